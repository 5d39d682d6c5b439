#!/usr/bin/env bash
# Reproduces Table 3.1 of the thesis on the simulated arm: one-step NRMSE (Eq. 3.15, against
# filtered targets) of GP models with the state compositions s1..s5, trained on 100 points
# chosen by random, k-means or equidistant selection, on the slow, fast and mixed data sets,
# 5 repetitions (seeds 1..5). Held-out test data: the same excitation with another seed.
# Writes results/table-3-1.md (and the raw per-run CSV next to it).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
pam="${CARGO_TARGET_DIR:-$root/target}/release/pam"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
out="$root/results"
mkdir -p "$out"
filt=(--columns 'q_*' --order 10 --cutoff 4 --suffix _f)
for set in slow fast mixed; do
  for role in train:11 test:22; do
    name=${role%%:*}; seed=${role##*:}
    "$pam" -q record --excite "$set" --duration 60 --seed "$seed" -o "$work/$set-$name-raw.parquet"
    "$pam" -q filter "$work/$set-$name-raw.parquet" --columns 'q_*' --derivatives-only -o "$work/$set-$name-d.parquet"
    "$pam" -q filter "$work/$set-$name-d.parquet" "${filt[@]}" -o "$work/$set-$name.parquet"
  done
done
csv="$out/table-3-1-runs.csv"
echo "set,state,selection,rep,joint,nrmse" > "$csv"
for set in slow fast mixed; do
  for s in s1 s2 s3 s4 s5; do
    for sel in random kmeans equidistant; do
      for rep in 1 2 3 4 5; do
        "$pam" -q fit-gp "$work/$set-train.parquet" --features "$s" --select "$sel" -n 100 \
          --target-suffix _f --restarts 1 --seed "$rep" -o "$work/m.json"
        "$pam" eval-nrmse "$work/$set-test.parquet" --model "$work/m.json" --against filtered --format csv \
          | awk -F, -v set="$set" -v s="$s" -v sel="$sel" -v rep="$rep" 'NR>1 {print set","s","sel","rep","$1","$5}' >> "$csv"
      done
    done
  done
done
# Mean over joints per run, then mean and standard deviation over the 5 runs.
awk -F, 'NR>1 { k=$1","$2","$3","$4; sum[k]+=$6; cnt[k]++ }
  END { for (k in sum) { split(k, a, ","); c=a[1]","a[2]","a[3]; v=sum[k]/cnt[k]; m[c]+=v; m2[c]+=v*v; n[c]++ }
        for (c in m) { mu=m[c]/n[c]; sd=sqrt((m2[c]/n[c]-mu*mu)>0 ? (m2[c]/n[c]-mu*mu)*n[c]/(n[c]-1) : 0); print c","mu","sd } }' "$csv" \
  | sort > "$work/agg.csv"
{
  echo "# Table 3.1 on the simulated arm"
  echo
  echo "One-step NRMSE (Eq. 3.15, standard form: RMSE of the predicted next angle / range of the"
  echo "angle) against filtered targets (10th-order zero-phase Butterworth, 4 Hz), mean over the"
  echo "4 joints, mean +- standard deviation over 5 repetitions; 100 training points, SE-ARD GP."
  echo "Rows: state composition and selection; columns: data set. Made by \`scripts/table-3-1.sh\`."
  echo
  echo "| state | selection | slow | fast | mixed |"
  echo "| --- | --- | ---: | ---: | ---: |"
  for s in s1 s2 s3 s4 s5; do
    for sel in random kmeans equidistant; do
      row="| $s | $sel |"
      for set in slow fast mixed; do
        cell=$(awk -F, -v k="$set,$s,$sel" '$1","$2","$3==k {printf "%.2e +- %.1e", $4, $5}' "$work/agg.csv")
        row="$row $cell |"
      done
      echo "$row"
    done
  done
} > "$out/table-3-1.md"
cat "$out/table-3-1.md"
