#!/usr/bin/env bash
# A Slurm job array of long-lived mmrl workers against one coordinator. Each
# array task is one worker process that leases many runs (Slurm starts only
# about one job per core per second, so never one run per job). Workers are
# stateless: cancel the array, or let tasks die, and the coordinator re-queues
# their leases.
#
#   MMRL_COORDINATOR=host:7070 MMRL_TOKEN_FILE=/etc/mmrl/token \
#     sbatch --array=0-7 --cpus-per-task=2 deploy/slurm/mmrl-workers.sbatch
#
# Environment: MMRL_COORDINATOR (required), MMRL_TOKEN_FILE (the shared
# token, needed off loopback), MMRL_TLS_CA (a PEM CA bundle for TLS),
# MMRL_WORKER (the mmrl-worker binary; default build/bin/mmrl-worker next to
# the submit directory). `scancel` sends SIGTERM: the worker waits up to
# --stop-grace-ms (1.5 s) for its running runs, reports what finished and
# exits 0; the rest is leased again when its leases expire.
#SBATCH --job-name=mmrl-workers
#SBATCH --cpus-per-task=1
#SBATCH --output=mmrl-worker-%A_%a.log
#SBATCH --signal=TERM@60
set -euo pipefail
: "${MMRL_COORDINATOR:?set MMRL_COORDINATOR=host:port}"
worker=${MMRL_WORKER:-${SLURM_SUBMIT_DIR:-.}/build/bin/mmrl-worker}
args=(--coordinator "$MMRL_COORDINATOR" --threads "${SLURM_CPUS_PER_TASK:-1}"
      --name "slurm-${SLURM_ARRAY_JOB_ID:-0}-${SLURM_ARRAY_TASK_ID:-0}@$(hostname)")
[ -n "${MMRL_TLS_CA:-}" ] && args+=(--tls-ca "$MMRL_TLS_CA")
# exec: Slurm's SIGTERM reaches the worker itself.
exec "$worker" "${args[@]}"
