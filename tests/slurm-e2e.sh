#!/usr/bin/env bash
# End to end on a real Slurm (issue 18, item 4), run by .ci/run after the test suite: brings
# up a single-node cluster of its own (scripts/slurm/local-cluster.sh: installs Debian's
# packages if missing, starts munge, slurmctld, slurmd), runs a small Table 3.1 sweep as a
# 3-task array through scripts/slurm-sweep.sh, and checks that the merged rows and the table
# are the bytes of the same sweep run whole on this machine, that the parts came from three
# tasks, and that a sweep with a failing job fails the wrapper with nothing merged. Stops the
# daemons it started, by their pids. Everything it writes is in one temporary directory.
#
# Needs root (for the packages and munge) unless Slurm is installed and a munged runs;
# PAM_SKIP_SLURM=1 skips it (say so wherever you report the run).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ -n "${PAM_SKIP_SLURM:-}" ]; then
  echo "slurm-e2e: skipped (PAM_SKIP_SLURM is set)"
  exit 0
fi
tmp="$(mktemp -d "${TMPDIR:-/tmp}/pam-slurm.XXXXXX")"
cluster="$tmp/cluster"
cleanup() {
  "$root/scripts/slurm/local-cluster.sh" stop "$cluster" || true
  rm -rf "$tmp"
}
trap cleanup EXIT
t0=$(date +%s)
eval "$("$root/scripts/slurm/local-cluster.sh" start "$cluster")"
t1=$(date +%s)
export PAM="${PAM:-${CARGO_TARGET_DIR:-$root/target}/release/pam}"
[ -x "$PAM" ] || cargo build --release --quiet --manifest-path "$root/Cargo.toml"
export SETS=slow STATES="s1 s4" REPS=2

OUT="$tmp/local" "$root/scripts/table-3-1.sh" > /dev/null
OUT="$tmp/slurm" RUN="$tmp/run" POLL=0.3 "$root/scripts/slurm-sweep.sh" "$root/scripts/table-3-1.sh" 3 \
  --time=00:10:00 > /dev/null 2> "$tmp/submit.err" || { cat "$tmp/submit.err" >&2; exit 1; }
cmp "$tmp/local/table-3-1-runs.csv" "$tmp/slurm/table-3-1-runs.csv"
cmp "$tmp/local/table-3-1.md" "$tmp/slurm/table-3-1.md"
parts=$(ls "$tmp/run/parts" | wc -l)
[ "$parts" = 3 ] || { echo "slurm-e2e: $parts parts, not 3" >&2; exit 1; }
for i in 1 2 3; do
  grep -q "^#shard $i/3$" "$tmp/run/parts/part-$i-of-3.part" \
    || { echo "slurm-e2e: part $i is not shard $i/3" >&2; exit 1; }
done
rows=$(($(wc -l < "$tmp/slurm/table-3-1-runs.csv") - 1))
[ "$rows" = 48 ] || { echo "slurm-e2e: $rows rows, not 48 (12 runs x 4 joints)" >&2; exit 1; }

# A job that fails (an unknown state composition): the wrapper fails, names the task, merges
# nothing.
if STATES="s1 s9" OUT="$tmp/bad" RUN="$tmp/run-bad" POLL=0.3 \
  "$root/scripts/slurm-sweep.sh" "$root/scripts/table-3-1.sh" 2 > /dev/null 2> "$tmp/bad.err"; then
  echo "slurm-e2e: a sweep with a failing job passed" >&2
  exit 1
fi
grep -q "did not complete" "$tmp/bad.err" || { cat "$tmp/bad.err" >&2; exit 1; }
[ ! -e "$tmp/bad/table-3-1-runs.csv" ] || { echo "slurm-e2e: a failed sweep merged" >&2; exit 1; }
echo "slurm-e2e: ok (cluster up in $((t1 - t0)) s; a 3-task array merged to the bytes of the local run; a failing task failed the sweep; $(($(date +%s) - t0)) s in all)"
