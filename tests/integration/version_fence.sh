#!/usr/bin/env bash
# The version fence (issue 11 item 2) with real processes on 127.0.0.1: a
# sweep is bound to the numerics fingerprint of its first executed run, and a
# worker of other numerics is refused it. The other build is
# mmrl-worker-test-numerics: mmrl-worker with its fingerprint salted by a
# compile-time test option (tests/CMakeLists.txt). Usage: version_fence.sh BIN_DIR
#   1. a coordinator, a 30-run sweep; an honest worker runs until a run is
#      committed, then is stopped (SIGTERM): the sweep is bound to its build
#   2. the other worker: exits non-zero within 20 s, its log names
#      FAILED_PRECONDITION and both fingerprints; no run changed
#   3. the honest worker again: the sweep completes, every provenance row of
#      the honest fingerprint
#   4. a second sweep, partly run by the honest worker; after a coordinator
#      restart (the binding read from the store) the other worker is refused
set -euo pipefail

bin=$(cd "$1" && pwd)
mmrl=$bin/mmrl
work=$(mktemp -d /tmp/mmrl_fence_it.XXXXXX)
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
q() { "$mmrl" query "$1" --db "$db" | tail -n +2; }

start_coordinator() {  # sets COORD_PID and PORT
  local out=$work/coord.$RANDOM.out
  "$bin/mmrl-coordinator" --listen "127.0.0.1:${1:-0}" --db "$db" >"$out" 2>>"$work/coord.err" &
  COORD_PID=$!
  pids+=("$COORD_PID")
  for _ in $(seq 200); do
    if grep -q "listening on" "$out" 2>/dev/null; then
      PORT=$(sed -n 's/^listening on .*:\([0-9]*\)$/\1/p' "$out")
      return 0
    fi
    kill -0 "$COORD_PID" 2>/dev/null || fail "coordinator exited: $(cat "$work/coord.err")"
    sleep 0.05
  done
  fail "coordinator did not start"
}

# refused_worker: the other build must exit non-zero, refused, changing nothing.
refused_worker() {
  local before after logf=$work/other.$RANDOM.log
  before=$(q "SELECT group_concat(run_id || status, ',') FROM runs")
  set +e
  timeout 20 "$bin/mmrl-worker-test-numerics" --coordinator "127.0.0.1:$PORT" --threads 1 \
    2>"$logf"
  local rc=$?
  set -e
  [ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] || fail "the other worker exited $rc: $(cat "$logf")"
  grep -q "FAILED_PRECONDITION" "$logf" || fail "no FAILED_PRECONDITION in: $(cat "$logf")"
  grep -q "bound to numerics fingerprint $honest" "$logf" || fail "log lacks $honest: $(cat "$logf")"
  grep -q "this worker has fingerprint $other" "$logf" || fail "log lacks $other: $(cat "$logf")"
  after=$(q "SELECT group_concat(run_id || status, ',') FROM runs")
  [ "$before" = "$after" ] || fail "the refused worker changed runs"
  log "  refused (exit $rc): $(grep -m1 FAILED_PRECONDITION "$logf")"
}

fp() { "$1" --version | sed -n 's/^numerics *\([0-9a-f]*\) .*/\1/p'; }
honest=$(fp "$bin/mmrl-worker")
other=$(fp "$bin/mmrl-worker-test-numerics")
[ -n "$honest" ] && [ -n "$other" ] || fail "no fingerprint from --version"
[ "$honest" != "$other" ] || fail "the test build has the same fingerprint $honest"
log "fingerprints: mmrl-worker $honest, mmrl-worker-test-numerics $other"

db=$work/fence.db
sweep=$work/fence.json
cat >"$sweep" <<'JSON'
{"name": "fence", "studies": [{"experiment": "hunting",
  "agents": [{"agent": "mmrl"}], "seeds": 30, "trials": 3000}]}
JSON
start_coordinator
"$mmrl" submit "$sweep" --coordinator "127.0.0.1:$PORT" >/dev/null

log "1. an honest worker until its first commit"
"$bin/mmrl-worker" --coordinator "127.0.0.1:$PORT" --threads 1 2>>"$work/honest.log" &
honest_pid=$!
pids+=("$honest_pid")
for _ in $(seq 600); do
  [ "$(q "SELECT count(*) FROM provenance")" -ge 1 ] && break
  sleep 0.05
done
kill -TERM "$honest_pid"
wait "$honest_pid" || true
done_=$(q "SELECT count(*) FROM runs WHERE status = 'done'")
[ "$done_" -ge 1 ] && [ "$done_" -lt 30 ] || fail "$done_ runs done after the first stop"
log "  $done_ of 30 runs done, bound to $honest"

log "2. the worker of other numerics"
refused_worker
grep -q "refused worker .*bound to numerics fingerprint $honest" "$work/coord.err" ||
  fail "the coordinator did not log the refusal"

log "3. the honest worker completes the sweep"
"$bin/mmrl-worker" --coordinator "127.0.0.1:$PORT" --threads 2 2>>"$work/honest.log" &
honest_pid=$!
pids+=("$honest_pid")
for _ in $(seq 1200); do
  [ "$(q "SELECT count(*) FROM runs WHERE status = 'done'")" -ge 30 ] && break
  sleep 0.1
done
kill -TERM "$honest_pid"
wait "$honest_pid" || true
[ "$(q "SELECT count(*) FROM provenance WHERE fingerprint = '$honest'")" = 30 ] ||
  fail "not every run has the honest fingerprint: $(q "SELECT fingerprint, count(*) FROM provenance GROUP BY 1")"

log "4. after a restart the binding comes from the store"
kill -TERM "$COORD_PID"
wait "$COORD_PID" 2>/dev/null || true
# A second sweep, partly run by the honest worker, then a restart: the new
# coordinator reads the binding from the store's provenance.
sweep2=$work/fence2.json
cat >"$sweep2" <<'JSON'
{"name": "fence2", "studies": [{"experiment": "hunting",
  "agents": [{"agent": "flat-q"}], "seeds": 20, "trials": 3000}]}
JSON
start_coordinator
"$mmrl" submit "$sweep2" --coordinator "127.0.0.1:$PORT" >/dev/null
"$bin/mmrl-worker" --coordinator "127.0.0.1:$PORT" --threads 1 2>>"$work/honest.log" &
honest_pid=$!
pids+=("$honest_pid")
for _ in $(seq 600); do
  [ "$(q "SELECT count(*) FROM provenance p JOIN runs r USING (run_id) JOIN sweeps s USING (sweep_id) WHERE s.name = 'fence2'")" -ge 1 ] && break
  sleep 0.05
done
kill -TERM "$honest_pid"
wait "$honest_pid" || true
[ "$(q "SELECT count(*) FROM runs WHERE status = 'pending'")" -ge 1 ] || fail "fence2 has no pending run"
kill -TERM "$COORD_PID"
wait "$COORD_PID" 2>/dev/null || true
start_coordinator
refused_worker
kill -TERM "$COORD_PID"
wait "$COORD_PID" 2>/dev/null || true
log "PASS: version fence"
