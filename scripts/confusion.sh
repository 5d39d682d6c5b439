#!/usr/bin/env bash
# The diagnosis's confusion matrix (issue 12): each candidate effect hidden in a simulated
# arm at several strengths over several seeds, control recordings with nothing hidden, and
# pairs of hidden effects for the ladder. Every case records training and test data (another
# seed, the same robot), calibrates a model without the effect from the `ideal` preset's
# nominal arm (`pam calibrate --preset ideal`: it learns the arm), diagnoses it on the test
# data with every candidate refitted (`pam diagnose`), and records every flagged effect.
# For a flagged case it runs the printed `add it:` command and measures the held-out
# horizon NRMSE before and after; a pair runs `pam diagnose --ladder`.
#
#   scripts/confusion.sh                     (OUT=results/confusion-perturbed.md)
#   SIM=sim2 OUT=results/confusion-sim2.md scripts/confusion.sh
#   SIM=sim2 RATE=50 CONTROLS=6 PAIRS= OUT=results/confusion-sim2-50hz.md scripts/confusion.sh
#
# A sweep (scripts/lib/sweep.sh), one job per case: `part I/N` runs a shard, `merge` the
# matrix from every shard's part; `scripts/slurm-sweep.sh scripts/confusion.sh N` on Slurm
# (the same variables set for it). The cases' rows go to OUT without .md plus -runs.jsonl
# (the same bytes however the cases were split), their seconds to -runs.timings.csv.
#
# SIM: `perturbed` (default: pam's plant with its arm drawn anew per seed, `--perturb-arm
# 0.3 --arm-seed s`, the same robot for training and test), `pam` (pam's nominal arm) or
# `sim2` (`pam-sim2`, the second simulator written apart from pam's plant: other equations
# for the arm and every effect, its arm drawn per seed within +-30 %; train --seed s, test
# --seed s+100 --arm-seed s; pam's `drag` is its `viscous_extra`, `encoder_delay` its
# `sensor_delay`). RATE (sim2 only,
# default 100 Hz), STRENGTHS (default "1 2", times the simulator's default; an entry of
# EFFECTS may carry its own as `effect=k1,k2`), SEEDS ("1 2
# 3"), CONTROLS (30 control recordings, seeds 1..N), PAIRS ("delay+hysteresis
# friction+thermal", strength 1, seeds 1..2; empty for none), TRAIN/TEST seconds (60/30),
# EFFECTS (all eight candidates on pam's plant; on sim2 all but two_link, whose arm is always a
# two-link arm, and viscous, whose linear damping is always on; drag and slack at 5 and 8,
# since at 1 and 2 the calibrated base absorbs them: its held-out error is no higher than
# on the control of the same seed), BASE (effects the base
# model is calibrated with besides `ideal`'s: `two_link,air` on sim2, whose shoulder and
# elbow are coupled as on any serial arm and whose valves and muscles move compressible air;
# none on pam's plant, whose joints are independent unless two_link is hidden and whose
# pressure loop is linear), JOBS (cases at once within a shard, default 2), WORK (a
# directory that keeps every case's files; cases with a result there are not rerun). Needs
# python3 (for the JSON).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
. "$root/scripts/lib/sweep.sh"
out="$(realpath -m "${OUT:-$root/results/confusion-perturbed.md}")"
mkdir -p "$(dirname "$out")"
sim="${SIM:-perturbed}"
rate="${RATE:-100}"
strengths="${STRENGTHS:-1 2}"
seeds="${SEEDS:-1 2 3}"
controls="${CONTROLS:-30}"
pairs="${PAIRS-delay+hysteresis friction+thermal}"
train_s="${TRAIN:-60}"
test_s="${TEST:-30}"
if [ "$sim" = sim2 ]; then
  effects="${EFFECTS:-delay hysteresis friction drag=5,8 slack=5,8 thermal}"
  base="${BASE-two_link,air}"
else
  effects="${EFFECTS:-delay hysteresis friction viscous drag slack thermal two_link}"
  base="${BASE-}"
