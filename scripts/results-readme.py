#!/usr/bin/env python3
"""results/README.md from the result files: each artefact's finding in the thesis, the
thesis's value beside ours, whether the finding holds, and what the run took. The notes
written by hand are results/NOTES.md. Run by `make results/README.md`; standard library only.

    python3 scripts/results-readme.py [RESULTS-DIR]
"""
import csv, glob, json, os, re, statistics, sys

res = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "results")
rows = []  # (artefact, finding, thesis, pam, holds)


def read(name):
    p = os.path.join(res, name)
    return open(p).read() if os.path.exists(p) else None


def verdict(ok):
    return {True: "holds", False: "does not hold", None: "not judged"}[ok]


def timing(*names):
    """What the runs took: the sweeps' job seconds summed (their timings), else the wall
    time the Makefile kept (results/times/NAME.s)."""
    out = []
    for n in names:
        t = os.path.join(res, n)
        if n.endswith(".timings.csv") and os.path.exists(t):
            s = sum(float(r["seconds"]) for r in csv.DictReader(open(t)))
            out.append(f"{s / 60:.1f} min of jobs")
        elif os.path.exists(t):
            out.append(f"{float(open(t).read().split()[0]) / 60:.1f} min")
    return "; ".join(out) or "-"


# Table 2.2: hand-tuned against BO-tuned tracking RMSE of the hit, per joint.
t = read("tune-bo/table-2-2.txt")
if t:
    ours = [tuple(map(float, l.split()[1:3])) for l in t.splitlines() if re.match(r"^\s+\d\s+[\d.]+\s+[\d.]+$", l)]
    thesis = [(12.08, 3.29), (11.06, 2.00), (7.22, 3.74), (3.47, 2.11)]
    rows.append(("Table 2.2 (`tune-bo/`)", "BO-tuned gains track the hit better than hand-tuned ones on every joint (RMSE, deg)",
                 ", ".join(f"{a:.2f} -> {b:.2f}" for a, b in thesis),
                 ", ".join(f"{a:.2f} -> {b:.2f}" for a, b in ours),
                 verdict(bool(ours) and all(b < a for a, b in ours)), timing("times/tune-bo.s")))

# Table 3.1: the best cells per data set, and the fast set's spread.
t = read("table-3-1-runs.csv")
if t:
    per = {}
    for r in csv.DictReader(t.splitlines()):
        per.setdefault((r["set"], r["state"], r["selection"], r["rep"]), []).append(float(r["nrmse"]))
    cell = {}
    for (s, st, sel, rep), v in per.items():
        cell.setdefault((s, st, sel), []).append(sum(v) / len(v))
    mean = {k: statistics.mean(v) for k, v in cell.items()}
    best = lambda s: min((k for k in mean if k[0] == s), key=mean.get)
    tm = timing("table-3-1-runs.timings.csv")
    b = best("slow")
    rows.append(("Table 3.1", "slow set: s2 with k-means is best", "s2, k-means", f"{b[1]}, {b[2]} ({mean[b]:.2e})",
                 verdict(b[1:] == ("s2", "kmeans")), tm))
    b = best("mixed")
    rows.append(("Table 3.1", "mixed set: s4 with k-means is best", "s4, k-means", f"{b[1]}, {b[2]} ({mean[b]:.2e})",
                 verdict(b[1:] == ("s4", "kmeans")), ""))
    fast = [v for k, v in mean.items() if k[0] == "fast" and k[1] != "s1"]
    rows.append(("Table 3.1", "fast set: at 100 points nearly independent of state (s2-s5) and selection",
                 "all cells alike", f"largest / smallest cell {max(fast) / min(fast):.2f}",
                 verdict(max(fast) / min(fast) < 1.5), ""))

# Fig. 3.3: the two findings its summary judges.
t = read("fig-3-3/fig-3-3.md")
if t:
    tm = timing("fig-3-3/runs.timings.csv")
    for name, thesis in (("The fast set needs the fewest points", "fast set fewest"),
                         ("Raw targets hide the improvement", "the error against raw targets rises with more points")):
        m = re.search(r"\*\*" + name + r": ([^*]+)\*\* \(([^\n]*)\)\.", t)
        if m:
            rows.append(("Fig. 3.3 (`fig-3-3/`)", name.lower(), thesis, m.group(2),
                         m.group(1), tm))
            tm = ""

