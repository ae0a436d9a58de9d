#!/usr/bin/env bash
# Checks every #include of the project's C++ sources against the allowed
# dependencies between folders. The rules are stated once, in ARCHITECTURE.md:
# the table between the "include rules" markers, read here. For each include
# that breaks them prints file:line and the rule broken, then exits 1; exits 0
# when none does, 2 when the table itself is wrong (a cycle, an unknown
# layer). Bash, git and awk only; scripts/test.sh runs it.
#
# A file belongs to the layer whose path prefix (column "files") is the
# longest that matches its path; an include "x/y.h" names a project file when
# a layer's prefix matches it, else it is from outside the project. A file may
# include its own layer's files, those of the layers in "may include", and
# from outside the project what "outside" allows: `any`, or `std` (a standard
# header: <name>, no '/' and no '.') and the listed prefixes.
set -euo pipefail
cd "$(dirname "$0")/.."

# Tracked and new (not ignored) sources, so that a file not yet added is checked too.
mapfile -t sources < <(git ls-files --cached --others --exclude-standard -- '*.cc' '*.h' | sort -u |
  while read -r f; do [ -f "$f" ] && echo "$f"; done)
# The repository's top-level folders: an include into one that no layer covers is an error.
folders=$(git ls-files --cached --others --exclude-standard | awk -F/ 'NF > 1 { print $1 }' | sort -u |
  tr '\n' ' ')

awk -v folders="$folders" '
function trim(s) { gsub(/^[ \t]+|[ \t]+$/, "", s); return s }
# The backquoted tokens of s, into out[1..n]; returns n.
function quoted(s, out,    n) {
  n = 0
  while (match(s, /`[^`]+`/)) {
    out[++n] = substr(s, RSTART + 1, RLENGTH - 2)
    s = substr(s, RSTART + RLENGTH)
  }
  return n
}
# The layer of a path: the one with the longest matching prefix ("" if none).
function layer_of(path,    i, best, len) {
  best = ""; len = 0
  for (i = 1; i <= nprefix; i++) {
    if (index(path, prefix[i]) == 1 && length(prefix[i]) > len) {
      best = prefix_layer[i]; len = length(prefix[i])
    }
  }
  return best
}
function fail(where, message) { print where ": " message; ++errors }

# ---- ARCHITECTURE.md: | layer | files | may include | outside | ----
FNR == NR {
  if ($0 ~ /<!-- include rules/) { in_rules = 1; next }
  if ($0 ~ /<!-- end of include rules/) { in_rules = 0; next }
  if (!in_rules || $0 !~ /^\|/ || $0 ~ /^\|[-| ]*$/) next
  split($0, col, "|")
  name = trim(col[2])
  if (name == "layer") next
  gsub(/`/, "", name)
  layers[name] = 1; order[++nlayers] = name
  n = quoted(col[3], tok)
  if (n == 0) { print "ARCHITECTURE.md:" FNR ": layer " name " names no files"; bad_rules = 1 }
  for (i = 1; i <= n; i++) { prefix[++nprefix] = tok[i]; prefix_layer[nprefix] = name }
  deps = trim(col[4]); gsub(/`/, "", deps)
  if (deps == "anything") all[name] = 1
  else if (deps != "" && deps != "-") {
    n = split(deps, tok, ",")
    for (i = 1; i <= n; i++) { d = trim(tok[i]); allowed[name, d] = 1; wanted[name, d] = FNR }
  }
  allowed_text[name] = deps == "" || deps == "-" ? "no other layer" : deps
  out = trim(col[5])
  if (out ~ /^any/) outside_any[name] = 1
  else {
    if (out ~ /(^|[ ,])std([ ,]|$)/) outside_std[name] = 1
    n = quoted(out, tok)
    for (i = 1; i <= n; i++) outside[name, ++noutside[name]] = tok[i]
  }
  gsub(/`/, "", out)
  outside_text[name] = out
  next
}

# ---- the sources ----
FNR == 1 {
  if (!checked_rules) {
    checked_rules = 1
    if (nlayers == 0) { print "ARCHITECTURE.md: no include rules found"; bad_rules = 1 }
    for (key in wanted) {
      split(key, kv, SUBSEP)
      if (!(kv[2] in layers)) {
        print "ARCHITECTURE.md:" wanted[key] ": layer " kv[1] " may include \"" kv[2] "\", which is no layer"
        bad_rules = 1
      }
    }
    # The rules must allow no cycle (a layer that could include itself through
    # others): the transitive closure of "may include", rows of `anything` aside.
    for (key in allowed) reach[key] = 1
    for (k = 1; k <= nlayers; k++)
      for (i = 1; i <= nlayers; i++)
        if ((order[i], order[k]) in reach)
          for (j = 1; j <= nlayers; j++)
            if ((order[k], order[j]) in reach) reach[order[i], order[j]] = 1
    for (i = 1; i <= nlayers; i++) {
      if ((order[i], order[i]) in reach) {
        print "ARCHITECTURE.md: the include rules have a cycle through " order[i]
        bad_rules = 1
      }
    }
    if (bad_rules) exit 2
  }
  file_layer = layer_of(FILENAME)
  if (file_layer == "") fail(FILENAME, "no layer of ARCHITECTURE.md covers this file")
}
file_layer != "" && /^[ \t]*#[ \t]*include[ \t]*[<"]/ {
  line = $0
  sub(/^[ \t]*#[ \t]*include[ \t]*/, "", line)
  angle = substr(line, 1, 1) == "<"
  path = substr(line, 2)
  if (angle) sub(/>.*/, "", path)
  else sub(/".*/, "", path)
  shown = angle ? "<" path ">" : "\"" path "\""
  where = FILENAME ":" FNR
  target = layer_of(path)
  if (target != "") {
    if (target != file_layer && !(file_layer in all) && !((file_layer, target) in allowed)) {
      fail(where, "#include " shown ": " file_layer " may not include " target \
           " (" file_layer " may include: " allowed_text[file_layer] "; ARCHITECTURE.md)")
    }
    next
  }
  top = path; sub(/\/.*/, "", top)
  if (index(path, "/") > 0 && index(" " folders, " " top " ") > 0) {
    fail(where, "#include " shown ": no layer of ARCHITECTURE.md covers " top "/")
    next
  }
  if (file_layer in outside_any) next
  if (angle && path !~ /[\/.]/ && (file_layer in outside_std)) next
  for (i = 1; i <= noutside[file_layer]; i++) {
    if (index(path, outside[file_layer, i]) == 1) next
  }
  fail(where, "#include " shown ": " file_layer " may include from outside the project only " \
       outside_text[file_layer] " (ARCHITECTURE.md)")
}
END {
  if (bad_rules) exit 2
  if (errors) {
    print errors " include(s) break the allowed dependencies of ARCHITECTURE.md" > "/dev/stderr"
    exit 1
  }
}
' ARCHITECTURE.md "${sources[@]}"
echo "includes: ${#sources[@]} files follow the allowed dependencies of ARCHITECTURE.md"
