//! `pam-sim2`, the second simulator written apart from src/plant: its recordings are valid pam
//! recordings, deterministic, its hidden effects are exact identities at strength 0 and grow
//! with strength, its base physics are sane (pressure settling, signs, joint range, richness),
//! the physics do not depend on the control rate, and its sources use nothing of pam.

use std::process::Command;

use crate::common::{col, Dir};

const EFFECTS: [&str; 8] = [
    "delay",
    "sensor_delay",
    "hysteresis",
    "friction",
    "thermal",
    "slack",
    "crosstalk",
    "viscous_extra",
];

/// Runs pam-sim2 in `d`; panics with its stderr unless it exits 0.
fn sim(d: &Dir, args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_pam-sim2"))
        .args(args)
        .current_dir(d.0.path())
        .output()
        .expect("spawn pam-sim2");
    assert!(
        out.status.success(),
        "pam-sim2 {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn sim_fails(d: &Dir, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_pam-sim2"))
        .args(args)
        .current_dir(d.0.path())
        .output()
        .expect("spawn pam-sim2");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn bytes(d: &Dir, name: &str) -> Vec<u8> {
    std::fs::read(d.path(name)).unwrap()
}

/// The data rows (comment lines dropped).
fn data_of(b: &[u8]) -> String {
    String::from_utf8_lossy(b)
        .lines()
        .filter(|l| !l.starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n")
}

fn cols(d: &Dir, name: &str, prefix: &str, n: usize) -> Vec<Vec<f64>> {
    let t = d.read(name);
    (0..n)
        .map(|i| col(&t, &format!("{prefix}{i}")).to_vec())
        .collect()
}

fn rms_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (x, y) in a.iter().zip(b) {
        for (u, v) in x.iter().zip(y) {
            s += (u - v) * (u - v);
            n += 1;
        }
    }
    (s / n as f64).sqrt()
}

#[test]
fn recording_passes_pam_check_and_converts_to_parquet() {
    let d = Dir::new();
    let all = EFFECTS.join(",");
    sim(
        &d,
        &[
            "--seed",
            "1",
            "--duration",
            "20",
            "--hidden",
            &all,
            "-o",
            "x.csv",
        ],
    );
    let r = d.ok(&["check", "x.csv"]);
    assert!(
        r.stdout.starts_with(b"x.csv: CSV, 2000 rows, 21 columns"),
        "{}",
        String::from_utf8_lossy(&r.stdout)
    );
    d.ok(&["convert", "x.csv", "-o", "x.parquet"]);
    let t = d.read("x.parquet");
    assert_eq!(t.nrows(), 2000);
    for c in pam::data::Table::required_columns() {
        assert!(t.column(&c).is_some(), "{c}");
    }
    let tt = col(&t, "t");
    assert_eq!(tt[0], 0.0);
    assert!(tt.windows(2).all(|w| ((w[1] - w[0]) - 0.01).abs() < 1e-12));
    // The Parquet file holds the CSV's values exactly.
    let c = d.read("x.csv");
    for name in ["q_2", "p_5", "p_des_7"] {
        assert_eq!(col(&t, name), col(&c, name), "{name}");
    }
}

#[test]
fn same_seed_same_bytes_different_seeds_differ() {
    let d = Dir::new();
    let run = |seed: &str, out: &str, extra: &[&str]| {
        let mut a = vec![
            "--seed",
            seed,
            "--duration",
            "5",
            "--hidden",
            "delay,slack",
            "-o",
            out,
        ];
        a.extend_from_slice(extra);
        sim(&d, &a);
    };
    run("7", "a.csv", &[]);
    run("7", "b.csv", &[]);
    run("8", "c.csv", &[]);
    assert_eq!(bytes(&d, "a.csv"), bytes(&d, "b.csv"));
    assert_ne!(data_of(&bytes(&d, "a.csv")), data_of(&bytes(&d, "c.csv")));
    // The arm draw and the delay are in the comment lines and differ by seed...
    let arm = |n: &str| -> Vec<String> {
        String::from_utf8_lossy(&bytes(&d, n))
            .lines()
            .filter(|l| l.starts_with("# arm.") || l.starts_with("# delay.ms"))
            .map(String::from)
            .collect()
    };
    assert!(!arm("a.csv").is_empty());
    assert!(arm("a.csv")
        .iter()
        .zip(arm("c.csv"))
        .all(|(x, y)| *x != y || x.contains("upper_link_length")));
    // ...and --nominal-arm makes them equal while the excitation still differs.
    // --arm-seed keeps the robot and changes only excitation and noise.
    run("8", "same-arm.csv", &["--arm-seed", "7"]);
    assert_eq!(arm("a.csv"), arm("same-arm.csv"));
    assert_ne!(
        data_of(&bytes(&d, "a.csv")),
        data_of(&bytes(&d, "same-arm.csv"))
    );
    run("7", "na.csv", &["--nominal-arm"]);
    run("8", "nb.csv", &["--nominal-arm"]);
    assert_eq!(arm("na.csv"), arm("nb.csv"));
    assert_ne!(data_of(&bytes(&d, "na.csv")), data_of(&bytes(&d, "nb.csv")));
}

