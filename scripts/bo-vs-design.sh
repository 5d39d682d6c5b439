#!/usr/bin/env bash
# Issue 14, item 3: is pam's BO worth its cost over its own space-filling design alone? On
# the joint-tuning objective (`pam tune-bo --joints 1`, the hit reference, 7 parameters),
# seeds 1..10: BO with 200 trials (10 Latin-hypercube points, then BO), and the design alone
# (`--initial N --trials N`) at N = 30, 60, 200. Writes the best loss of each at 30, 60 and
# 200 trials, per seed and as geometric means, to results/bo-vs-design.md (the runs in
# results/bo-vs-design-runs.csv). About 2 minutes on 2 cores (JOBS=2). Needs python3.
#
# A sweep of 40 jobs (scripts/lib/sweep.sh): `part I/N` runs a shard, `merge` the table from
# every shard's part; `scripts/slurm-sweep.sh scripts/bo-vs-design.sh N` on Slurm.
#
#   OUT=results/bo-vs-design.md SEEDS="1 2 3" scripts/bo-vs-design.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
. "$root/scripts/lib/sweep.sh"
out="$(realpath -m "${OUT:-$root/results/bo-vs-design.md}")"
mkdir -p "$(dirname "$out")"
seeds="${SEEDS:-1 2 3 4 5 6 7 8 9 10}"
sweep_name=bo-vs-design
sweep_header="seed,optimiser,trials,best_loss"
sweep_runs="${out%.md}-runs.csv"
sweep_parts="$root/results/parts/$(basename "$out" .md)"

sweep_prepare() { :; }

sweep_list() {
  local s n
  for s in $seeds; do
    echo "$s bo 200"
    for n in 30 60 200; do echo "$s design $n"; done
  done
}

# One run: SEED bo|design N -> the best loss after 30, 60 and 200 trials (those it ran).
sweep_job() {
  local s=$1 kind=$2 n=$3 init=()
  local f="$SWEEP_WORK/$kind-$n-$s"
  [ "$kind" = design ] && init=(--initial "$n")
  "$PAM" -q tune-bo --joints 1 --trials "$n" "${init[@]}" --seed "$s" -o "$f.parquet"
  "$PAM" convert "$f.parquet" --format csv -o "$f.csv"
  python3 - "$f.csv" "$s" "$kind" "$n" <<'PY'
import csv, sys
path, s, kind, n = sys.argv[1:]
rows = sorted(csv.DictReader(open(path)), key=lambda r: int(r["iteration"]))
for k in (30, 60, 200):
    if k <= int(n) and (kind == "bo" or k == int(n)):
        print(f"{s},{kind},{k},{min(float(r['loss']) for r in rows[:k])!r}")
PY
}

sweep_summarise() {
  python3 - "$sweep_runs" "$out" "$sweep_timings" <<'PY'
import csv, math, sys
runs, out, timings = sys.argv[1:]
best = {(r["seed"], r["optimiser"], int(r["trials"])): float(r["best_loss"]) for r in csv.DictReader(open(runs))}
seeds = sorted({k[0] for k in best}, key=int)
secs = sum(float(r["seconds"]) for r in csv.DictReader(open(timings)))
gm = lambda v: math.exp(sum(math.log(x) for x in v) / len(v))
lines = [
    "# BO against its own space-filling design (issue 14)",
    "",
    f"Made by `scripts/bo-vs-design.sh` ({secs:.0f} s of runs): `pam tune-bo --joints 1` (hit, 7 parameters,",
    "Eq. 2.18 loss), seeds " + " ".join(seeds) + ". BO: `--trials 200` (10 Latin-hypercube points, then",
    "BO), its best loss after 30, 60 and 200 trials. Design alone: `--initial N --trials N`.",
    "",
    "| trials | BO (geometric mean) | design alone | BO at least as good | BO per seed | design per seed |",
    "| ---: | ---: | ---: | ---: | --- | --- |",
]
for k in (30, 60, 200):
    bo = [best[(s, "bo", k)] for s in seeds]
    sf = [best[(s, "design", k)] for s in seeds]
    wins = sum(a <= b for a, b in zip(bo, sf))
    lines.append(
        f"| {k} | {gm(bo):.4f} | {gm(sf):.4f} | {wins}/{len(seeds)} | "
        + " ".join(f"{x:.3f}" for x in bo) + " | " + " ".join(f"{x:.3f}" for x in sf) + " |"
    )
open(out, "w").write("\n".join(lines) + "\n")
print("wrote", out)
PY
}

sweep_main "$@"
