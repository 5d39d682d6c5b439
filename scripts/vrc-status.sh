#!/usr/bin/env bash
# Where `pam track-vrc` stands (issue 15): VRC, its ablation without the variance
# term and the PID that made the model's data, on the 0.1 Hz sine, per arm. For each arm: 120 s
# of PID tracking (seed 1), filtered, an s4 model of 300 k-means points with filtered targets,
# then 30 s of control (seed 2). Prints per joint the RMSE (deg) and the share of time within
# +-1 deg. About 2 minutes; with HORIZON=H a row of VRC looking H steps ahead (`--horizon`,
# beyond the thesis) per arm, about 100 s more per arm for H = 6.
#
# Usage: [HORIZON=H] scripts/vrc-status.sh [PAM]     (PAM: the binary, default target/release/pam)
set -euo pipefail
PAM="${1:-${CARGO_TARGET_DIR:-target}/release/pam}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"

summary() {
  # One line: per joint "RMSE (share of steps within +-1 deg)" of q against q_ref.
  python3 - "$1" <<'PY'
import csv, math, os, subprocess, sys
rows = list(csv.DictReader(subprocess.run(
    [os.environ["PAM"], "convert", sys.argv[1], "--format", "csv"],
    check=True, capture_output=True, text=True).stdout.splitlines()))
out = []
for j in range(4):
    e = [math.degrees(float(r[f"q_{j}"]) - float(r[f"q_ref_{j}"])) for r in rows]
    out.append("%.2f (%.0f %%)" % (math.sqrt(sum(v * v for v in e) / len(e)),
                                   100 * sum(abs(v) <= 1 for v in e) / len(e)))
print(" | ".join(out))
PY
}
export PAM

echo "| arm | data | controller | joint 0 | joint 1 | joint 2 | joint 3 |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
case_() {
  local name="$1" dither="$2"; shift 2
  "$PAM" record "$@" --excite pid:sine0.1 --dither "$dither" --duration 120 --seed 1 -q -o pid.parquet
  "$PAM" filter pid.parquet --suffix _f -q -o pid-f.parquet
  "$PAM" fit-gp pid-f.parquet --features s4 --select kmeans -n 300 --target-suffix _f --seed 1 -q -o gp.json
  "$PAM" track-vrc "$@" --model gp.json --reference sine0.1 --duration 30 --seed 2 -q -o vrc.parquet
  "$PAM" track-vrc "$@" --model gp.json --reference sine0.1 --duration 30 --seed 2 --no-variance -q -o abl.parquet
  "$PAM" record "$@" --excite pid:sine0.1 --dither "$dither" --duration 30 --seed 2 -q -o pid30.parquet
  echo "| $name | PID, dither $dither | VRC (Eq. 3.19) | $(summary vrc.parquet) |"
  if [ -n "${HORIZON:-}" ]; then
    "$PAM" track-vrc "$@" --model gp.json --reference sine0.1 --duration 30 --seed 2 \
      --horizon "$HORIZON" -q -o vrch.parquet
    echo "| $name | PID, dither $dither | VRC, horizon $HORIZON | $(summary vrch.parquet) |"
  fi
  echo "| $name | PID, dither $dither | without variance (Eq. 3.17) | $(summary abl.parquet) |"
  echo "| $name | PID, dither $dither | the data's PID | $(summary pid30.parquet) |"
}
case_ "ideal" 0 --preset ideal
case_ "realistic without delay" 0 --without delay
case_ "realistic without delay" 0.1 --without delay
case_ "realistic" 0 --preset realistic
