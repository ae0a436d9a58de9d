#!/usr/bin/env bash
# Integration tests of the farm with real processes on 127.0.0.1 (port 0 for
# the first start; a restarted coordinator reuses its port). Each scenario is
# bounded in time. Usage: farm_integration.sh BIN_DIR [SCENARIO...]
#   workers-killed  kill -9 a worker 10 times during a 60-run sweep
#   coord-killed    kill -9 the coordinator at ~25/50/75% and restart it
#   sigstop         a worker paused past its lease: its late writes are rejected
#   malformed       >= 30 malformed sweeps and bad invocations: exit 2, DB unchanged
#   auth            wrong/no token, oversized message: rejected, nothing written
#   sigterm         SIGTERM ends a worker promptly with no coordinator, mid-run
#                   and (twice) at once; the sweep then completes exactly
#   local-fails     `mmrl local` and `mmrl run-sweep` whose store refuses
#                   writes (an injected trigger): exit 1 with the cause, promptly
#   export          `mmrl export` of a farm-run store equals run-sweep's, matches
#                   the run_summary view; `mmrl diff` of two groups; bad exports
#                   exit 2 and write no file
#   degraded        a full store (--max-db-bytes): `mmrl local` exits 1 with the
#                   cause after --degraded-wait-s; a coordinator says degraded
#                   (status, log), its worker waits instead of exiting, and after
#                   a restart with room the sweep ends as `mmrl run-sweep` does
#   resume-retry    `submit --dry-run` and `local --dry-run` write nothing; runs
#                   failed by an injected fault are re-queued by `mmrl retry`
#                   (their errors kept in `retries`) and complete; a cancelled
#                   sweep is resumed through the coordinator and, with --db,
#                   without one; refusals exit 2 and change nothing
#   read-only       `mmrl report`, `query` and `claims` read a store on a
#                   read-only bind mount (skipped where no mount can be made)
# `mmrl query` runs in a loop during workers-killed and coord-killed: any
# "database is locked" or a query slower than 5 s fails the test.
set -euo pipefail

