#!/bin/sh
# Table 4.2 and Figs. 4.3, 4.6, 4.7 on the simulated arm (issue 17, item 4): PPO learns the
# return and the smash task from scratch with Table 4.1's settings over several seeds, and
# each final policy is judged on flights held out from its training.
#
# The shipped flights (datasets/ball-flights) come from four launcher settings, five each:
# the last of each setting is held out (4 recorded flights), the other 16 are the training
# set. A second held-out set is simulated: 200 flights drawn from the launcher model fitted
# to the training flights only (`pam replay-balls --fit-drag --simulate`).
#
# Writes OUT/table-4-2.md (the table against the thesis's), the learning logs and curves
# (Fig. 4.3), OUT/fig-4-6-4-7.svg (seed 1's return and smash policies on the simulated
# held-out flights) and every evaluation's JSON. A policy already in OUT is reused, so an
# interrupted run goes on where it stopped.
#
# Environment: PAM (default target/release/pam), OUT (default results/table-4-2), SEEDS
# (default "1 2 3"), STEPS (default 1500000), THREADS (default 2), EPISODES (evaluation
# episodes on the recorded held-out flights, default 100).
set -eu
cd "$(dirname "$0")/.."
PAM=${PAM:-target/release/pam}
OUT=${OUT:-results/table-4-2}
SEEDS=${SEEDS:-1 2 3}
STEPS=${STEPS:-1500000}
THREADS=${THREADS:-2}
EPISODES=${EPISODES:-100}
mkdir -p "$OUT/train" "$OUT/held-out"

for g in ball_gun_pos_1 ball_gun_pos_2 ball_gun_pos_3 new_ball_gun; do
    last=$(ls datasets/ball-flights/$g-*.json | tail -n 1)
    for f in datasets/ball-flights/$g-*.json; do
        if [ "$f" = "$last" ]; then cp "$f" "$OUT/held-out/"; else cp "$f" "$OUT/train/"; fi
    done
done
"$PAM" replay-balls "$OUT/train" --fit-drag --simulate 200 --seed 1000 \
    -o "$OUT/held-out-simulated.parquet" > "$OUT/held-out-simulated.txt"

for seed in $SEEDS; do
    for task in return smash; do
        p="$OUT/$task-$seed.json"
        if [ ! -f "$p" ]; then
            "$PAM" train-ppo --balls "$OUT/train" --task "$task" --seed "$seed" --steps "$STEPS" \
                --threads "$THREADS" -o "$p" --log "$OUT/$task-$seed-log.parquet" \
                --plot "$OUT/fig-4-3-$task-$seed.svg" -q
        fi
        "$PAM" eval-policy "$p" --balls "$OUT/held-out" --episodes "$EPISODES" --seed 1 \
            --report-format json -q > "$OUT/eval-$task-$seed-recorded.json"
        "$PAM" eval-policy "$p" --balls "$OUT/held-out-simulated.parquet" --seed 1 \
            --report-format json -q > "$OUT/eval-$task-$seed-simulated.json"
        "$PAM" eval-policy "$p" --balls "$OUT/train" --episodes 160 --seed 1 \
            --report-format json -q > "$OUT/eval-$task-$seed-train.json"
    done
done
first=$(echo $SEEDS | cut -d' ' -f1)
"$PAM" eval-policy "$OUT/return-$first.json" "$OUT/smash-$first.json" \
    --balls "$OUT/held-out-simulated.parquet" --seed 1 --plot "$OUT/fig-4-6-4-7.svg" -q \
    > "$OUT/eval-$first-both.txt"

python3 - "$OUT" $SEEDS > "$OUT/table-4-2.md" <<'EOF'
import json, statistics, sys
out, seeds = sys.argv[1], sys.argv[2:]
thesis = {"return": (0.96, 0.75, 107), "smash": (0.77, 0.29, 128)}
def load(task, seed, which):
    return json.load(open(f"{out}/eval-{task}-{seed}-{which}.json"))["policies"][0]["summary"]
def ms(v):
    return f"{statistics.mean(v):.2f} +- {statistics.stdev(v):.2f}" if len(v) > 1 else f"{v[0]:.2f}"
print(f"# Table 4.2 on the simulated arm, seeds {' '.join(seeds)}\n")
print("Rates of the final policies (mean actions), mean +- sd over the seeds; each seed's in brackets.\n")
print("| task | balls | hitting rate | returned to the opponent's half | largest ball speed after the hit, median (m/s) |")
print("| --- | --- | --- | --- | --- |")
for task in ("return", "smash"):
    h, r, n = thesis[task]
    print(f"| {task} | thesis: the real arm, {n} real balls | {h:.2f} | {r:.2f} | |")
    for which, label in (("recorded", "4 recorded held-out flights"),
                         ("simulated", "200 simulated held-out flights"),
                         ("train", "the 16 training flights")):
        s = [load(task, seed, which) for seed in seeds]
        hr = [x["hit_rate"] for x in s]
        rr = [x["return_rate"] for x in s]
        sp = [x["speed_after_hit"]["median"] for x in s if x["speed_after_hit"]]
        each = lambda v: " ".join(f"{x:.2f}" for x in v)
        print(f"| {task} | {label} | {ms(hr)} [{each(hr)}] | {ms(rr)} [{each(rr)}] | "
              f"{ms(sp) if sp else '-'} |")
EOF
cat "$OUT/table-4-2.md"
