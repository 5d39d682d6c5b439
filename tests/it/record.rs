//! `pam record`: contract columns, determinism, excitations, closed-loop tracking.

use crate::common::{col, Dir};

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let d = Dir::new();
    for (name, seed) in [("a.parquet", "5"), ("b.parquet", "5"), ("c.parquet", "6")] {
        d.ok(&[
            "record",
            "--excite",
            "random",
            "--duration",
            "3",
            "--seed",
            seed,
            "-o",
            name,
        ]);
    }
    let bytes = |n: &str| std::fs::read(d.path(n)).unwrap();
    // The command line is in the metadata and differs in the output name only: compare data.
    assert_eq!(d.read("a.parquet").columns, d.read("b.parquet").columns);
    assert_ne!(d.read("a.parquet").columns, d.read("c.parquet").columns);
    let a = d.ok(&[
        "record",
        "--excite",
        "steps",
        "--duration",
        "2",
        "--seed",
        "9",
        "--format",
        "csv",
    ]);
    let b = d.ok(&[
        "record",
        "--excite",
        "steps",
        "--duration",
        "2",
        "--seed",
        "9",
        "--format",
        "csv",
    ]);
    assert_eq!(a.stdout, b.stdout);
    assert!(!bytes("a.parquet").is_empty());
}

#[test]
fn every_excitation_records_the_contract_with_provenance() {
    let d = Dir::new();
    for kind in [
        "slow",
        "fast",
        "mixed",
        "steps",
        "chirp",
        "random",
        "ballistic",
        "sweep",
    ] {
        let out = format!("{kind}.parquet");
        d.ok(&[
            "record",
            "--excite",
            kind,
            "--duration",
            "2",
            "--seed",
            "1",
            "-o",
            &out,
        ]);
        let t = d.read(&out);
        t.validate_contract().unwrap();
        assert_eq!(t.nrows(), 200, "{kind}: 2 s at 100 Hz");
        assert_eq!(t.meta["dt"], "0.01");
        assert_eq!(t.meta["seed"], "1");
        assert!(t.meta["command"].contains("record"), "{:?}", t.meta);
        assert!(t.meta["plant"].contains("[effects.thermal]"));
        let pd = col(&t, "p_des_0");
        assert!(
            pd.iter().all(|p| (0.3..=3.0).contains(p)),
            "{kind}: pressures in range"
        );
    }
}

#[test]
fn mixed_is_slow_then_fast() {
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "mixed",
        "--duration",
        "40",
        "--seed",
        "2",
        "-o",
        "m.parquet",
    ]);
    let t = d.read("m.parquet");
    let q = col(&t, "q_2");
    let speed = |r: std::ops::Range<usize>| {
        r.clone().map(|i| (q[i + 1] - q[i]).abs()).sum::<f64>() / r.len() as f64
    };
    assert!(
        speed(2000..3999) > 3.0 * speed(0..1999),
        "second half faster"
    );
}

#[test]
fn pid_tracks_the_slow_sine_and_the_hit() {
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "pid:sine0.05",
        "--duration",
        "30",
        "-o",
        "s.parquet",
    ]);
    let t = d.read("s.parquet");
    for j in 0..4 {
        let (q, r) = (col(&t, &format!("q_{j}")), col(&t, &format!("q_ref_{j}")));
        let rmse =
            (q.iter().zip(r).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / q.len() as f64).sqrt();
        let amp = r.iter().fold(0f64, |m, x| m.max(x.abs()));
        assert!(
            rmse < 0.15 * amp,
            "joint {j}: RMSE {} deg on a {} deg sine",
            rmse.to_degrees(),
            amp.to_degrees()
        );
    }
    // The hit reference has its own length (6 s) when --duration is not given.
    d.ok(&["record", "--excite", "pid:hit", "-o", "h.csv"]);
    assert_eq!(d.read("h.csv").nrows(), 600);
}

