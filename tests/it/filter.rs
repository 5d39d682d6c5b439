//! `pam filter`: zero-phase low-pass and derivatives on recorded data.

use crate::common::{col, Dir};

#[test]
fn filter_smooths_without_lag_and_adds_derivatives() {
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "slow",
        "--duration",
        "20",
        "--seed",
        "3",
        "-o",
        "raw.parquet",
    ]);
    d.ok(&[
        "filter",
        "raw.parquet",
        "--order",
        "4",
        "--cutoff",
        "3",
        "--suffix",
        "_f",
        "--derivatives",
        "-o",
        "f.parquet",
    ]);
    let raw = d.read("raw.parquet");
    let f = d.read("f.parquet");
    f.validate_contract().unwrap();
    // Raw columns untouched, filtered and derivative columns added.
    assert_eq!(col(&f, "q_0"), col(&raw, "q_0"));
    let (q, qf, dq) = (col(&raw, "q_1"), col(&f, "q_1_f"), col(&f, "dq_1_f"));
    // Smoother: the second differences (noise, quantisation steps) shrink a lot.
    let rough = |x: &[f64]| {
        (1..x.len() - 1)
            .map(|i| (x[i + 1] - 2.0 * x[i] + x[i - 1]).abs())
            .sum::<f64>()
    };
    assert!(rough(qf) < 0.2 * rough(q), "{} vs {}", rough(qf), rough(q));
    // Zero phase: the filtered signal is not shifted against the raw one.
    let err = |s: i64| {
        (100..q.len() - 100)
            .map(|i| (q[i] - qf[(i as i64 + s) as usize]).powi(2))
            .sum::<f64>()
    };
    assert!(err(0) < err(2) && err(0) < err(-2), "no lag");
    // Derivative matches the slope of the filtered angle.
    let t = col(&f, "t");
    let i = 1000;
    let slope = (qf[i + 1] - qf[i - 1]) / (t[i + 1] - t[i - 1]);
    assert!((dq[i] - slope).abs() < 1e-12);
    assert!(f.meta["history"].contains("record") && f.meta["command"].contains("filter"));
}

#[test]
fn filter_replaces_in_place_by_default_and_pipes() {
    let d = Dir::new();
    let rec = d.ok(&[
        "record",
        "--excite",
        "fast",
        "--duration",
        "5",
        "--format",
        "csv",
    ]);
    let r = d.run_stdin(
        &["filter", "--columns", "p_*", "--format", "csv"],
        &rec.stdout,
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    d.write("raw.csv", &rec.stdout);
    d.write("f.csv", &r.stdout);
    let (raw, f) = (d.read("raw.csv"), d.read("f.csv"));
    assert_eq!(raw.names(), f.names(), "same columns, same order");
    assert_ne!(col(&raw, "p_0"), col(&f, "p_0"));
    assert_eq!(
        col(&raw, "q_0"),
        col(&f, "q_0"),
        "unfiltered columns pass through"
    );
}
