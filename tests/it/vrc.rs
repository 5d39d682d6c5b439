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
    let args = |extra: &[&'static str], out: &'static str| {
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
        a
    };
    let run = |extra: &[&'static str], out: &'static str| d.ok(&args(extra, out));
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

    // A horizon (beyond the thesis) is a different controller on the same arm and model;
    // outside 1..=50 it is refused before anything runs.
    run(&["--horizon", "3"], "h3.parquet");
    let h3 = d.read("h3.parquet");
    assert_eq!(h3.nrows(), 1000);
    assert!(
        col(&h3, "p_des_0") != col(&vrc, "p_des_0"),
        "--horizon 3 chose the one-step commands"
    );
    let r = d.run(&args(&["--horizon", "0"], "h0.parquet"));
    assert!(
        r.code != 0 && r.stderr.contains("--horizon"),
        "{}",
        r.stderr
    );
    assert!(!d.path("h0.parquet").exists());

    // Fig. 3.4: the run beside the ablation, with the table of what the summary printed.
    run(
        &[
            "--plot",
            "fig.svg",
            "--compare",
            "no variance=ablation.parquet",
        ],
        "vrc2.parquet",
    );
    // The same run (the provenance differs: it records the command line).
    let vrc2 = d.read("vrc2.parquet");
    assert!(
        vrc2.columns == vrc.columns,
        "a plot changes the run's columns"
    );
    let svg = std::fs::read_to_string(d.path("fig.svg")).unwrap();
    for label in [
        "reference",
        "VRC",
        "no variance",
        "+-1 deg",
        "joint 3: error",
    ] {
        assert!(svg.contains(label), "the plot lacks `{label}`");
    }
    let cell = |t: &pam::data::Table, j: usize| {
        let within = {
            let (q, r) = (col(t, &format!("q_{j}")), col(t, &format!("q_ref_{j}")));
            q.iter()
                .zip(r)
                .filter(|(a, b)| (*a - *b).to_degrees().abs() <= 1.0)
                .count() as f64
                / q.len() as f64
        };
        format!("{:.2} ({:.0} %)", rmse_deg(t, j), 100.0 * within)
    };
    for j in 0..4 {
        for t in [&vrc, &abl] {
            assert!(
                svg.contains(&cell(t, j)),
                "the plot's table lacks {}",
                cell(t, j)
            );
        }
    }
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
    // Within range, but sampled every 20 ms (the arm's control period is 10 ms).
    let coarse: String = (0..=60)
        .map(|i| format!("{},0.1,0,0,0\n", 0.02 * i as f64))
        .collect();
    d.write(
        "coarse-ref.csv",
        format!("t,q_ref_0,q_ref_1,q_ref_2,q_ref_3\n{coarse}").as_bytes(),
    );
    // Sampled every 10 ms, but only for half a second.
    let short: String = (0..=50)
        .map(|i| format!("{},0.1,0,0,0\n", 0.01 * i as f64))
        .collect();
    d.write(
        "short-ref.csv",
        format!("t,q_ref_0,q_ref_1,q_ref_2,q_ref_3\n{short}").as_bytes(),
    );
    d.write(
        "no-ref.csv",
        b"t,q_0,q_1,q_2,q_3\n0,0,0,0,0\n0.01,0,0,0,0\n",
    );
    let cases: [(&[&str], &str); 11] = [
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
        (
            &["--model", "gp.json", "--reference", "coarse-ref.csv"],
            "20.0 ms apart, coarser than the 10 ms control period",
        ),
        (
            &["--model", "gp.json", "--reference", "short-ref.csv"],
            "ends at t = 0.50 s",
        ),
        (
            &[
                "--model",
                "gp.json",
                "--plot",
                "fig.svg",
                "--compare",
                "PID=no-ref.csv",
            ],
            "no-ref.csv: no column `q_ref_0`",
        ),
        (
            &[
                "--model",
                "gp.json",
                "--plot",
                "fig.svg",
                "--compare",
                "pid.parquet",
            ],
            "expected LABEL=FILE",
        ),
        (
            &["--model", "gp.json", "--plot", "fig.pdf"],
            "must end in .svg or .png",
        ),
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
        assert!(!d.path("fig.svg").exists(), "{a:?} left a plot");
    }
}