#[test]
fn a_reference_file_drives_the_pid() {
    let d = Dir::new();
    let mut csv = String::from("t,q_ref_0,q_ref_1,q_ref_2,q_ref_3\n");
    for i in 0..=50 {
        let t = i as f64 * 0.1;
        csv += &format!("{t},{},0,0,0\n", if t < 1.0 { 0.0 } else { 0.4 });
    }
    d.write("ref.csv", csv.as_bytes());
    d.ok(&["record", "--excite", "pid:ref.csv", "-o", "r.parquet"]);
    let t = d.read("r.parquet");
    assert_eq!(t.nrows(), 500);
    let q = col(&t, "q_0");
    assert!(
        (q[499] - 0.4).abs() < 0.05,
        "settles at the reference: {}",
        q[499]
    );
}

#[test]
fn a_perturbed_arm_is_another_robot_recorded_with_its_truth() {
    let d = Dir::new();
    let rec = |name: &str, extra: &[&str]| {
        let mut args = vec![
            "-q",
            "record",
            "--preset",
            "ideal",
            "--duration",
            "2",
            "--seed",
            "1",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", name]);
        d.ok(&args);
        std::fs::read(d.path(name)).unwrap()
    };
    // (The bytes differ by the output's name in the provenance: compare the data.)
    let cols = |name: &str, extra: &[&str]| {
        rec(name, extra);
        d.read(name).columns
    };
    let nominal = cols("n.parquet", &[]);
    let a = cols("a.parquet", &["--perturb-arm", "0.3", "--arm-seed", "5"]);
    let again = cols("a2.parquet", &["--perturb-arm", "0.3", "--arm-seed", "5"]);
    let b = cols("b.parquet", &["--perturb-arm", "0.3", "--arm-seed", "6"]);
    assert!(a == again, "same arm seed, same data");
    assert!(a != nominal && a != b, "another arm, other data");
    // The drawn arm travels in the provenance: a plant file that records the same data.
    let t = d.read("a.parquet");
    let plant = &t.meta["plant"];
    assert_ne!(plant, &d.read("n.parquet").meta["plant"]);
    d.write("drawn.toml", plant.as_bytes());
    d.ok(&[
        "-q",
        "record",
        "--plant",
        "drawn.toml",
        "--duration",
        "2",
        "--seed",
        "1",
        "-o",
        "c.parquet",
    ]);
    let c = d.read("c.parquet");
    assert_eq!(
        c.columns, t.columns,
        "the provenance's plant reproduces the data"
    );
    let r = d.run(&["record", "--perturb-arm", "1", "-o", "x.parquet"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

/// `--dither` moves each pair's commands apart by held random offsets, from the seed, and
/// only with a closed-loop excitation.
#[test]
fn dither_explores_around_the_pid_and_needs_it() {
    let d = Dir::new();
    for (name, dither) in [
        ("plain.parquet", "0"),
        ("a.parquet", "0.1"),
        ("b.parquet", "0.1"),
    ] {
        d.ok(&[
            "record",
            "--excite",
            "pid:sine0.1",
            "--dither",
            dither,
            "--duration",
            "5",
            "--seed",
            "3",
            "-q",
            "-o",
            name,
        ]);
    }
    assert_eq!(d.read("a.parquet").columns, d.read("b.parquet").columns);
    let (plain, dithered) = (d.read("plain.parquet"), d.read("a.parquet"));
    // The first command is the PID's plus the offset (the arm has not yet moved apart).
    let (p0, p1) = (col(&plain, "p_des_0")[0], col(&plain, "p_des_1")[0]);
    let (d0, d1) = (col(&dithered, "p_des_0")[0], col(&dithered, "p_des_1")[0]);
    assert!((d0 - p0).abs() > 1e-6, "no offset: {p0} {d0}");
    assert!(((d0 - p0) + (d1 - p1)).abs() < 1e-9, "not antagonistic");
    let r = d.run(&[
        "record",
        "--excite",
        "slow",
        "--dither",
        "0.1",
        "-o",
        "open.parquet",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("--dither needs a closed-loop excitation"),
        "{}",
        r.stderr
    );
    assert!(!d.path("open.parquet").exists());
    let r = d.run(&[
        "record",
        "--excite",
        "pid:hit",
        "--dither",
        "-1",
        "-o",
        "neg.parquet",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}
