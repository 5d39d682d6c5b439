#!/usr/bin/env bash
# Issue 14, item 3: is pam's BO worth its cost over its own space-filling design alone? On
# the joint-tuning objective (`pam tune-bo --joints 1`, the hit reference, 7 parameters),
# seeds 1..10: BO with 200 trials (10 Latin-hypercube points, then BO), and the design alone
# (`--initial N --trials N`) at N = 30, 60, 200. Writes the best loss of each at 30, 60 and
# 200 trials, per seed and as geometric means, to results/bo-vs-design.md. About 5 minutes on
# 2 cores. Needs python3.
#
#   scripts/bo-vs-design.sh [OUT.md]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="$(realpath -m "${1:-$root/results/bo-vs-design.md}")"
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
pam="${PAM:-${CARGO_TARGET_DIR:-$root/target}/release/pam}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
seeds="${SEEDS:-1 2 3 4 5 6 7 8 9 10}"
start=$(date +%s)
for s in $seeds; do
  "$pam" -q tune-bo --joints 1 --trials 200 --seed "$s" -o "$work/bo-$s.parquet"
  "$pam" convert "$work/bo-$s.parquet" --format csv -o "$work/bo-$s.csv"
  for n in 30 60 200; do
    "$pam" -q tune-bo --joints 1 --trials "$n" --initial "$n" --seed "$s" -o "$work/sf-$n-$s.parquet"
    "$pam" convert "$work/sf-$n-$s.parquet" --format csv -o "$work/sf-$n-$s.csv"
  done
done
secs=$(( $(date +%s) - start ))
python3 - "$work" "$out" "$secs" $seeds <<'PY'
import csv, math, sys
work, out, secs, seeds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
def best(path, k):
    rows = sorted(csv.DictReader(open(path)), key=lambda r: int(r["iteration"]))
    return min(float(r["loss"]) for r in rows[:k])
gm = lambda v: math.exp(sum(math.log(x) for x in v) / len(v))
lines = [
    "# BO against its own space-filling design (issue 14)",
    "",
    f"Made by `scripts/bo-vs-design.sh` in {secs} s: `pam tune-bo --joints 1` (hit, 7 parameters,",
    "Eq. 2.18 loss), seeds " + " ".join(seeds) + ". BO: `--trials 200` (10 Latin-hypercube points, then",
    "BO), its best loss after 30, 60 and 200 trials. Design alone: `--initial N --trials N`.",
    "",
    "| trials | BO (geometric mean) | design alone | BO at least as good | BO per seed | design per seed |",
    "| ---: | ---: | ---: | ---: | --- | --- |",
]
for k in (30, 60, 200):
    bo = [best(f"{work}/bo-{s}.csv", k) for s in seeds]
    sf = [best(f"{work}/sf-{k}-{s}.csv", k) for s in seeds]
    wins = sum(a <= b for a, b in zip(bo, sf))
    lines.append(
        f"| {k} | {gm(bo):.4f} | {gm(sf):.4f} | {wins}/{len(seeds)} | "
        + " ".join(f"{x:.3f}" for x in bo) + " | " + " ".join(f"{x:.3f}" for x in sf) + " |"
    )
open(out, "w").write("\n".join(lines) + "\n")
print("wrote", out)
PY
