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

/// A file of two episodes is filtered as two recordings: each episode's filtered angles and
/// derivatives are, bit for bit, those of its recording filtered alone (no filter or
/// difference runs from one episode into the next, 100 s later).
#[test]
fn episodes_are_filtered_each_on_its_own() {
    use pam::data::{write_table, ColumnData, Format, Table};
    let d = Dir::new();
    for seed in ["1", "2"] {
        d.ok(&[
            "record",
            "--excite",
            "fast",
            "--duration",
            "6",
            "--seed",
            seed,
            "-o",
            &format!("r{seed}.parquet"),
        ]);
        d.ok(&[
            "filter",
            &format!("r{seed}.parquet"),
            "--order",
            "4",
            "--cutoff",
            "5",
            "--suffix",
            "_f",
            "--derivatives",
            "-o",
            &format!("f{seed}.parquet"),
        ]);
    }
    let (a, b) = (d.read("r1.parquet"), d.read("r2.parquet"));
    // The second episode 100 s later (a gap is allowed where the episode changes).
    let mut both = Table::new();
    for c in &a.columns {
        let (x, mut y) = (col(&a, &c.name), col(&b, &c.name).to_vec());
        if c.name == "t" {
            y.iter_mut().for_each(|t| *t += 100.0);
        }
        both.set_f64(&c.name, [x, &y].concat());
    }
    let ep = [vec![0u32; a.nrows()], vec![1u32; b.nrows()]].concat();
    both.set("episode", ColumnData::U32(ep));
    write_table(&both, Some(&d.path("both.parquet")), Some(Format::Parquet)).unwrap();
    d.ok(&[
        "filter",
        "both.parquet",
        "--order",
        "4",
        "--cutoff",
        "5",
        "--suffix",
        "_f",
        "--derivatives",
        "-o",
        "fb.parquet",
    ]);
    let (fa, fb, f) = (
        d.read("f1.parquet"),
        d.read("f2.parquet"),
        d.read("fb.parquet"),
    );
    // The filtered values bit for bit; the derivatives divide by steps of the shifted `t`,
    // which round differently, so to 1e-9 relative.
    for c in ["q_0_f", "dq_0_f", "q_3_f", "dq_3_f", "p_5_f", "dp_5_f"] {
        let want = [col(&fa, c), col(&fb, c)].concat();
        let got = col(&f, c);
        let tol = if c.starts_with('d') { 1e-9 } else { 0.0 };
        let bad =
            (0..want.len()).find(|&i| (want[i] - got[i]).abs() > tol * want[i].abs().max(1.0));
        assert!(
            bad.is_none(),
            "{c}: row {bad:?} of the two-episode file differs from its episode filtered alone"
        );
    }
}
