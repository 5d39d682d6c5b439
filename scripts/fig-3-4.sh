#!/usr/bin/env bash
# Fig. 3.4 of the thesis on the simulated arm (issue 15): variance-regularised control (VRC,
# Eq. 3.19) with a GP forward model learnt from the data of a PID tracking a reference with
# sharp edges, against that PID, the BO-tuned PID of `scripts/tune-bo.sh`
# (results/tune-bo/tuned-gains.toml) and the ablation without the variance term (Eq. 3.17).
#
# The reference with sharp edges is the truncated triangle of Fig. 2.7 begun a quarter period
# in (2.5 s), where joints 0-2 pass through 0 deg: the arm starts at rest at 0 deg, and the
# named `triangle` starts 21 deg away, a jump that neither the PID's data nor a model of them
# cover (TRAIN_REF=triangle runs the named one; TRAIN_REF takes a name or an absolute path). Joint 3's reference is the rectangle of Fig.
# 2.7, all jumps. The shifted triangle is the named one as `pam record` writes it (q_ref_*),
# a table reference sampled at the 10 ms control period.
#
# Per arm and seed S: 120 s of the hand-tuned PID tracking that triangle (plant seed S),
# filtered; an s4 model of 300 k-means points with filtered targets (seed S); then 30 s of
# each controller on the triangle, and of VRC and the data's PID on the 0.1 Hz sine, which the
# model was not trained on (plant seed 100 + S, the same for every controller). Arms: the
# realistic preset without its 12 ms valve delay (one-step control cannot act through a delay
# longer than the 10 ms period; `pam track-vrc --help`), and the ideal preset.
#
# Writes OUT/table.md (RMSE and time within +-1 deg per joint, mean and spread over the seeds),
# OUT/fig-3-4-<arm>.svg (seed 1 on the triangle) and OUT/runs.csv (every run). Beyond the
# thesis, VRC with a 6-step horizon (`--horizon 6`) on both references. About 3-5 minutes on 2
# cores (the horizon's runs are most of it). Needs python3.
#
#   scripts/fig-3-4.sh                (OUT=results/fig-3-4 by default; SEEDS="1 2 3" to change seeds)
#
# A sweep, one job per arm and seed (scripts/lib/sweep.sh): `part I/N` runs a shard, `merge`
# the table from every shard's part; `scripts/slurm-sweep.sh scripts/fig-3-4.sh 6` on Slurm.
# JOBS (default 2) runs that many at once.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
. "$root/scripts/lib/sweep.sh"
out="$(realpath -m "${OUT:-$root/results/fig-3-4}")"
gains="$root/results/tune-bo/tuned-gains.toml"
seeds="${SEEDS:-1 2 3}"
export JOBS="${JOBS:-2}"
mkdir -p "$out"
sweep_name=fig-3-4
sweep_header="arm,seed,run,reference,joint,rmse_deg,within_1deg,longest_outside_s"
sweep_runs="$out/runs.csv"
sweep_parts="$root/results/parts/fig-3-4"

# The triangle from rest: 160 s of the named triangle as q_ref_*, from t = 2.5 s on, t - 2.5.
sweep_prepare() {
  cd "$SWEEP_WORK"
  "$PAM" -q record --preset ideal --excite pid:triangle --duration 160 --seed 0 -o tri.parquet
  "$PAM" convert tri.parquet --format csv -o tri.csv
  python3 - <<'PY'
import csv
with open("triangle-from-rest.csv", "w") as f:
    f.write("t,q_ref_0,q_ref_1,q_ref_2,q_ref_3\n")
    for k, r in enumerate(csv.DictReader(open("tri.csv"))):
        if k >= 250:
            f.write("%.2f,%s,%s,%s,%s\n" % ((k - 250) / 100,
                    *(r["q_ref_%d" % j] for j in range(4))))
PY
  cd - > /dev/null
}

sweep_list() {
  local arm s
  echo "# TRAIN_REF=${TRAIN_REF:-}"
  for arm in nodelay ideal; do
    for s in $seeds; do echo "$arm $s"; done
  done
}

