#!/usr/bin/env bash
# Fig. 3.3 of the thesis on the simulated arm: one-step NRMSE (Eq. 3.15) of s4 GP models
# against the number of training points (25 to 800), for random, k-means and equidistant
# selection, on the slow, fast and mixed data sets, 5 repetitions, each model judged on the
# held-out test recording against filtered and against raw targets (the model learns the
# filtered ones). Writes results/fig-3-3/: fig-3-3.svg, fig-3-3.md (the curves' numbers and
# whether the thesis's two findings hold) and runs.csv (every run's NRMSE per joint).
#
# A sweep of 270 jobs (scripts/lib/sweep.sh): `scripts/fig-3-3.sh` runs it all here, `part
# I/N` one shard, `merge` the figure from every shard's part; `scripts/slurm-sweep.sh
# scripts/fig-3-3.sh N` on Slurm. Needs python3 (standard library only) for the summary.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
. "$root/scripts/lib/sweep.sh"
. "$root/scripts/lib/table-3-1-data.sh"
out="${OUT:-$root/results/fig-3-3}"
mkdir -p "$out"
sweep_name=fig-3-3
sweep_header="set,selection,n,rep,against,joint,nrmse"
sweep_runs="$out/runs.csv"
sweep_parts="$root/results/parts/fig-3-3"
SETS="${SETS:-slow fast mixed}"
SIZES="${SIZES:-25 50 100 200 400 800}"
REPS="${REPS:-5}"

sweep_prepare() { table_3_1_data "$SWEEP_WORK"; }

sweep_list() {
  local set sel n rep
  for set in $SETS; do
    for sel in random kmeans equidistant; do
      for n in $SIZES; do
        for rep in $(seq 1 "$REPS"); do echo "$set $sel $n $rep"; done
      done
    done
  done
}

# One run: SET SELECTION N REP -> a row per joint and target kind.
sweep_job() {
  local set=$1 sel=$2 n=$3 rep=$4 m="$SWEEP_WORK/m-$PAM_SWEEP_JOB.json" against
  "$PAM" -q fit-gp "$SWEEP_WORK/$set-train.parquet" --features s4 --select "$sel" -n "$n" \
    --target-suffix _f --restarts 1 --seed "$rep" -o "$m"
  for against in filtered raw; do
    "$PAM" eval-nrmse "$SWEEP_WORK/$set-test.parquet" --model "$m" --against "$against" --format csv \
      | awk -F, -v p="$set,$sel,$n,$rep,$against" 'NR>1 {print p","$1","$5}'
  done
  rm -f "$m"
}

