//! `pam track-vrc` through the binary (issue 15).

use crate::common::{col, Dir};

/// PID tracking data of the ideal arm on a sine, filtered, and an s4 model of it.
fn model(d: &Dir) {
    d.ok(&[
        "record",
        "--preset",
        "ideal",
        "--excite",
        "pid:sine0.1",
        "--duration",
        "60",
        "--seed",
        "1",
        "-q",
        "-o",
        "pid.parquet",
    ]);
    d.ok(&[
        "filter",
        "pid.parquet",
        "--suffix",
        "_f",
        "-q",
        "-o",
        "pid-f.parquet",
    ]);
    d.ok(&[
        "fit-gp",
        "pid-f.parquet",
        "--features",
        "s4",
        "--select",
        "kmeans",
        "-n",
        "150",
        "--target-suffix",
        "_f",
        "--seed",
        "1",
        "-q",
        "-o",
        "gp.json",
    ]);
}

fn rmse_deg(t: &pam::data::Table, j: usize) -> f64 {
    let (q, r) = (col(t, &format!("q_{j}")), col(t, &format!("q_ref_{j}")));
    let s: f64 = q
        .iter()
        .zip(r)
        .map(|(a, b)| (a - b).to_degrees().powi(2))
        .sum();
    (s / q.len() as f64).sqrt()
}

#[test]
fn vrc_tracks_with_its_predictions_recorded_and_the_variance_term_matters() {
    let d = Dir::new();
    model(&d);
    let run = |extra: &[&str], out: &str| {
        let mut a = vec![
            "track-vrc",
            "--preset",
            "ideal",
            "--model",
            "gp.json",
            "--reference",
            "sine0.1",
            "--duration",
            "10",
            "--seed",
            "2",
            "-o",
            out,
        ];
        a.extend_from_slice(extra);
        d.ok(&a)
    };
    let r = run(&[], "vrc.parquet");
    assert!(r.stderr.contains("joint 3: RMSE"), "{}", r.stderr);
    let first = std::fs::read(d.path("vrc.parquet")).unwrap();
    run(&[], "vrc.parquet");
    // Not assert_eq!: a failure would print both files.
    assert!(
        first == std::fs::read(d.path("vrc.parquet")).unwrap(),
        "same seed, same bytes"
    );
    run(&["--no-variance"], "ablation.parquet");
    let vrc = d.read("vrc.parquet");
    let abl = d.read("ablation.parquet");
    assert_eq!(vrc.nrows(), 1000);
    for j in 0..4 {
        for c in ["q_ref", "q_pred", "q_pred_var", "p_des"] {
            assert!(vrc.column(&format!("{c}_{j}")).is_some(), "no {c}_{j}");
        }
        assert!(vrc.column(&format!("vrc_iterations_{j}")).is_some());
        // Predictions of every step: finite angles, non-negative variances.
        let (pred, var) = (
            col(&vrc, &format!("q_pred_{j}")),
            col(&vrc, &format!("q_pred_var_{j}")),
        );
        assert!(pred.iter().all(|v| v.is_finite()));
        assert!(var.iter().all(|v| v.is_finite() && *v >= 0.0));
    }
    // The ablation leaves the data and tracks worse in all (Eq. 3.19 against 3.17).
    let with: f64 = (0..4).map(|j| rmse_deg(&vrc, j)).sum();
    let without: f64 = (0..4).map(|j| rmse_deg(&abl, j)).sum();
    assert!(
        with < without,
        "RMSE summed over joints: {with} with the variance term, {without} without"
    );
}

#[test]
fn models_and_references_vrc_cannot_use_are_refused_without_output() {
    let d = Dir::new();
    model(&d);
    d.ok(&[
        "fit-gp",
        "pid-f.parquet",
        "--features",
        "s1",
        "-n",
        "50",
        "--joints",
        "1",
        "--seed",
        "1",
        "-q",
        "-o",
        "one-joint.json",
    ]);
    d.ok(&[
        "fit-gp",
        "pid-f.parquet",
        "--features",
        "q[t], t[t]",
        "-n",
        "50",
        "--seed",
        "1",
        "-q",
        "-o",
        "time.json",
    ]);
    d.write(
        "physics.json",
        br#"{"format": "pam-physics", "version": 1}"#,
    );
    d.write(
        "ref.csv",
        b"t,q_ref_0,q_ref_1,q_ref_2,q_ref_3\n0,0,0,0,0\n1,2.5,0,0,0\n",
    );
    d.write("bad-ref.csv", b"t,q_ref_0\n0,0\n1,0.1\n");
    let cases: [(&[&str], &str); 6] = [
        (
            &["--model", "physics.json"],
            "a physics model (pam calibrate)",
        ),
        (&["--model", "one-joint.json"], "joint models [1]"),
        (&["--model", "time.json"], "needs input `t`"),
        (
            &["--model", "gp.json", "--reference", "ref.csv"],
            "beyond the arm's range",
        ),
        (
            &["--model", "gp.json", "--reference", "bad-ref.csv"],
            "q_ref_1",
        ),
        (&["--model", "missing.json"], "missing.json"),
    ];
    for (args, msg) in cases {
        let mut a = vec![
            "track-vrc",
            "--preset",
            "ideal",
            "--duration",
            "1",
            "-o",
            "out.parquet",
        ];
        if !args.contains(&"--reference") {
            a.extend_from_slice(&["--reference", "sine0.1"]);
        }
        a.extend_from_slice(args);
        let r = d.run(&a);
        assert_eq!(r.code, 1, "{a:?}: {}", r.stderr);
        assert!(r.stderr.contains(msg), "{a:?}: {}", r.stderr);
        assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
        assert!(!d.path("out.parquet").exists(), "{a:?} left an output");
    }
}