# One arm and seed: ARM SEED -> a row per run and joint.
sweep_job() {
  local arm=$1 s=$2 args
  case "$arm" in nodelay) args=(--without delay) ;; ideal) args=(--preset ideal) ;; esac
  cd "$SWEEP_WORK"
  local ref="${TRAIN_REF:-triangle-from-rest.csv}" d="$SWEEP_WORK/$arm-$s"
  run_seed "$arm" "$s" "$ref" "$d" "${args[@]}"
  for f in "$d"/*.parquet; do
    case "$f" in *data*) continue ;; esac
    "$PAM" convert "$f" --format csv -o "${f%.parquet}.csv"
  done
  python3 - "$d" "$arm" "$s" <<'PY'
import csv, math, sys
d, arm, s = sys.argv[1:]
runs = [("vrc-triangle", "triangle"), ("pid-triangle", "triangle"), ("bo-pid-triangle", "triangle"),
        ("ablation-triangle", "triangle"), ("vrc6-triangle", "triangle"), ("vrc-sine0.1", "sine0.1"),
        ("vrc6-sine0.1", "sine0.1"), ("pid-sine0.1", "sine0.1")]
for key, ref in runs:
    rows = list(csv.DictReader(open(f"{d}/{key}.csv")))
    for j in range(4):
        e = [math.degrees(float(r[f"q_{j}"]) - float(r[f"q_ref_{j}"])) for r in rows]
        rmse = math.sqrt(sum(v * v for v in e) / len(e))
        within = sum(abs(v) <= 1.0 for v in e) / len(e)
        # Return after the edges: the longest stretch outside +-1 deg (s).
        longest = cur = 0
        for v in e:
            cur = cur + 1 if abs(v) > 1.0 else 0
            longest = max(longest, cur)
        print(f"{arm},{s},{key},{ref},{j},{rmse!r},{within!r},{round(longest * 0.01, 2)!r}")
PY
}

# Per arm and seed: the data, the model, and every controller's 30 s (see the header).
run_seed() {
  local arm=$1 s=$2 ref=$3 d=$4
  shift 4
  mkdir -p "$d"
  "$PAM" -q record "$@" --excite "pid:$ref" --duration 120 --seed "$s" -o "$d/data.parquet"
  "$PAM" -q filter "$d/data.parquet" --suffix _f -o "$d/data-f.parquet"
  "$PAM" -q fit-gp "$d/data-f.parquet" --features s4 --select kmeans -n 300 --target-suffix _f \
    --seed "$s" -o "$d/gp.json"
  local plant_seed=$((100 + s))
  "$PAM" -q record "$@" --excite "pid:$ref" --duration 30 --seed "$plant_seed" \
    -o "$d/pid-triangle.parquet"
  "$PAM" -q record "$@" --excite "pid:$ref" --gains "$gains" --duration 30 \
    --seed "$plant_seed" -o "$d/bo-pid-triangle.parquet"
  "$PAM" -q track-vrc "$@" --model "$d/gp.json" --reference "$ref" --no-variance \
    --duration 30 --seed "$plant_seed" -o "$d/ablation-triangle.parquet"
  # Beyond the thesis: a horizon of 6 steps (60 ms) with the rolled-out model.
  "$PAM" -q track-vrc "$@" --model "$d/gp.json" --reference "$ref" --duration 30 \
    --horizon 6 --seed "$plant_seed" -o "$d/vrc6-triangle.parquet"
  # The figure: the first seed on the triangle.
  local plot=()
  if [ "$s" = "${seeds%% *}" ]; then
    plot=(--plot "$out/fig-3-4-$arm.svg"
      --compare "VRC, horizon 6=$d/vrc6-triangle.parquet"
      --compare "data's PID=$d/pid-triangle.parquet"
      --compare "BO-tuned PID=$d/bo-pid-triangle.parquet"
      --compare "without variance=$d/ablation-triangle.parquet")
  fi
  "$PAM" -q track-vrc "$@" --model "$d/gp.json" --reference "$ref" --duration 30 \
    --seed "$plant_seed" -o "$d/vrc-triangle.parquet" "${plot[@]}"
  "$PAM" -q track-vrc "$@" --model "$d/gp.json" --reference sine0.1 --duration 30 \
    --seed "$plant_seed" -o "$d/vrc-sine0.1.parquet"
  "$PAM" -q track-vrc "$@" --model "$d/gp.json" --reference sine0.1 --duration 30 \
    --horizon 6 --seed "$plant_seed" -o "$d/vrc6-sine0.1.parquet"
  "$PAM" -q record "$@" --excite pid:sine0.1 --duration 30 --seed "$plant_seed" \
    -o "$d/pid-sine0.1.parquet"
}

sweep_summarise() {
python3 - "$sweep_runs" "$out" "$sweep_timings" "${TRAIN_REF:-triangle-from-rest.csv}" <<'PY'
import csv, glob, math, os, statistics, sys
runs_f, out, timings, ref_name = sys.argv[1:]
secs = f"{sum(float(r['seconds']) for r in csv.DictReader(open(timings))):.0f}"
have = list(csv.DictReader(open(runs_f)))
seeds = sorted({r["seed"] for r in have}, key=int)
got = {(r["arm"], r["seed"], r["run"], int(r["joint"])): (float(r["rmse_deg"]), float(r["within_1deg"]), float(r["longest_outside_s"])) for r in have}
arms = {"nodelay": "realistic preset without its valve delay (`--without delay`)",
        "ideal": "ideal preset (`--preset ideal`)"}
runs = [("vrc-triangle", "VRC (Eq. 3.19)", "triangle"),
        ("pid-triangle", "the data's PID (hand-tuned)", "triangle"),
        ("bo-pid-triangle", "BO-tuned PID (`tune-bo.sh`)", "triangle"),
        ("ablation-triangle", "without variance (Eq. 3.17)", "triangle"),
        ("vrc6-triangle", "VRC, horizon 6 (beyond the thesis)", "triangle"),
        ("vrc-sine0.1", "VRC, reference not trained on", "sine0.1"),
        ("vrc6-sine0.1", "VRC, horizon 6, reference not trained on", "sine0.1"),
        ("pid-sine0.1", "the data's PID", "sine0.1")]

def stats(arm, s, key):
    return [got[(arm, s, key, j)] for j in range(4)]

lines = ["# Fig. 3.4 on the simulated arm (issue 15)", "",
         f"Made by `scripts/fig-3-4.sh` ({secs} s of runs), seeds {' '.join(seeds)}, reference `{ref_name}`",
         "(`triangle` in the table). Per seed S: 120 s of the",
         "hand-tuned PID on it (plant seed S) make the data; an s4 GP of 300",
         "k-means points with filtered targets; then 30 s of each controller (plant seed 100 + S). RMSE",
         "in degrees (mean over seeds, and the smallest and largest), then the share of time within",
         "+-1 deg and the longest stretch outside it (s), means over seeds.", ""]
table = {}
for arm, title in arms.items():
    lines += [f"## {title}", "", "| controller | reference | joint 0 | joint 1 | joint 2 | joint 3 |",
              "| --- | --- | --- | --- | --- | --- |"]
    for key, label, ref in runs:
        per_seed = [stats(arm, s, key) for s in seeds]
        cells = []
        for j in range(4):
            r = [st[j][0] for st in per_seed]
            w = statistics.mean(st[j][1] for st in per_seed)
            l = statistics.mean(st[j][2] for st in per_seed)
            table[(arm, key, j)] = (statistics.mean(r), w)
            cells.append(f"{statistics.mean(r):.2f} ({min(r):.2f}-{max(r):.2f}); {100 * w:.0f} %, {l:.1f} s")
        lines.append(f"| {label} | {ref} | " + " | ".join(cells) + " |")
    lines.append("")

lines += ["## Which of the thesis's findings hold", ""]
for arm, title in arms.items():
    beats = [j for j in range(4) if table[(arm, "vrc-triangle", j)][0] < table[(arm, "pid-triangle", j)][0]]
    most = [j for j in range(4) if table[(arm, "vrc-triangle", j)][1] > 0.5]
    lines.append(f"- {title}: VRC's RMSE is below its data's PID's on joints "
                 f"{beats if beats else 'none'}; VRC is within +-1 deg more than half of the time on joints "
                 f"{most if most else 'none'}.")
    beats6 = [j for j in range(4) if table[(arm, "vrc6-triangle", j)][0] < table[(arm, "pid-triangle", j)][0]]
    lines.append(f"  With a 6-step horizon, VRC's RMSE is below the data's PID's on joints "
                 f"{beats6 if beats6 else 'none'}.")
lines.append("")
open(os.path.join(out, "table.md"), "w").write("\n".join(lines))
print("\n".join(lines))
PY
}

sweep_main "$@"