sweep_summarise() {
  python3 - "$sweep_runs" "$out" <<'PY'
import collections, math, sys
runs, out = sys.argv[1:]
rows = [l.rstrip("\n").split(",") for l in open(runs)][1:]
# Mean over the joints per run, then over the repetitions.
per_run = collections.defaultdict(list)
for s, sel, n, rep, ag, j, v in rows:
    per_run[(s, sel, int(n), ag, rep)].append(float(v))
cell = collections.defaultdict(list)
for (s, sel, n, ag, rep), v in per_run.items():
    cell[(s, sel, n, ag)].append(sum(v) / len(v))
mean = {k: sum(v) / len(v) for k, v in cell.items()}
sets = [s for s in ["slow", "fast", "mixed"] if any(k[0] == s for k in mean)]
sels = ["random", "kmeans", "equidistant"]
sizes = sorted({k[2] for k in mean})
L = ["# Fig. 3.3 on the simulated arm", "",
     "One-step NRMSE (Eq. 3.15) of s4 GP models (SE-ARD, filtered training targets) against the "
     "number of training points, mean over the 4 joints and "
     f"{len(next(iter(cell.values())))} repetitions, on the held-out test recording, against "
     "filtered and against raw targets. Made by `scripts/fig-3-3.sh`; every run in `runs.csv`.", ""]
for ag in ["filtered", "raw"]:
    L += [f"## Against {ag} targets", "",
          "| set | selection | " + " | ".join(f"N = {n}" for n in sizes) + " |",
          "| --- | --- | " + " | ".join("---:" for _ in sizes) + " |"]
    for s in sets:
        for sel in sels:
            L.append(f"| {s} | {sel} | " + " | ".join(f"{mean[(s, sel, n, ag)]:.2e}" for n in sizes) + " |")
    L.append("")
# Finding 1: the fast set needs the fewest points. The points a set needs: the smallest N
# whose NRMSE (against filtered targets, mean over the selections) is within 10 % of the
# largest N's.
avg = {(s, n, ag): sum(mean[(s, sel, n, ag)] for sel in sels) / len(sels)
       for s in sets for n in sizes for ag in ["filtered", "raw"]}
need = {s: next(n for n in sizes if avg[(s, n, "filtered")] <= 1.1 * avg[(s, sizes[-1], "filtered")]) for s in sets}
fewest = min(need.values())
holds1 = "fast" in need and need["fast"] == fewest and list(need.values()).count(fewest) == 1
# Finding 2: raw targets hide the improvement (the thesis: against raw targets the NRMSE
# "tends to rise for more provided data points", as the GP learns the noise and predicts
# smoother). From N = 100 to the most points, where the error against filtered targets falls
# by at least 5 %: it holds where the error against raw targets falls by less than half as
# much (or rises). Where the filtered error does not fall there is nothing to hide.
mid = 100 if 100 in sizes else sizes[len(sizes) // 2]
late = {(s, ag): avg[(s, sizes[-1], ag)] / avg[(s, mid, ag)] - 1 for s in sets for ag in ["filtered", "raw"]}
improves = {s: late[(s, "filtered")] <= -0.05 for s in sets}
hides = {s: improves[s] and late[(s, "raw")] > 0.5 * late[(s, "filtered")] for s in sets}
fall = {(s, ag): 1 - avg[(s, sizes[-1], ag)] / avg[(s, sizes[0], ag)] for s in sets for ag in ["filtered", "raw"]}
pct = lambda x: f"{100 * x:+.0f} %"
L += ["## The thesis's findings", "",
      "Mean over the selections.", "",
      f"| set | points needed (within 10 % of N = {sizes[-1]}, filtered) | N = {sizes[0]} to {sizes[-1]}, filtered | raw | N = {mid} to {sizes[-1]}, filtered | raw |",
      "| --- | ---: | ---: | ---: | ---: | ---: |"]
for s in sets:
    L.append(f"| {s} | {need[s]} | {pct(-fall[(s, 'filtered')])} | {pct(-fall[(s, 'raw')])} | "
             f"{pct(late[(s, 'filtered')])} | {pct(late[(s, 'raw')])} |")
judged = [s for s in sets if improves[s]]
verdict2 = ("no set improves against filtered targets beyond N = %d" % mid if not judged else
            "holds" if all(hides[s] for s in judged) else
            "holds on " + ", ".join(s for s in judged if hides[s]) if any(hides[s] for s in judged)
            else "does not hold")
L += ["",
      f"- **The fast set needs the fewest points: {'holds' if holds1 else 'does not hold'}** "
      f"({', '.join(f'{s} {need[s]}' for s in sets)} points to come within 10 % of N = {sizes[-1]}).",
      f"- **Raw targets hide the improvement: {verdict2}** (from N = {mid} to {sizes[-1]}, where "
      "the error against filtered targets falls by 5 % or more, it holds if the error against raw "
      "targets falls by less than half as much; raw against filtered: "
      + ", ".join(f"{s} {pct(late[(s, 'raw')])} against {pct(late[(s, 'filtered')])}"
                  + ("" if improves[s] else " (nothing to hide)") for s in sets) + ").",
      ""]
open(f"{out}/fig-3-3.md", "w").write("\n".join(L))
# The figure: one panel per set, log-log axes, a colour per selection, solid against
# filtered targets, dashed against raw ones.
W, H, M = 300, 240, 50
colours = {"random": "#1f77b4", "kmeans": "#d62728", "equidistant": "#2ca02c"}
vals = [v for v in mean.values() if v > 0]
lo, hi = math.log10(min(vals)) - 0.05, math.log10(max(vals)) + 0.05
x0, x1 = math.log10(sizes[0]), math.log10(sizes[-1])
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{len(sets) * (W + M) + M}" height="{H + 2 * M + 40}" font-family="DejaVu Sans, sans-serif" font-size="11">',
       '<rect width="100%" height="100%" fill="white"/>']
for i, s in enumerate(sets):
    ox, oy = M + i * (W + M), M
    X = lambda n: ox + (math.log10(n) - x0) / (x1 - x0) * W
    Y = lambda v: oy + H - (math.log10(v) - lo) / (hi - lo) * H
    svg.append(f'<rect x="{ox}" y="{oy}" width="{W}" height="{H}" fill="none" stroke="black"/>')
    svg.append(f'<text x="{ox + W / 2}" y="{oy - 8}" text-anchor="middle" font-size="13">({"abc"[i]}) {s}</text>')
    for n in sizes:
        svg.append(f'<text x="{X(n):.1f}" y="{oy + H + 14}" text-anchor="middle">{n}</text>')
    for e in range(math.floor(lo), math.ceil(hi) + 1):
        for m in (1, 2, 5):
            v = m * 10 ** e
            if lo <= math.log10(v) <= hi:
                svg.append(f'<line x1="{ox}" x2="{ox + W}" y1="{Y(v):.1f}" y2="{Y(v):.1f}" stroke="#ddd"/>')
                if i == 0:
                    svg.append(f'<text x="{ox - 4}" y="{Y(v) + 4:.1f}" text-anchor="end">{m}e{e}</text>')
    svg.append(f'<text x="{ox + W / 2}" y="{oy + H + 30}" text-anchor="middle">training points</text>')
    for sel in sels:
        for ag, dash in [("filtered", ""), ("raw", ' stroke-dasharray="5,3"')]:
            pts = " ".join(f"{X(n):.1f},{Y(mean[(s, sel, n, ag)]):.1f}" for n in sizes)
            svg.append(f'<polyline points="{pts}" fill="none" stroke="{colours[sel]}" stroke-width="1.5"{dash}/>')
svg.append(f'<text x="14" y="{M + H / 2}" transform="rotate(-90 14 {M + H / 2})" text-anchor="middle">one-step NRMSE</text>')
lx, ly = M, H + 2 * M + 20
for k, sel in enumerate(sels):
    svg.append(f'<line x1="{lx + k * 150}" x2="{lx + k * 150 + 24}" y1="{ly}" y2="{ly}" stroke="{colours[sel]}" stroke-width="2"/>')
    svg.append(f'<text x="{lx + k * 150 + 30}" y="{ly + 4}">{sel}</text>')
svg.append(f'<text x="{lx + 470}" y="{ly + 4}">solid: against filtered targets, dashed: against raw</text>')
svg.append("</svg>")
open(f"{out}/fig-3-3.svg", "w").write("\n".join(svg) + "\n")
print("\n".join(L))
PY
}

sweep_main "$@"
