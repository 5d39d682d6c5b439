//! Physical sanity of the simulated arm, through `pam record` (issue 2, item 4).

use crate::common::{col, Dir};

fn first_at(t: &[f64], time: f64) -> usize {
    t.iter().position(|&x| x >= time - 1e-9).unwrap()
}

#[test]
fn pressure_step_settles_in_150_to_300_ms() {
    let d = Dir::new();
    // p_min = 0 so that `ballistic` commands a 0 -> 3 bar step on muscle 1 at t = 1.5 s.
    d.write(
        "p.toml",
        b"[arm]\np_min = 0.0\n[effects.pressure_noise]\nenabled = false\n",
    );
    d.ok(&[
        "record",
        "--plant",
        "p.toml",
        "--excite",
        "ballistic",
        "--duration",
        "3",
        "-o",
        "s.csv",
    ]);
    let s = d.read("s.csv");
    let (t, p, pd) = (col(&s, "t"), col(&s, "p_1"), col(&s, "p_des_1"));
    let i0 = first_at(t, 1.5);
    assert_eq!(
        (pd[i0 - 1], pd[i0]),
        (0.0, 3.0),
        "a 0 -> 3 bar command step"
    );
    assert!(p[i0] < 0.01, "starts from 0 bar: {}", p[i0]);
    let last_out = (i0..t.len())
        .filter(|&i| t[i] < 2.5 && (p[i] - 3.0).abs() > 0.06)
        .max()
        .unwrap();
    let settle_ms = (t[last_out + 1] - t[i0]) * 1e3;
    assert!(
        (150.0..=300.0).contains(&settle_ms),
        "settled to 2% in {settle_ms} ms"
    );
}

#[test]
fn joint_reacts_one_to_three_steps_after_a_command_step() {
    let d = Dir::new();
    for (name, extra) in [("on.csv", vec![]), ("off.csv", vec!["--without", "delay"])] {
        let mut args = vec![
            "record",
            "--excite",
            "ballistic",
            "--duration",
            "1",
            "-o",
            name,
        ];
        args.extend(extra);
        d.ok(&args);
    }
    let react = |name: &str| {
        let s = d.read(name);
        let (t, q, pd) = (col(&s, "t"), col(&s, "q_0"), col(&s, "p_des_0"));
        let k = first_at(t, 0.5);
        assert!(pd[k] > pd[k - 1] + 1.0, "command step at row {k}");
        (k + 1..t.len()).find(|&i| q[i] != q[k]).unwrap() - k
    };
    let (on, off) = (react("on.csv"), react("off.csv"));
    assert!(
        (1..=3).contains(&on),
        "first reaction {on} control steps after the command"
    );
    assert!(
        off <= on,
        "without delay the joint reacts no later ({off} vs {on})"
    );
}

#[test]
fn ballistic_steps_are_fast_and_stay_inside_the_joint_limits() {
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "ballistic",
        "--duration",
        "6",
        "-o",
        "b.parquet",
    ]);
    let s = d.read("b.parquet");
    let dt = 0.01;
    for j in 0..4 {
        let q = col(&s, &format!("q_{j}"));
        let max_deg = q.iter().fold(0f64, |m, x| m.max(x.abs())).to_degrees();
        assert!(max_deg < 90.0, "joint {j} reached {max_deg} deg");
        assert!(max_deg > 45.0, "joint {j} moved only {max_deg} deg");
    }
    let q = col(&s, "q_2");
    let v = (1..q.len() - 1)
        .map(|i| ((q[i + 1] - q[i - 1]) / (2.0 * dt)).abs())
        .fold(0.0, f64::max);
    let a = (1..q.len() - 1)
        .map(|i| ((q[i + 1] - 2.0 * q[i] + q[i - 1]) / (dt * dt)).abs())
        .fold(0.0, f64::max);
    assert!(
        v.to_degrees() > 1000.0,
        "joint 2 peak velocity {} deg/s",
        v.to_degrees()
    );
    assert!(
        a.to_degrees() > 20_000.0,
        "joint 2 peak acceleration {} deg/s^2",
        a.to_degrees()
    );
}

