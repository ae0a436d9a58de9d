#!/usr/bin/env bash
# The abuse suite of issue 10 ("Bounded under abuse"), with real processes on
# 127.0.0.1: one mmrl-coordinator (a token file, port 0), an honest
# mmrl-worker running a small sweep, and abuse_client (a client of its own,
# tests/abuse/attacks.h) replaying the issue's attacks beside it. Checks:
#   - each attack gets the expected gRPC codes (abuse_client exits 0);
#   - the coordinator's peak RSS during each attack (VmHWM of /proc/PID/status,
#     reset before it through /proc/PID/clear_refs) stays within the RSS before
#     it plus the attack's bound (below, with why);
#   - its VmRSS once the abusers are gone and the sweep is done returns to the
#     baseline (taken after the honest sweep was submitted) plus 96 MB;
#   - the honest sweep finishes, every run done, with results identical to
#     `mmrl run-sweep` of the same file (scripts/result_hashes.sh).
# Items 5 (`mmrl local` whose worker dies) and 6 (SIGTERM with no coordinator)
# are the scenarios local-fails and sigterm of tests/integration/farm_integration.sh
# (ctest's abuse_stop_scenarios runs them under the label "abuse").
#
# Usage: abuse_suite.sh BIN_DIR [ATTACK...]
# Without attacks it runs the live ones; ABUSE_PENDING=1 adds every pending
# one, ABUSE_PENDING="snapshots probes" the ones named. Attacks (greedy always
# runs: the others write to the leases it holds):
#   live:    greedy poison grid nested million concurrent-submits commit-fails snapshots
#            probes
#   pending: none
#            (a pending attack is written against the behaviour issue 10 asks for; it fails on a
#            coordinator without it, see "pending" below)
# When a fix is merged, move its attack from `pending` to `live` below.
# ABUSE_KEEP_GOING=1 counts a failed attack and goes on (the suite still fails
# at the end): to measure the pending ones on a coordinator without their fix.
# KEEP=1 keeps the work directory.
set -euo pipefail

bin=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
shift
# What the live attacks expect (attacks.h; the pending ones below):
#   greedy              threads 1 and 256, LeaseRuns(1024): exactly 2 and
#                       --max-leases-per-worker (8) leases, then none; held until SIGTERM
#   poison              junk names for unleased and foreign runs: refused per message,
#                       nothing accepted; past 256 names on its own lease: RESOURCE_EXHAUSTED
#   grid                a 10^9-run grid, alone and 4 at once: INVALID_ARGUMENT
#   nested              arrays nested 20 000 deep: INVALID_ARGUMENT naming the depth
#   million             a sweep of 10^6 runs: INVALID_ARGUMENT (--max-runs-per-sweep, 10 000)
#   concurrent-submits  6 sweeps of 5 000 runs at once: some RESOURCE_EXHAUSTED
#                       (--max-concurrent-submits, 2), the rest accepted (then cancelled)
#   commit-fails        a commit that fails in the store (an injected trigger) counts
#                       as an attempt: leased --max-attempts (3) times, then failed
#                       with the cause in `mmrl status` and the coordinator's log
live=(greedy poison grid nested million concurrent-submits commit-fails snapshots probes)
# Live since the buffer budgets and streamed-metric checks (what each expects):
#   snapshots           24 snapshot-only messages of 62 MB to one lease: RESOURCE_EXHAUSTED
#                       (--max-run-bytes), peak RSS within the bound below
#   probes              steps = -7, condition = 123456, module rows of a flat-Q run,
#                       a snapshot key repeated: INVALID_ARGUMENT when streamed
pending=()
if [ $# -gt 0 ]; then
  attacks=(greedy "$@")
else
  attacks=("${live[@]}")
  case "${ABUSE_PENDING:-}" in
    "") ;;
    1) attacks+=("${pending[@]}") ;;
    *) read -r -a more <<<"$ABUSE_PENDING" && attacks+=("${more[@]}") ;;
  esac
fi
want() { [[ " ${attacks[*]} " == *" $1 "* ]]; }
pend() { [[ " ${pending[*]} " != *" $1 "* ]] || echo ", pending"; }  # for the logs

# The coordinator's limits the attacks are checked against.
max_leases=8    # --max-leases-per-worker: a 256-thread worker gets 8, a 1-thread one 2
max_attempts=3  # --max-attempts
lease_ms=3000   # --lease-ms; the greedy leases come back this long after it is gone

