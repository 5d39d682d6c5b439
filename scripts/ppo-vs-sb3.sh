#!/bin/sh
# pam's PPO against stable-baselines3 on the same tasks, in one run (issue 17, items 5 and 6).
#
# 1. Correctness: gymnasium's Pendulum-v1 (pam's in Rust, SB3's own) with SB3's default PPO
#    settings (`pam train-ppo --pendulum --ppo-defaults sb3`), 200 000 steps, seeds 1-6 each;
#    the mean return of the episodes that end in the last 20 480 steps, per seed and over the
#    seeds, and per step (an episode is 200 steps).
# 2. Speed: Table 4.1's settings on a free environment of 36 observations and 8 actions, on
#    the machine's cores: `cargo bench --bench speed -- ppo`, which runs benches/ppo_sb3.py
#    beside pam's learner and prints the ratio.
#
# Needs SB3 (not in CI):  python3 -m venv /var/tmp/sb3 && /var/tmp/sb3/bin/pip install
# stable-baselines3 gymnasium; then  PYTHON=/var/tmp/sb3/bin/python scripts/ppo-vs-sb3.sh
# Environment: PAM (default target/release/pam), PYTHON (default python3), OUT (default
# /tmp/pam-ppo-vs-sb3), SEEDS (default "1 2 3 4 5 6"), STEPS (default 200000), SPEED_UPDATES
# (default 3).
set -eu
cd "$(dirname "$0")/.."
PAM=${PAM:-target/release/pam}
PYTHON=${PYTHON:-python3}
OUT=${OUT:-/tmp/pam-ppo-vs-sb3}
SEEDS=${SEEDS:-1 2 3 4 5 6}
STEPS=${STEPS:-200000}
SPEED_UPDATES=${SPEED_UPDATES:-3}
mkdir -p "$OUT"
"$PYTHON" -c "import stable_baselines3, gymnasium" || {
    echo "ppo-vs-sb3: $PYTHON has no stable_baselines3 or gymnasium (see the header)" >&2
    exit 1
}

for s in $SEEDS; do
    t0=$(date +%s.%N)
    "$PAM" train-ppo --pendulum --ppo-defaults sb3 --steps "$STEPS" --seed "$s" \
        -o "$OUT/pam-$s.json" --log "$OUT/pam-$s.csv" -q
    python3 -c 'import sys; print(float(sys.argv[1]) - float(sys.argv[2]))' "$(date +%s.%N)" "$t0" \
        > "$OUT/pam-$s.seconds"
    "$PYTHON" benches/ppo_sb3.py pendulum "$s" "$STEPS" > "$OUT/sb3-$s.json"
done

python3 - "$OUT" "$STEPS" $SEEDS <<'EOF'
import csv, json, statistics, sys
out, steps, seeds = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
tail = 20480
def pam(s):
    rows = list(csv.DictReader(open(f"{out}/pam-{s}.csv")))
    total = int(rows[-1]["steps"])
    got = [(float(r["reward_mean"]), int(r["episodes"])) for r in rows
           if int(r["steps"]) > total - tail and int(r["episodes"]) > 0]
    n = sum(k for _, k in got)
    secs = float(open(f"{out}/pam-{s}.seconds").read())
    return sum(m * k for m, k in got) / n, n, secs
def sb3(s):
    d = json.load(open(f"{out}/sb3-{s}.json"))
    total = d["ends"][-1]
    r = [x for x, e in zip(d["returns"], d["ends"]) if e > steps - tail]
    return sum(r) / len(r), len(r), d["seconds"]
print(f"Pendulum-v1, SB3's default PPO settings, {steps} steps: mean return of the episodes ending in the last {tail} steps")
print("| seed | pam | SB3 2.9 |")
print("| --- | --- | --- |")
P, S = [], []
for s in seeds:
    p, s_ = pam(s), sb3(s)
    P.append(p[0]); S.append(s_[0])
    print(f"| {s} | {p[0]:.0f} ({p[1]} episodes, {p[2]:.0f} s) | {s_[0]:.0f} ({s_[1]} episodes, {s_[2]:.0f} s) |")
sd = lambda v: statistics.stdev(v) if len(v) > 1 else float("nan")
print(f"| mean +- sd | {statistics.mean(P):.0f} +- {sd(P):.0f} | {statistics.mean(S):.0f} +- {sd(S):.0f} |")
print(f"| per step | {statistics.mean(P) / 200:.2f} | {statistics.mean(S) / 200:.2f} |")
EOF

echo
echo "Speed: Table 4.1 on the free 36/8 environment, on the machine's cores"
PAM_SB3_PYTHON=$PYTHON PAM_PPO_BENCH_UPDATES=$SPEED_UPDATES \
    cargo bench --quiet --bench speed -- ppo 2>/dev/null | grep -E "all cores|ppo_sb3"
