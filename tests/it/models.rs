//! Model files a user can write: every field that is read is validated (one-line errors
//! through the binary), each value has one source of truth (a file read and written again is
//! the same file), and a seeded fuzz of physics and GP model files never panics, neither on
//! reading nor when the model that was accepted is used on data.

use serde_json::Value;

use crate::common::Dir;
use pam::diagnose::Model;
use pam::rng::Rng;

/// Training data, a calibrated physics model and a small GP model, made by the binary.
fn models(d: &Dir) -> (String, String) {
    d.ok(&[
        "-q",
        "record",
        "--preset",
        "ideal",
        "--excite",
        "random",
        "--duration",
        "6",
        "--seed",
        "1",
        "-o",
        "train.parquet",
    ]);
    d.ok(&[
        "-q",
        "calibrate",
        "train.parquet",
        "--preset",
        "ideal",
        "--max-iter",
        "2",
        "-o",
        "physics.json",
    ]);
    d.ok(&[
        "-q",
        "fit-gp",
        "train.parquet",
        "--features",
        "s1",
        "-n",
        "20",
        "--restarts",
        "0",
        "-o",
        "gp.json",
    ]);
    (
        std::fs::read_to_string(d.path("physics.json")).unwrap(),
        std::fs::read_to_string(d.path("gp.json")).unwrap(),
    )
}

