//! The diagnosis loop through the binary: data with a hidden effect, a model calibrated
//! without it, `pam diagnose` naming it, `pam calibrate --with` adding it and the held-out
//! error falling; a control case; the ladder on two hidden effects; bad input.

use crate::common::Dir;

/// Records train (40 s) and test (30 s, another seed) recordings of the ideal plant with
/// sensor effects and `extra` effects on, then calibrates a model with `model_flags`.
fn setup(d: &Dir, extra: &str, seed: u64, model_flags: &[&str]) {
    let with = if extra.is_empty() {
        "quantization,pressure_noise".to_string()
    } else {
        format!("quantization,pressure_noise,{extra}")
    };
    for (name, secs, s) in [
        ("train.parquet", "40", seed),
        ("test.parquet", "30", seed + 100),
    ] {
        d.ok(&[
            "-q",
            "record",
            "--preset",
            "ideal",
            "--with",
            &with,
            "--excite",
            "random",
            "--duration",
            secs,
            "--seed",
            &s.to_string(),
            "-o",
            name,
        ]);
    }
    let mut args = vec!["-q", "calibrate", "train.parquet"];
    args.extend_from_slice(model_flags);
    args.extend_from_slice(&["-o", "model.json"]);
    d.ok(&args);
}

fn diagnose_json(d: &Dir, model: &str) -> serde_json::Value {
    let r = d.ok(&[
        "diagnose",
        "test.parquet",
        "--model",
        model,
        "--format",
        "json",
    ]);
    serde_json::from_slice(&r.stdout).unwrap()
}

fn mean_nrmse(v: &serde_json::Value) -> f64 {
    let a = v["nrmse_horizon"].as_array().unwrap();
    a.iter().map(|x| x.as_f64().unwrap()).sum::<f64>() / a.len() as f64
}

fn significant(v: &serde_json::Value) -> Vec<String> {
    v["effects"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["significant"].as_bool().unwrap())
        .map(|e| e["name"].as_str().unwrap().to_string())
        .collect()
}

/// The hidden effect is ranked first, and adding it lowers the held-out NRMSE by >= 30 %.
fn hidden(effect: &str, seed: u64) {
    let d = Dir::new();
    setup(&d, effect, seed, &["--preset", "ideal"]);
    let before = diagnose_json(&d, "model.json");
    let top = &before["effects"][0];
    assert_eq!(top["name"], effect, "ranking: {:?}", before["effects"]);
    assert!(top["significant"].as_bool().unwrap());
    assert!(top["p_value"].as_f64().unwrap() <= 0.01);
    let cmd = top["command"].as_str().unwrap();
    assert!(cmd.contains(&format!("--with {effect}")), "{cmd}");
    d.ok(&[
        "-q",
        "calibrate",
        "train.parquet",
        "--model",
        "model.json",
        "--with",
        effect,
        "-o",
        "added.json",
    ]);
    let after = diagnose_json(&d, "added.json");
    let (b, a) = (mean_nrmse(&before), mean_nrmse(&after));
    assert!(a < 0.7 * b, "{effect}: NRMSE {b:.3e} -> {a:.3e}");
}

#[test]
fn hidden_hysteresis_is_named_and_adding_it_lowers_the_error() {
    hidden("hysteresis", 1);
}

#[test]
fn hidden_friction_is_named_and_adding_it_lowers_the_error() {
    hidden("friction", 1);
}

#[test]
fn hidden_slack_is_named_and_adding_it_lowers_the_error() {
    hidden("slack", 1);
}

