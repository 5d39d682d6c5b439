#!/usr/bin/env bash
# Table 4.2 and Figs. 4.3, 4.6, 4.7 on the simulated arm (issue 17, item 4): PPO learns the
# return and the smash task from scratch with Table 4.1's settings over several seeds, and
# each final policy is judged on flights held out from its training.
#
# The shipped flights (datasets/ball-flights) come from four launcher settings, five each:
# the last of each setting is held out (4 recorded flights), the other 16 are the training
# set. A second held-out set is simulated: 200 flights drawn from the launcher model fitted
# to the training flights only (`pam replay-balls --fit-drag --simulate`).
#
# Writes OUT/table-4-2.md (the table against the thesis's), OUT/runs.jsonl (each policy's
# rates on the three sets), the policies with their learning logs and curves (Fig. 4.3),
# every evaluation's JSON, and OUT/fig-4-6-4-7.svg (the first seed's return and smash
# policies on the simulated held-out flights). A policy already in OUT is reused, so an
# interrupted run goes on where it stopped. About 2.5 min per policy on 2 cores.
#
# A sweep, one job per task and seed (scripts/lib/sweep.sh): `part I/N` runs a shard,
# `merge` the table; `scripts/slurm-sweep.sh scripts/table-4-2.sh 6 --cpus-per-task=2` on
# Slurm (OUT must be on the file system every node sees). JOBS is the cores to use (default
# 1 policy at a time), each policy trains on THREADS of them.
#
# Environment: PAM (default: built here), OUT (default results/table-4-2), SEEDS (default
# "1 2 3"), STEPS (default 1500000), THREADS (default 2), EPISODES (evaluation episodes on the
# recorded held-out flights, default 100), TRAIN_FLAGS (more train-ppo flags, e.g.
# "--hold-after-hit"; part of the sweep's list).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
. "$root/scripts/lib/sweep.sh"
OUT="$(realpath -m "${OUT:-$root/results/table-4-2}")"
SEEDS=${SEEDS:-1 2 3}
STEPS=${STEPS:-1500000}
THREADS=${THREADS:-2}
EPISODES=${EPISODES:-100}
TRAIN_FLAGS=${TRAIN_FLAGS:-}
# JOBS counts cores (as a Slurm task's CPUs do): each policy trains on THREADS of them.
export JOBS=$(( ${JOBS:-1} > THREADS ? ${JOBS:-1} / THREADS : 1 ))
sweep_name=table-4-2
sweep_header=""
sweep_runs="$OUT/runs.jsonl"
sweep_parts="$root/results/parts/table-4-2"
mkdir -p "$OUT"

# The split and the simulated held-out flights (deterministic), into DIR.
split() {
  local d=$1 g last f
  mkdir -p "$d/train" "$d/held-out"
  for g in ball_gun_pos_1 ball_gun_pos_2 ball_gun_pos_3 new_ball_gun; do
    last=$(ls "$root"/datasets/ball-flights/$g-*.json | tail -n 1)
    for f in "$root"/datasets/ball-flights/$g-*.json; do
      if [ "$f" = "$last" ]; then cp "$f" "$d/held-out/"; else cp "$f" "$d/train/"; fi
    done
  done
  "$PAM" -q replay-balls "$d/train" --fit-drag --simulate 200 --seed 1000 \
    -o "$d/held-out-simulated.parquet" > "$d/held-out-simulated.txt"
}

sweep_prepare() { split "$SWEEP_WORK"; }

sweep_list() {
  local seed task
  echo "# STEPS=$STEPS EPISODES=$EPISODES TRAIN_FLAGS=$TRAIN_FLAGS"
  for seed in $SEEDS; do
    for task in return smash; do echo "$task $seed"; done
  done
}

