//! The diagnosis loop through the binary: data with a hidden effect, a model calibrated
//! without it, `pam diagnose` naming it, `pam calibrate --with` adding it and the held-out
//! error falling; a control case; the ladder on two hidden effects; bad input.

use crate::common::Dir;

/// Records train (40 s) and test (30 s, another seed) recordings of the ideal plant with
/// sensor effects and `extra` effects on, then calibrates a model with `model_flags`.
fn setup(d: &Dir, extra: &str, seed: u64, model_flags: &[&str]) {
    setup_secs(d, extra, seed, model_flags, "40", "30");
}

/// [`setup`] with `train_s` seconds of training and `test_s` of test data.
fn setup_secs(d: &Dir, extra: &str, seed: u64, model_flags: &[&str], train_s: &str, test_s: &str) {
    let with = if extra.is_empty() {
        "quantization,pressure_noise".to_string()
    } else {
        format!("quantization,pressure_noise,{extra}")
    };
    for (name, secs, s) in [
        ("train.parquet", train_s, seed),
        ("test.parquet", test_s, seed + 100),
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
    // One start: on pam's own arm the first ends at the best (the starts are tested on
    // the second simulator, where it does not).
    let mut args = vec!["-q", "calibrate", "train.parquet", "--starts", "1"];
    args.extend_from_slice(model_flags);
    args.extend_from_slice(&["-o", "model.json"]);
    d.ok(&args);
}

/// `pam diagnose` on the test recording, every candidate refitted on the model's own
/// training recording (unless `extra` says otherwise).
fn diagnose_json_with(d: &Dir, model: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "diagnose",
        "test.parquet",
        "--model",
        model,
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    let r = d.ok(&args);
    serde_json::from_slice(&r.stdout).unwrap()
}

fn diagnose_json(d: &Dir, model: &str) -> serde_json::Value {
    diagnose_json_with(d, model, &[])
}

/// The mean over joints of a diagnosis's per-joint NRMSE `key`.
fn mean_of(v: &serde_json::Value, key: &str) -> f64 {
    let a = v[key].as_array().unwrap();
    a.iter().map(|x| x.as_f64().unwrap()).sum::<f64>() / a.len() as f64
}

fn mean_nrmse(v: &serde_json::Value) -> f64 {
    mean_of(v, "nrmse_horizon")
}

/// Runs a printed `pam ...` command line in `d`, as printed.
fn run_printed(d: &Dir, cmd: &str) {
    let words: Vec<&str> = cmd.split_whitespace().skip(1).collect();
    d.ok(&[&["-q"], &words[..]].concat());
}

/// Runs the printed `calibrate` command `cmd` that adds `name` to a calibrated model: the
/// report (stderr) lists four fits (default and weak strength, each staged and in one stage
/// from the model, as the diagnosis refitted it) and keeps the one of lowest cost, whose
/// cost the model file `added` records.
fn kept_the_lowest_cost(d: &Dir, cmd: &str, name: &str, added: &str) {
    let words: Vec<&str> = cmd.split_whitespace().skip(1).collect();
    let report = d.ok(&words).stderr;
    let line = report
        .lines()
        .find(|l| l.starts_with(&format!("{name} started at default strength")))
        .unwrap_or_else(|| panic!("no starts line in\n{report}"));
    let costs: Vec<f64> = line
        .split("cost ")
        .skip(1)
        .map(|c| c.split([')', ',']).next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(costs.len(), 4, "{line}");
    assert!(
        line.contains(", staged; in one stage from the model"),
        "{line}"
    );
    let kept = line.rsplit(": kept ").next().unwrap();
    let k = [
        "at default strength, staged",
        "weak, staged",
        "at default strength, in one stage",
        "weak, in one stage",
    ]
    .iter()
    .position(|l| *l == kept)
    .unwrap_or_else(|| panic!("kept what? {line}"));
    let min = costs.iter().cloned().fold(f64::INFINITY, f64::min);
    assert_eq!(costs[k], min, "{line}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path(added)).unwrap()).unwrap();
    let cost = m["fit"]["cost"].as_f64().unwrap();
    assert!((cost - min).abs() <= 1e-4 * min, "{cost} vs {line}");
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

/// The hidden effect (`NAME` or `NAME=STRENGTH`) is the one flagged by its refit (Holm p <=
/// 0.01), the printed command adds it and the held-out horizon NRMSE falls by at least
/// `fall`; with `again`, the new model is diagnosed with every candidate refitted and nothing
/// is flagged.
fn hidden(
    effect: &str,
    seed: u64,
    model_flags: &[&str],
    fall: f64,
    again: bool,
) -> serde_json::Value {
    let d = Dir::new();
    setup(&d, effect, seed, model_flags);
    let name = effect.split('=').next().unwrap();
    let before = diagnose_json(&d, "model.json");
    assert_eq!(before["decided_by"], "refit");
    assert_eq!(significant(&before), [name], "{:?}", before["refit"]);
    // `setup` calibrates from one start, which the report says.
    assert_eq!(before["refit"]["base_starts"], 1);
    let top = &before["effects"][0];
    assert_eq!(top["name"], name);
    assert!(top["p_value"].as_f64().unwrap() <= 0.01);
    let refit = &before["refit"]["candidates"][0];
    assert_eq!(refit["effect"], name);
    assert!(refit["gain"].as_f64().unwrap() > 0.2, "{refit}");
    // The remedy, structured, and its printed command, run as printed.
    let remedy = &top["remedy"];
    assert_eq!(remedy["adds"], name);
    assert_eq!(remedy["train"], "train.parquet");
    assert_eq!(remedy["model"], "model.json");
    assert_eq!(remedy["refit"]["with"], "calibrate");
    let cmd = top["command"].as_str().unwrap();
    assert_eq!(
        cmd,
        format!(
            "pam calibrate train.parquet --model model.json --with {name} -o model+{name}.json"
        )
    );
    let added = format!("model+{name}.json");
    kept_the_lowest_cost(&d, cmd, name, &added);
    let after = if again {
        diagnose_json(&d, &added)
    } else {
        diagnose_json_with(&d, &added, &["--no-refit"])
    };
    let (b, a) = (mean_nrmse(&before), mean_nrmse(&after));
    assert!(a < (1.0 - fall) * b, "{effect}: NRMSE {b:.3e} -> {a:.3e}");
    // Once added, it is no longer a candidate, and nothing else is flagged.
    assert!(significant(&after).is_empty(), "{:?}", after["effects"]);
    before
}

const IDEAL: &[&str] = &["--preset", "ideal"];

#[test]
fn hidden_hysteresis_is_named_and_adding_it_lowers_the_error() {
    hidden("hysteresis", 1, IDEAL, 0.5, true);
}

#[test]
fn hidden_friction_is_named_and_adding_it_lowers_the_error() {
    hidden("friction", 1, IDEAL, 0.3, false);
}

// Slack, thermal drift, viscous damping and drag on pam's plant are measured through the
// binary in results/confusion*.md (scripts/confusion.sh); each costs a minute here, so CI
// runs three (and thermal drift on the second simulator, below).

#[test]
fn hidden_delay_is_named_with_its_size_and_adding_it_lowers_the_error() {
    // The learned valve lags take up part of a dead time in the base, so adding it lowers the
    // held-out error less than the validation gain (80 %) says: 20 % on this recording.
    let v = hidden("delay", 2, IDEAL, 0.15, false);
    // The plant's dead time is 12 ms, found off the 1 ms grid of the integrator.
    let ms = v["effects"][0]["estimate"]["delay.delay_ms"]
        .as_f64()
        .unwrap();
    assert!((8.0..=16.0).contains(&ms), "delay estimate {ms} ms");
    assert!(ms.fract() != 0.0, "{ms}");
}

#[test]
fn control_with_nothing_missing_reports_nothing_and_sees_the_encoder_floor() {
    let d = Dir::new();
    setup(&d, "", 1, &["--preset", "ideal"]);
    let v = diagnose_json(&d, "model.json");
    assert_eq!(v["decided_by"], "refit");
    // The refit check's level by default: Holm-corrected, 0.05 bounds the any-flag rate.
    assert_eq!(v["refit"]["alpha"], 0.05);
    assert!(significant(&v).is_empty(), "{:?}", v["refit"]);
    assert!(v["base_misfit"].is_null(), "{}", v["base_misfit"]);
    // Every candidate judged but two_link ended its fit at or below the base it nests, or
    // gains on the validation split (a fit stopped above it that predicts worse is listed
    // as failed, saying so).
    let base_fit = mean_of(&v["refit"], "base_fit_nrmse");
    for c in v["refit"]["candidates"].as_array().unwrap() {
        if c["effect"] != "two_link" {
            let gain = c["gain"].as_f64().unwrap();
            assert!(
                mean_of(c, "fit_nrmse") <= base_fit * 1.01 || gain > 0.0,
                "{c}"
            );
        }
    }
    for f in v["refit"]["failed"].as_array().unwrap() {
        assert!(
            f[1].as_str().unwrap().contains("stopped above the base"),
            "{f}"
        );
    }
    // The screen alone decides nothing, and says so.
    let s = diagnose_json_with(&d, "model.json", &["--no-refit"]);
    assert_eq!(s["decided_by"], "none");
    assert!(significant(&s).is_empty());
    assert!(s["refit"].is_null());
    let q = v["effects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "quantization")
        .expect("the encoder floor is reported");
    let res = q["estimate"]["resolution_deg"].as_f64().unwrap();
    assert!((res - 0.036).abs() < 1e-6, "resolution {res}");
    // The plot as PNG, drawn in-process (no program or font of the machine), and a plot name
    // of another kind refused before any work.
    let args = [
        "-q",
        "diagnose",
        "test.parquet",
        "--model",
        "model.json",
        "--no-refit",
    ];
    let r = d.run(&[&args[..], &["--plot", "d.jpg"]].concat());
    assert_eq!(r.code, 1);
    assert!(
        r.stderr
            .contains("--plot d.jpg: the name must end in .svg or .png"),
        "{}",
        r.stderr
    );
    assert!(!d.path("d.jpg").exists());
    let plot = |name: &str| {
        d.ok(&[&args[..], &["--plot", name, "-o", "r.txt"]].concat());
        std::fs::read(d.path(name)).unwrap()
    };
    let png = plot("d.png");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "PNG signature");
    assert_eq!(&png[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes(b.try_into().unwrap());
    let (w, h) = (be(&png[16..20]), be(&png[20..24]));
    // Twice the SVG's size: the same figure written as SVG says how big it is.
    let svg = String::from_utf8(plot("d.svg")).unwrap();
    let size = |a: &str| -> f64 {
        let k = svg.find(&format!(" {a}=\"")).unwrap() + a.len() + 3;
        svg[k..k + svg[k..].find('"').unwrap()].parse().unwrap()
    };
    assert_eq!(
        (w, h),
        (
            (2.0 * size("width")).ceil() as u32,
            (2.0 * size("height")).ceil() as u32
        )
    );
    assert!(png.len() > 50_000, "{} bytes", png.len());
    // Same figure, same bytes.
    assert_eq!(plot("d2.png"), png);
    // Nothing flagged, and the figure says so.
    assert!(
        svg.contains(">nothing flagged ("),
        "no 'nothing flagged' in the plot"
    );
}

/// A GP model is diagnosed too, and its ladder refits it with the features that carry each
/// candidate: every kept step lowers the held-out one-step error, and the final model is a
/// GP model file that the other subcommands read. (The GP's screen decides from pam's own
/// signatures, so which features it adds is not the point here; on this delayed plant it
/// adds lagged pressures. On hysteresis data it now adds nothing: the velocity terms of
/// friction and drag need dq columns the recording lacks, and with drag's family removed
/// the missing state is no longer significant.)
#[test]
fn gp_ladder_refits_with_features_and_lowers_the_error() {
    let d = Dir::new();
    setup(&d, "delay", 1, IDEAL);
    d.ok(&[
        "-q",
        "fit-gp",
        "train.parquet",
        "--features",
        "s4",
        "-n",
        "200",
        "--seed",
        "1",
        "-o",
        "gp.json",
    ]);
    let r = d.ok(&[
        "-q",
        "diagnose",
        "test.parquet",
        "--model",
        "gp.json",
        "--ladder",
        "--train",
        "train.parquet",
        "--format",
        "json",
        "--save-model",
        "gp-final.json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let steps = v["ladder"].as_array().unwrap();
    let kept: Vec<&serde_json::Value> = steps
        .iter()
        .filter(|s| s["accepted"].as_bool().unwrap())
        .collect();
    assert!(kept.len() >= 2, "no step kept: {steps:?}");
    for w in kept.windows(2) {
        let (a, b) = (
            w[0]["mean_nrmse"].as_f64().unwrap(),
            w[1]["mean_nrmse"].as_f64().unwrap(),
        );
        assert!(b < 0.98 * a, "a kept step must lower the error: {a} -> {b}");
    }
    let m = std::fs::read_to_string(d.path("gp-final.json")).unwrap();
    let mv: serde_json::Value = serde_json::from_str(&m).unwrap();
    assert_eq!(mv["format"], "pam-model");
    let orig: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path("gp.json")).unwrap()).unwrap();
    let (f0, f1) = (
        orig["features"].as_str().unwrap(),
        mv["features"].as_str().unwrap(),
    );
    assert!(f1.starts_with(f0) && f1.len() > f0.len(), "{f0} -> {f1}");
    // The refitted model is a model file like any other.
    d.ok(&["eval-nrmse", "test.parquet", "--model", "gp-final.json"]);
}

/// The text of the plot's `<text>` elements, in order.
fn svg_texts(svg: &str) -> Vec<String> {
    let unescape = |t: &str| {
        t.replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&amp;", "&")
    };
    svg.lines()
        .filter(|l| l.starts_with("<text") && l.ends_with("</text>"))
        .map(|l| unescape(&l[l.find('>').unwrap() + 1..l.len() - 7]))
        .collect()
}

/// The diagnose plot carries the report: the flagged effects in rank order with their p and
/// size as the JSON report gives them, each error panel named after its prediction, the
/// worst windows, and the ladder.
fn plot_shows_the_report(svg: &str, v: &serde_json::Value) {
    let texts = svg_texts(svg);
    let effects = v["effects"].as_array().unwrap();
    let flagged: Vec<(usize, &serde_json::Value)> = effects
        .iter()
        .enumerate()
        .filter(|(_, e)| e["significant"].as_bool().unwrap())
        .collect();
    assert!(!flagged.is_empty());
    let head = texts
        .iter()
        .position(|t| t == "rank")
        .expect("the effects table");
    assert_eq!(
        texts[head + 1..head + 5],
        ["effect", "p", "size", "gain (fall of the validation error)"]
    );
    for (row, (k, e)) in flagged.iter().enumerate() {
        let cells = &texts[head + 5 + 5 * row..head + 10 + 5 * row];
        assert_eq!(cells[0], format!("{}.", k + 1));
        assert_eq!(cells[1], e["name"].as_str().unwrap());
        assert_eq!(cells[2], format!("{:.3}", e["p_value"].as_f64().unwrap()));
        let size: Vec<String> = e["estimate"]
            .as_object()
            .unwrap()
            .iter()
            .filter(|(k, _)| *k != "explained_fraction")
            .map(|(k, x)| format!("{k} {:.3}", x.as_f64().unwrap()))
            .collect();
        assert!(!size.is_empty());
        assert_eq!(cells[3], size.join(", "));
        assert_eq!(cells[4], format!("{:.3}", e["score"].as_f64().unwrap()));
    }
    let first = flagged[0].1["command"].as_str().unwrap();
    assert!(texts.contains(&format!("add the first: {first}")));
    let h = v["horizon"].as_u64().unwrap();
    for j in 0..4 {
        let title = format!("joint {j}: {h}-step prediction error (rad)");
        assert!(texts.contains(&title), "no '{title}'");
    }
    let windows = v["worst_windows"].as_array().unwrap().len();
    assert!(windows > 0);
    for k in 1..=windows {
        // Labelled over each joint's angle panel.
        assert_eq!(texts.iter().filter(|t| **t == format!("#{k}")).count(), 4);
    }
    assert!(texts.iter().any(|t| t.starts_with("ladder: held-out")));
    assert_eq!(
        svg.matches("class=\"bar\"").count(),
        v["ladder"].as_array().unwrap().len()
    );
}

/// Two hidden effects, friction and thermal drift: the ladder adds both before anything
/// else (and checks the first again after the second) and the held-out error falls at each
/// step. A minute of each: the drift builds up over
/// the recording (with 40 s of training the validation split's last 12 s show too little of
/// it to be significant, and a 30 s test from cold barely shows it).
#[test]
fn ladder_finds_two_hidden_effects() {
    let d = Dir::new();
    setup_secs(
        &d,
        "friction,thermal",
        5,
        &["--preset", "ideal"],
        "60",
        "60",
    );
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
        "2",
        "--format",
        "json",
        "--plot",
        "ladder.svg",
        "--save-model",
        "final.json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let steps = v["ladder"].as_array().unwrap();
    let accepted: Vec<&serde_json::Value> = steps
        .iter()
        .filter(|s| s["accepted"].as_bool().unwrap())
        .collect();
    let added: Vec<&str> = accepted
        .iter()
        .filter_map(|s| s["added"].as_str())
        .collect();
    assert!(added.len() >= 2, "{added:?}");
    let mut first_two = added[..2].to_vec();
    first_two.sort();
    assert_eq!(first_two, ["friction", "thermal"], "{added:?}");
    // The held-out error falls at every addition, by a third overall; a removal (an
    // effect added before that no longer passes) names one the ladder added, and is not
    // offered again.
    let err = |s: &serde_json::Value| s["mean_nrmse"].as_f64().unwrap();
    for w in accepted.windows(2) {
        if w[1]["added"].is_string() {
            assert!(err(w[1]) < err(w[0]), "{} -> {}", err(w[0]), err(w[1]));
        } else {
            let r = w[1]["removed"].as_str().expect("an addition or a removal");
            assert!(added.contains(&r), "{r} removed, {added:?} added");
            assert_eq!(added.iter().filter(|a| **a == r).count(), 1, "{added:?}");
        }
    }
    let (first, last) = (err(accepted[0]), err(accepted[accepted.len() - 1]));
    assert!(last < 0.67 * first, "{first} -> {last}");
    let svg = std::fs::read_to_string(d.path("ladder.svg")).unwrap();
    assert!(svg.starts_with("<?xml") && svg.contains("</svg>"));
    plot_shows_the_report(&svg, &v);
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

/// Records `pam-sim2` training (`train_s` seconds, seed s) and test (30 s, seed s + 100, the
/// same robot) data with `hidden` effects, and calibrates a model with `model_flags`.
fn setup_sim2(d: &Dir, hidden: &[&str], seed: u64, train_s: &str, model_flags: &[&str]) {
    for (name, secs, s) in [
        ("train.csv", train_s, seed),
        ("test.parquet", "30", seed + 100),
    ] {
        let csv = name.replace(".parquet", ".csv");
        let (s, a) = (s.to_string(), seed.to_string());
        let mut args = vec!["--seed", &s, "--arm-seed", &a, "--duration", secs];
        for h in hidden {
            args.extend_from_slice(&["--hidden", h]);
        }
        args.extend_from_slice(&["-o", &csv]);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_pam-sim2"))
            .args(&args)
            .current_dir(d.0.path())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        if name.ends_with(".parquet") {
            d.ok(&["-q", "convert", &csv, "-o", name]);
        }
    }
    let mut args = vec!["-q", "calibrate", "train.csv"];
    args.extend_from_slice(model_flags);
    args.extend_from_slice(&["-o", "model.json"]);
    d.ok(&args);
}

/// On the second simulator (written apart from src/plant), whose shoulder and elbow are a
/// coupled two-link arm, a model of independent joints has `two_link` named as missing, and
/// adding it as printed lowers the held-out error by more than half.
#[test]
fn sim2_arm_is_found_to_be_a_two_link_arm() {
    let d = Dir::new();
    setup_sim2(&d, &[], 1, "40", IDEAL);
    named_alone_and_added(&d, "two_link", 0.5);
}

/// One staged fit can stop far from the best: on the second simulator with tendon play
/// (seed 2, 60 s), the mechanics stage from the nominal arm stops after a few iterations,
/// and the fit ends with an inertia at its bound and force-velocity doing the damping's
/// work, at ten times the 25-step error another start of a plausible size reaches. `pam
/// calibrate` (three starts by default) finishes the start that predicts best after the
/// first stages and the nominal one, keeps the better, and the model file records every
/// start.
#[test]
fn sim2_a_stranded_start_is_left_for_a_better_one() {
    let d = Dir::new();
    setup_sim2(
        &d,
        &["slack"],
        2,
        "60",
        &["--preset", "ideal", "--with", "two_link,air"],
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path("model.json")).unwrap()).unwrap();
    let starts = m["fit"]["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 3);
    let mean = |v: &serde_json::Value| {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum::<f64>()
            / 4.0
    };
    // After the pneumatic and mechanical stages, the nominal start predicts several times
    // worse than the best; both ran the last stages, the nominal one ending (as one start
    // alone would) at several times the kept model's error.
    let screens: Vec<f64> = starts.iter().map(|s| mean(&s["screen"])).collect();
    let kept = mean(&m["fit"]["nrmse_horizon"]);
    let chosen: Vec<usize> = (0..3)
        .filter(|&k| starts[k]["chosen"].as_bool().unwrap())
        .collect();
    assert_eq!(chosen.len(), 1, "{starts:?}");
    let best = screens[chosen[0]];
    assert!(screens.iter().all(|&e| e >= best), "{screens:?}");
    assert!(screens[0] > 4.0 * best && chosen[0] != 0, "{screens:?}");
    assert_eq!(mean(&starts[chosen[0]]["nrmse_horizon"]), kept);
    assert!(mean(&starts[0]["nrmse_horizon"]) > 4.0 * kept, "{starts:?}");
    // Its end is as good as on this robot without the play (about 7e-3 at 25 steps).
    assert!(kept < 1.2e-2, "{kept}");
}

/// `name` is the one effect flagged on `model.json`, and its printed command lowers the
/// held-out horizon NRMSE below `keep` times the base's. Returns the diagnosis.
fn named_alone_and_added(d: &Dir, name: &str, keep: f64) -> serde_json::Value {
    let before = diagnose_json(d, "model.json");
    assert_eq!(significant(&before), [name], "{:?}", before["refit"]);
    // `setup_sim2` calibrates with pam's default starts.
    assert_eq!(before["refit"]["base_starts"], 3);
    run_printed(d, before["effects"][0]["command"].as_str().unwrap());
    let after = diagnose_json_with(d, &format!("model+{name}.json"), &["--no-refit"]);
    let (b, a) = (mean_nrmse(&before), mean_nrmse(&after));
    assert!(a < keep * b, "NRMSE {b:.3e} -> {a:.3e}");
    before
}

/// On the second simulator with its two-link arm in the base model, its hidden Stribeck
/// friction (a smooth law unlike pam's Karnopp friction) is the one effect named, and adding
/// pam's friction lowers the held-out error. On this robot (the confusion matrix's case
/// `friction 1.0 1`) braid hysteresis gains more on the validation split, not told apart from
/// friction, but only at its lower length bound, where Dahl's model is a Coulomb friction:
/// the report names friction and says why.
#[test]
fn sim2_hidden_friction_is_named_on_a_two_link_base() {
    let d = Dir::new();
    setup_sim2(
        &d,
        &["friction"],
        1,
        "60",
        &["--preset", "ideal", "--with", "two_link,air"],
    );
    let v = named_alone_and_added(&d, "friction", 0.85);
    let up = &v["refit"]["runner_up"];
    assert_eq!(up["effect"], "hysteresis", "{up}");
    assert_eq!(up["told_apart"], false, "{up}");
    let why = up["named_instead"].as_str().unwrap_or_default();
    assert!(why.contains("hysteresis.length_scale"), "{up}");
}

/// On the second simulator the rubber of each muscle is warmed by the air flowing through its
/// port and then contracts further (its free contraction grows), where pam's plant warms it
/// by pneumatic work and has it pull less. pam's thermal family (both heat sources, both ways
/// of acting, time constant free) is the one effect named, its time constant is that of the
/// simulator's muscles (36-51 s for this robot; pam's default 200 s) and adding it as printed
/// lowers the held-out error.
#[test]
fn sim2_hidden_thermal_drift_is_named_with_its_time_constant() {
    let d = Dir::new();
    setup_sim2(
        &d,
        &["thermal"],
        1,
        "60",
        &["--preset", "ideal", "--with", "two_link,air"],
    );
    let v = named_alone_and_added(&d, "thermal", 0.95);
    let tau = v["refit"]["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["effect"] == "thermal")
        .unwrap()["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "thermal.time_constant")
        .unwrap()["value"]
        .as_f64()
        .unwrap();
    assert!((25.0..=75.0).contains(&tau), "time constant {tau} s");
}

/// On the second simulator each braid follows a Bouc-Wen law of its own shape (for this robot
/// beta 0.55-0.90 and n 1.02-2.00 over the eight muscles; pam's default is Dahl's, beta = n =
/// 1). `--with hysteresis` fits Dahl's shape; refining that model with `--free
/// hysteresis.shape,hysteresis.exponent` moves both into the robot's range, each with a
/// standard deviation that excludes Dahl's.
#[test]
fn sim2_bouc_wen_shape_is_refined_into_the_robots_range() {
    let d = Dir::new();
    setup_sim2(
        &d,
        &["hysteresis=2"],
        1,
        "60",
        &["--preset", "ideal", "--with", "two_link,air,hysteresis"],
    );
    // A model file's plant, read as pam reads it.
    let hysteresis = |file: &str, param: &str| {
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.path(file)).unwrap()).unwrap();
        pam::plant::PlantConfig::from_toml(m["plant"].as_str().unwrap())
            .unwrap()
            .scalar("hysteresis", param)
    };
    assert_eq!(hysteresis("model.json", "shape"), 1.0);
    assert_eq!(hysteresis("model.json", "exponent"), 1.0);
    // The report (on stderr) lists each free parameter: name, value, standard deviation.
    let out = d
        .ok(&[
            "calibrate",
            "train.csv",
            "--model",
            "model.json",
            "--free",
            "hysteresis.shape,hysteresis.exponent",
            "-o",
            "bw.json",
        ])
        .stderr;
    let row = |name: &str| -> (f64, f64) {
        let line = out
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no {name} in\n{out}"));
        let v: Vec<f64> = line
            .split_whitespace()
            .skip(1)
            .take(2)
            .map(|x| x.parse().unwrap())
            .collect();
        (v[0], v[1])
    };
    let (beta, beta_sd) = row("hysteresis.shape");
    let (n, n_sd) = row("hysteresis.exponent");
    assert!(
        (0.55..=0.95).contains(&beta) && beta + 2.0 * beta_sd < 1.0,
        "beta {beta} +- {beta_sd}"
    );
    assert!(
        (1.1..=2.0).contains(&n) && n - 2.0 * n_sd > 1.0,
        "n {n} +- {n_sd}"
    );
    // The model file holds them, and nothing else moved.
    assert!((hysteresis("bw.json", "shape") - beta).abs() <= 1e-4 * beta);
    assert!((hysteresis("bw.json", "exponent") - n).abs() <= 1e-4 * n);
    assert_eq!(
        hysteresis("bw.json", "friction"),
        hysteresis("model.json", "friction")
    );
}

/// On the second simulator, whose encoders report the angles late (its `sensor_delay`, here
/// twice its 4-9 ms draw), `--with encoder_delay` fits the simulator's latency (the angles
/// lagging the measured pressures, in equations of pam's own) and lowers the held-out error
/// by a quarter.
#[test]
fn sim2_encoder_latency_is_fitted_and_lowers_the_error() {
    let d = Dir::new();
    setup_sim2(
        &d,
        &["sensor_delay=2"],
        1,
        "60",
        &["--preset", "ideal", "--with", "two_link,air"],
    );
    d.ok(&[
        "-q",
        "calibrate",
        "train.csv",
        "--model",
        "model.json",
        "--with",
        "encoder_delay",
        "-o",
        "lagged.json",
    ]);
    let err = |m: &str| mean_nrmse(&diagnose_json_with(&d, m, &["--no-refit"]));
    let (b, a) = (err("model.json"), err("lagged.json"));
    assert!(a < 0.85 * b, "NRMSE {b:.3e} -> {a:.3e}");
    // The simulator writes its draw as `# sensor_delay.ms = 5.42219 ms` (before the strength);
    // the model file's plant (TOML) has the fitted `delay_ms` under `[effects.encoder_delay]`.
    let train = std::fs::read_to_string(d.path("train.csv")).unwrap();
    let drawn: f64 = train
        .lines()
        .find_map(|l| l.strip_prefix("# sensor_delay.ms = "))
        .and_then(|l| l.trim_end_matches(" ms").parse().ok())
        .unwrap();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path("lagged.json")).unwrap()).unwrap();
    let plant = m["plant"].as_str().unwrap();
    let ms: f64 = plant
        .split("[effects.encoder_delay]")
        .nth(1)
        .and_then(|t| t.lines().find_map(|l| l.strip_prefix("delay_ms = ")))
        .and_then(|v| v.parse().ok())
        .unwrap();
    let want = 2.0 * drawn;
    assert!(
        (ms - want).abs() < 0.25 * want,
        "latency {ms} ms against {want} ms"
    );
}

/// On the second simulator, whose valves move compressible air (orifice flow, volume change
/// with contraction, in equations of its own), a base with `air` predicts the held-out data
/// better than the same base without it, and its fitted parameters are determined.
#[test]
fn sim2_pneumatics_are_fitted_better_with_air() {
    let d = Dir::new();
    setup_sim2(
        &d,
        &[],
        1,
        "40",
        &["--preset", "ideal", "--with", "two_link"],
    );
    d.ok(&[
        "-q",
        "calibrate",
        "train.csv",
        "--preset",
        "ideal",
        "--with",
        "two_link,air",
        "-o",
        "air.json",
    ]);
    let without = diagnose_json_with(&d, "model.json", &["--no-refit"]);
    let with = diagnose_json_with(&d, "air.json", &["--no-refit"]);
    let (b, a) = (
        mean_of(&without, "nrmse_free_run"),
        mean_of(&with, "nrmse_free_run"),
    );
    assert!(a < 0.95 * b, "free-run NRMSE {b:.3e} -> {a:.3e}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.0.path().join("air.json")).unwrap())
            .unwrap();
    let vent = m["free"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "air.vent_ratio")
        .unwrap();
    let std = vent["std"].as_f64().unwrap();
    assert!(std < 0.2, "{vent}");
}