bin=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
shift
scenarios=("$@")
[ ${#scenarios[@]} -eq 0 ] && scenarios=(malformed auth sigstop sigterm local-fails export degraded resume-retry read-only workers-killed coord-killed)
mmrl=$bin/mmrl
work=$(mktemp -d /tmp/mmrl_farm_it.XXXXXX)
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

# start_coordinator DB LISTEN [args...]: sets COORD_PID and PORT.
start_coordinator() {
  local db=$1 listen=$2
  shift 2
  local out=$work/coord.$RANDOM.out
  "$bin/mmrl-coordinator" --listen "$listen" --db "$db" "$@" >"$out" 2>>"$work/coord.err" &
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

start_worker() {  # start_worker LOG [args...]: sets WORKER_PID
  local logf=$1
  shift
  "$bin/mmrl-worker" --coordinator "127.0.0.1:$PORT" "$@" 2>>"$logf" &
  WORKER_PID=$!
  pids+=("$WORKER_PID")
}

q() { "$mmrl" query "$1" --db "$2" | tail -n +2; }
# The harness's own reads with the sqlite3 shell wait for locks like every
# reader should (after a kill -9 the first opener recovers the WAL, briefly
# holding a lock); without a timeout the shell fails at once with "locked".

# The content of every results table, canonical, keyed by run key (not run id).
digest() {
  sqlite3 -cmd ".timeout 10000" "$1" "
    SELECT r.run_key, t.trial, t.steps, quote(t.reward), t.terminated, t.condition
      FROM trials t JOIN runs r USING(run_id) ORDER BY 1, 2;
    SELECT r.run_key, m.trial, m.module, quote(m.responsibility), quote(m.likelihood)
      FROM module_trials m JOIN runs r USING(run_id) ORDER BY 1, 2, 3;
    SELECT r.run_key, s.trial, s.module, s.kind, s.data
      FROM snapshots s JOIN runs r USING(run_id) ORDER BY 1, 2, 3, 4;" | sha256sum | cut -d' ' -f1
}

db_checksum() {  # the database's logical content (any file, even a missing one)
  if [ -f "$1" ]; then sqlite3 -cmd ".timeout 10000" "$1" .dump | sha256sum | cut -d' ' -f1; else echo missing; fi
}

wait_done() {  # wait_done DB TOTAL SECONDS
  local deadline=$((SECONDS + $3))
  while [ "$SECONDS" -lt "$deadline" ]; do
    local done_
    done_=$(q "SELECT count(*) FROM runs WHERE status = 'done'" "$1")
    [ "$done_" -ge "$2" ] && return 0
    sleep 0.2
  done
  fail "only $(q "SELECT count(*) FROM runs WHERE status = 'done'" "$1")/$2 runs done after $3 s"
}

# A loop of read-only queries during ingestion; its log is checked afterwards.
start_query_loop() {  # start_query_loop DB LOG
  (
    while :; do
      start=$(date +%s%N)
      if ! out=$("$mmrl" query "SELECT count(*), sum(steps) FROM trials" --db "$1" 2>&1); then
        echo "query failed: $out"
      fi
      ms=$((($(date +%s%N) - start) / 1000000))
      [ "$ms" -gt 5000 ] && echo "query took $ms ms"
      echo "ok" >>"$2.count"
      sleep 0.05
    done
  ) >>"$2" 2>&1 &
  QUERY_PID=$!
  pids+=("$QUERY_PID")
}

check_query_loop() {  # check_query_loop LOG
  kill "$QUERY_PID" 2>/dev/null || true
  wait "$QUERY_PID" 2>/dev/null || true
  local n
  n=$(wc -l <"$1.count" 2>/dev/null || echo 0)
  [ "$n" -ge 10 ] || fail "query loop ran only $n queries"
  if grep -qi "locked\|failed\|took" "$1"; then fail "query loop: $(head -3 "$1")"; fi
  log "  $n concurrent queries, none locked or slow"
}

# ---- the sweep of the fault tests, and its fault-free reference ---------------
sweep60=$work/sweep60.json
cat >"$sweep60" <<'JSON'
{"name": "faults60", "studies": [{"experiment": "hunting",
  "agents": [{"agent": "flat-q"}, {"agent": "cql"}, {"agent": "mmrl"}],
  "seeds": 20, "trials": 10000, "snapshot_trials": [5000]}]}
JSON
ref=$work/ref.db
reference() {
  if [ ! -f "$ref" ]; then
    log "reference: mmrl run-sweep (in-process, fault-free)"
    "$mmrl" run-sweep "$sweep60" --db "$ref" --threads 2 --quiet >/dev/null
    REF_DIGEST=$(digest "$ref")
  fi
}

expect_complete() {  # expect_complete DB: 60 runs done, exact rows, equal to the reference
  local db=$1
  [ "$(q "SELECT count(*) FROM runs WHERE status = 'done'" "$db")" = 60 ] || fail "not all done"
  [ "$(q "SELECT count(*) FROM trials" "$db")" = 600000 ] || fail "trial rows"
  [ "$(q "SELECT count(*) FROM (SELECT DISTINCT run_id, trial FROM trials)" "$db")" = 600000 ] ||
    fail "duplicate trials"
  [ "$(q "SELECT count(*) FROM module_trials" "$db")" = "$(q "SELECT count(*) FROM module_trials" "$ref")" ] ||
    fail "module rows"
  [ "$(sqlite3 -cmd ".timeout 10000" "$db" "PRAGMA integrity_check")" = ok ] || fail "integrity_check"
  [ "$(digest "$db")" = "$REF_DIGEST" ] || fail "metrics differ from the fault-free run"
}

scenario_workers_killed() {
  reference
  local db=$work/wk.db
  start_coordinator "$db" 127.0.0.1:0 --lease-ms 1000 --max-attempts 50
  "$mmrl" submit "$sweep60" --coordinator "127.0.0.1:$PORT" >/dev/null
  start_query_loop "$db" "$work/wk.queries"
  local w=()
  for i in 0 1 2; do
    start_worker "$work/wk.worker.log" --threads 1
    w[$i]=$WORKER_PID
  done
  local kills=0 deadline=$((SECONDS + 120)) done_at_last_kill=0
  # Kill often enough that the 10 kills land while the sweep runs, however
  # fast this machine is: every kill holds a run back by its 1 s lease. A kill
  # happens only while runs are leased (read just before it); the victim is
  # the worker started longest ago, so it has had time to lease.
  while [ "$kills" -lt 10 ] && [ "$SECONDS" -lt "$deadline" ]; do
    sleep 0.1
    local state
    state=$(q "SELECT sum(status = 'running') || ' ' || sum(status = 'done') FROM runs" "$db")
    [ "${state% *}" -gt 0 ] || continue
    done_at_last_kill=${state#* }
    local i=$((kills % 3))
    kill -9 "${w[$i]}"
    wait "${w[$i]}" 2>/dev/null || true
    kills=$((kills + 1))
    start_worker "$work/wk.worker.log" --threads 1
    w[$i]=$WORKER_PID
  done
  [ "$kills" -ge 10 ] || fail "only $kills kills while runs were leased"
  [ "$done_at_last_kill" -lt 60 ] || fail "sweep finished before the 10th kill: kills not mid-run"
  wait_done "$db" 60 120
  check_query_loop "$work/wk.queries"
  for p in "${w[@]}"; do kill -TERM "$p"; done
  for p in "${w[@]}"; do wait "$p" || fail "worker did not exit cleanly on SIGTERM"; done
  kill -TERM "$COORD_PID"
  wait "$COORD_PID" || fail "coordinator did not exit cleanly"
  expect_complete "$db"
  local retried
  retried=$(q "SELECT count(*) FROM runs WHERE attempts > 0" "$db")
  [ "$retried" -ge 1 ] || fail "no run was ever re-leased"
  log "  $kills worker kills (done at last kill: $done_at_last_kill/60), $retried run(s) re-leased; rows exact, equal to fault-free"
}

scenario_coord_killed() {
  reference
  local db=$work/ck.db
  start_coordinator "$db" 127.0.0.1:0 --lease-ms 2000 --max-attempts 50
  local port=$PORT
  "$mmrl" submit "$sweep60" --coordinator "127.0.0.1:$port" >/dev/null
  start_query_loop "$db" "$work/ck.queries"
  local w=()
  for i in 0 1; do
    start_worker "$work/ck.worker.log" --threads 1
    w[$i]=$WORKER_PID
  done
  for pct in 25 50 75; do
    local target=$((60 * pct / 100)) deadline=$((SECONDS + 120))
    while [ "$(q "SELECT count(*) FROM runs WHERE status = 'done'" "$db")" -lt "$target" ]; do
      [ "$SECONDS" -lt "$deadline" ] || fail "stuck before $pct%"
      sleep 0.1
    done
    kill -9 "$COORD_PID"
    wait "$COORD_PID" 2>/dev/null || true
    # What was acknowledged (committed) before the kill.
    local acked
    acked=$(sqlite3 -cmd ".timeout 10000" "$db" "SELECT group_concat(run_key) FROM (SELECT run_key FROM runs WHERE status = 'done' ORDER BY 1)")
    local n_acked
    n_acked=$(q "SELECT count(*) FROM runs WHERE status = 'done'" "$db")
    # The leases the killed coordinator had granted (run:epoch).
    local stale
    stale=$(q "SELECT group_concat(run_id || ':' || lease_epoch) FROM runs WHERE status = 'running'" "$db")
    sleep 0.5
    start_coordinator "$db" "127.0.0.1:$port" --lease-ms 2000 --max-attempts 50
    local still
    still=$(sqlite3 -cmd ".timeout 10000" "$db" "SELECT count(*) FROM runs WHERE status = 'done' AND instr(',' || '$acked' || ',', ',' || run_key || ',') > 0")
    [ "$still" = "$n_acked" ] || fail "acknowledged runs lost across the restart at $pct%"
    # The old leases are void: their runs went back to pending at the restart.
    # Workers resume within a second and may lease them again at once, but only
    # under a new epoch, so no run may still be running under an old one.
    [ "$(q "SELECT count(*) FROM runs WHERE status = 'running' AND instr(',' || '${stale:-}' || ',', ',' || run_id || ':' || lease_epoch || ',') > 0" "$db")" = 0 ] ||
      fail "leased runs not re-queued on restart (a run still running under its old epoch)"
    log "  killed the coordinator at $n_acked/60 done ($pct%); restarted on port $port"
  done
  wait_done "$db" 60 180
  check_query_loop "$work/ck.queries"
  for p in "${w[@]}"; do kill -TERM "$p"; done
  for p in "${w[@]}"; do wait "$p" || fail "worker did not exit cleanly on SIGTERM"; done
  kill -TERM "$COORD_PID"
  wait "$COORD_PID" || true
  expect_complete "$db"
  log "  sweep finished after 3 coordinator kills; integrity ok, equal to fault-free"
}

scenario_sigstop() {
  local db=$work/ss.db sweep=$work/one.json
  echo '{"name": "one", "studies": [{"experiment": "hunting", "agents": [{"agent": "mmrl"}],
    "seeds": 1, "trials": 60000}]}' >"$sweep"
  start_coordinator "$db" 127.0.0.1:0 --lease-ms 500 --max-attempts 5
  "$mmrl" submit "$sweep" --coordinator "127.0.0.1:$PORT" >/dev/null
  # A long grace: after SIGCONT and SIGTERM it must still finish and report its stale run.
  start_worker "$work/ss.a.log" --threads 1 --name paused --stop-grace-ms 60000
  local a=$WORKER_PID
  for _ in $(seq 100); do
    [ "$(q "SELECT count(*) FROM runs WHERE status = 'running'" "$db")" = 1 ] && break
    sleep 0.02
  done
  kill -STOP "$a"
  sleep 1.5  # three lease times: expired and re-queued
  start_worker "$work/ss.b.log" --threads 1 --name fresh
  local b=$WORKER_PID
  wait_done "$db" 1 60
  local before
  before=$(db_checksum "$db")
  kill -CONT "$a"
  # The paused worker finishes its stale run and reports it: it must be rejected.
  local deadline=$((SECONDS + 60))
  kill -TERM "$a"
  wait "$a" || fail "paused worker did not exit cleanly"
  grep -q "1 rejected" "$work/ss.a.log" || fail "stale result not rejected: $(cat "$work/ss.a.log")"
  [ "$SECONDS" -lt "$deadline" ] || fail "too slow"
  [ "$(db_checksum "$db")" = "$before" ] || fail "late writes changed the database"
  [ "$(q "SELECT attempts || ',' || lease_epoch FROM runs" "$db")" = "1,2" ] || fail "attempts/epoch"
  kill -TERM "$b" "$COORD_PID"
  wait "$b" "$COORD_PID" || true
  log "  paused worker's late result rejected; rows unchanged (attempts 1, epoch 2)"
}

# term_within PID MS: SIGTERM PID, wait for it at most MS ms; sets RC and TOOK (ms).
term_within() {
  local start
  start=$(date +%s%N)
  kill -TERM "$1"
  for _ in $(seq $(($2 / 20))); do kill -0 "$1" 2>/dev/null || break; sleep 0.02; done
  TOOK=$((($(date +%s%N) - start) / 1000000))
  kill -0 "$1" 2>/dev/null && fail "worker $1 still running ${TOOK} ms after SIGTERM"
  RC=0
  wait "$1" || RC=$?
}

scenario_sigterm() {
  local db=$work/st.db sweep=$work/term.json refdb=$work/st.ref.db
  # Nothing listens on port 1: the worker retries Register until SIGTERM.
  "$bin/mmrl-worker" --coordinator 127.0.0.1:1 --threads 1 2>"$work/st.gone.log" &
  local w=$!
  pids+=("$w")
  sleep 0.5
  term_within "$w" 2000
  [ "$RC" = 0 ] || fail "unreachable coordinator: exit $RC: $(cat "$work/st.gone.log")"
  log "  no coordinator: exit 0, ${TOOK} ms after SIGTERM"
  echo '{"name": "term", "studies": [{"experiment": "hunting", "agents": [{"agent": "mmrl"}],
    "seeds": 3, "trials": 150000}]}' >"$sweep"
  # 150 000-trial MMRL runs buffer ~36 MB each: past the default --max-run-bytes (24 MiB,
  # ten times the paper's largest run).
  start_coordinator "$db" 127.0.0.1:0 --lease-ms 500 --max-run-bytes 67108864
  "$mmrl" submit "$sweep" --coordinator "127.0.0.1:$PORT" >/dev/null
  wait_running() {
    for _ in $(seq 250); do
      [ "$(q "SELECT count(*) FROM runs WHERE status = 'running'" "$db")" -ge 2 ] && return 0
      sleep 0.02
    done
    fail "no runs started"
  }
  # A long grace, so the first SIGTERM waits for the runs; the second ends it.
  start_worker "$work/st.a.log" --threads 2 --stop-grace-ms 60000 --name twice
  w=$WORKER_PID
  wait_running
  kill -TERM "$w"
  sleep 0.2
  term_within "$w" 1000
  [ "$RC" = 143 ] || fail "second SIGTERM: exit $RC, want 143: $(cat "$work/st.a.log")"
  log "  second SIGTERM mid-run: exit 143 in ${TOOK} ms"
  sleep 0.6  # its leases expire
  # A short grace (50 ms: a run here computes for ~0.3 s): the worker leaves its runs to
  # lease expiry.
  start_worker "$work/st.b.log" --threads 2 --stop-grace-ms 50 --name graced
  w=$WORKER_PID
  wait_running
  term_within "$w" 2500
  [ "$RC" = 0 ] || fail "SIGTERM mid-run: exit $RC: $(cat "$work/st.b.log")"
  grep -q "2 left to lease expiry" "$work/st.b.log" || fail "runs not abandoned: $(cat "$work/st.b.log")"
  log "  SIGTERM mid-run (grace 50 ms): exit 0 in ${TOOK} ms, 2 runs left to lease expiry"
  start_worker "$work/st.c.log" --threads 2 --name finisher
  wait_done "$db" 3 60
  kill -TERM "$WORKER_PID" "$COORD_PID"
  wait "$WORKER_PID" "$COORD_PID" || true
  "$mmrl" run-sweep "$sweep" --db "$refdb" --threads 2 --quiet >/dev/null
  [ "$("$src/scripts/result_hashes.sh" "$db" | wc -l)" = 3 ] || fail "not 3 finished runs"
  diff <("$src/scripts/result_hashes.sh" "$refdb") <("$src/scripts/result_hashes.sh" "$db") >"$work/st.diff" ||
    fail "results differ from mmrl run-sweep: $(head -5 "$work/st.diff")"
  log "  the sweep completed with another worker; results identical to mmrl run-sweep"
}

