#!/usr/bin/env bash
# The main job on the built-in simulated arm: the diagnosis loop on a robot the model does
# not know. Record data from another robot of the arm's design (every parameter a lab cannot
# read off a datasheet drawn within +-30 %) with a hidden physical effect (hysteresis of the
# muscles' braid), calibrate a physics model that lacks it from the nominal arm (it learns
# the arm), diagnose the model on held-out data (every candidate effect refitted and
# tested), run the command the diagnosis prints for the effect it flags, and watch the
# held-out error fall. Then the ladder on a robot with two hidden effects (Coulomb friction
# and thermal drift), which adds effects one by one until none is significant (it finds the
# friction; see README.md for what it makes of the drift). Output goes to ./pam-demo (or
# the directory given). Several minutes on 2 cores.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-pam-demo}"
mkdir -p "$out"
cd "$out"
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
pam="${CARGO_TARGET_DIR:-$root/target}/release/pam"
if [ -t 1 ]; then b=$'\033[1m' n=$'\033[0m'; else b='' n=''; fi
step() { printf '\n%s== %s%s\n' "$b" "$*" "$n"; }
run() { printf '$ %s\n' "$*"; "$@"; }

step "1. Record another robot (arm drawn by --arm-seed 3) with braid hysteresis: 60 s to train on, 30 s to test on"
hidden="quantization,pressure_noise,hysteresis"
robot=(--perturb-arm 0.3 --arm-seed 3)
run "$pam" -q record --preset ideal --with "$hidden" "${robot[@]}" --excite random --duration 60 --seed 1 -o train.parquet
run "$pam" -q record --preset ideal --with "$hidden" "${robot[@]}" --excite random --duration 30 --seed 101 -o test.parquet

step "2. Calibrate a physics model without hysteresis, from the nominal arm (it learns the robot's)"
run "$pam" calibrate train.parquet --preset ideal -o model.json

step "3. Diagnose it on the held-out data (each candidate refitted on train.parquet and tested)"
run "$pam" diagnose test.parquet --model model.json --plot diagnosis.svg | tee diagnosis.txt

step "4. Run the command the diagnosis printed for the effect it flagged"
cmd="$(grep -m1 '^ *add it: ' diagnosis.txt | sed 's/^ *add it: pam //')"
if [ -z "$cmd" ]; then
  echo "the diagnosis flagged nothing" >&2
  exit 1
fi
# shellcheck disable=SC2086 # the printed command is plain words
run "$pam" $cmd
added="$(sed 's/.* -o //' <<< "$cmd")"

step "5. Diagnose the new model on the same held-out data"
run "$pam" diagnose test.parquet --model "$added" --plot diagnosis-after.svg | tee diagnosis-after.txt

step "6. Two hidden effects at once (friction and thermal drift) on another robot: the ladder adds effects one by one"
two="quantization,pressure_noise,friction,thermal"
robot2=(--perturb-arm 0.3 --arm-seed 5)
run "$pam" -q record --preset ideal --with "$two" "${robot2[@]}" --excite random --duration 60 --seed 5 -o train2.parquet
run "$pam" -q record --preset ideal --with "$two" "${robot2[@]}" --excite random --duration 30 --seed 105 -o test2.parquet
run "$pam" -q calibrate train2.parquet --preset ideal -o model2.json
run "$pam" diagnose test2.parquet --model model2.json --ladder \
  --save-model final2.json --plot ladder.svg | tee ladder.txt

before="$(awk '/^ *25-step/ {print $NF}' diagnosis.txt | tr -d ')')"
after="$(awk '/^ *25-step/ {print $NF}' diagnosis-after.txt | tr -d ')')"
step "Summary"
echo "hidden effect: hysteresis; flagged: $(grep -m1 -oE '^ *1\. [a-z-]+ .*SIGNIFICANT' diagnosis.txt | awk '{print $2}')"
echo "held-out 25-step NRMSE (mean over joints): $before before, $after after adding it"
echo "made in $out/: diagnosis.txt/.svg (before), diagnosis-after.txt/.svg, ladder.txt/.svg,"
echo "  model.json, $added, final2.json (physics models), *.parquet (the recordings)"