work=$(mktemp -d /tmp/mmrl_abuse.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [ -n "${KEEP:-}" ] || rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
log() { echo "[$(date +%T)] $*"; }
mmrl=$bin/mmrl
q() { "$mmrl" query "$1" --db "$db" | tail -n +2; }
kb() { sed -n "s/^$1:[[:space:]]*\([0-9]*\) kB$/\1/p" "/proc/$COORD_PID/status"; }

token=$work/token
echo "abuse-suite-token-0123456789abcdef" >"$token"
chmod 600 "$token"
db=$work/farm.db

# The honest sweep: 32 runs, a few seconds on 2 threads. The pendulum runs
# come first in the queue (so the greedy holder takes 10 of them) and report
# named scalars and traces, the metrics that item 1's poisoning broke.
sweep=$work/honest.json
cat >"$sweep" <<'JSON'
{"name": "honest", "studies": [
  {"experiment": "pendulum", "agents": [{"agent": "mlqc"}, {"agent": "actor-critic"}],
   "seeds": 6, "trials": 10, "trace_trials": [3]},
  {"experiment": "hunting", "agents": [{"agent": "flat-q"}, {"agent": "mmrl"}],
   "seeds": 10, "trials": 3000, "snapshot_trials": [1000]}]}
JSON
total=32
held=$((2 + max_leases))

log "reference: mmrl run-sweep (in-process, no abuse)"
"$mmrl" run-sweep "$sweep" --db "$work/ref.db" --threads 2 --quiet >/dev/null 2>"$work/ref.err" &
ref_pid=$!
pids+=("$ref_pid")

"$bin/mmrl-coordinator" --listen 127.0.0.1:0 --db "$db" --token-file "$token" \
  --lease-ms "$lease_ms" --max-attempts "$max_attempts" --max-leases-per-worker "$max_leases" \
  >"$work/coord.out" 2>"$work/coord.err" &
COORD_PID=$!
pids+=("$COORD_PID")
for _ in $(seq 600); do
  grep -q "listening on" "$work/coord.out" 2>/dev/null && break
  kill -0 "$COORD_PID" 2>/dev/null || fail "coordinator exited: $(cat "$work/coord.err")"
  sleep 0.05
done
PORT=$(sed -n 's/^listening on .*:\([0-9]*\)$/\1/p' "$work/coord.out")
[ -n "$PORT" ] || fail "coordinator did not start"
c=(--coordinator "127.0.0.1:$PORT" --token-file "$token")
abuse() { "$bin/abuse_client" "$@" "${c[@]}"; }

"$mmrl" submit "$sweep" "${c[@]}" >/dev/null
base_rss=$(kb VmRSS)
log "coordinator pid $COORD_PID on port $PORT; baseline VmRSS $((base_rss / 1024)) MB (VmHWM $(($(kb VmHWM) / 1024)) MB)"

# attack NAME BOUND_MB ARGS...: runs one attack, which must exit 0, and checks
# that the coordinator's peak RSS during it stays within BOUND_MB of its RSS
# before it.
attack() {
  local name=$1 bound=$2
  shift 2
  local before rc=0 peak
  before=$(kb VmRSS)
  echo 5 >"/proc/$COORD_PID/clear_refs"  # VmHWM := VmRSS
  abuse "$name" "$@" >"$work/$name.out" 2>&1 || rc=$?
  kill -0 "$COORD_PID" 2>/dev/null || fail "$name: the coordinator died: $(tail -3 "$work/coord.err")"
  peak=$(kb VmHWM)
  sed 's/^/    /' "$work/$name.out"
  log "  $name: coordinator VmHWM $((peak / 1024)) MB, RSS before $((before / 1024)) MB (+$(((peak - before) / 1024)) MB, bound +$bound MB); VmRSS now $(($(kb VmRSS) / 1024)) MB"
  [ "$rc" = 0 ] || attack_failed "$name: abuse_client exit $rc (see the FAIL lines above)"
  [ $((peak - before)) -le $((bound * 1024)) ] ||
    attack_failed "$name: the coordinator's peak RSS grew by $(((peak - before) / 1024)) MB, over $bound MB"
}
# With ABUSE_KEEP_GOING=1 a failed attack is counted and the suite goes on
# (to measure every pending attack against a coordinator without its fix);
# the suite still fails at the end.
failed_attacks=()
attack_failed() {
  [ -n "${ABUSE_KEEP_GOING:-}" ] || fail "$1"
  echo "FAIL (going on): $1" >&2
  failed_attacks+=("$1")
}

# ---- item 3: the greedy holder, started before the honest worker -----------
log "== greedy (item 3): threads 1 and 256 ask for 1024 leases each =="
"$bin/abuse_client" greedy "${c[@]}" --leases-out "$work/leases" --expect-cap-1 2 \
  --expect-cap-256 "$max_leases" >"$work/greedy.out" 2>&1 &
greedy_pid=$!
pids+=("$greedy_pid")
for _ in $(seq 1200); do
  grep -q "^holding" "$work/greedy.out" 2>/dev/null && break
  kill -0 "$greedy_pid" 2>/dev/null || break
  sleep 0.05
done
sed 's/^/    /' "$work/greedy.out"
grep -q "^holding $held leases" "$work/greedy.out" || fail "greedy: not holding $held leases"
grep -q "^FAIL" "$work/greedy.out" && fail "greedy: a lease cap did not hold"

log "honest worker: mmrl-worker --threads 2"
"$bin/mmrl-worker" "${c[@]}" --threads 2 --name honest 2>"$work/honest.log" &
honest_pid=$!
pids+=("$honest_pid")

# ---- the attacks, one at a time, while the honest worker runs --------------
# Bounds on the growth of the coordinator's peak RSS, over the RSS before:
#  64 MB where the attack should cost the coordinator nothing but the
#     messages it is refusing: poison's are ~0.6 MB (64 names x 50 trials),
#     grid's 1 KB, nested's 40 KB. The honest worker's own load beside it is
#     a few MB (at most 4 leased runs of 3 000 trials, ~200 bytes a trial,
#     and its 8 192-trial messages). Before the fixes these attacks cost
#     ~1 GB (grid, 3.9 GB four at once) or tens of seconds of parsing.
#  256 MB for the 62 MB snapshot messages: gRPC holds a message in flight in
#     its wire buffer, the parsed request and, once decoded, the snapshots
#     (3 x 64 MiB at the --max-message-bytes limit), plus what the run may
#     buffer (--max-run-bytes, 32 MiB); before the fix the flood buffered 1.7 GB.
want poison && { log "== poison (item 1) =="; attack poison 64 --leases "$work/leases" --messages 100 --max-run-id 64; }
want grid && { log "== grid (item 4) =="; attack grid 64 --concurrent 4; }
want snapshots && { log "== snapshots (item 2$(pend snapshots)) =="; attack snapshots 256 --leases "$work/leases" --lease-index 1; }
want nested && { log "== nested (item 4) =="; attack nested 64 --depth 20000; }

# Beside the greedy holder, the honest worker gets through everything else.
deadline=$((SECONDS + 300))
until [ "$(q "SELECT count(*) FROM runs r JOIN sweeps s USING(sweep_id) WHERE s.name = 'honest' AND r.status = 'done'")" -ge $((total - held)) ]; do
  [ "$SECONDS" -lt "$deadline" ] || fail "the honest worker finished only $(q "SELECT count(*) FROM runs WHERE status = 'done'") runs beside the greedy holder"
  sleep 0.2
done
log "honest worker: $((total - held))/$total runs done while the greedy holder keeps its $held leases"

kill -TERM "$greedy_pid"
rc=0
wait "$greedy_pid" || rc=$?
sed -n 's/^/    /; /^    note/p' "$work/greedy.out"
[ "$rc" = 0 ] || fail "greedy: exit $rc: $(grep FAIL "$work/greedy.out")"
log "greedy holder gone; its leases come back after ${lease_ms} ms"

deadline=$((SECONDS + 300))
until [ "$(q "SELECT count(*) FROM runs r JOIN sweeps s USING(sweep_id) WHERE s.name = 'honest' AND r.status = 'done'")" = "$total" ]; do
  [ "$SECONDS" -lt "$deadline" ] || fail "honest sweep: $(q "SELECT group_concat(status || ':' || n) FROM (SELECT status, count(*) n FROM runs GROUP BY 1)")"
  sleep 0.2
done
after_rss=$(kb VmRSS)
log "honest sweep done: $total/$total; coordinator VmRSS $((after_rss / 1024)) MB (baseline $((base_rss / 1024)) MB)"
# "Returns to its baseline": glibc keeps up to M_TRIM_THRESHOLD (64 MiB,
# server/farm/malloc_tuning.h) of freed memory at the top of a heap before it
# gives it back, and the honest sweep's own rows cost a few MB; 96 MB leaves
# room for both (measured: +9..13 MB on main, +29..40 MB after a refused
# snapshot flood with budgets; +800..1300 MB after an accepted one).
[ $((after_rss - base_rss)) -le $((96 * 1024)) ] ||
  attack_failed "the coordinator's RSS stayed $(((after_rss - base_rss) / 1024)) MB over its baseline after the abusers left"
kill -TERM "$honest_pid"
rc=0
wait "$honest_pid" || rc=$?
[ "$rc" = 0 ] || fail "honest worker: exit $rc: $(tail -3 "$work/honest.log")"
[ "$(q "SELECT count(*) FROM runs r JOIN sweeps s USING(sweep_id) WHERE s.name = 'honest' AND r.status <> 'done'")" = 0 ] ||
  fail "honest runs not done"
rc=0
wait "$ref_pid" || rc=$?
[ "$rc" = 0 ] || fail "mmrl run-sweep: exit $rc: $(cat "$work/ref.err")"
"$src/scripts/result_hashes.sh" "$work/ref.db" >"$work/ref.hashes"
"$src/scripts/result_hashes.sh" "$db" | grep '^honest ' >"$work/farm.hashes" || true
[ "$(wc -l <"$work/ref.hashes")" = "$total" ] || fail "the reference has $(wc -l <"$work/ref.hashes") runs"
diff "$work/ref.hashes" "$work/farm.hashes" >"$work/hashes.diff" ||
  fail "honest results differ from mmrl run-sweep: $(head -5 "$work/hashes.diff")"
log "honest results identical to mmrl run-sweep ($total runs; re-leased after the abusers: $(q "SELECT count(*) FROM runs r JOIN sweeps s USING(sweep_id) WHERE s.name = 'honest' AND r.attempts > 0"))"

# ---- attacks that need the coordinator to themselves (no other worker) -----
if want commit-fails; then
  log "== commit-fails (item 7$(pend commit-fails)) =="
  # The store refuses this sweep's trial rows, as a full disk would refuse
  # any (a trigger, as in farm_integration.sh's local-fails). Issue 10's
  # duplicate snapshot key did the same on main, but a coordinator that
  # validates what it buffers refuses the repeat when it is streamed (probes).
  echo '{"name": "commitfail", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
    "seeds": 1, "first_seed": 4242, "trials": 17}]}' >"$work/commitfail.json"
  "$mmrl" submit "$work/commitfail.json" "${c[@]}" >/dev/null
  sqlite3 -cmd ".timeout 10000" "$db" "CREATE TRIGGER abuse_commit_fault BEFORE INSERT ON trials
    WHEN NEW.run_id IN (SELECT run_id FROM runs JOIN sweeps USING(sweep_id) WHERE name = 'commitfail')
    BEGIN SELECT RAISE(FAIL, 'injected commit failure'); END;"
  attack commit-fails 64 --sweep-file "$work/commitfail.json" --trials 17 --spoil none \
    --cause "injected commit failure" --rounds $((max_attempts + 2)) --expect-attempts "$max_attempts"
  grep -q "injected commit failure" "$work/coord.err" ||
    attack_failed "commit-fails: the coordinator logged no cause"
  "$mmrl" status commitfail "${c[@]}" >"$work/commitfail.status" 2>&1 || true
  grep -q "injected commit failure" "$work/commitfail.status" ||
    attack_failed "commit-fails: mmrl status shows no cause: $(cat "$work/commitfail.status")"