#[test]
fn control_with_nothing_missing_reports_nothing_and_sees_the_encoder_floor() {
    let d = Dir::new();
    setup(&d, "", 1, &["--preset", "ideal"]);
    let v = diagnose_json(&d, "model.json");
    assert!(significant(&v).is_empty(), "{:?}", v["effects"]);
    let q = v["effects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "quantization")
        .expect("the encoder floor is reported");
    let res = q["estimate"]["resolution_deg"].as_f64().unwrap();
    assert!((res - 0.036).abs() < 1e-6, "resolution {res}");
}

#[test]
fn ladder_finds_two_hidden_effects() {
    let d = Dir::new();
    setup(&d, "friction,thermal", 5, &["--preset", "ideal"]);
    let r = d.ok(&[
        "-q",
        "diagnose",
        "test.parquet",
        "--model",
        "model.json",
        "--ladder",
        "--train",
        "train.parquet",
        "--max-steps",
        "3",
        "--format",
        "json",
        "--plot",
        "ladder.svg",
        "--save-model",
        "final.json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let added: Vec<&str> = v["ladder"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["accepted"].as_bool().unwrap())
        .filter_map(|s| s["added"].as_str())
        .collect();
    assert!(
        added.contains(&"friction") && added.contains(&"thermal"),
        "{added:?}"
    );
    let steps = v["ladder"].as_array().unwrap();
    let first = steps[0]["mean_nrmse"].as_f64().unwrap();
    let last = steps
        .iter()
        .rev()
        .find(|s| s["accepted"].as_bool().unwrap())
        .unwrap()["mean_nrmse"]
        .as_f64()
        .unwrap();
    assert!(last < 0.5 * first, "{first} -> {last}");
    let svg = std::fs::read_to_string(d.path("ladder.svg")).unwrap();
    assert!(svg.starts_with("<?xml") && svg.contains("</svg>"));
    let m = std::fs::read_to_string(d.path("final.json")).unwrap();
    assert!(m.contains("\"pam-physics\""));
}

#[test]
fn bad_models_and_data_give_one_line_errors() {
    let d = Dir::new();
    d.ok(&[
        "-q",
        "record",
        "--preset",
        "ideal",
        "--excite",
        "random",
        "--duration",
        "6",
        "-o",
        "t.parquet",
    ]);
    std::fs::write(d.path("junk.json"), "{ not json").unwrap();
    std::fs::write(d.path("foreign.json"), r#"{"format": "other"}"#).unwrap();
    std::fs::write(
        d.path("v9.json"),
        r#"{"format": "pam-physics", "version": 9}"#,
    )
    .unwrap();
    for (model, msg) in [
        ("junk.json", "not a model file"),
        ("foreign.json", "unknown model format"),
        ("v9.json", "version 9 is not supported"),
        ("missing.json", "cannot read"),
    ] {
        let r = d.run(&["diagnose", "t.parquet", "--model", model, "-o", "rep.txt"]);
        assert_eq!(r.code, 1, "{model}");
        assert!(
            r.stderr.contains(model) && r.stderr.contains(msg),
            "{}",
            r.stderr
        );
        assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
        assert!(!d.path("rep.txt").exists());
    }
    for (free, msg) in [
        ("viscous.nothing", "no parameter `nothing`"),
        ("friction.coulomb", "--with friction"),
    ] {
        let r = d.run(&[
            "calibrate",
            "t.parquet",
            "--preset",
            "ideal",
            "--free",
            free,
            "-o",
            "m.json",
        ]);
        assert_eq!(r.code, 1);
        assert!(r.stderr.contains(msg), "{}", r.stderr);
        assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
        assert!(!d.path("m.json").exists());
    }
    // Too short for the diagnosis: named, no report written.
    d.ok(&[
        "-q",
        "calibrate",
        "t.parquet",
        "--preset",
        "ideal",
        "--max-iter",
        "2",
        "-o",
        "m.json",
    ]);
    d.ok(&[
        "-q",
        "record",
        "--preset",
        "ideal",
        "--excite",
        "random",
        "--duration",
        "2",
        "-o",
        "s.parquet",
    ]);
    let r = d.run(&[
        "diagnose",
        "s.parquet",
        "--model",
        "m.json",
        "-o",
        "rep.txt",
    ]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.contains("s.parquet") && r.stderr.contains("usable rows"),
        "{}",
        r.stderr
    );
    assert!(!d.path("rep.txt").exists());
}
