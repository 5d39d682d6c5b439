#!/usr/bin/env bash
# The diagnosis's confusion matrix on the simulated arm (issue 4): each candidate effect
# hidden in the plant at several strengths, over several seeds, and a control with nothing
# hidden. Every case records 40 s of training and 30 s of test data (`random` excitation,
# plant `ideal` with encoder quantisation and pressure noise plus the hidden effect),
# calibrates a model without the effect (`--preset ideal`), diagnoses it on the test data and
# takes the first *flagged* effect as the answer ("none" if nothing is flagged).
#
#   scripts/confusion.sh [OUT.md] [STRENGTHS] [SEEDS]
#   SIM=sim2 scripts/confusion.sh results/confusion-sim2.md "1 2"
#   SIM=perturbed scripts/confusion.sh results/confusion-perturbed.md "1 2"
#
# Defaults: results/confusion.md, strengths "0.5 1 2 4", seeds "1 2 3" (the control runs on
# twice as many seeds). Takes about 2-8 minutes on 2 cores. Needs python3 (for the JSON).
#
# SIM=sim2 records from `pam-sim2` instead, the second simulator written apart from pam's
# plant (other equations for the arm and for every effect, its arm drawn per seed within
# +-30 %): train with --seed s, test with --seed s+100 --arm-seed s (the same robot, other
# excitation and noise); pam's `viscous` is sim2's `viscous_extra`. SIM=perturbed records
# from pam's plant with its arm drawn anew per seed (`--perturb-arm 0.3 --arm-seed s`, the
# same arm for training and test), while the model starts from the nominal arm.
#
# METHOD=refit judges by `pam diagnose --refit` (each candidate refitted on the training
# recording, Diebold-Mariano + Holm) instead of the signatures; CAL="..." adds flags to the
# calibration (e.g. CAL="--staged --free arm.inertia,..." to learn the arm).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="$(realpath -m "${1:-$root/results/confusion.md}")"
strengths="${2:-0.5 1 2 4}"
seeds="${3:-1 2 3}"
effects="delay hysteresis friction viscous slack thermal"
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
pam="${PAM:-${CARGO_TARGET_DIR:-$root/target}/release/pam}" # PAM=path: another binary
sim="${SIM:-pam}"
method="${METHOD:-signature}"
cal="${CAL:-}"
sim2="${CARGO_TARGET_DIR:-$root/target}/release/pam-sim2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# One case: EFFECT STRENGTH SEED -> a line "effect strength seed answer nrmse score..." in
# $work/EFFECT-STRENGTH-SEED.txt.
case_run() {
  local e=$1 k=$2 s=$3 pam=$4 work=$5 sim=$6 sim2=$7 method=$8 cal=$9
  local t="$work/$e-$k-$s" with="quantization,pressure_noise" model=(--preset ideal)
  if [ "$sim" = sim2 ]; then
    local hidden=()
    case $e in
      none) ;;
      viscous) hidden=(--hidden "viscous_extra=$k"); model+=(--without viscous) ;;
      *) hidden=(--hidden "$e=$k") ;;
    esac
    "$sim2" --seed "$s" --duration 40 "${hidden[@]}" -o "$t-train.csv"
    "$sim2" --seed $((s + 100)) --arm-seed "$s" --duration 30 "${hidden[@]}" -o "$t-test.csv"
    "$pam" -q convert "$t-train.csv" -o "$t-train.parquet"
    "$pam" -q convert "$t-test.csv" -o "$t-test.parquet"
  else
    case $e in
      none) ;;
      viscous) with="$with,viscous=$k"; model+=(--without viscous) ;; # `ideal` has viscous
      *) with="$with,$e=$k" ;;
    esac
    local arm=()
    [ "$sim" = perturbed ] && arm=(--perturb-arm 0.3 --arm-seed "$s")
    "$pam" -q record --preset ideal --with "$with" "${arm[@]}" --excite random --duration 40 --seed "$s" -o "$t-train.parquet"
    "$pam" -q record --preset ideal --with "$with" "${arm[@]}" --excite random --duration 30 --seed $((s + 100)) -o "$t-test.parquet"
  fi
  # A model without viscous damping cannot free it.
  [ "$e" = viscous ] && { cal="${cal//viscous.damping,/}"; cal="${cal//,viscous.damping/}"; }
  # shellcheck disable=SC2086 # CAL is a list of flags
  "$pam" -q calibrate "$t-train.parquet" "${model[@]}" $cal -o "$t-model.json"
  local refit=()
  [ "$method" = refit ] && refit=(--refit --train "$t-train.parquet")
  "$pam" -q diagnose "$t-test.parquet" --model "$t-model.json" "${refit[@]}" --format json > "$t-diag.json"
  python3 - "$t-diag.json" "$e" "$k" "$s" "$method" > "$t.txt" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
