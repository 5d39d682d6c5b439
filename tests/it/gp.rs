//! `pam fit-gp` and `pam eval-nrmse` through the binary (issue 3).

use crate::common::Dir;

/// 20 s of mixed excitation, raw.
fn raw_recording(d: &Dir, name: &str, seed: &str) {
    d.ok(&[
        "record",
        "--excite",
        "mixed",
        "--duration",
        "20",
        "--seed",
        seed,
        "-q",
        "-o",
        name,
    ]);
}

fn recording(d: &Dir, name: &str, seed: &str) {
    let raw = format!("raw-{name}");
    raw_recording(d, &raw, seed);
    d.ok(&[
        "filter",
        &raw,
        "--columns",
        "q_*",
        "--order",
        "10",
        "--cutoff",
        "4",
        "--suffix",
        "_f",
        "-q",
        "-o",
        name,
    ]);
}

fn nrmse_column(csv: &[u8], mode: &str) -> Vec<f64> {
    String::from_utf8_lossy(csv)
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(1) == Some(mode))
        .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_fitted_model_predicts_held_out_data_and_round_trips() {
    let d = Dir::new();
    recording(&d, "train.parquet", "1");
    recording(&d, "test.parquet", "2");
    d.ok(&[
        "fit-gp",
        "train.parquet",
        "--features",
        "s4",
        "-n",
        "60",
        "--target-suffix",
        "_f",
        "--seed",
        "3",
        "-o",
        "m.json",
    ]);
    let r = d.ok(&[
        "eval-nrmse",
        "test.parquet",
        "--model",
        "m.json",
        "--against",
        "filtered",
        "--free-run",
        "--format",
        "csv",
    ]);
    let one = nrmse_column(&r.stdout, "one-step");
    assert_eq!(one.len(), 4);
    // A model that predicts "no change" is the baseline every model must beat by far.
    d.ok(&[
        "fit-gp",
        "train.parquet",
        "--features",
        "q[t]",
        "-n",
        "60",
        "--target-suffix",
        "_f",
        "--seed",
        "3",
        "-o",
        "weak.json",
    ]);
    let weak = nrmse_column(
        &d.ok(&[
            "eval-nrmse",
            "test.parquet",
            "--model",
            "weak.json",
            "--against",
            "filtered",
            "--format",
            "csv",
        ])
        .stdout,
        "one-step",
    );
    let test = d.read("test.parquet");
    for j in 0..4 {
        let q = test.f64(&format!("q_{j}_f")).unwrap();
        let rms = (q.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / (q.len() - 1) as f64)
            .sqrt();
        let range =
            q.iter().cloned().fold(f64::MIN, f64::max) - q.iter().cloned().fold(f64::MAX, f64::min);
        let zero = rms / range;
        assert!(
            one[j] < 0.3 * zero,
            "joint {j}: NRMSE {} vs no-change baseline {zero}",
            one[j]
        );
        assert!(
            one[j] < weak[j],
            "joint {j}: s4 ({}) beats q[t] alone ({})",
            one[j],
            weak[j]
        );
    }
    let free = nrmse_column(&r.stdout, "free-run");
    assert_eq!(free.len(), 4);
    for j in 0..4 {
        assert!(
            free[j] > one[j],
            "joint {j}: errors accumulate in a free run ({} vs {})",
            free[j],
            one[j]
        );
    }
    // Same seed, same model bytes (modulo the output path in the provenance).
    d.ok(&[
        "fit-gp",
        "train.parquet",
        "--features",
        "s4",
        "-n",
        "60",
        "--target-suffix",
        "_f",
        "--seed",
        "3",
        "-o",
        "m2.json",
    ]);
    let strip = |n: &str| {
        std::fs::read_to_string(d.path(n))
            .unwrap()
            .replace("m2.json", "m.json")
    };
    assert_eq!(strip("m.json"), strip("m2.json"));
    // JSON and Markdown tables.
    let j = d.ok(&[
        "eval-nrmse",
        "test.parquet",
        "--model",
        "m.json",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 4);
    let md = String::from_utf8(
        d.ok(&["eval-nrmse", "test.parquet", "--model", "m.json"])
            .stdout,
    )
    .unwrap();
    assert!(md.starts_with("| joint | mode |"), "{md}");
}

fn fails(d: &Dir, args: &[&str], needle: &str) {
    let r = d.run(args);
    assert_eq!(r.code, 1, "{args:?}: {}", r.stderr);
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(r.stderr.contains(needle), "`{needle}` in {}", r.stderr);
}

#[test]
fn bad_models_and_data_are_one_line_errors() {
    let d = Dir::new();
    recording(&d, "train.parquet", "1");
    fails(
        &d,
        &[
            "fit-gp",
            "train.parquet",
            "--features",
            "q[t], temp[t]",
            "-n",
            "20",
            "-o",
            "x.json",
        ],
        "needs column `temp`",
    );
    fails(
        &d,
        &[
            "fit-gp",
            "train.parquet",
            "--features",
            "q[t+1]",
            "-o",
            "x.json",
        ],
        "--features",
    );
    d.ok(&[
        "fit-gp",
        "train.parquet",
        "--features",
        "s2",
        "-n",
        "20",
        "-o",
        "m.json",
    ]);
    // A model applied to data lacking its feature columns.
    d.ok(&["convert", "train.parquet", "-o", "t.csv"]);
    let csv = std::fs::read_to_string(d.path("t.csv")).unwrap();
    let keep: Vec<usize> = csv
        .lines()
        .next()
        .unwrap()
        .split(',')
        .enumerate()
        .filter(|(_, c)| !c.starts_with("q_0"))
        .map(|(i, _)| i)
        .collect();
    let cut: String = csv
        .lines()
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| c[i]).collect::<Vec<_>>().join(",") + "\n"
        })
        .collect();
    d.write("noq.csv", cut.as_bytes());
    fails(
        &d,
        &["eval-nrmse", "noq.csv", "--model", "m.json"],
        "noq.csv",
    );
    // Corrupt and wrong-version model files.
    d.write(
        "bad.json",
        b"{\"format\": \"pam-model\", \"version\": 1, \"joints\": [",
    );
    fails(
        &d,
        &["eval-nrmse", "train.parquet", "--model", "bad.json"],
        "bad.json: not a JSON model file",
    );
    let m = std::fs::read_to_string(d.path("m.json")).unwrap().replacen(
        "\"version\": 1",
        "\"version\": 7",
        1,
    );
    d.write("v7.json", m.as_bytes());
    fails(
        &d,
        &["eval-nrmse", "train.parquet", "--model", "v7.json"],
        "version 7 is not supported",
    );
    d.write("other.json", b"{\"hello\": 1}");
    fails(
        &d,
        &["eval-nrmse", "train.parquet", "--model", "other.json"],
        "not a pam model file",
    );
    // Fewer rows than lags.
    d.ok(&["record", "--duration", "0.02", "-o", "two.parquet"]);
    fails(
        &d,
        &[
            "fit-gp",
            "two.parquet",
            "--features",
            "s2",
            "-n",
            "1",
            "-o",
            "y.json",
        ],
        "too few",
    );
    fails(
        &d,
        &["eval-nrmse", "two.parquet", "--model", "m.json"],
        "too few",
    );
    assert!(!d.path("x.json").exists() && !d.path("y.json").exists());
}

#[test]
fn a_velocity_input_works_on_a_raw_recording() {
    // The raw recording has no `dq_*` columns: `dq[t]` is the angle's backward difference,
    // in the fit and in the evaluation, so s5 (Table 3.1) needs no `pam filter` first.
    let d = Dir::new();
    raw_recording(&d, "train.parquet", "1");
    raw_recording(&d, "test.parquet", "2");
    let one_step = |features: &str, out: &str| {
        d.ok(&[
            "fit-gp",
            "train.parquet",
            "--features",
            features,
            "-n",
            "150",
            "--seed",
            "1",
            "-q",
            "-o",
            out,
        ]);
        let r = d.ok(&[
            "eval-nrmse",
            "test.parquet",
            "--model",
            out,
            "--free-run",
            "--format",
            "csv",
        ]);
        assert_eq!(nrmse_column(&r.stdout, "free-run").len(), 4);
        nrmse_column(&r.stdout, "one-step")
    };
    let with = one_step("s5", "s5.json");
    let without = one_step("q[t], p[t]", "qp.json");
    // The change of the angle over one step is mostly velocity times the step.
    for j in 0..4 {
        assert!(
            with[j] < 0.5 * without[j],
            "joint {j}: {with:?} against {without:?}"
        );
    }
}