# One policy: TASK SEED -> trained (unless in OUT), judged on the three sets, one JSON row.
sweep_job() {
  local task=$1 seed=$2 p="$OUT/$1-$2.json" w=$SWEEP_WORK which balls
  if [ ! -f "$p" ]; then
    # shellcheck disable=SC2086 # TRAIN_FLAGS is words
    "$PAM" train-ppo --balls "$w/train" --task "$task" --seed "$seed" --steps "$STEPS" \
      --threads "$THREADS" $TRAIN_FLAGS -o "$p" --log "$OUT/$task-$seed-log.parquet" \
      --plot "$OUT/fig-4-3-$task-$seed.svg" -q
  fi
  "$PAM" eval-policy "$p" --balls "$w/held-out" --episodes "$EPISODES" --seed 1 \
    --report-format json -q > "$OUT/eval-$task-$seed-recorded.json"
  "$PAM" eval-policy "$p" --balls "$w/held-out-simulated.parquet" --seed 1 \
    --report-format json -q > "$OUT/eval-$task-$seed-simulated.json"
  "$PAM" eval-policy "$p" --balls "$w/train" --episodes 160 --seed 1 \
    --report-format json -q > "$OUT/eval-$task-$seed-train.json"
  python3 - "$OUT" "$task" "$seed" <<'PY'
import json, sys
out, task, seed = sys.argv[1:]
row = {"task": task, "seed": int(seed)}
for which in ("recorded", "simulated", "train"):
    s = json.load(open(f"{out}/eval-{task}-{seed}-{which}.json"))["policies"][0]["summary"]
    row[which] = {"hit_rate": s["hit_rate"], "return_rate": s["return_rate"],
                  "speed_median": s["speed_after_hit"]["median"] if s["speed_after_hit"] else None}
print(json.dumps(row, sort_keys=True))
PY
}

sweep_summarise() {
  local first tmp
  first=$(echo $SEEDS | cut -d' ' -f1)
  tmp="$(mktemp -d)"
  split "$tmp"
  "$PAM" eval-policy "$OUT/return-$first.json" "$OUT/smash-$first.json" \
    --balls "$tmp/held-out-simulated.parquet" --seed 1 --plot "$OUT/fig-4-6-4-7.svg" -q \
    > "$OUT/eval-$first-both.txt"
  rm -rf "$tmp"
  python3 - "$sweep_runs" > "$OUT/table-4-2.md" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
seeds = sorted({r["seed"] for r in rows})
thesis = {"return": (0.96, 0.75, 107), "smash": (0.77, 0.29, 128)}
def ms(v):
    return f"{statistics.mean(v):.2f} +- {statistics.stdev(v):.2f}" if len(v) > 1 else f"{v[0]:.2f}"
print(f"# Table 4.2 on the simulated arm, seeds {' '.join(map(str, seeds))}\n")
print("Rates of the final policies (mean actions), mean +- sd over the seeds; each seed's in brackets.\n")
print("| task | balls | hitting rate | returned to the opponent's half | largest ball speed after the hit, median (m/s) |")
print("| --- | --- | --- | --- | --- |")
for task in ("return", "smash"):
    h, r, n = thesis[task]
    print(f"| {task} | thesis: the real arm, {n} real balls | {h:.2f} | {r:.2f} | |")
    for which, label in (("recorded", "4 recorded held-out flights"),
                         ("simulated", "200 simulated held-out flights"),
                         ("train", "the 16 training flights")):
        s = [x[which] for x in sorted((x for x in rows if x["task"] == task), key=lambda x: x["seed"])]
        hr = [x["hit_rate"] for x in s]
        rr = [x["return_rate"] for x in s]
        sp = [x["speed_median"] for x in s if x["speed_median"] is not None]
        each = lambda v: " ".join(f"{x:.2f}" for x in v)
        print(f"| {task} | {label} | {ms(hr)} [{each(hr)}] | {ms(rr)} [{each(rr)}] | "
              f"{ms(sp) if sp else '-'} |")
PY
  cat "$OUT/table-4-2.md"
}

sweep_main "$@"