#[test]
fn strength_zero_is_bit_identical_to_the_effect_absent() {
    let d = Dir::new();
    sim(&d, &["--seed", "3", "--duration", "4", "-o", "base.csv"]);
    let base = bytes(&d, "base.csv");
    for e in EFFECTS {
        let h = format!("{e}=0");
        sim(
            &d,
            &[
                "--seed",
                "3",
                "--duration",
                "4",
                "--hidden",
                &h,
                "-o",
                "z.csv",
            ],
        );
        assert!(bytes(&d, "z.csv") == base, "{e}=0 differs from no {e}");
    }
    // Also next to another effect.
    sim(
        &d,
        &[
            "--seed",
            "3",
            "--duration",
            "4",
            "--hidden",
            "friction",
            "-o",
            "f.csv",
        ],
    );
    sim(
        &d,
        &[
            "--seed",
            "3",
            "--duration",
            "4",
            "--hidden",
            "delay=0,friction,thermal=0",
            "-o",
            "g.csv",
        ],
    );
    assert!(bytes(&d, "f.csv") == bytes(&d, "g.csv"));
    assert!(bytes(&d, "f.csv") != base);
}

#[test]
fn each_hidden_effect_changes_the_data_and_more_with_strength() {
    let d = Dir::new();
    let common = ["--seed", "5", "--duration", "20", "--excite", "holds"];
    let run = |out: &str, hidden: Option<&str>| {
        let mut a: Vec<&str> = common.to_vec();
        if let Some(h) = hidden {
            a.extend_from_slice(&["--hidden", h]);
        }
        a.extend_from_slice(&["-o", out]);
        sim(&d, &a);
        (cols(&d, out, "q_", 4), cols(&d, out, "p_", 8))
    };
    let (q0, p0) = run("clean.csv", None);
    for e in EFFECTS {
        let (qa, pa) = run("a.csv", Some(&format!("{e}=0.5")));
        let (qb, pb) = run("b.csv", Some(&format!("{e}=2")));
        // Angles in rad and pressures in bar, on a common footing of "visible": one encoder
        // count is 8.7e-4 rad, the pressure noise 0.008 bar.
        let change =
            |q: &[Vec<f64>], p: &[Vec<f64>]| rms_diff(q, &q0) / 8.7e-4 + rms_diff(p, &p0) / 0.008;
        let (small, large) = (change(&qa, &pa), change(&qb, &pb));
        assert!(small > 0.5, "{e}=0.5 changes the data by only {small}");
        assert!(
            large > 1.5 * small,
            "{e}: strength 2 changes {large}, 0.5 changes {small}"
        );
    }
}

/// Seconds after `t0` from which every sample of `p` up to `t1` is within `tol` of `target`.
fn settle(t: &[f64], p: &[f64], t0: f64, t1: f64, target: f64, tol: f64) -> f64 {
    let mut last_out = t0;
    for (ti, pi) in t.iter().zip(p) {
        if *ti >= t0 && *ti < t1 && (pi - target).abs() > tol {
            last_out = *ti;
        }
    }
    last_out - t0
}