scenario_local_fails() {
  local db=$work/lf.db sweep=$work/lf.json
  echo '{"name": "lf", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
    "seeds": 2, "trials": 100}]}' >"$sweep"
  start_coordinator "$db" 127.0.0.1:0
  "$mmrl" submit "$sweep" --coordinator "127.0.0.1:$PORT" >/dev/null
  kill -TERM "$COORD_PID"
  wait "$COORD_PID" || true
  # Planned; now every lease fails to be written (as on a full disk; chmod does not stop root).
  sqlite3 "$db" "CREATE TRIGGER injected_fault BEFORE UPDATE ON runs
    BEGIN SELECT RAISE(FAIL, 'injected write failure'); END;"
  local rc=0 start=$SECONDS
  timeout 20 "$mmrl" local "$sweep" --db "$db" --workers 1 >/dev/null 2>"$work/lf.err" || rc=$?
  [ "$rc" = 1 ] || fail "mmrl local with a failing store: exit $rc, want 1: $(tail -3 "$work/lf.err")"
  grep -q "mmrl local: worker: .*injected write failure" "$work/lf.err" ||
    fail "the cause is not reported: $(tail -3 "$work/lf.err")"
  [ $((SECONDS - start)) -le 10 ] || fail "mmrl local took $((SECONDS - start)) s to notice"
  log "  mmrl local: exit 1 in $((SECONDS - start)) s: $(grep -o 'injected write failure' "$work/lf.err" | head -1)"
  # mmrl run-sweep, whose sink cannot insert a trial row.
  sqlite3 "$db" "DROP TRIGGER injected_fault; CREATE TRIGGER injected_fault BEFORE INSERT ON trials
    BEGIN SELECT RAISE(FAIL, 'injected write failure'); END;"
  rc=0 start=$SECONDS
  timeout 20 "$mmrl" run-sweep "$sweep" --db "$db" --threads 1 >/dev/null 2>"$work/lf.err" || rc=$?
  [ "$rc" = 1 ] || fail "mmrl run-sweep with a failing store: exit $rc, want 1"
  grep -q "mmrl run-sweep: .*injected write failure" "$work/lf.err" || fail "run-sweep: cause not reported"
  [ $((SECONDS - start)) -le 10 ] || fail "mmrl run-sweep took $((SECONDS - start)) s"
  log "  mmrl run-sweep: exit 1 in $((SECONDS - start)) s with the cause"
}