fn edited(text: &str, edit: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(text).unwrap();
    edit(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn hand_edited_model_files_get_one_line_errors() {
    let d = Dir::new();
    let (phys, gp) = models(&d);
    // Read back and written again, a model file is the same bytes: no value has a copy
    // that could disagree.
    let m = Model::from_json(&phys).unwrap();
    assert_eq!(m.to_json(), phys);
    let g = Model::from_json(&gp).unwrap();
    assert_eq!(g.to_json(), gp);

    let first_free = |v: &mut Value| v["free"][0].clone();
    assert!(first_free(&mut serde_json::from_str(&phys).unwrap())["name"].is_string());
    let cases: Vec<(String, &str)> = vec![
        (
            edited(&phys, |v| v["free"][0]["name"] = "warp.speed".into()),
            "unknown effect `warp`",
        ),
        (
            edited(&phys, |v| v["free"][0]["name"] = "viscous.grip[0]".into()),
            "has no parameter `grip`",
        ),
        (
            edited(&phys, |v| {
                v["free"][0]["name"] = "viscous.damping[9]".into()
            }),
            "index 9 out of range",
        ),
        (
            edited(&phys, |v| v["free"][0]["name"] = "viscous.damping".into()),
            "names 4 parameters",
        ),
        (
            edited(&phys, |v| {
                v["free"][0]["name"] = "hysteresis.friction".into()
            }),
            "switched off",
        ),
        (
            edited(&phys, |v| v["free"][0]["value"] = 3.0.into()),
            "unknown field `value`",
        ),
        (
            edited(&phys, |v| v["free"][0]["std"] = (-1.0).into()),
            "std -1",
        ),
        (
            edited(&phys, |v| {
                let f = v["free"][0].clone();
                v["free"].as_array_mut().unwrap().push(f);
            }),
            "named twice",
        ),
        (edited(&phys, |v| v["cutoff_hz"] = 0.0.into()), "cutoff_hz"),
        (edited(&phys, |v| v["horizon"] = 0.into()), "horizon"),
        (edited(&gp, |v| v["kind"] = "nn".into()), "kind `nn`"),
        (
            edited(&gp, |v| v["joints"][0]["inputs"][0] = "q_9[t]".into()),
            "are not those of features",
        ),
        (
            edited(&gp, |v| v["joints"][0]["target_column"] = "q_3".into()),
            "target `q_3`",
        ),
        (
            edited(&gp, |v| v["joints"][1]["joint"] = 0.into()),
            "given twice",
        ),
        (
            edited(&gp, |v| v["joints"][0]["x_std"][0] = 0.0.into()),
            "x_std finite and positive",
        ),
        (
            edited(&gp, |v| {
                let l = v["joints"][0]["gp"]["lml"].as_f64().unwrap();
                v["joints"][0]["gp"]["lml"] = (l + 1.0).into();
            }),
            "stored lml",
        ),
    ];
    for (k, (text, needle)) in cases.iter().enumerate() {
        let name = format!("bad{k}.json");
        d.write(&name, text.as_bytes());
        for args in [
            &["diagnose", "train.parquet", "--model", &name][..],
            &[
                "calibrate",
                "train.parquet",
                "--model",
                &name,
                "-o",
                "out.json",
            ],
        ] {
            let is_gp = text.contains("pam-model");
            if is_gp && args[0] == "calibrate" {
                continue;
            }
            let r = d.run(args);
            assert_eq!(r.code, 1, "{needle}: {}", r.stderr);
            assert_eq!(r.stderr.lines().count(), 1, "{needle}: {}", r.stderr);
            assert!(
                r.stderr.starts_with(&format!("pam: error: {name}: ")),
                "{}",
                r.stderr
            );
            assert!(r.stderr.contains(needle), "`{needle}` in {}", r.stderr);
            assert!(!d.path("out.json").exists());
        }
    }
}

/// One random change somewhere in a JSON tree: a number made extreme, a string replaced by
/// a plausible wrong name, a key removed or added, an array cut or grown, a type changed.
fn mutate(v: &mut Value, rng: &mut Rng, depth: usize) {
    const NUMBERS: [f64; 9] = [0.0, -1.0, 1e308, -1e308, 1e-308, 4e9, 0.5, 1e6, -0.0];
    const STRINGS: [&str; 10] = [
        "",
        "bogus",
        "q_9[t]",
        "arm.inertia[7]",
        "delay.delay_ms",
        "nn",
        "se",
        "viscous.damping[0]",
        "p[t], p_des[t-1]",
        "[effects.delay]\nenabled = true\ndelay_ms = 1e308\n",
    ];
    let descend = depth < 8 && rng.below(4) != 0;
    match v {
        Value::Object(map) if descend && !map.is_empty() => {
            let k = map.keys().nth(rng.below(map.len())).unwrap().clone();
            mutate(map.get_mut(&k).unwrap(), rng, depth + 1);
        }
        Value::Array(a) if descend && !a.is_empty() => {
            let i = rng.below(a.len());
            mutate(&mut a[i], rng, depth + 1);
        }
        Value::Object(map) => match rng.below(3) {
            0 if !map.is_empty() => {
                let k = map.keys().nth(rng.below(map.len())).unwrap().clone();
                map.remove(&k);
            }
            1 => {
                map.insert("extra".into(), Value::from(1));
            }
            _ => *v = Value::Null,
        },
        Value::Array(a) => match rng.below(3) {
            0 => a.truncate(rng.below(a.len() + 1)),
            1 if !a.is_empty() => {
                let x = a[rng.below(a.len())].clone();
                a.push(x);
            }
            _ => *v = Value::from(STRINGS[rng.below(STRINGS.len())]),
        },
        Value::String(s) => {
            *v = if s.contains("[arm]") && rng.below(2) == 0 {
                // The embedded plant file: one number in it made extreme.
                let nums: Vec<usize> = s
                    .match_indices(" = ")
                    .map(|(i, _)| i + 3)
                    .filter(|&i| s[i..].starts_with(|c: char| c.is_ascii_digit() || c == '-'))
                    .collect();
                let mut t = s.clone();
                if !nums.is_empty() {
                    let at = nums[rng.below(nums.len())];
                    let end = t[at..].find(['\n', ',', ']']).map_or(t.len(), |e| at + e);
                    t.replace_range(at..end, &NUMBERS[rng.below(NUMBERS.len())].to_string());
                }
                Value::from(t)
            } else {
                Value::from(STRINGS[rng.below(STRINGS.len())])
            }
        }
        _ => {
            // Half of the numbers are only rescaled: a plausible hand edit, which the reader
            // may accept, so that the accepted models get used too.
            let scaled = v.as_f64().map(|x| x * [0.5, 2.0, 10.0, 1e3][rng.below(4)]);
            *v = match (rng.below(6), scaled) {
                (0, _) => Value::from(STRINGS[rng.below(STRINGS.len())]),
                (1, _) => Value::Null,
                (2 | 3, Some(x)) => {
                    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
                }
                _ => serde_json::Number::from_f64(NUMBERS[rng.below(NUMBERS.len())])
                    .map_or(Value::Null, Value::Number),
            }
        }
    }
}

#[test]
fn fuzzed_model_files_never_panic_and_accepted_ones_run() {
    let d = Dir::new();
    let (phys, gp) = models(&d);
    let table = d.read("train.parquet");
    let data = pam::model::physics::Prepared::from_table(&table, 10.0).unwrap();
    let mut rng = Rng::new(11);
    let (mut accepted, mut refused) = (0, 0);
    for case in 0..2000 {
        let base = if case % 2 == 0 { &phys } else { &gp };
        let mut v: Value = serde_json::from_str(base).unwrap();
        for _ in 0..1 + rng.below(2) {
            mutate(&mut v, &mut rng, 0);
        }
        let text = serde_json::to_string(&v).unwrap();
        let outcome = std::panic::catch_unwind(|| {
            let Ok(m) = Model::from_json(&text) else {
                return false;
            };
            // Accepted: it reads back as itself, and it can be used.
            let again = Model::from_json(&m.to_json()).expect("a written model reads back");
            assert_eq!(again.to_json(), m.to_json());
            match &m {
                Model::Physics(pm) => {
                    let cfg = pm.config().unwrap();
                    let r = pam::model::physics::rollout(&cfg, &data, Some(pm.horizon));
                    let _ = pam::model::physics::nrmse(&data, &r);
                    let mut free = pm.free.clone();
                    let opts = pam::model::physics::CalibrateOptions {
                        horizon: pm.horizon.min(25),
                        max_iter: 1,
                        ..Default::default()
                    };
                    let _ =
                        pam::model::physics::calibrate(&cfg, &data, &mut free, &opts, |_, _| {});
                }
                Model::Gp(gm) => {
                    let _ = pam::model::dynamics::one_step(gm, &table, "");
                }
            }
            true
        });
        match outcome {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(_) => panic!("case {case} panicked on:\n{text}"),
        }
    }
    eprintln!("model fuzz: {accepted} accepted, {refused} refused");
    // Both outcomes are exercised: the fuzz is neither all-refused nor all-accepted.
    assert!(
        accepted >= 200 && refused >= 200,
        "{accepted} accepted, {refused} refused"
    );
}
