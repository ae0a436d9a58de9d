#!/usr/bin/env bash
# Prints one line per finished run of a results database: its sweep, run key
# and a SHA3-256 of every row it owns (trials, module_trials, snapshots,
# trial_metrics, module_metrics, traces; trial_epochs for a run recorded as
# epochs), in key order. Two databases hold the
# same results exactly when the outputs are equal, whatever their run ids (the
# runs of a sweep that grew, or ran in another order, keep their hashes):
#   diff <(scripts/result_hashes.sh a.db) <(scripts/result_hashes.sh b.db)
# Used to show that a change of the code leaves the paper's numbers alone.
# A change that adds per-trial metrics leaves the others alone when the hashes
# agree without the new ones: EXCLUDE_METRICS=name1,name2 drops those names
# from trial_metrics and module_metrics (hash both stores with the same list:
# the hashed statement text includes it).
set -euo pipefail
db=${1:?usage: [EXCLUDE_METRICS=a,b] scripts/result_hashes.sh DB}
exclude=""
if [ -n "${EXCLUDE_METRICS:-}" ]; then
  [[ "$EXCLUDE_METRICS" =~ ^[A-Za-z0-9_,]+$ ]] || { echo "EXCLUDE_METRICS: names and commas only" >&2; exit 2; }
  exclude=" AND name NOT IN ('${EXCLUDE_METRICS//,/\',\'}')"
fi
tables="trials module_trials snapshots trial_metrics module_metrics traces"
parts=""
for t in $tables; do
  # Every column but run_id, in the table's own order; a table an older store lacks is skipped.
  cols=$(sqlite3 -readonly "$db" "SELECT group_concat(name, ', ') FROM pragma_table_info('$t') WHERE name <> 'run_id'")
  [ -n "$cols" ] || continue
  pk=$(sqlite3 -readonly "$db" "SELECT group_concat(name, ', ') FROM (SELECT name FROM pragma_table_info('$t') WHERE pk > 0 AND name <> 'run_id' ORDER BY pk)")
  # sha3_query hashes each statement's text with its rows, so the text names the
  # run by its sweep and key, never by its run_id (which differs between stores
  # that ran the same runs in another order).
  where=""
  case $t in trial_metrics | module_metrics) where=$exclude ;; esac
  parts="$parts || hex(sha3_query(printf('SELECT $cols FROM $t WHERE run_id = (SELECT run_id FROM runs WHERE run_key = %Q AND sweep_id IS (SELECT sweep_id FROM sweeps WHERE name = %Q))${where//\'/\'\'} ORDER BY ${pk:-rowid}', r.run_key, s.name)))"
done
# A run recorded as epochs (schema v9: trial_epochs instead of trials) adds
# its epochs' rows; every other run's hash is what it was before v9.
if [ -n "$(sqlite3 -readonly "$db" "SELECT 1 FROM pragma_table_info('trial_epochs') LIMIT 1")" ]; then
  cols=$(sqlite3 -readonly "$db" "SELECT group_concat(name, ', ') FROM pragma_table_info('trial_epochs') WHERE name <> 'run_id'")
  parts="$parts || CASE WHEN EXISTS (SELECT 1 FROM trial_epochs e WHERE e.run_id = r.run_id) THEN hex(sha3_query(printf('SELECT $cols FROM trial_epochs WHERE run_id = (SELECT run_id FROM runs WHERE run_key = %Q AND sweep_id IS (SELECT sweep_id FROM sweeps WHERE name = %Q)) ORDER BY last_trial, condition', r.run_key, s.name))) ELSE '' END"
fi
sqlite3 -readonly -separator ' ' "$db" \
  "SELECT coalesce(s.name, '(mmrl run)'), r.run_key, hex(sha3(''$parts, 256))
   FROM runs r LEFT JOIN sweeps s ON s.sweep_id = r.sweep_id WHERE r.status = 'done'
   ORDER BY 1, 2"