scenario_export() {
  local farm=$work/ex_farm.db ref=$work/ex_ref.db sweep=$work/ex.json
  echo '{"name": "ex", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"},
    {"agent": "mmrl"}], "seeds": 6, "trials": 400}]}' >"$sweep"
  "$mmrl" local "$sweep" --db "$farm" --workers 2 >/dev/null 2>&1 || fail "mmrl local"
  "$mmrl" run-sweep "$sweep" --db "$ref" --threads 2 --quiet >/dev/null || fail "mmrl run-sweep"
  # The farm's table is the in-process one, trial for trial (run ids included).
  "$mmrl" export --db "$farm" --format csv --level trial --out "$work/ex_farm.csv" 2>/dev/null ||
    fail "export (farm)"
  "$mmrl" export --db "$ref" --format csv --level trial 2>/dev/null >"$work/ex_ref.csv" ||
    fail "export (run-sweep, stdout)"
  [ "$(wc -l <"$work/ex_farm.csv")" = $((12 * 400 + 1)) ] || fail "trial rows: $(wc -l <"$work/ex_farm.csv")"
  cmp -s "$work/ex_farm.csv" "$work/ex_ref.csv" || fail "the farm's export differs from run-sweep's"
  # Run level: one line per run, final as the view says (sqlite3 sees the view).
  "$mmrl" export --db "$farm" --format jsonl --out "$work/ex_runs.jsonl" 2>/dev/null || fail "export jsonl"
  [ "$(wc -l <"$work/ex_runs.jsonl")" = 12 ] || fail "run rows"
  [ "$(sqlite3 "$farm" "SELECT count(*) FROM run_summary WHERE status = 'done' AND final IS NOT NULL")" = 12 ] ||
    fail "run_summary"
  local mean
  mean=$(sqlite3 "$farm" "SELECT printf('%.6f', avg(final)) FROM run_summary WHERE agent = 'mmrl'")
  /usr/bin/env python3 -c "import json,sys; v=[json.loads(l)['final'] for l in open(sys.argv[1]) if json.loads(l)['agent']=='mmrl']; print('%.6f' % (sum(v)/len(v)))"     "$work/ex_runs.jsonl" | grep -qx "$mean" || fail "export's final differs from the view's ($mean)"
  # diff of the two agents, paired over the 6 seeds.
  "$mmrl" diff --db "$farm" --a agent=mmrl --b agent=flat-q --json >"$work/ex_diff.json" || fail "diff"
  grep -q '"pairs":6' "$work/ex_diff.json" || fail "diff pairs: $(cat "$work/ex_diff.json")"
  # Bad input: exit 2, no file.
  local rc
  for args in "--format xlsx" "--sweep nope" "--level module"; do
    rc=0
    # shellcheck disable=SC2086
    "$mmrl" export --db "$farm" $args --out "$work/ex_bad.csv" 2>/dev/null || rc=$?
    [ "$rc" = 2 ] || fail "export $args: exit $rc, want 2"
    [ ! -e "$work/ex_bad.csv" ] || fail "export $args wrote a file"
  done
  rc=0
  "$mmrl" diff --db "$farm" 1 99999 >/dev/null 2>&1 || rc=$?
  [ "$rc" = 2 ] || fail "diff of an unknown run: exit $rc, want 2"
  ls "$work" | grep -q '\.tmp\.' && fail "a temporary file was left behind"
  log "  export: 4801 trial rows equal to run-sweep's; diff paired 6 seeds; bad input exit 2, no file"
}

