#!/usr/bin/env bash
# A sweep on a Slurm cluster: submit its shards as one array, wait for it, fail on any failed
# task, and merge the parts into the very bytes a run on one machine writes.
#
#   scripts/slurm-sweep.sh SCRIPT N [SBATCH-FLAG..]
#   scripts/slurm-sweep.sh scripts/table-3-1.sh 8 --partition=cpu --time=00:30:00 --mem-per-cpu=2G
#
# SCRIPT is a sweep script (scripts/table-3-1.sh, fig-3-3.sh, confusion-sweep.sh, ...: those
# that source scripts/lib/sweep.sh), N the array's tasks (shards). Flags after N go to
# sbatch as they are (partition, account, time and memory limits, --qos, ...); sbatch's own
# SBATCH_* variables (SBATCH_PARTITION, SBATCH_TIMELIMIT, ...) work too. The binary is built
# once here and every task runs it (PAM), so the cluster's nodes must see this directory (a
# shared file system, as on any lab cluster); so must they see the outputs:
#
#   RUN (default results/slurm/NAME-DATE-PID)   RUN/parts: every task's part,
#                                               RUN/logs: every task's stdout and stderr
#
# The sweep's results go where its script puts them (results/...), as with a local run.
# Waits by polling squeue every POLL seconds (default 1); a task that failed, was cancelled or
# ran out of time makes this fail, naming the task and its log, with nothing merged.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
[ $# -ge 2 ] || { echo "usage: $0 SCRIPT N [SBATCH-FLAG..]" >&2; exit 2; }
script="$(realpath "$1")"
n=$2
shift 2
[ -x "$script" ] || { echo "$0: $script is not an executable sweep script" >&2; exit 2; }
case "$n" in '' | *[!0-9]* | 0) echo "$0: N must be a whole number >= 1, not \`$n\`" >&2; exit 2 ;; esac
name="$(basename "$script" .sh)"
if [ -z "${PAM:-}" ]; then
  cargo build --release --quiet --manifest-path "$root/Cargo.toml"
  PAM="${CARGO_TARGET_DIR:-$root/target}/release/pam"
fi
export PAM
run="$(realpath -m "${RUN:-$root/results/slurm/$name-$(date +%Y%m%d-%H%M%S)-$$}")"
mkdir -p "$run/parts" "$run/logs"
export PARTS="$run/parts"

job=$(sbatch --parsable --array="1-$n" --job-name="pam-$name" \
  --output="$run/logs/%A_%a.out" --error="$run/logs/%A_%a.err" "$@" \
  "$root/scripts/slurm/sweep.sbatch" "$script")
job=${job%%;*}
echo "$name: Slurm job $job, $n tasks; parts and logs in $run" >&2
while squeue -h -j "$job" 2> /dev/null | grep -q .; do sleep "${POLL:-1}"; done

# Each task's end: from the accounting (sacct) where the cluster keeps it, else from the
# controller's memory of the job (scontrol, some minutes after its end).
states=""
if sacct -n -X -j "$job" -o JobID,State,ExitCode -P > "$run/states.txt" 2> /dev/null && [ -s "$run/states.txt" ]; then
  states=$(awk -F'|' '{ split($1, a, "_"); print a[2], $2, $3 }' "$run/states.txt")
else
  states=$(scontrol show job "$job" -o 2> /dev/null | awk '{
    id = ""; st = ""; ec = ""
    for (i = 1; i <= NF; i++) {
      if ($i ~ /^ArrayTaskId=/) id = substr($i, 13)
      if ($i ~ /^JobState=/) st = substr($i, 10)
      if ($i ~ /^ExitCode=/) ec = substr($i, 10)
    }
    print id, st, ec }')
fi
bad=$(echo "$states" | awk 'NF && !($2 == "COMPLETED" && $3 == "0:0") { print }')
if [ -n "$bad" ]; then
  echo "$name: tasks of job $job did not complete (task, state, exit code):" >&2
  echo "$bad" | while read -r id st ec; do
    echo "  task $id: $st, exit $ec; see $run/logs/${job}_$id.err" >&2
  done
  exit 1
fi
for i in $(seq 1 "$n"); do
  [ -n "$(ls "$PARTS"/part-"$i"-of-*.part 2> /dev/null)" ] || {
    echo "$name: task $i of job $job left no part; see $run/logs/${job}_$i.err" >&2
    exit 1
  }
done
"$script" merge
echo "$name: merged $n parts of job $job" >&2
