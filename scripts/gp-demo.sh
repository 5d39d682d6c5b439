#!/usr/bin/env bash
# The learned-dynamics pipeline (Chapter 3) on the built-in simulated arm: record a data set,
# filter it, subsample it, fit GP dynamics models and evaluate them;
# says what was made. Output goes to ./pam-gp-demo (or the directory given).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-pam-gp-demo}"
mkdir -p "$out"
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
pam="${CARGO_TARGET_DIR:-$root/target}/release/pam"
set -x
"$pam" plant --preset realistic > "$out/plant.txt"
"$pam" record --excite mixed --duration 60 --seed 1 -o "$out/mixed.parquet"
"$pam" filter "$out/mixed.parquet" --order 4 --cutoff 5 --suffix _f --derivatives -o "$out/mixed-filtered.parquet"
"$pam" subsample "$out/mixed-filtered.parquet" --method kmeans -n 100 --columns 'q_*,dq_*_f,p_*' --seed 1 -o "$out/train.parquet"
"$pam" convert "$out/train.parquet" -o "$out/train.csv"
"$pam" fit-gp "$out/mixed-filtered.parquet" --features s4 --select kmeans -n 100 --target-suffix _f --seed 1 -o "$out/model-s4.json"
"$pam" record --excite mixed --duration 60 --seed 2 -o "$out/test.parquet"
"$pam" filter "$out/test.parquet" --columns 'q_*' --order 4 --cutoff 5 --suffix _f -o "$out/test-filtered.parquet"
"$pam" eval-nrmse "$out/test-filtered.parquet" --model "$out/model-s4.json" --against filtered --free-run | tee "$out/nrmse.md"
set +x
echo
echo "made in $out/:"
echo "  plant.txt               the simulated arm's effects and parameters"
echo "  mixed.parquet           60 s of slow-then-fast excitation, 6000 rows at 100 Hz"
echo "  mixed-filtered.parquet  plus zero-phase filtered q_*_f, p_*_f and derivatives dq_*_f, dp_*_f"
echo "  train.parquet/.csv      100 rows picked by k-means over q, dq, p: a GP training set"
echo "  model-s4.json           a GP dynamics model per joint (state s4 of Table 3.1, k-means points)"
echo "  test*.parquet, nrmse.md held-out data and the model's one-step and free-run NRMSE on it"
