#!/usr/bin/env bash
# Makes the small data sets in datasets/ (Fig. 3.2 of the thesis: slow, fast, mixed), each
# 60 s at 100 Hz on the realistic simulated arm. Same seed, same bytes.
set -euo pipefail
cd "$(dirname "$0")/.."
pam() { cargo run --release --quiet -- "$@"; }
pam record --excite slow  --duration 60 --seed 1 -o datasets/slow.parquet
pam record --excite fast  --duration 60 --seed 2 -o datasets/fast.parquet
pam record --excite mixed --duration 60 --seed 3 -o datasets/mixed.parquet