fi
export JOBS="${JOBS:-2}"
# ALPHA: the diagnosis's --alpha (default pam's: 0.05 for the refit check; the matrices made
# before 2026-12-21's last change used 0.01).
alpha_arg=""
[ -n "${ALPHA:-}" ] && alpha_arg="--alpha $ALPHA"
sim2="${SIM2:-$(dirname "${PAM:-${CARGO_TARGET_DIR:-$root/target}/release/pam}")/pam-sim2}" # SIM2=path: another binary
sweep_name="confusion $(basename "$out" .md)"
sweep_header=""
sweep_runs="${out%.md}-runs.jsonl"
sweep_parts="$root/results/parts/$(basename "$out" .md)"

sweep_prepare() {
  if [ "$sim" = sim2 ] && [ ! -x "$sim2" ]; then
    cargo build --release --quiet --manifest-path "$root/Cargo.toml" --bin pam-sim2
  fi
}

# One case: KIND EFFECTS STRENGTH SEED -> its JSON line (kept in $SWEEP_WORK/KIND-EFFECTS-
# STRENGTH-SEED.row: with WORK, a case with its row there prints it and is not rerun).
sweep_job() {
  local kind=$1 e=$2 k=$3 s=$4
  local t="$SWEEP_WORK/$kind-$e-$k-$s" with="quantization,pressure_noise" model=(--preset ideal)
  [ -s "$t.row" ] && { cat "$t.row"; return 0; }
  [ -n "$base" ] && model+=(--with "$base")
  local hidden=() list
  IFS=+ read -ra list <<< "$e"
  for x in "${list[@]}"; do
    [ "$x" = none ] && continue
    if [ "$sim" = sim2 ]; then
      case "$x" in
        drag) hidden+=(--hidden "viscous_extra=$k") ;;
        encoder_delay) hidden+=(--hidden "sensor_delay=$k") ;;
        *) hidden+=(--hidden "$x=$k") ;;
      esac
    else
      # `ideal` has viscous damping: the hidden one is a model without it.
      with="$with,$x=$k"
      [ "$x" = viscous ] && model+=(--without viscous)
    fi
  done
  if [ "$sim" = sim2 ]; then
    "$sim2" --seed "$s" --duration "$train_s" --rate "$rate" "${hidden[@]}" -o "$t-train.csv"
    "$sim2" --seed $((s + 100)) --arm-seed "$s" --duration "$test_s" --rate "$rate" "${hidden[@]}" -o "$t-test.csv"
    "$PAM" -q convert "$t-train.csv" -o "$t-train.parquet"
    "$PAM" -q convert "$t-test.csv" -o "$t-test.parquet"
  else
    local arm=()
    [ "$sim" = perturbed ] && arm=(--perturb-arm 0.3 --arm-seed "$s")
    "$PAM" -q record --preset ideal --with "$with" "${arm[@]}" --excite random --duration "$train_s" --seed "$s" -o "$t-train.parquet"
    "$PAM" -q record --preset ideal --with "$with" "${arm[@]}" --excite random --duration "$test_s" --seed $((s + 100)) -o "$t-test.parquet"
  fi
  "$PAM" -q calibrate "$t-train.parquet" "${model[@]}" -o "$t-model.json"
  if [ "$kind" = pair ]; then
    # shellcheck disable=SC2086 # empty or two words
    "$PAM" -q diagnose "$t-test.parquet" --model "$t-model.json" --ladder $alpha_arg --format json > "$t-diag.json"
  else
    # shellcheck disable=SC2086
    "$PAM" -q diagnose "$t-test.parquet" --model "$t-model.json" $alpha_arg --format json > "$t-diag.json"
  fi
  # The printed command of the first flagged effect, run, and the new model diagnosed.
  local cmd
  cmd="$(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); f=[x for x in d["effects"] if x["significant"]]; print(f[0]["command"] if f and f[0].get("command") else "")' "$t-diag.json")"
  if [ -n "$cmd" ] && [ "$kind" = single ]; then
    # shellcheck disable=SC2086 # the printed command is plain words
    "$PAM" -q ${cmd#pam } 2> /dev/null || true
    local added="${cmd##* -o }"
    [ -f "$added" ] && "$PAM" -q diagnose "$t-test.parquet" --model "$added" --no-refit --format json > "$t-after.json" || true
  fi
  python3 - "$t" "$kind" "$e" "$k" "$s" > "$t.row.tmp" <<'PY'
import json, os, sys
t, kind, e, k, s = sys.argv[1:]
d = json.load(open(t + "-diag.json"))
mean = lambda v: sum(v) / len(v)
r = d.get("refit") or {"candidates": []}
# Flagged: the effect the report names (its `significant`), then any other candidate
# significant alone ("also alone", which the ladder would test after the first).
named = [x["name"] for x in d["effects"] if x["significant"]]
flagged = named + [x["effect"] for x in r["candidates"] if x["significant"] and x["effect"] not in named]
row = dict(kind=kind, effect=e, strength=float(k), seed=int(s), flagged=flagged,
           first=flagged[0] if flagged else "none",
           alpha=r.get("alpha"),
           before=mean(d["nrmse_horizon"]), misfit=d.get("base_misfit"),
           p_raw={x["effect"]: x["test"]["p"] for x in r["candidates"]},
           p_rel={x["effect"]: x["test_relevant"]["p"] for x in r["candidates"]},
           p_holm={x["effect"]: x["p_holm"] for x in r["candidates"]},
           gain={x["effect"]: x["gain"] for x in r["candidates"]})
# The next significant candidate, when the data do not tell it from the named one.
ru = r.get("runner_up")
row["tied_with"] = ru["effect"] if ru and not ru["told_apart"] else None
if os.path.exists(t + "-after.json"):
    row["after"] = mean(json.load(open(t + "-after.json"))["nrmse_horizon"])
if kind == "pair":
    row["added"] = [st["added"] for st in d["ladder"] if st.get("added")]
    # The whole path: "+e" for an addition, "-e" for a removal (an effect added before
    # that no longer passes once later ones are in).
    row["path"] = [f"+{st['added']}" if st.get("added") else f"-{st['removed']}"
                   for st in d["ladder"] if st.get("added") or st.get("removed")]
    row["final"] = sorted(set(row["added"]) - {st["removed"] for st in d["ladder"] if st.get("removed")})
    row["ladder"] = [st["mean_nrmse"] for st in d["ladder"]]
print(json.dumps(row))
PY
  mv "$t.row.tmp" "$t.row"
  cat "$t.row"
}