/// Area of the closed curve (p_a - p_b, q) over a recording (shoelace), in bar rad.
fn loop_area(d: &Dir, name: &str, j: usize) -> f64 {
    let s = d.read(name);
    let (pa, pb, q) = (
        col(&s, &format!("p_{}", 2 * j)),
        col(&s, &format!("p_{}", 2 * j + 1)),
        col(&s, &format!("q_{j}")),
    );
    let x: Vec<f64> = pa.iter().zip(pb).map(|(a, b)| a - b).collect();
    let n = x.len();
    let mut area = 0.0;
    for i in 0..n {
        let k = (i + 1) % n;
        area += x[i] * q[k] - x[k] * q[i];
    }
    0.5 * area.abs()
}

#[test]
fn hysteresis_makes_a_loop_in_a_slow_sweep_and_its_absence_none() {
    let d = Dir::new();
    // Without the rate-dependent effects, a 0.05 Hz sweep is quasi-static.
    let base = [
        "record",
        "--preset",
        "ideal",
        "--without",
        "force_velocity,viscous",
        "--excite",
        "sweep",
        "--duration",
        "20",
    ];
    let mut off = base.to_vec();
    off.extend(["-o", "off.csv"]);
    d.ok(&off);
    let mut on = base.to_vec();
    on.extend(["--with", "hysteresis", "-o", "on.csv"]);
    d.ok(&on);
    for j in 0..4 {
        let (a_on, a_off) = (loop_area(&d, "on.csv", j), loop_area(&d, "off.csv", j));
        assert!(a_on > 0.1, "joint {j}: loop area with hysteresis {a_on}");
        assert!(
            a_off < 0.03 * a_on,
            "joint {j}: loop area without {a_off} (with: {a_on})"
        );
    }
}

#[test]
fn switching_one_effect_leaves_the_others_unchanged() {
    let d = Dir::new();
    let rec = |name: &str, without: &str| {
        let mut a = vec![
            "record",
            "--excite",
            "random",
            "--duration",
            "5",
            "--seed",
            "4",
            "-o",
            name,
        ];
        if !without.is_empty() {
            a.extend(["--without", without]);
        }
        d.ok(&a);
        d.read(name)
    };
    let all = rec("all.parquet", "");
    // The pneumatics do not depend on the mechanics: switching a mechanical effect off
    // leaves every measured pressure bit-identical (same noise draws).
    for effect in [
        "hysteresis",
        "slack",
        "friction",
        "viscous",
        "gravity",
        "thermal",
        "force_velocity",
        "quantization",
    ] {
        let t = rec(&format!("no-{effect}.parquet"), effect);
        for m in 0..8 {
            let c = format!("p_{m}");
            assert_eq!(col(&t, &c), col(&all, &c), "{effect} off changed {c}");
        }
    }
    // Sensor effects do not act on the arm: without pressure noise the angles are identical
    // and the pressures differ by the noise only; without quantisation the angles differ by
    // at most half a count.
    let t = rec("no-noise.parquet", "pressure_noise");
    for j in 0..4 {
        assert_eq!(col(&t, &format!("q_{j}")), col(&all, &format!("q_{j}")));
    }
    let dp: f64 = col(&t, "p_0")
        .iter()
        .zip(col(&all, "p_0"))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        dp > 0.0 && dp < 0.06,
        "pressure noise of 0.008 bar: max difference {dp}"
    );
    let t = rec("no-quant.parquet", "quantization");
    let half = 0.036f64.to_radians() / 2.0 + 1e-12;
    let mut differs = false;
    for j in 0..4 {
        for (a, b) in col(&t, &format!("q_{j}"))
            .iter()
            .zip(col(&all, &format!("q_{j}")))
        {
            assert!(
                (a - b).abs() <= half,
                "quantisation off moved q by {}",
                (a - b).abs()
            );
            differs |= a != b;
        }
    }
    assert!(differs);
    // Delay only shifts the pneumatics in time: the noise-free pressure without delay leads.
    let lag = rec("no-delay.parquet", "delay,pressure_noise");
    let with = rec("delay.parquet", "pressure_noise");
    let (a, b) = (col(&lag, "p_0"), col(&with, "p_0"));
    let err = |shift: usize| {
        (0..a.len() - shift)
            .map(|i| (a[i] - b[i + shift]).powi(2))
            .sum::<f64>()
    };
    assert!(
        err(1) < err(0) && err(1) < err(3),
        "a 12 ms delay is closest to a one-step shift"
    );
}