#[test]
fn a_0_to_3_bar_step_settles_within_150_to_350_ms() {
    let d = Dir::new();
    sim(
        &d,
        &[
            "--seed",
            "1",
            "--nominal-arm",
            "--excite",
            "step",
            "--duration",
            "2",
            "--rate",
            "1000",
            "-o",
            "s.csv",
        ],
    );
    let tab = d.read("s.csv");
    let t = col(&tab, "t");
    for i in 0..8 {
        let p = col(&tab, &format!("p_{i}"));
        let pd = col(&tab, &format!("p_des_{i}"));
        // The command: 0 bar before 1 s, 3 bar from 1 s.
        assert_eq!(pd[999], 0.0);
        assert_eq!(pd[1000], 3.0);
        assert!(p[990].abs() < 0.05, "muscle {i} starts empty: {}", p[990]);
        let ts = settle(t, p, 1.0, 2.0, 3.0, 0.1);
        assert!((0.15..=0.35).contains(&ts), "muscle {i} settles in {ts} s");
    }
}

#[test]
fn a_pressure_step_on_muscle_2i_raises_q_i() {
    let d = Dir::new();
    for seed in ["1", "2", "3"] {
        sim(
            &d,
            &[
                "--seed",
                seed,
                "--excite",
                "step",
                "--duration",
                "7",
                "-o",
                "s.csv",
            ],
        );
        let tab = d.read("s.csv");
        for j in 0..4 {
            let q = col(&tab, &format!("q_{j}"));
            // Rows at 100 Hz: agonist 2 / antagonist 1 bar from 3 s, 1.5/1.5 from 4 s,
            // 1 / 2 bar from 5 s.
            let up = q[390] - q[290];
            let down = q[590] - q[490];
            assert!(
                up > 0.1,
                "seed {seed} joint {j}: agonist step moved it by {up}"
            );
            assert!(
                down < -0.1,
                "seed {seed} joint {j}: antagonist step moved it by {down}"
            );
            assert!(q.iter().all(|x| x.abs() <= 1.6), "seed {seed} joint {j}");
        }
    }
}

#[test]
fn joints_stay_in_range_and_the_motion_is_rich() {
    let d = Dir::new();
    let all = EFFECTS.join(",");
    for (seed, hidden) in [("1", ""), ("2", all.as_str()), ("3", "friction=2,slack=2")] {
        let mut a = vec!["--seed", seed, "--duration", "120", "-o", "m.csv"];
        if !hidden.is_empty() {
            a.extend_from_slice(&["--hidden", hidden]);
        }
        sim(&d, &a);
        let tab = d.read("m.csv");
        for j in 0..4 {
            let q = col(&tab, &format!("q_{j}"));
            let n = q.len() as f64;
            let max = q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(max <= 1.6, "seed {seed} joint {j}: |q| reaches {max}");
            let inside = q.iter().filter(|x| x.abs() <= 1.0).count() as f64 / n;
            assert!(
                inside >= 0.95,
                "seed {seed} joint {j}: {inside} of the time within 1 rad"
            );
            let lo = q.iter().cloned().fold(f64::MAX, f64::min);
            let hi = q.iter().cloned().fold(f64::MIN, f64::max);
            assert!(hi - lo > 1.0, "seed {seed} joint {j}: range {lo}..{hi}");
            // Velocities over 50 ms: fast and slow parts, frequent reversals.
            let v: Vec<f64> = q.windows(6).map(|w| (w[5] - w[0]) / 0.05).collect();
            let fast = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let slow = v.iter().filter(|x| x.abs() < 0.3).count() as f64 / v.len() as f64;
            // A reversal: from above +0.2 rad/s to below -0.2 rad/s or back.
            let (mut sign, mut reversals) = (0, 0);
            for x in &v {
                let s = if *x > 0.2 {
                    1
                } else if *x < -0.2 {
                    -1
                } else {
                    0
                };
                if s != 0 && s != sign {
                    reversals += (sign != 0) as usize;
                    sign = s;
                }
            }
            assert!(fast > 4.0, "seed {seed} joint {j}: fastest {fast} rad/s");
            assert!(slow > 0.1, "seed {seed} joint {j}: slow fraction {slow}");
            assert!(
                reversals > 120,
                "seed {seed} joint {j}: {reversals} reversals in 120 s"
            );
        }
        for i in 0..8 {
            let pd = col(&tab, &format!("p_des_{i}"));
            assert!(pd.iter().all(|x| (0.0..=3.0).contains(x)));
            // Co-contraction varies: the command spans most of 0-3 bar.
            let lo = pd.iter().cloned().fold(f64::MAX, f64::min);
            let hi = pd.iter().cloned().fold(f64::MIN, f64::max);
            assert!(hi - lo > 1.5, "seed {seed} muscle {i}: commands {lo}..{hi}");
        }
    }
}