scenario_degraded() {
  local db=$work/dg.db refdb=$work/dg.ref.db sweep=$work/dg.json
  echo '{"name": "dg", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
    "seeds": 6, "trials": 3000}]}' >"$sweep"
  # mmrl local on a store that is full after its plan: bounded, exit 1, the cause.
  local rc=0 start=$SECONDS
  timeout 30 "$mmrl" local "$sweep" --db "$work/dg.local.db" --workers 1 --max-db-bytes 200000 \
    --degraded-wait-s 2 >/dev/null 2>"$work/dg.local.err" || rc=$?
  [ "$rc" = 1 ] || fail "mmrl local on a full store: exit $rc, want 1: $(tail -3 "$work/dg.local.err")"
  grep -q "mmrl local: the store cannot write .*database or disk is full" "$work/dg.local.err" ||
    fail "mmrl local: the cause is not reported: $(tail -3 "$work/dg.local.err")"
  log "  mmrl local on a full store: exit 1 in $((SECONDS - start)) s with the cause"
  # A coordinator whose store fills up: degraded, shown and logged; its worker waits.
  start_coordinator "$db" 127.0.0.1:0 --max-db-bytes 200000
  local port=$PORT c="--coordinator 127.0.0.1:$PORT"
  "$mmrl" submit "$sweep" $c >/dev/null
  start_worker "$work/dg.worker.log" --threads 1
  local w=$WORKER_PID
  for _ in $(seq 200); do
    "$mmrl" status dg $c >"$work/dg.status" 2>&1
    grep -q "^degraded since" "$work/dg.status" && break
    sleep 0.05
  done
  grep -q "^degraded since .*database or disk is full" "$work/dg.status" ||
    fail "status does not say degraded: $(cat "$work/dg.status")"
  grep -q "degraded: the store cannot write" "$work/coord.err" || fail "the coordinator logged nothing"
  sleep 2
  kill -0 "$w" 2>/dev/null || fail "the worker exited on a degraded coordinator: $(tail -3 "$work/dg.worker.log")"
  grep -q " 0 failed" "$work/dg.status" || fail "runs were blamed: $(cat "$work/dg.status")"
  log "  full store: status says degraded, the worker waits, no run failed"
  # Room again (a restart without the limit): the same worker finishes the sweep.
  kill -TERM "$COORD_PID"
  wait "$COORD_PID" || true
  start_coordinator "$db" "127.0.0.1:$port"
  wait_done "$db" 6 60
  kill -TERM "$w" "$COORD_PID"
  wait "$w" "$COORD_PID" || true
  "$mmrl" run-sweep "$sweep" --db "$refdb" --threads 2 --quiet >/dev/null
  diff <("$src/scripts/result_hashes.sh" "$refdb") <("$src/scripts/result_hashes.sh" "$db") >"$work/dg.diff" ||
    fail "results differ from mmrl run-sweep: $(head -5 "$work/dg.diff")"
  log "  room again: the worker resumed; results identical to mmrl run-sweep"
}

