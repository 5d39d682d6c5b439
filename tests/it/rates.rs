//! A physics model steps once per row of the recording: at 50, 100 and 200 Hz the same arm
//! calibrates to the same accuracy over the same time span, and a recording that is not
//! uniformly sampled, or sampled outside 20-1000 Hz, is refused with one line.

use crate::common::Dir;

/// Records 20 s of the ideal arm (with encoder and pressure noise) at `hz`.
fn record_at(d: &Dir, hz: u32, seed: &str, name: &str) {
    let toml = d
        .ok(&[
            "plant",
            "--preset",
            "ideal",
            "--with",
            "quantization,pressure_noise",
            "--format",
            "toml",
        ])
        .stdout;
    let text = String::from_utf8(toml).unwrap();
    assert!(text.contains("control_hz = 100.0"), "{text}");
    let plant = format!("p{hz}.toml");
    d.write(
        &plant,
        text.replace("control_hz = 100.0", &format!("control_hz = {hz}.0"))
            .as_bytes(),
    );
    d.ok(&[
        "-q",
        "record",
        "--plant",
        &plant,
        "--excite",
        "random",
        "--duration",
        "20",
        "--seed",
        seed,
        "-o",
        name,
    ]);
}

fn mean_horizon_nrmse(d: &Dir, data: &str, horizon: u32) -> f64 {
    let out = d.ok(&[
        "-q",
        "calibrate",
        data,
        "--preset",
        "ideal",
        "--starts",
        "1",
        "--horizon",
        &horizon.to_string(),
        "--format",
        "json",
        "-o",
        "m.json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let h: Vec<f64> = v["nrmse_horizon"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    h.iter().sum::<f64>() / h.len() as f64
}

#[test]
fn the_model_steps_at_the_recordings_rate() {
    let d = Dir::new();
    // The same quarter-second horizon at each rate.
    let mut errs = Vec::new();
    for (hz, horizon) in [(50, 12), (100, 25), (200, 50)] {
        let name = format!("r{hz}.parquet");
        record_at(&d, hz, "1", &name);
        errs.push((hz, mean_horizon_nrmse(&d, &name, horizon)));
    }
    let best = errs.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
    for &(hz, e) in &errs {
        // Simulated at 10 ms per row, the 50 Hz recording was 30 times worse (4.9e-2).
        assert!(e < 3e-3 && e < 2.0 * best, "{hz} Hz: NRMSE {e} ({errs:?})");
    }
}

#[test]
fn uneven_or_out_of_range_sampling_is_refused() {
    let d = Dir::new();
    d.ok(&[
        "-q",
        "record",
        "--duration",
        "3",
        "--seed",
        "2",
        "-o",
        "r.csv",
    ]);
    let text = std::fs::read_to_string(d.path("r.csv")).unwrap();
    // Every third step 30 % longer: jitter beyond 10 % of the period.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header = lines.iter().position(|l| l.starts_with("t,")).unwrap();
    for (k, l) in lines.iter_mut().skip(header + 1).enumerate() {
        let (t, rest) = l.split_once(',').unwrap();
        let t: f64 = t.parse().unwrap();
        let shifted = t + 0.003 * k.div_ceil(3) as f64;
        *l = format!("{shifted},{rest}");
    }
    d.write("jitter.csv", (lines.join("\n") + "\n").as_bytes());
    let r = d.run(&[
        "calibrate",
        "jitter.csv",
        "--preset",
        "ideal",
        "-o",
        "m.json",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("jitter.csv: not uniformly sampled: row "),
        "{}",
        r.stderr
    );
    // 10 Hz: below the rates a model runs at.
    let slow: Vec<String> = text
        .lines()
        .enumerate()
        .filter(|(i, l)| {
            *i <= header || (l.starts_with(|c: char| c.is_ascii_digit()) && i % 10 == 0)
        })
        .map(|(_, l)| l.to_string())
        .collect();
    d.write("slow.csv", (slow.join("\n") + "\n").as_bytes());
    let r = d.run(&["calibrate", "slow.csv", "--preset", "ideal", "-o", "m.json"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("which must lie in 20 to 1000 Hz"),
        "{}",
        r.stderr
    );
    assert!(!d.path("m.json").exists());
}

#[test]
fn default_calibration_learns_the_arm_in_stages() {
    // Slower valves than the defaults: the default calibration (every parameter a lab cannot
    // read off a datasheet free, pneumatics first from the pressures) finds them.
    let d = Dir::new();
    let toml = String::from_utf8(
        d.ok(&["plant", "--preset", "ideal", "--format", "toml"])
            .stdout,
    )
    .unwrap();
    let slow = toml.replace(
        "tau_ms = [52.0, 52.0, 40.0, 40.0, 40.0, 40.0, 40.0, 40.0]",
        "tau_ms = [70.0, 70.0, 55.0, 55.0, 55.0, 55.0, 55.0, 55.0]",
    );
    assert_ne!(slow, toml, "the plant file names tau_ms as expected");
    d.write("slow.toml", slow.as_bytes());
    d.ok(&[
        "-q",
        "record",
        "--plant",
        "slow.toml",
        "--excite",
        "random",
        "--duration",
        "10",
        "--seed",
        "3",
        "-o",
        "r.parquet",
    ]);
    let out = d.ok(&[
        "-q",
        "calibrate",
        "r.parquet",
        "--preset",
        "ideal",
        "--format",
        "json",
        "-o",
        "m.json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let staged = v["nrmse_horizon"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .sum::<f64>()
        / 4.0;
    let model = std::fs::read_to_string(d.path("m.json")).unwrap();
    assert!(staged < 2e-3, "staged fit: 25-step NRMSE {staged}");
    let m: serde_json::Value = serde_json::from_str(&model).unwrap();
    // The arm a lab does not know is free by default, each parameter with its uncertainty.
    let free: Vec<&str> = m["free"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    for want in [
        "arm.inertia[0]",
        "arm.lever[3]",
        "arm.rest_contraction[7]",
        "pressure_lag.tau_ms[5]",
        "pressure_lag.max_rate",
        "mckibben.epsilon",
        "mckibben.rubber_stiffness",
        "mckibben.threshold[7]",
        "mckibben.braid_angle",
        "force_velocity.v_max",
        "viscous.damping[2]",
        "gravity.mgl[1]",
    ] {
        assert!(free.contains(&want), "{want} not in {free:?}");
    }
    // 36, and the force law's 9 refinements (fitted last).
    assert_eq!(free.len(), 45, "{free:?}");
    assert!(m["free"]
        .as_array()
        .unwrap()
        .iter()
        .all(|f| f["std"].as_f64().is_some_and(|s| s > 0.0)));
    let plant = m["plant"].as_str().unwrap();
    let line = plant.lines().find(|l| l.starts_with("tau_ms")).unwrap();
    let tau: Vec<f64> = line
        .trim_start_matches("tau_ms = [")
        .trim_end_matches(']')
        .split(", ")
        .map(|x| x.parse().unwrap())
        .collect();
    for (got, want) in tau
        .iter()
        .zip([70.0, 70.0, 55.0, 55.0, 55.0, 55.0, 55.0, 55.0])
    {
        assert!((got / want - 1.0).abs() < 0.05, "{line}");
    }
    // The model it wrote is one pam reads.
    d.ok(&[
        "-q",
        "diagnose",
        "r.parquet",
        "--model",
        "m.json",
        "--no-refit",
        "--permutations",
        "19",
    ]);
    // Three starts by default, each one's end in the report and the model, the kept one the
    // best, and the printed summary lists them.
    let starts = v["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 3);
    assert_eq!(m["fit"]["starts"], v["starts"]);
    let mean = |v: &serde_json::Value| {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum::<f64>()
            / 4.0
    };
    // Every start's model after the first two stages is scored; the best ran the last ones,
    // and the given start too; the better end is the model's.
    let screens: Vec<f64> = starts.iter().map(|e| mean(&e["screen"])).collect();
    let b = (0..3)
        .min_by(|&x, &y| screens[x].total_cmp(&screens[y]))
        .unwrap();
    let kept: Vec<bool> = starts.iter().map(|e| e["chosen"] == true).collect();
    assert_eq!(kept.iter().filter(|&&k| k).count(), 1);
    for (k, e) in starts.iter().enumerate() {
        assert_eq!(e["nrmse_horizon"].is_array(), k == 0 || k == b, "{e}");
        if e["nrmse_horizon"].is_array() {
            assert!(mean(&e["nrmse_horizon"]) >= staged);
        }
        if kept[k] {
            assert_eq!(mean(&e["nrmse_horizon"]), staged);
        }
    }
    let r = d.ok(&[
        "calibrate",
        "r.parquet",
        "--preset",
        "ideal",
        "--starts",
        "2",
        "--max-iter",
        "1",
        "-o",
        "m2.json",
    ]);
    let line = r.stderr.lines().find(|l| l.starts_with("starts")).unwrap();
    assert!(
        line.starts_with(
            "starts (mean 25-step NRMSE after the pneumatic and mechanical stages -> at the end): 1: "
        ) && line.contains(", 2: ")
            && line.contains(" -> "),
        "{line}"
    );
    assert_eq!(line.matches("(kept)").count(), 1, "{line}");
    let r = d.run(&["calibrate", "r.parquet", "--starts", "0", "-o", "m3.json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(!d.path("m3.json").exists());
}