if sys.argv[5] == "refit":
    # The refit check decides: its first significant candidate (sorted by gain), and the
    # hidden effect's gain and test NRMSE ratio as its score and size.
    cands = d["refit"]["candidates"]
    flagged = [c for c in cands if c["significant"]]
    ans = flagged[0]["effect"] if flagged else "none"
    name = sys.argv[2] if sys.argv[2] != "none" else (cands[0]["effect"] if cands else "none")
    hit = [c for c in cands if c["effect"] == name]
    score = hit[0]["gain"] if hit else float("nan")
    base = sum(d["refit"]["base_test_nrmse"]) / 4
    size = (sum(hit[0]["test_nrmse"]) / 4 / base) if hit else float("nan")
    print(sys.argv[2], sys.argv[3], sys.argv[4], ans, f"{score:.3f}", f"{size:.2f}", name)
    sys.exit(0)
flagged = [x for x in d["effects"] if x["significant"]]
ans = flagged[0]["name"] if flagged else "none"
# For a control, the strongest candidate's numbers (what a false alarm would have been).
name = sys.argv[2] if sys.argv[2] != "none" else max(
    (x for x in d["effects"] if x["name"] not in ("quantization", "missing-state")),
    key=lambda x: x["score"])["name"]
hidden = [x for x in d["effects"] if x["name"] == name]
score = hidden[0]["score"] if hidden else float("nan")
size = hidden[0]["estimate"].get("scale", float("nan")) if hidden else float("nan")
print(sys.argv[2], sys.argv[3], sys.argv[4], ans, f"{score:.3f}", f"{size:.2f}", name)
PY
}
export -f case_run

{
  for s in $seeds; do
    echo "none 0 $s"
    echo "none 0 $((s + 10))"
  done
  for e in $effects; do
    for k in $strengths; do
      for s in $seeds; do echo "$e $k $s"; done
    done
  done
} | xargs -P 2 -L 1 bash -c 'case_run "$0" "$1" "$2" "'"$pam"'" "'"$work"'" "'"$sim"'" "'"$sim2"'" "'"$method"'" "'"$cal"'"'