#[test]
fn the_physics_do_not_depend_on_the_control_rate() {
    let d = Dir::new();
    let run = |rate: &str, out: &str| {
        sim(
            &d,
            &[
                "--seed",
                "4",
                "--duration",
                "10",
                "--excite",
                "holds",
                "--hidden",
                "delay,hysteresis",
                "--rate",
                rate,
                "-o",
                out,
            ],
        );
        let t = d.read(out);
        (
            cols(&d, out, "q_", 4),
            cols(&d, out, "p_des_", 8),
            col(&t, "t").to_vec(),
        )
    };
    let (q200, c200, t200) = run("200", "r200.csv");
    // 50 Hz shares the integration grid; 30 Hz splits steps at its control instants.
    for (rate, every200, every) in [("50", 4, 1), ("30", 20, 3)] {
        let (q, c, t) = run(rate, "r.csv");
        let mut compared = 0;
        for k in 0.. {
            let (a, b) = (k * every200, k * every);
            if a >= t200.len() || b >= t.len() {
                break;
            }
            assert!((t200[a] - t[b]).abs() < 1e-9);
            for i in 0..8 {
                assert_eq!(c200[i][a], c[i][b], "rate {rate}: the same held commands");
            }
            for j in 0..4 {
                let e = (q200[j][a] - q[j][b]).abs();
                // Two encoder counts (0.05 deg each).
                assert!(
                    e <= 2.0 * 8.8e-4,
                    "rate {rate} joint {j} at t = {}: {e} rad",
                    t[b]
                );
            }
            compared += 1;
        }
        assert!(compared >= 100, "{compared}");
    }
    // Not a trivial agreement: the arm moves.
    for q in &q200 {
        let lo = q.iter().cloned().fold(f64::MAX, f64::min);
        let hi = q.iter().cloned().fold(f64::MIN, f64::max);
        assert!(hi - lo > 0.3, "{lo}..{hi}");
    }
}

#[test]
fn bad_flags_are_refused_with_one_line_and_no_output() {
    let d = Dir::new();
    for (args, needle) in [
        (
            vec!["--seed", "1", "--hidden", "wobble", "-o", "x.csv"],
            "unknown effect `wobble`",
        ),
        (
            vec!["--seed", "1", "--hidden", "delay=-1", "-o", "x.csv"],
            "strength -1",
        ),
        (
            vec!["--seed", "1", "--rate", "10", "-o", "x.csv"],
            "--rate: `10`",
        ),
        (vec!["--seed", "x", "-o", "x.csv"], "--seed: `x`"),
        (vec!["-o", "x.csv"], "--seed is required"),
        (
            vec!["--seed", "1", "--excite", "sines", "-o", "x.csv"],
            "--excite: `sines`",
        ),
    ] {
        let (code, err) = sim_fails(&d, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        let first = err.lines().next().unwrap_or("");
        assert!(
            first.starts_with("pam-sim2: error: ") && first.contains(needle),
            "{err}"
        );
    }
    let (code, err) = sim_fails(
        &d,
        &["--seed", "1", "--duration", "1", "-o", "no/such/dir/x.csv"],
    );
    assert_eq!(code, 1, "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("no/such/dir/x.csv"), "{err}");
    assert!(d.files().is_empty(), "{:?}", d.files());
}

#[test]
fn the_sources_use_nothing_of_pam() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sim2");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().and_then(|x| x.to_str()) != Some("rs") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(!text.contains("pam::"), "{} names pam::", path.display());
        for line in text.lines() {
            let l = line.trim_start();
            assert!(
                !(l.starts_with("use pam")
                    || l.contains("extern crate pam")
                    || l.contains("crate::plant")),
                "{}: {line}",
                path.display()
            );
        }
        n += 1;
    }
    assert!(n >= 2, "sim2/ has {n} sources");
}
