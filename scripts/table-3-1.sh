#!/usr/bin/env bash
# Reproduces Table 3.1 of the thesis on the simulated arm: one-step NRMSE (Eq. 3.15, against
# filtered targets) of GP models with the state compositions s1..s5, trained on 100 points
# chosen by random, k-means or equidistant selection, on the slow, fast and mixed data sets,
# 5 repetitions (seeds 1..5). Held-out test data: the same excitation with another seed.
# Writes results/table-3-1.md and the per-run rows, results/table-3-1-runs.csv.
#
# A sweep of 225 jobs (scripts/lib/sweep.sh): `scripts/table-3-1.sh` runs it all here;
# `scripts/table-3-1.sh part I/N` one shard, `scripts/table-3-1.sh merge` the table from
# every shard's part (the same bytes), `scripts/slurm-sweep.sh scripts/table-3-1.sh N` on a
# Slurm cluster.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
. "$root/scripts/lib/sweep.sh"
. "$root/scripts/lib/table-3-1-data.sh"
out="${OUT:-$root/results}"
mkdir -p "$out"
sweep_name=table-3-1
sweep_header="set,state,selection,rep,joint,nrmse"
sweep_runs="$out/table-3-1-runs.csv"
sweep_parts="$out/parts/table-3-1"
SETS="${SETS:-slow fast mixed}"
STATES="${STATES:-s1 s2 s3 s4 s5}"
REPS="${REPS:-5}"

sweep_prepare() { table_3_1_data "$SWEEP_WORK"; }

sweep_list() {
  local set s sel rep
  for set in $SETS; do
    for s in $STATES; do
      for sel in random kmeans equidistant; do
        for rep in $(seq 1 "$REPS"); do echo "$set $s $sel $rep"; done
      done
    done
  done
}

# One run: SET STATE SELECTION REP -> a row per joint.
sweep_job() {
  local set=$1 s=$2 sel=$3 rep=$4 m="$SWEEP_WORK/m-$PAM_SWEEP_JOB.json"
  "$PAM" -q fit-gp "$SWEEP_WORK/$set-train.parquet" --features "$s" --select "$sel" -n 100 \
    --target-suffix _f --restarts 1 --seed "$rep" -o "$m"
  "$PAM" eval-nrmse "$SWEEP_WORK/$set-test.parquet" --model "$m" --against filtered --format csv \
    | awk -F, -v set="$set" -v s="$s" -v sel="$sel" -v rep="$rep" 'NR>1 {print set","s","sel","rep","$1","$5}'
  rm -f "$m"
}

sweep_summarise() {
  local agg
  agg="$(mktemp)"
  # Mean over joints per run, then mean and standard deviation over the repetitions.
  awk -F, 'NR>1 { k=$1","$2","$3","$4; sum[k]+=$6; cnt[k]++ }
    END { for (k in sum) { split(k, a, ","); c=a[1]","a[2]","a[3]; v=sum[k]/cnt[k]; m[c]+=v; m2[c]+=v*v; n[c]++ }
          for (c in m) { mu=m[c]/n[c]; sd=sqrt((m2[c]/n[c]-mu*mu)>0 ? (m2[c]/n[c]-mu*mu)*n[c]/(n[c]-1) : 0); print c","mu","sd } }' "$sweep_runs" \
    | sort > "$agg"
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
    for s in $STATES; do
      for sel in random kmeans equidistant; do
        row="| $s | $sel |"
        for set in slow fast mixed; do
          cell=$(awk -F, -v k="$set,$s,$sel" '$1","$2","$3==k {printf "%.2e +- %.1e", $4, $5}' "$agg")
          row="$row $cell |"
        done
        echo "$row"
      done
    done
  } > "$out/table-3-1.md"
  rm -f "$agg"
  cat "$out/table-3-1.md"
}

sweep_main "$@"