cat "$work"/*.txt > "$work/all.rows"
python3 - "$out" "$strengths" "$seeds" "$work/all.rows" "$sim" "$method" "$cal" <<'PY'
import sys, collections
out, strengths, seeds, sim = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[5]
method, cal = sys.argv[6], sys.argv[7]
rows = [l.split() for l in open(sys.argv[4]) if l.strip()]
labels = ["delay", "hysteresis", "friction", "viscous", "slack", "thermal", "missing-state", "none"]
order = ["none"] + labels[:6]
cases = collections.defaultdict(list)
for e, k, s, ans, score, size, name in rows:
    cases[(e, k)].append((int(s), ans, score, size))
def strength_key(k):
    return float(k)
if sim == "perturbed":
    intro = [
        "# Confusion matrix of `pam diagnose` on pam's arm with its arm parameters drawn anew",
        "",
        f"Made by `SIM=perturbed scripts/confusion.sh` (strengths `{strengths}`, seeds `{seeds}`;",
        "the control on twice as many seeds). As `confusion.md`, but each seed is another robot:",
        "every arm parameter a lab cannot read off a datasheet drawn within +-30 %",
        "(`--perturb-arm 0.3 --arm-seed s`, the same robot for training and test), while the model",
        "is calibrated from the `ideal` preset's nominal arm (`--preset ideal`; for viscous:",
        "`--without viscous`).",
        "",
    ]
elif sim == "sim2":
    intro = [
        "# Confusion matrix of `pam diagnose` on the second simulator (`pam-sim2`)",
        "",
        f"Made by `SIM=sim2 scripts/confusion.sh` (strengths `{strengths}`, seeds `{seeds}`; the",
        "control on twice as many seeds). `pam-sim2` is written apart from pam's plant: other",
        "equations for the arm and for every effect, its arm drawn per seed within +-30 % of the",
        "nominal one, encoder quantisation and pressure noise on. Each row is one hidden effect",
        "at one strength (times sim2's own default); each column counts the cases whose first",
        "*flagged* effect was that one (`none`: nothing flagged). Train 40 s (seed s), test 30 s",
        "(seed s + 100, the same arm), sim2's own excitation; the model is calibrated with",
        "`--preset ideal` (for viscous, sim2's `viscous_extra`: `--without viscous`).",
        "",
    ]
else:
    intro = [
        "# Confusion matrix of `pam diagnose` on the simulated arm",
        "",
        f"Made by `scripts/confusion.sh` (strengths `{strengths}`, seeds `{seeds}`; the control on",
        "twice as many seeds). Each row is one hidden effect at one strength (times the plant's",
        "default); each column counts the cases whose first *flagged* effect was that one",
        "(`none`: nothing flagged). Train 40 s (seed s), test 30 s (seed s + 100), `random`",
        "excitation, plant `ideal` + quantization + pressure_noise + the hidden effect; the model",
        "is calibrated with `--preset ideal` (for viscous: `--without viscous`).",
        "",
    ]
if method == "refit" or cal:
    intro[-1:] = [
        f"Decided by: {'the refit check (`pam diagnose --refit`: each candidate refitted on the training recording, Diebold-Mariano + Holm; score = validation gain, size = held-out NRMSE ratio after/before)' if method == 'refit' else 'the signatures'}"
        + (f"; calibration flags `{cal}`" if cal else "") + ".",
        "",
    ]
lines = intro + [
    "| hidden | strength | " + " | ".join(labels) + " | correct |",
    "| --- | --- | " + " | ".join("---" for _ in labels) + " | --- |",
]
total = correct_total = 0
for e in order:
    for k in sorted({k for (ee, k) in cases if ee == e}, key=strength_key):
        got = cases[(e, k)]
        c = collections.Counter(a for _, a, _, _ in got)
        ok = c[e]
        total += len(got)
        correct_total += ok
        lines.append(
            f"| {e} | {k if e != 'none' else '-'} | "
            + " | ".join(str(c[l]) if c[l] else "." for l in labels)
            + f" | {ok}/{len(got)} |"
        )
if method == "refit":
    caption = ["Per case: hidden effect, strength, seed, first flagged, the hidden effect's",
               "validation gain of its refit (the fall of the validation error) and the ratio of",
               "its held-out test NRMSE to the base's; for a control, those of the candidate with",
               "the largest gain."]
else:
    caption = ["Per case: hidden effect, strength, seed, first flagged, the hidden effect's score",
               "(held-out explained fraction) and estimated size (times the default strength); for a",
               "control, those of the strongest candidate."]
lines += ["", f"Correct in {correct_total} of {total} cases.", ""] + caption + ["", "```"]
for e, k, s, ans, score, size, name in sorted(rows, key=lambda r: (order.index(r[0]), float(r[1]), int(r[2]))):
    lines.append(f"{e:11} {k:4} {s:3} -> {ans:14} {name:11} score {score:>7} size {size:>6}")
lines.append("```")
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines[len(intro):len(intro) + 2 + sum(1 for _ in cases)]))
PY
echo "wrote $out"