sweep_list() {
  # The settings the cases depend on beyond their lines: parts of other settings do not merge.
  echo "# SIM=$sim RATE=$rate TRAIN=$train_s TEST=$test_s BASE=$base ALPHA=${ALPHA:-}"
  for s in $(seq 1 "$controls"); do echo "control none 0 $s"; done
  for item in $effects; do
    e="${item%%=*}" ks="$strengths"
    [ "$e" != "$item" ] && ks="${item#*=}" && ks="${ks//,/ }"
    for k in $ks; do
      for s in $seeds; do echo "single $e $k $s"; done
    done
  done
  for p in $pairs; do
    for s in 1 2; do echo "pair $p 1 $s"; done
  done
}

sweep_summarise() {
python3 - "$out" "$sweep_runs" "$sim" "$rate" "$strengths" "$seeds" "$controls" "$train_s" "$test_s" "$sweep_timings" "$base" "$effects" <<'PY'
import csv, json, math, os, sys, collections
out, rows_f, sim, rate, strengths, seeds, controls, train_s, test_s, timings, base, effects = sys.argv[1:]
rows = [json.loads(l) for l in open(rows_f)]
# Each case's seconds (recording, calibration, diagnosis and the printed command), from the
# merge's timings: the n-th job is the n-th row.
secs = [float(r["seconds"]) for r in csv.DictReader(open(timings))]
for r, t in zip(rows, secs):
    r["seconds"] = t
labels = ["delay", "hysteresis", "friction", "viscous", "drag", "slack", "thermal", "two_link"]
# Any other effect hidden or flagged (e.g. EFFECTS=encoder_delay) gets a column too.
labels += sorted({e for r in rows for e in r["effect"].split("+") + r["flagged"]}
                 - set(labels) - {"none"}) + ["none"]
what = {
    "perturbed": "pam's plant with its arm drawn anew per seed (every parameter a lab cannot "
                 "read off a datasheet within +-30 %, `--perturb-arm 0.3 --arm-seed s`, the same "
                 "robot for training and test)",
    "pam": "pam's plant with its nominal arm",
    "sim2": f"`pam-sim2` at {rate} Hz, the second simulator written apart from pam's plant "
            "(other equations for the arm and every effect, its arm drawn per seed within "
            "+-30 %, encoder quantisation and pressure noise on)",
}[sim]
env = f"SIM={sim}" + (f" RATE={rate}" if sim == "sim2" and rate != "100" else "")
default_base = "two_link,air" if sim == "sim2" else ""
if base != default_base:
    env += " BASE=" + (base or '""')

title = {"perturbed": "pam's plant with its arm drawn anew per seed", "pam": "pam's plant",
         "sim2": f"the second simulator (`pam-sim2`, {rate} Hz)"}[sim]
L = [f"# Confusion matrix of `pam diagnose` on {title}",
     "",
     f"Made by `{env} scripts/confusion.sh` (effects `{' '.join(effects.split())}` at strengths "
     f"`{strengths}` unless named with their own, seeds `{seeds}`, "
     f"{controls} controls; {int(sum(r['seconds'] for r in rows)) // 60} min of "
     "cases summed, run "
     f"{os.environ.get('JOBS', '2')} at a time on this machine). Data: {what}. Each case records "
     f"{train_s} s of training and {test_s} s of test data (seed s + 100), calibrates a model "
     "without the hidden effect from the `ideal` preset's nominal arm (`pam calibrate "
     f"--preset ideal{' --with ' + base if base else ''}`, which learns the arm"
     + ("; for viscous: `--without viscous`" if sim != "sim2" else "") + ") and runs "
     "`pam diagnose` on the test data: every candidate refitted on the training recording "
     "(70 % fit, 30 % validation), Diebold-Mariano with a HAC variance, Holm-corrected at "
     f"alpha {' and '.join(sorted({str(r['alpha']) for r in rows if r.get('alpha') is not None}) or ['0.01'])}.",
     ""]
single = [r for r in rows if r["kind"] == "single"]
ctrl = [r for r in rows if r["kind"] == "control"]
pairs = [r for r in rows if r["kind"] == "pair"]
def binom_ci(k, n):
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    h = 1.96 * math.sqrt(max(p * (1 - p), 1e-12) / n)
    return (max(0.0, p - h), min(1.0, p + h))
# Acceptance figures.
hits = [r for r in single if r["first"] == r["effect"]]
tied = [r for r in single if r["first"] == r["effect"] or r.get("tied_with") == r["effect"]]
gains = [r for r in hits if "after" in r]
good = [r for r in gains if r["after"] <= 0.8 * r["before"]]
fa = [r for r in ctrl if r["flagged"]]
praw = [p for r in ctrl for p in r["p_raw"].values()]
below = sum(1 for p in praw if p < 0.05)
lo, hi = binom_ci(below, len(praw))
# The decision's test ("lowers the error by more than 5 %") before Holm's correction.
prel = [p for r in ctrl for p in r.get("p_rel", {}).values()]
rbelow = sum(1 for p in prel if p < 0.05)
rlo, rhi = binom_ci(rbelow, len(prel))
# What the hidden effect leaves for a diagnosis to find: how much worse the calibrated base
# predicts the test data than it predicts the control of the same seed (the same robot and
# excitation with nothing hidden). An effect the base absorbs leaves nothing to name.
control_of = {r["seed"]: r["before"] for r in ctrl}
for r in single:
    c = control_of.get(r["seed"])
    r["excess"] = r["before"] / c - 1 if c else None
visible = [r for r in single if r["excess"] is not None and r["excess"] >= 0.1]
vhits = [r for r in visible if r["first"] == r["effect"]]
L += ["## Acceptance", "",
      "| check | target | measured |", "| --- | --- | --- |",
      f"| single effect flagged first | >= 90 % | {len(hits)}/{len(single)} ({100 * len(hits) / max(1, len(single)):.0f} %) |",
      f"| ... or flagged beside the first and not told apart from it (the first against it: p > alpha) | - | {len(tied)}/{len(single)} ({100 * len(tied) / max(1, len(single)):.0f} %) |",
      f"| flagged first, where it raises the base's held-out error by >= 10 % over its seed's control | - | {len(vhits)}/{len(visible)} ({100 * len(vhits) / max(1, len(visible)):.0f} %) |",
      f"| printed command lowers the held-out {''}horizon NRMSE by >= 20 % | every hit | {len(good)}/{len(hits)} |",
      f"| controls with any effect flagged | <= 5 % | {len(fa)}/{len(ctrl)} ({100 * len(fa) / max(1, len(ctrl)):.0f} %) |",
      f"| raw p < 0.05 under the null (controls x candidates) | 5 % | {below}/{len(praw)} ({100 * below / max(1, len(praw)):.1f} %, 95 % interval {100 * lo:.1f}-{100 * hi:.1f} %) |",
      f"| ... of the decision's test (gain > 5 %), before Holm | <= 5 % | {rbelow}/{len(prel)} ({100 * rbelow / max(1, len(prel)):.1f} %, 95 % interval {100 * rlo:.1f}-{100 * rhi:.1f} %) |"]
if pairs:
    both = [r for r in pairs if set(r["added"][:2]) == set(r["effect"].split("+"))]
    L.append(f"| two hidden effects: the ladder adds both first | every pair | {len(both)}/{len(pairs)} |")
    exact = [r for r in pairs if sorted(r.get("final", r["added"])) == sorted(r["effect"].split("+"))]
    L.append(f"| ... and its final model has the two and nothing else | - | {len(exact)}/{len(pairs)} |")
L += ["", "## First flagged effect", "",
      "| hidden | strength | " + " | ".join(labels) + " | correct | any flagged (also) |",
      "| --- | --- | " + " | ".join("---" for _ in labels) + " | --- | --- |"]
groups = collections.defaultdict(list)
for r in ctrl + single:
    groups[(r["effect"], r["strength"])].append(r)
order = ["none"] + labels[:-1]
for e in order:
    for k in sorted(s for (ee, s) in groups if ee == e):
        g = groups[(e, k)]
        c = collections.Counter(r["first"] for r in g)
        also = collections.Counter(x for r in g for x in r["flagged"][1:])
        L.append(f"| {e} | {k if e != 'none' else '-'} | "
                 + " | ".join(str(c[l]) if c[l] else "." for l in labels)
                 + f" | {c[e]}/{len(g)} | {', '.join(f'{x} {n}' for x, n in also.items()) or '-'} |")
L += ["", f"Base misfit reported in {sum(1 for r in rows if r.get('misfit'))} of {len(rows)} cases.", ""]
if pairs:
    L += ["## Pairs (the ladder)", "", "```"]
    for r in pairs:
        L.append(f"{r['effect']:18} seed {r['seed']}: {' -> '.join(r.get('path', r['added'])) or 'nothing added'}; "
                 f"held-out NRMSE {' -> '.join(f'{x:.2e}' for x in r['ladder'])}")
    L += ["```", ""]
L += ["## Every case", "",
      "Hidden effect, strength, seed, every flagged effect (by gain), the hidden effect's "
      "validation gain and Holm p (for a control: the candidate with the smallest raw p), "
      "the held-out horizon NRMSE before and after the printed command, how much higher the "
      "error before is than on the control of the same seed (`+x %`: what the effect leaves "
      "after the base is calibrated), and the case's seconds (recording, calibration, diagnosis).",
      "", "```"]
for r in sorted(single + ctrl, key=lambda r: (order.index(r["effect"]), r["strength"], r["seed"])):
    name = r["effect"] if r["effect"] != "none" else (min(r["p_raw"], key=r["p_raw"].get) if r["p_raw"] else "-")
    after = f"{r['after']:.2e}" if "after" in r else "-"
    L.append(f"{r['effect']:10} {r['strength']:4} {r['seed']:3} -> {','.join(r['flagged']) or 'none':22} "
             f"{name:10} gain {r['gain'].get(name, float('nan')):7.3f} p {r['p_holm'].get(name, float('nan')):8.1e} "
             f"NRMSE {r['before']:.2e} -> {after:8} "
             + (f"{100 * r['excess']:+5.0f} %" if r.get("excess") is not None else "      -")
             + f"  {r['seconds']:5.0f} s")
L.append("```")
open(out, "w").write("\n".join(L) + "\n")
print("\n".join(L[:30]))
PY
  echo "wrote $out"
}

sweep_main "$@"