scenario_malformed() {
  local db=$work/mf.db dir=$work/bad
  mkdir -p "$dir"
  start_coordinator "$db" 127.0.0.1:0
  local c="--coordinator 127.0.0.1:$PORT"
  "$mmrl" submit "$sweep60" $c >/dev/null  # a valid sweep, so that the DB has content
  local n=0
  bad() {  # bad NAME JSON
    printf '%s' "$2" >"$dir/$1.json"
  }
  local s='"experiment": "hunting", "agents": [{"agent": "flat-q"}]'
  bad empty ''
  bad brace '{'
  bad array '[]'
  bad garbage $'\x01\x02\xff'
  bad trailing "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5}]} x"
  bad no_name "{\"studies\": [{$s, \"seeds\": 1, \"trials\": 5}]}"
  bad bad_name "{\"name\": \"a b\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5}]}"
  bad long_name "{\"name\": \"$(printf 'x%.0s' $(seq 80))\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5}]}"
  bad no_studies '{"name": "a", "studies": []}'
  bad studies_object '{"name": "a", "studies": {}}'
  bad unknown_field "{\"name\": \"a\", \"colour\": 1, \"studies\": [{$s, \"seeds\": 1, \"trials\": 5}]}"
  bad unknown_experiment '{"name": "a", "studies": [{"experiment": "chess", "agents": [{"agent": "flat-q"}], "seeds": 1, "trials": 5}]}'
  bad unknown_agent '{"name": "a", "studies": [{"experiment": "hunting", "agents": [{"agent": "sarsa"}], "seeds": 1, "trials": 5}]}'
  bad no_agents '{"name": "a", "studies": [{"experiment": "hunting", "agents": [], "seeds": 1, "trials": 5}]}'
  bad seeds_zero "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 0, \"trials\": 5}]}"
  bad seeds_negative "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": -3, \"trials\": 5}]}"
  bad seeds_huge "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 999999999, \"trials\": 5}]}"
  bad seeds_string "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": \"many\", \"trials\": 5}]}"
  bad trials_zero "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 0}]}"
  bad trials_huge "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 2000000000}]}"
  bad trials_float "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 2.5}]}"
  bad snapshot_past "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"snapshot_trials\": [6]}]}"
  bad snapshot_zero "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"snapshot_trials\": [0]}]}"
  bad unknown_param "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"set\": {\"eta_q\": 0.1}}]}"
  bad wrong_agent_param "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"set\": {\"eta_f\": 0.1}}]}"
  bad bad_enum "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"set\": {\"catch_rule\": \"sideways\"}}]}"
  bad param_type "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"set\": {\"gamma\": \"high\"}}]}"
  bad param_range "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"set\": {\"gamma\": 7}}]}"
  bad grid_empty "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"grid\": [{\"key\": \"gamma\", \"values\": []}]}]}"
  bad grid_unknown "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"grid\": [{\"key\": \"nope\", \"values\": [1]}]}]}"
  bad grid_dup_values "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"grid\": [{\"key\": \"gamma\", \"values\": [0.5, 0.5]}]}]}"
  bad deep_nesting "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"grid\": [{\"key\": \"gamma\", \"values\": $(printf '[%.0s' $(seq 20000))$(printf ']%.0s' $(seq 20000))}]}]}"
  local axes='' k
  for k in 1 2 3 4 5 6 7 8 9; do axes+="${axes:+,}{\"key\": \"k$k\", \"values\": [0,1,2,3,4,5,6,7,8,9]}"; done
  bad grid_1e9_runs "{\"name\": \"a\", \"studies\": [{$s, \"seeds\": 1, \"trials\": 5, \"grid\": [$axes]}]}"
  bad srv_changed_same_name '{"name": "faults60", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 10}]}'
  local before
  before=$(db_checksum "$db")
  for f in "$dir"/*.json; do
    local rc=0
    "$mmrl" submit "$f" $c >/dev/null 2>"$work/err" || rc=$?
    [ "$rc" = 2 ] || fail "submit $(basename "$f"): exit $rc, expected 2: $(cat "$work/err")"
    [ -s "$work/err" ] || fail "submit $(basename "$f"): no message"
    case $(basename "$f") in srv_*) n=$((n + 1)); continue ;; esac  # invalid only against this DB
    local rc2=0
    "$mmrl" local "$f" --db "$work/never.db" >/dev/null 2>&1 || rc2=$?
    [ "$rc2" = 2 ] || fail "local $(basename "$f"): exit $rc2, expected 2"
    n=$((n + 1))
  done
  # Bad invocations.
  invocations=(
    "submit"
    "submit $sweep60 $sweep60 $c"
    "submit $sweep60"
    "submit $sweep60 $c --bogus"
    "submit $dir/missing.json $c"
    "status a b $c"
    "cancel $c"
    "cancel no-such-sweep $c"
    "status no-such-sweep $c"
    "watch $c"
    "list extra $c"
    "frobnicate"
    "local $sweep60"
    "local $sweep60 --db $work/never.db --workers 0"
    "local $sweep60 --db $work/never.db --workers abc"
    "query --db $db"
    "query 'DELETE FROM runs' --db $db"
    "query 'SELECT 1; DROP TABLE runs' --db $db"
    "query 'UPDATE runs SET seed = 0' --db $db"
    "query 'PRAGMA user_version = 7' --db $db"
    "query 'INSERT INTO sweeps(name, spec) VALUES(1, 2)' --db $db"
    "query 'SELECT * FROM no_such_table' --db $db"
    "query 'SELECT 1' --db $db --csv --json"
    "query 'SELECT 1' --db $work/never.db"
    "status --coordinator 127.0.0.1:70000"
  )
  for inv in "${invocations[@]}"; do
    local rc=0
    eval "\"$mmrl\" $inv" >/dev/null 2>"$work/err" || rc=$?
    [ "$rc" = 2 ] || fail "mmrl $inv: exit $rc, expected 2: $(cat "$work/err")"
    n=$((n + 1))
  done
  for inv in "--db $db --listen 0.0.0.0:0" "--listen 127.0.0.1:0" "--db $db --lease-ms 1" \
    "--db $db --tls-cert x" "--db $work/never.db --listen 127.0.0.1:70000" \
    "--db $work/never.db --tls-cert $dir/absent.crt --tls-key $dir/absent.key"; do
    local rc=0
    eval "\"$bin/mmrl-coordinator\" $inv" >/dev/null 2>&1 || rc=$?
    [ "$rc" = 2 ] || fail "mmrl-coordinator $inv: exit $rc, expected 2"
    n=$((n + 1))
  done
  for inv in "--threads 0 $c" "--threads 1" "$c --max-leased 0" "--coordinator 127.0.0.1:70000"; do
    local rc=0
    eval "\"$bin/mmrl-worker\" $inv" >/dev/null 2>&1 || rc=$?
    [ "$rc" = 2 ] || fail "mmrl-worker $inv: exit $rc, expected 2"
    n=$((n + 1))
  done
  [ "$(db_checksum "$db")" = "$before" ] || fail "the database changed"
  [ ! -e "$work/never.db" ] || fail "a database was created by bad usage"
  [ "$n" -ge 30 ] || fail "corpus too small ($n)"
  kill -TERM "$COORD_PID"
  wait "$COORD_PID" || true
  log "  $n malformed inputs and invocations: exit 2 with a message, database unchanged"
}

scenario_auth() {
  local db=$work/au.db token=$work/token wrong=$work/wrong
  echo "correct-horse-battery-staple" >"$token"
  echo "correct-horse-battery-stapler" >"$wrong"
  start_coordinator "$db" 127.0.0.1:0 --token-file "$token" --max-message-bytes 65536
  local c="--coordinator 127.0.0.1:$PORT"
  local small=$work/small.json
  echo '{"name": "small", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}], "seeds": 2, "trials": 50}]}' >"$small"
  local before rc
  before=$(db_checksum "$db")
  rc=0; "$mmrl" submit "$small" $c 2>"$work/err" >/dev/null || rc=$?
  [ "$rc" = 1 ] && grep -q UNAUTHENTICATED "$work/err" || fail "no token: exit $rc $(cat "$work/err")"
  rc=0; "$mmrl" submit "$small" $c --token-file "$wrong" 2>"$work/err" >/dev/null || rc=$?
  [ "$rc" = 1 ] && grep -q UNAUTHENTICATED "$work/err" || fail "wrong token: exit $rc"
  grep -q "correct-horse" "$work/err" "$work/coord.err" && fail "a token was logged"
  rc=0; MMRL_TOKEN_FILE=$wrong "$mmrl" list $c 2>/dev/null >/dev/null || rc=$?
  [ "$rc" = 1 ] || fail "wrong token via MMRL_TOKEN_FILE: exit $rc"
  rc=0; timeout 20 "$bin/mmrl-worker" $c --threads 1 --token-file "$wrong" 2>/dev/null || rc=$?
  [ "$rc" = 2 ] || fail "worker with a wrong token: exit $rc"
  # Oversized: a valid sweep with a 100 kB description, over the 64 kB limit.
  local big=$work/big.json
  printf '{"name": "big", "description": "%s", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}], "seeds": 1, "trials": 5}]}' \
    "$(head -c 100000 /dev/zero | tr '\0' x)" >"$big"
  rc=0; "$mmrl" submit "$big" $c --token-file "$token" 2>"$work/err" >/dev/null || rc=$?
  [ "$rc" = 1 ] && grep -q RESOURCE_EXHAUSTED "$work/err" || fail "oversized: exit $rc $(cat "$work/err")"
  [ "$(db_checksum "$db")" = "$before" ] || fail "a rejected call wrote something"
  # With the token everything works, end to end.
  MMRL_TOKEN_FILE=$token "$mmrl" submit "$small" $c >/dev/null
  start_worker "$work/au.worker.log" --threads 1 --token-file "$token"
  wait_done "$db" 2 30
  kill -TERM "$WORKER_PID" "$COORD_PID"
  wait "$WORKER_PID" "$COORD_PID" || true
  grep -q "correct-horse" "$work"/*.log "$work/coord.err" && fail "a token was logged"
  log "  no token / wrong token: UNAUTHENTICATED; oversized: RESOURCE_EXHAUSTED; nothing written"
}

scenario_resume_retry() {
  local db=$work/rr.db sweep=$work/rr.json grown=$work/rr6.json
  echo '{"name": "rr", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
    "seeds": 4, "trials": 200}]}' >"$sweep"
  sed 's/"seeds": 4/"seeds": 6/' "$sweep" >"$grown"
  # --dry-run of a sweep on a database that does not exist: not created.
  "$mmrl" local "$sweep" --db "$db" --dry-run >"$work/rr.out"
  grep -q "sweep rr: new, 4 run(s) to add" "$work/rr.out" || fail "local --dry-run: $(cat "$work/rr.out")"
  [ ! -e "$db" ] || fail "local --dry-run created the database"
  start_coordinator "$db" 127.0.0.1:0 --max-attempts 1
  local c="--coordinator 127.0.0.1:$PORT"
  "$mmrl" submit "$sweep" $c >/dev/null
  # Seeds 3 and 4 fail on their data at commit (max-attempts 1: failed for good).
  sqlite3 -cmd ".timeout 10000" "$db" "CREATE TRIGGER injected_fault BEFORE INSERT ON trials
    WHEN (SELECT seed FROM runs WHERE run_id = NEW.run_id) >= 3
    BEGIN SELECT RAISE(ABORT, 'injected fault for seeds 3-4'); END;"
  start_worker "$work/rr.worker.log" --threads 1
  local deadline=$((SECONDS + 60))
  until [ "$(q "SELECT count(*) FROM runs WHERE status IN ('done', 'failed')" "$db")" = 4 ]; do
    [ "$SECONDS" -lt "$deadline" ] || fail "the sweep did not finish: $(q "SELECT status, count(*) FROM runs GROUP BY 1" "$db")"
    sleep 0.2
  done
  [ "$(q "SELECT count(*) FROM runs WHERE status = 'failed'" "$db")" = 2 ] || fail "want 2 failed runs"
  # Dry runs and refusals change nothing.
  local before rc
  before=$(db_checksum "$db")
  "$mmrl" submit "$grown" $c --dry-run >"$work/rr.out"
  grep -q "sweep rr: grows by 2 run(s); 4 stored run(s) kept (2 done, 2 not done)" "$work/rr.out" &&
    grep -q "+ studies\[0\] (hunting) hunting/flat-q/trials=200: seeds 5-6 (2 runs)" "$work/rr.out" ||
    fail "submit --dry-run: $(cat "$work/rr.out")"
  sed 's/"trials": 200/"trials": 201/' "$grown" >"$work/rr_changed.json"
  rc=0; "$mmrl" submit "$work/rr_changed.json" $c --dry-run >/dev/null 2>"$work/rr.err" || rc=$?
  [ "$rc" = 2 ] && grep -q "studies\[0\].trials: 200 -> 201" "$work/rr.err" ||
    fail "dry run of a changed sweep: exit $rc $(cat "$work/rr.err")"
  rc=0; "$mmrl" resume rr $c 2>"$work/rr.err" || rc=$?
  [ "$rc" = 2 ] && grep -q "is not cancelled.*FAILED_PRECONDITION" "$work/rr.err" ||
    fail "resume of a sweep not cancelled: exit $rc $(cat "$work/rr.err")"
  rc=0; "$mmrl" retry nope $c 2>"$work/rr.err" || rc=$?
  [ "$rc" = 2 ] && grep -q "NOT_FOUND" "$work/rr.err" || fail "retry of an unknown sweep: exit $rc"
  [ "$(db_checksum "$db")" = "$before" ] || fail "a dry run or a refusal wrote something"
  # The fault gone, retry: the two failed runs run again; their errors are kept.
  sqlite3 -cmd ".timeout 10000" "$db" "DROP TRIGGER injected_fault"
  "$mmrl" retry rr --failed $c >"$work/rr.out"
  grep -q "sweep rr: 2 run(s) queued again, 2 done run(s) kept" "$work/rr.out" || fail "retry: $(cat "$work/rr.out")"
  wait_done "$db" 4 60
  [ "$(q "SELECT count(*) FROM retries WHERE command = 'retry' AND status = 'failed' AND error LIKE '%injected fault for seeds 3-4%'" "$db")" = 2 ] ||
    fail "the earlier errors are not kept"
  [ "$(q "SELECT group_concat(attempt) FROM provenance p JOIN runs r USING (run_id) WHERE r.seed >= 3" "$db")" = "2,2" ] ||
    fail "retried runs' attempts: $(q "SELECT group_concat(attempt) FROM provenance" "$db")"
  # A cancelled sweep (no worker leases it meanwhile) resumes through the coordinator.
  kill -STOP "$WORKER_PID"
  local second=$work/rr2.json
  # (Seeds of their own: a sweep that plans rr's runs would refer to them, done.)
  sed 's/"name": "rr"/"name": "rr2"/; s/"seeds": 4/"seeds": 4, "first_seed": 11/' "$sweep" >"$second"
  "$mmrl" submit "$second" $c >/dev/null
  "$mmrl" cancel rr2 $c | grep -q "4 run(s) cancelled" || fail "cancel"
  "$mmrl" resume rr2 $c | grep -q "sweep rr2: 4 run(s) queued again, 0 done run(s) kept" || fail "resume"
  kill -CONT "$WORKER_PID"
  wait_done "$db" 8 60
  # ... and, with --db, without a coordinator: cancelled, resumed, run by `mmrl local`.
  local third=$work/rr3.json
  sed 's/"name": "rr"/"name": "rr3"/; s/"seeds": 4/"seeds": 4, "first_seed": 21/' "$sweep" >"$third"
  kill -STOP "$WORKER_PID"
  "$mmrl" submit "$third" $c >/dev/null
  "$mmrl" cancel rr3 $c >/dev/null
  kill -TERM "$COORD_PID"
  wait "$COORD_PID" || true
  kill -9 "$WORKER_PID" 2>/dev/null || true
  wait "$WORKER_PID" 2>/dev/null || true
  before=$(db_checksum "$db")
  "$mmrl" local "$third" --db "$db" --dry-run | grep -q "sweep rr3: unchanged, nothing to add; 4 stored run(s) kept (0 done, 4 not done)" ||
    fail "local --dry-run of a stored sweep"
  [ "$(db_checksum "$db")" = "$before" ] || fail "local --dry-run wrote something"
  "$mmrl" resume rr3 --db "$db" | grep -q "sweep rr3: 4 run(s) queued again" || fail "resume --db"
  "$mmrl" local "$third" --db "$db" --workers 1 --quiet >/dev/null
  [ "$(q "SELECT count(*) FROM runs WHERE status = 'done'" "$db")" = 12 ] || fail "not all 12 runs done"
  [ "$(q "SELECT count(*) FROM retries WHERE command = 'resume'" "$db")" = 8 ] || fail "resume rows"
  log "  dry runs wrote nothing; 2 failed runs retried (errors kept), 2 cancelled sweeps resumed (coordinator, --db)"
}

# A store on read-only media: SQLite cannot create the WAL's -shm beside it,
# so the readers open it immutable. A read-only bind mount is real read-only
# media even for root (chmod is not); where none can be made the scenario is
# skipped, saying so (tests/server/results_reader_test.cc covers the
# immutable path by itself).
scenario_read_only() {
  local src=$work/ro_src mnt=$work/ro_mnt sweep=$work/ro.json
  mkdir -p "$src" "$mnt"
  echo '{"name": "ro", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
    "seeds": 2, "trials": 100}]}' >"$sweep"
  "$mmrl" run-sweep "$sweep" --db "$src/ro.db" --threads 1 --quiet >/dev/null
  [ ! -s "$src/ro.db-wal" ] || fail "the writer left a -wal behind"
  rm -f "$src/ro.db-shm" "$src/ro.db-wal"
  if ! mount --bind "$src" "$mnt" 2>/dev/null; then
    log "  SKIPPED: no bind mount can be made here"
    return 0
  fi
  if ! mount -o remount,ro,bind "$mnt" 2>/dev/null; then
    umount "$mnt"
    log "  SKIPPED: no read-only remount here"
    return 0
  fi
  local rc=0 sum
  sum=$(sha256sum "$src/ro.db" | cut -d' ' -f1)
  touch "$mnt/probe" 2>/dev/null && rc=1
  [ "$rc" = 0 ] || { umount "$mnt"; fail "the mount is writable"; }
  "$mmrl" query "SELECT count(*) FROM trials" --db "$mnt/ro.db" >"$work/ro.out" 2>&1 || rc=$?
  "$mmrl" report --db "$mnt/ro.db" --out "$work/ro.html" >>"$work/ro.out" 2>&1 || rc=$?
  "$mmrl" claims --db "$mnt/ro.db" >>"$work/ro.out" 2>&1 || rc=$?
  umount "$mnt"
  [ "$rc" = 0 ] || fail "reading a read-only store: $(cat "$work/ro.out")"
  grep -qx 200 "$work/ro.out" || fail "query on the read-only store: $(head -3 "$work/ro.out")"
  [ -s "$work/ro.html" ] || fail "no report from the read-only store"
  [ "$(sha256sum "$src/ro.db" | cut -d' ' -f1)" = "$sum" ] && [ ! -e "$src/ro.db-shm" ] ||
    fail "the read-only store changed"
  log "  query, report and claims read a store on a read-only mount"
}

for s in "${scenarios[@]}"; do
  log "== $s =="
  "scenario_${s//-/_}"
done
log "== all farm integration scenarios passed =="