fi
if want probes; then
  log "== probes (item 8$(pend probes)) =="
  echo '{"name": "probes", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
    "seeds": 4, "first_seed": 777, "trials": 20}]}' >"$work/probes.json"
  attack probes 64 --sweep-file "$work/probes.json" --trials 20
fi
if want concurrent-submits; then
  log "== concurrent-submits (item 4) =="
  # Bound: at most --max-concurrent-submits (2) sweeps expand at once, ~1.8 kB
  # a planned run (measured: six of 20 000 runs at once took +210 MB), so
  # ~18 MB, and the 64 MB of the other attacks.
  attack concurrent-submits 96 --count 6 --runs 5000
fi
if want million; then
  log "== million (item 4) =="
  attack million 64 --runs 1000000
fi

kill -TERM "$COORD_PID"
rc=0
wait "$COORD_PID" || rc=$?
[ "$rc" = 0 ] || fail "coordinator: exit $rc: $(tail -3 "$work/coord.err")"
[ "$(sqlite3 "$db" "PRAGMA integrity_check")" = ok ] || fail "integrity_check"
[ ${#failed_attacks[@]} = 0 ] || fail "${#failed_attacks[@]} attack(s) failed: $(printf '\n  %s' "${failed_attacks[@]}")"
log "== abuse suite passed: ${attacks[*]} =="
