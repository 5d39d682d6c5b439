#!/usr/bin/env bash
# The diagnosis loop on the built-in simulated arm: record data with a hidden effect
# (hysteresis of the muscles' braid), calibrate a physics model that lacks it, diagnose the
# model on held-out data (it names the missing effect and the command that adds it), add it,
# and watch the held-out error fall; then the ladder on two hidden effects at once.
# Output goes to ./pam-diagnose (or the directory given).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-pam-diagnose}"
mkdir -p "$out"
cd "$out"
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
pam="${CARGO_TARGET_DIR:-$root/target}/release/pam"
hidden="quantization,pressure_noise,hysteresis"
set -x
"$pam" -q record --preset ideal --with "$hidden" --excite random --duration 40 --seed 1 -o train.parquet
"$pam" -q record --preset ideal --with "$hidden" --excite random --duration 30 --seed 101 -o test.parquet
"$pam" calibrate train.parquet --preset ideal -o model.json
"$pam" diagnose test.parquet --model model.json --plot diagnosis.svg | tee diagnosis.txt
"$pam" calibrate train.parquet --model model.json --with hysteresis -o model+hysteresis.json
"$pam" diagnose test.parquet --model model+hysteresis.json --plot diagnosis-after.svg | tee diagnosis-after.txt
two="quantization,pressure_noise,friction,thermal"
"$pam" -q record --preset ideal --with "$two" --excite random --duration 40 --seed 5 -o train2.parquet
"$pam" -q record --preset ideal --with "$two" --excite random --duration 30 --seed 105 -o test2.parquet
"$pam" -q calibrate train2.parquet --preset ideal -o model2.json
"$pam" diagnose test2.parquet --model model2.json --ladder --train train2.parquet --save-model final2.json --plot ladder.svg | tee ladder.txt
