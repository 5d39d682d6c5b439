#!/usr/bin/env bash
#SBATCH --job-name=pam-sweep
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
# One task of a sweep's Slurm array: the shard SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT
# of the sweep script given (scripts/table-3-1.sh, fig-3-3.sh, ...), written to $PARTS.
# Submitted by scripts/slurm-sweep.sh, which passes the environment (PAM, PARTS, the
# sweep's own settings) and merges the parts when every task is done.
# Jobs at once within the task: the CPUs Slurm gave it (sbatch --cpus-per-task=C).
set -euo pipefail
export JOBS="${SLURM_CPUS_PER_TASK:-1}"
exec "$1" part