# Fig. 3.4: VRC against the PID that made its data, per joint, on the ideal arm.
t = read("fig-3-4/table.md")
if t and "## ideal preset" in t:
    ideal = t.split("## ideal preset")[1]
    num = lambda label: [float(x) for x in re.findall(r"\| ([\d.]+) \(", next(l for l in ideal.splitlines() if l.startswith(f"| {label} |")))]
    vrc, pid = num("VRC (Eq. 3.19)"), num("the data's PID (hand-tuned)")
    better = [j for j in range(4) if vrc[j] < pid[j]]
    rows.append(("Fig. 3.4 (`fig-3-4/`)", "VRC tracks better than the PID that made its data (ideal arm, RMSE deg per joint)",
                 "within +-1 deg most of the time, below the data's PID",
                 " / ".join(f"{v:.2f} vs {p:.2f}" for v, p in zip(vrc, pid)),
                 "holds on joint" + ("s " if len(better) != 1 else " ") + ", ".join(map(str, better)) if better else "does not hold",
                 timing("fig-3-4/runs.timings.csv")))

# Table 4.2: the rates of the final policies on simulated held-out flights.
t = read("table-4-2/runs.jsonl")
if t:
    runs = [json.loads(l) for l in t.splitlines() if l.strip()]
    tm = timing("table-4-2/runs.timings.csv")
    stats = {}
    for task in ("return", "smash"):
        r = [x["simulated"] for x in runs if x["task"] == task]
        if r:
            stats[task] = (statistics.mean(x["hit_rate"] for x in r), statistics.mean(x["return_rate"] for x in r),
                           statistics.median(x["speed_median"] for x in r if x["speed_median"] is not None), len(r))
    if "return" in stats:
        h, rr, _, n = stats["return"]
        rows.append(("Table 4.2 (`table-4-2/`)", f"return task: hit >= 0.9, returned >= 0.7 (200 simulated held-out flights, {n} seeds)",
                     "0.96, 0.75", f"{h:.2f}, {rr:.2f}", verdict(h >= 0.9 and rr >= 0.7), tm))
    if "return" in stats and "smash" in stats:
        rows.append(("Fig. 4.6, Table 4.2", "smash: faster balls than return at a lower return rate",
                     "0.29 against 0.75 returned; faster",
                     f"median speed {stats['smash'][2]:.1f} against {stats['return'][2]:.1f} m/s; returned {stats['smash'][1]:.2f} against {stats['return'][1]:.2f}",
                     verdict(stats["smash"][2] > stats["return"][2] and stats["smash"][1] < stats["return"][1]), ""))

# The diagnosis (pam's own targets; the thesis has none).
for f, what in (("confusion-sim2.md", "the second simulator"), ("confusion-perturbed.md", "pam's plant, arm drawn per seed")):
    t = read(f)
    if not t:
        continue
    first = re.search(r"\| single effect flagged first \| >= 90 % \| (\d+)/(\d+)", t)
    ctrl = re.search(r"\| controls with any effect flagged \| <= 5 % \| (\d+)/(\d+)", t)
    if first and ctrl:
        a, n, c, m = (int(x) for x in first.groups() + ctrl.groups())
        tm = timing(f.replace(".md", "-runs.timings.csv"))
        if tm == "-":
            # Made before the sweeps kept timings: the minutes its header counts.
            m2 = re.search(r"; (\d+) min of (?:calibration and diagnosis|cases) summed", t)
            tm = f"{m2.group(1)} min of cases (its header)" if m2 else "-"
        rows.append((f"diagnosis (`{f}`)", f"{what}: the hidden effect named first in >= 90 % of cases, <= 5 % false alarms",
                     "-", f"{a}/{n} named, {c}/{m} controls flagged",
                     verdict(a >= 0.9 * n and c <= 0.05 * m), tm))

L = ["# Results", "",
     "Generated by `scripts/results-readme.py` from the result files (`make results/README.md`);",
     "what each shows, what changed it and why is written by hand in [NOTES.md](NOTES.md). Each",
     "artefact is made by its `make` target (README.md, \"Reproducing the thesis\"); the time is",
     "the sweep's jobs summed, or the target's wall time on the machine that made it.", "",
     "| artefact | finding | thesis | pam | | time |", "| --- | --- | --- | --- | --- | --- |"]
L += [f"| {a} | {f} | {t} | {p} | {h} | {tm} |" for a, f, t, p, h, tm in rows]
L += ["", "The simulator is not the thesis's robot: compare orderings and findings, not digits.", ""]
open(os.path.join(res, "README.md"), "w").write("\n".join(L))
print("\n".join(L))
