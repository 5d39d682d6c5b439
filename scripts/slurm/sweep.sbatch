#!/usr/bin/env bash
#SBATCH --job-name=pam-sweep
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
# One task of a sweep's Slurm array: the shard SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT
# of the sweep script given (scripts/table-3-1.sh, fig-3-3.sh, ...), written to $PARTS.
# Submitted by scripts/slurm-sweep.sh, which passes the environment (PAM, PARTS, the
# sweep's own settings) and merges the parts when every task is done.
set -euo pipefail
exec "$1" part
