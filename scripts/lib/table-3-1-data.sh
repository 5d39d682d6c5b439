# Sourced by table-3-1.sh and fig-3-3.sh: the data sets of Table 3.1 (Fig. 3.2) into DIR:
# per set in SETS, 60 s at 100 Hz on the realistic arm, training seed 11 and test seed 22,
# the angles' derivatives, then their 4 Hz 10th-order zero-phase Butterworth (suffix _f):
# DIR/SET-train.parquet, DIR/SET-test.parquet.
table_3_1_data() {
  local w=$1 set role name seed filt=(--columns 'q_*' --order 10 --cutoff 4 --suffix _f)
  for set in $SETS; do
    for role in train:11 test:22; do
      name=${role%%:*}; seed=${role##*:}
      "$PAM" -q record --excite "$set" --duration 60 --seed "$seed" -o "$w/$set-$name-raw.parquet"
      "$PAM" -q filter "$w/$set-$name-raw.parquet" --columns 'q_*' --derivatives-only -o "$w/$set-$name-d.parquet"
      "$PAM" -q filter "$w/$set-$name-d.parquet" "${filt[@]}" -o "$w/$set-$name.parquet"
    done
  done
}
