#!/usr/bin/env bash
# Reproduces Table 2.2, Fig. 2.11 and Fig. 2.12 of the thesis on the simulated arm (issue 5):
# Algorithm 1 (pam tune-bo) tunes the PID + feedforward + co-contraction gains of each joint
# on the fast hitting motion of Fig. 2.10, 200 trials per joint on the realistic plant; then
# the hand-tuned and the tuned gains track the hit on all joints at once (Table 2.2), the best
# loss per trial is plotted (Fig. 2.12) and the Pareto fronts of L_pos against L_vel are
# listed and plotted coloured by p0 (Fig. 2.11). Writes results/tune-bo/. About 1 minute.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="$root/results/tune-bo"
mkdir -p "$out"
[ -n "${PAM:-}" ] || cargo build --release --quiet --manifest-path "$root/Cargo.toml"
pam="${PAM:-${CARGO_TARGET_DIR:-$root/target}/release/pam}"
cd "$out"
start=$(date +%s)
"$pam" tune-bo --trials 200 --seed 1 -o trials.parquet --gains-out tuned-gains.toml \
  --plot fig-2-12.svg 2> table-2-2.txt
end=$(date +%s)
echo "wall time of the whole run: $((end - start)) s (4 joints x 200 trials)" >> table-2-2.txt
"$pam" pareto trials.parquet --plot fig-2-11.svg > pareto.txt
cat table-2-2.txt
head -n 1 pareto.txt
grep '^joint' pareto.txt
