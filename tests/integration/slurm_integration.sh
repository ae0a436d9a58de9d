#!/usr/bin/env bash
# Single-node Slurm test of deploy/slurm/mmrl-workers.sbatch: brings up munged,
# slurmctld and slurmd on localhost (a throwaway config in a temp dir), runs a
# sweep whose workers are an `sbatch --array` job against a coordinator with a
# token, checks the results equal `mmrl local`'s, then cancels the array and
# stops the daemons. Needs root and Debian's slurm-wlm and munge; skips (exit
# 77) without them. Usage: slurm_integration.sh BIN_DIR
set -euo pipefail
bin=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
if [ "$(id -u)" -ne 0 ] || ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "SKIP: needs root, slurm-wlm and munge"
  exit 77
fi
work=$(mktemp -d /tmp/mmrl_slurm_it.XXXXXX)
chmod 755 "$work"
pids=()
munge_started=""
cleanup() {
  set +e
  [ -n "${JOB:-}" ] && SLURM_CONF=$work/slurm.conf scancel "$JOB" 2>/dev/null
  for f in slurmd slurmctld; do
    [ -f "$work/$f.pid" ] && kill "$(cat "$work/$f.pid")" 2>/dev/null
  done
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  [ -n "$munge_started" ] && [ -f "$work/munge/munged.pid" ] && kill "$(cat "$work/munge/munged.pid")" 2>/dev/null
  sleep 0.5
  wait 2>/dev/null
  [ -n "${KEEP:-}" ] || rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for f in "$work"/*.log; do echo "--- $f" >&2; tail -20 "$f" >&2; done
  exit 1
}
log() { echo "[$(date +%T)] $*"; }

# munge: use the running daemon if there is one, else start one for the test.
if ! munge -n </dev/null >/dev/null 2>&1; then
  mkdir -p /run/munge && chown munge:munge /run/munge 2>/dev/null || true
  [ -f /etc/munge/munge.key ] || { mungekey --create 2>/dev/null || create-munge-key -f; }
  mkdir -p "$work/munge" && chown munge:munge "$work/munge"
  runuser -u munge -- /usr/sbin/munged --pid-file="$work/munge/munged.pid" ||
    /usr/sbin/munged --force --pid-file="$work/munge/munged.pid"
  munge_started=yes
  for _ in $(seq 50); do munge -n </dev/null >/dev/null 2>&1 && break; sleep 0.1; done
  munge -n </dev/null >/dev/null || fail "munged does not work"
fi

mkdir -p "$work/state" "$work/spool"
cat >"$work/slurm.conf" <<CONF
ClusterName=mmrltest
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerParameters=batch_sched_delay=0
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
log "starting slurmctld and slurmd"
slurmctld -f "$SLURM_CONF" -i
slurmd -f "$SLURM_CONF" -N localhost
for _ in $(seq 100); do
  sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)' && break
  sleep 0.3
done
sinfo -h -o %t | grep -qE '^(idle|mix|alloc)' || fail "the node did not come up: $(sinfo 2>&1)"
log "slurm is up: $(sinfo -h -o '%P %t %C')"

sweep=$work/sweep.json
echo '{"name": "slurm", "studies": [{"experiment": "hunting",
  "agents": [{"agent": "flat-q"}, {"agent": "cql"}, {"agent": "mmrl"}],
  "seeds": 4, "trials": 3000, "snapshot_trials": [1000]}]}' >"$sweep"
head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$work/token"
chmod 600 "$work/token"
"$bin/mmrl-coordinator" --listen 127.0.0.1:0 --db "$work/farm.db" --token-file "$work/token" \
  >"$work/coordinator.out" 2>"$work/coordinator.log" &
pids+=($!)
for _ in $(seq 100); do grep -q "listening on" "$work/coordinator.out" && break; sleep 0.05; done
port=$(sed -n 's/^listening on .*:\([0-9]*\)$/\1/p' "$work/coordinator.out")
[ -n "$port" ] || fail "coordinator did not start"
MMRL_TOKEN_FILE=$work/token "$bin/mmrl" submit "$sweep" --coordinator "127.0.0.1:$port" >/dev/null

cd "$work"
JOB=$(MMRL_COORDINATOR=127.0.0.1:$port MMRL_TOKEN_FILE=$work/token MMRL_WORKER=$bin/mmrl-worker \
  sbatch --parsable --array=0-1 --cpus-per-task=1 --export=ALL "$src/deploy/slurm/mmrl-workers.sbatch")
log "submitted worker array job $JOB"
deadline=$((SECONDS + 180))
while :; do
  done_=$("$bin/mmrl" query "SELECT count(*) FROM runs WHERE status = 'done'" --db "$work/farm.db" | tail -1)
  [ "$done_" = 12 ] && break
  [ "$SECONDS" -lt "$deadline" ] || fail "only $done_/12 runs done; $(squeue 2>&1)"
  sleep 0.5
done
tasks=$(ls "$work"/mmrl-worker-"$JOB"_*.log 2>/dev/null | wc -l)
[ "$tasks" -ge 1 ] || fail "no array task ran"
scancel "$JOB"
for _ in $(seq 100); do [ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ] && break; sleep 0.3; done
[ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ] || fail "array job did not stop"
sleep 1
grep -q "run(s) committed" "$work"/mmrl-worker-"$JOB"_*.log || fail "workers did not exit cleanly"
JOB=""

"$bin/mmrl" local "$sweep" --db "$work/local.db" --workers 2 --quiet >/dev/null
digest() {
  sqlite3 "$1" "SELECT r.run_key, t.trial, t.steps, quote(t.reward), t.terminated, t.condition
      FROM trials t JOIN runs r USING(run_id) ORDER BY 1, 2;
    SELECT r.run_key, m.trial, m.module, quote(m.responsibility), quote(m.likelihood)
      FROM module_trials m JOIN runs r USING(run_id) ORDER BY 1, 2, 3;
    SELECT r.run_key, s.trial, s.module, s.kind, s.data FROM snapshots s JOIN runs r USING(run_id)
      ORDER BY 1, 2, 3, 4;" | sha256sum
}
[ "$(digest "$work/farm.db")" = "$(digest "$work/local.db")" ] ||
  fail "the Slurm workers' results differ from mmrl local's"
log "12 runs by $tasks Slurm array task(s) equal mmrl local's; array cancelled"
log "== slurm integration passed =="
