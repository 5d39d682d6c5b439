//! `pam train-ppo` and `pam eval-policy` through the binary (issue 17): same seed, same
//! bytes; a run stopped and resumed ends where an unbroken one does; the learning log and
//! curve; an evaluation's report against its episodes' time series; bad input.

use crate::common::Dir;

fn flights_dir() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/ball-flights").to_string()
}

/// A small run of the real task: 6 updates of 512 steps with 32-unit networks.
fn small(out: &str, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "train-ppo",
        "--balls",
        &flights_dir(),
        "--steps",
        "3072",
        "--hidden",
        "32",
        "--nsteps",
        "512",
        "--noptepochs",
        "4",
        "--seed",
        "2",
        "--checkpoint-every",
        "2",
        "-q",
        "-o",
        out,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

/// A folder `far` of one flight that ends 1.4 m before the robot.
fn far_flights(d: &Dir) {
    std::fs::create_dir(d.path("far")).unwrap();
    let rows: Vec<String> = (0..40)
        .map(|k| format!("[1.0, {}, 0.2, 0.1, -4.0, 0.5]", 3.0 - 0.04 * k as f64))
        .collect();
    d.write(
        "far/a.json",
        format!("{{\"ob\": [{}]}}", rows.join(", ")).as_bytes(),
    );
}

fn ok(d: &Dir, a: &[String]) {
    d.ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
}

fn without_command(path: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["meta"].as_object_mut().unwrap().remove("command");
    v
}

/// Same seed, same bytes, on one thread or two; a run stopped after 3 updates (`--max-updates`, as a batch job's
/// time limit would) and resumed writes the policy and the log of the unbroken run (the
/// policy's first command line aside); the log has a row per update with the losses, and
/// the curve is drawn.
#[test]
fn a_resumed_run_ends_where_an_unbroken_one_does() {
    let (a, b) = (Dir::new(), Dir::new());
    ok(
        &a,
        &small("p.json", &["--log", "log.csv", "--plot", "curve.svg"]),
    );
    let first = std::fs::read(a.path("p.json")).unwrap();
    ok(
        &a,
        &small("p.json", &["--log", "log.csv", "--plot", "curve.svg"]),
    );
    assert!(
        first == std::fs::read(a.path("p.json")).unwrap(),
        "same seed, same bytes"
    );

    // Two threads (the networks side by side) give one thread's bytes.
    let c = Dir::new();
    ok(&c, &small("p.json", &["--threads", "2"]));
    assert_eq!(
        without_command(&c.path("p.json")),
        without_command(&a.path("p.json"))
    );

    ok(
        &b,
        &small("p.json", &["--log", "log.csv", "--max-updates", "3"]),
    );
    let part = without_command(&b.path("p.json"));
    assert_eq!(part["updates"], 3);
    ok(&b, &small("p.json", &["--log", "log.csv", "--resume"]));
    assert_eq!(
        without_command(&b.path("p.json")),
        without_command(&a.path("p.json"))
    );
    let (la, lb) = (
        std::fs::read(a.path("log.csv")).unwrap(),
        std::fs::read(b.path("log.csv")).unwrap(),
    );
    assert!(la == lb, "the logs differ");

    let log = a.read("log.csv");
    assert_eq!(log.nrows(), 6);
    for c in [
        "reward_mean",
        "hit_rate",
        "pg_loss",
        "vf_loss",
        "entropy",
        "approx_kl",
        "clip_frac",
        "lr",
    ] {
        assert!(log.f64(c).is_some(), "no column {c}");
    }
    let lr = log.f64("lr").unwrap();
    assert!(
        lr[0] == 1e-3 && lr.windows(2).all(|w| w[1] < w[0]),
        "{lr:?}"
    );
    let svg = std::fs::read_to_string(a.path("curve.svg")).unwrap();
    assert!(svg.contains("hit rate") && svg.contains("Fig. 4.3"));
}

/// Resuming with other settings, or from a policy of another observation space, is refused
/// naming the file; a ball set that does not reach the robot is refused before anything is
/// written.
#[test]
fn train_ppo_refuses_what_it_cannot_go_on_with() {
    let d = Dir::new();
    ok(&d, &small("p.json", &["--max-updates", "1"]));
    let before = std::fs::read(d.path("p.json")).unwrap();
    let mut other = small("p.json", &["--resume"]);
    other[12] = "3".into(); // --seed 3
    let r = d.run(&other.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("p.json") && r.stderr.contains("--resume needs the settings"),
        "{}",
        r.stderr
    );
    assert!(before == std::fs::read(d.path("p.json")).unwrap());

    // Another ball set (half the flights) or another arm.
    std::fs::create_dir(d.path("half")).unwrap();
    let mut names: Vec<_> = std::fs::read_dir(flights_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    names.sort();
    for p in names.iter().step_by(2) {
        std::fs::copy(p, d.path("half").join(p.file_name().unwrap())).unwrap();
    }
    let mut half = small("p.json", &["--resume"]);
    half[2] = "half".into();
    let r = d.run(&half.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(r.code, 1);
    assert!(
        r.stderr
            .contains("the ball set, the arm, --action-scale and --hold-after-hit of its run"),
        "{}",
        r.stderr
    );
    let r = d.run(
        &small("p.json", &["--resume", "--preset", "ideal"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(r.code, 1);
    assert!(
        r.stderr
            .contains("the ball set, the arm, --action-scale and --hold-after-hit of its run"),
        "{}",
        r.stderr
    );
    // Nor with the arm holding after the hit where the run's policy acted.
    let r = d.run(
        &small("p.json", &["--resume", "--hold-after-hit"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("--hold-after-hit of its run"),
        "{}",
        r.stderr
    );
    assert!(before == std::fs::read(d.path("p.json")).unwrap());

    // A Pendulum policy (3 observations, 1 action) where a table-tennis one is expected.
    use pam::rl::{
        envs::Pendulum,
        policy::PolicyFile,
        train::{Ppo, PpoConfig},
    };
    let env = Pendulum::default();
    let ppo: Ppo<f32> = Ppo::new(
        &env,
        PpoConfig {
            hidden: vec![32],
            nsteps: 512,
            noptepochs: 4,
            ..PpoConfig::default()
        },
        6,
        2,
    );
    let file = PolicyFile::of(&ppo, "return", &[], &Default::default());
    d.write("pendulum.json", file.to_json().as_bytes());
    let r = d.run(
        &small("pendulum.json", &["--resume"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.contains("pendulum.json") && r.stderr.contains("observations: 3, but 22 here"),
        "{}",
        r.stderr
    );

    // Flights that end 1.4 m before the robot.
    far_flights(&d);
    let files = d.files();
    let mut far = small("q.json", &["--log", "q.csv"]);
    far[2] = "far".into();
    let r = d.run(&far.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(r.code, 1);
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("far") && r.stderr.contains("no flight reaches the robot"),
        "{}",
        r.stderr
    );
    assert_eq!(d.files(), files);
}

/// `pam eval-policy` on two small policies (return and smash) over the shipped flights: the
/// report's counts are what its episodes did, and the time series of -o says the same
/// independently (each episode's last row holds its reward and whether the ball was hit);
/// same seed, same bytes; sampled actions differ from the mean's; the figure is drawn.
#[test]
fn eval_policy_reports_what_its_episodes_did() {
    let d = Dir::new();
    ok(&d, &small("r.json", &[]));
    ok(&d, &small("s.json", &["--task", "smash"]));
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "eval-policy",
            "r.json",
            "s.json",
            "--balls",
            &flights_dir(),
            "--episodes",
            "25",
            "--seed",
            "4",
            "--report-format",
            "json",
            "-q",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |extra: &[&str]| -> serde_json::Value {
        let a = args(extra);
        let r = d.ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
        serde_json::from_slice(&r.stdout).unwrap()
    };
    let v = run(&["-o", "ep.parquet", "--plot", "fig.svg"]);
    let ep1 = std::fs::read(d.path("ep.parquet")).unwrap();
    let again = run(&["-o", "ep.parquet", "--plot", "fig.svg"]);
    assert_eq!(v["policies"], again["policies"]);
    assert!(
        ep1 == std::fs::read(d.path("ep.parquet")).unwrap(),
        "same seed, same bytes"
    );
    let pols = v["policies"].as_array().unwrap();
    assert_eq!(pols.len(), 2);
    assert_eq!(
        (pols[0]["task"].as_str(), pols[1]["task"].as_str()),
        (Some("return"), Some("smash"))
    );
    let t = d.read("ep.parquet");
    t.validate_contract().unwrap();
    let ep_col = t.column("episode").unwrap().data.clone();
    let pam::data::ColumnData::U32(ep_col) = ep_col else {
        panic!("episode is u32")
    };
    let Some(pam::data::ColumnData::Bool(hit_col)) = t.column("hit").map(|c| c.data.clone()) else {
        panic!("no hit column")
    };
    let Some(pam::data::ColumnData::U32(pol_col)) = t.column("policy").map(|c| c.data.clone())
    else {
        panic!("no policy column")
    };
    let reward = t.f64("reward").unwrap();
    let mut rows = 0;
    for (k, p) in pols.iter().enumerate() {
        let eps = p["episodes"].as_array().unwrap();
        assert_eq!(eps.len(), 25);
        let s = &p["summary"];
        let hits = eps.iter().filter(|e| e["hit"] == true).count();
        let returns = eps.iter().filter(|e| e["returned"] == true).count();
        assert_eq!(s["hits"].as_u64(), Some(hits as u64));
        assert_eq!(s["returns"].as_u64(), Some(returns as u64));
        assert!((s["hit_rate"].as_f64().unwrap() - hits as f64 / 25.0).abs() < 1e-12);
        for (i, e) in eps.iter().enumerate() {
            // The 20 shipped flights in order, every one as often.
            assert_eq!(e["flight"].as_u64(), Some((i % 20) as u64));
            let n = e["steps"].as_u64().unwrap() as usize + 1;
            let last = rows + n - 1;
            assert!(ep_col[rows..=last].iter().all(|&x| x == ep_col[rows]));
            assert!(pol_col[rows..=last].iter().all(|&x| x == k as u32));
            assert_eq!(hit_col[last], e["hit"] == true, "policy {k} episode {i}");
            assert!((reward[last] - e["reward"].as_f64().unwrap()).abs() < 1e-12);
            if e["returned"] == true {
                assert!(e["hit"] == true && e["landing"].is_array());
            }
            rows += n;
        }
    }
    assert_eq!(rows, t.nrows());
    let svg = std::fs::read_to_string(d.path("fig.svg")).unwrap();
    assert!(svg.contains("Fig. 4.7") && svg.contains("b_des"));

    let sampled = run(&["--sampled"]);
    assert_ne!(sampled["policies"], v["policies"]);
    let text = d.ok(&[
        "eval-policy",
        "r.json",
        "--balls",
        &flights_dir(),
        "--episodes",
        "5",
        "-q",
    ]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(
        text.contains("hitting rate") && text.contains("thesis 0.96"),
        "{text}"
    );
}

/// A policy of another space or task, a damaged policy file and a ball set that does not
/// reach the robot: one line naming the file, exit 1, nothing written.
#[test]
fn eval_policy_refuses_bad_input() {
    use pam::rl::{
        envs::Pendulum,
        policy::PolicyFile,
        train::{Ppo, PpoConfig},
    };
    let d = Dir::new();
    ok(&d, &small("r.json", &["--max-updates", "1"]));
    let env = Pendulum::default();
    let cfg = PpoConfig {
        hidden: vec![8],
        ..PpoConfig::default()
    };
    let ppo: Ppo<f32> = Ppo::new(&env, cfg, 1, 2);
    d.write(
        "pendulum.json",
        PolicyFile::of(&ppo, "pendulum", &[], &Default::default())
            .to_json()
            .as_bytes(),
    );
    let good = std::fs::read_to_string(d.path("r.json")).unwrap();
    d.write("cut.json", &good.as_bytes()[..good.len() / 2]);
    d.write(
        "other-task.json",
        good.replacen("\"task\":\"return\"", "\"task\":\"serve\"", 1)
            .as_bytes(),
    );
    far_flights(&d);
    let files = d.files();
    let flights = flights_dir();
    for (policy, balls, says) in [
        ("pendulum.json", flights.as_str(), "observations: 3, but 22"),
        ("cut.json", flights.as_str(), "not a pam-ppo-policy"),
        ("other-task.json", flights.as_str(), "a policy for `serve`"),
        ("r.json", "far", "no flight reaches the robot"),
    ] {
        let r = d.run(&[
            "eval-policy",
            policy,
            "--balls",
            balls,
            "-o",
            "ep.mcap",
            "--plot",
            "f.svg",
        ]);
        assert_eq!(r.code, 1, "{policy}: {}", r.stderr);
        assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
        let named = if balls == "far" { "far" } else { policy };
        assert!(
            r.stderr.contains(named) && r.stderr.contains(says),
            "{policy}: {}",
            r.stderr
        );
        assert_eq!(d.files(), files, "{policy}: nothing is written");
    }
}

/// `--pendulum --ppo-defaults sb3`: stable-baselines3's settings reach the policy file
/// (a flag still overrides one), the learning rate stays constant, and the log says so.
#[test]
fn train_ppo_takes_sb3_defaults_on_the_pendulum() {
    let d = Dir::new();
    d.ok(&[
        "train-ppo",
        "--pendulum",
        "--ppo-defaults",
        "sb3",
        "--steps",
        "4096",
        "--noptepochs",
        "2",
        "--seed",
        "1",
        "-o",
        "p.json",
        "--log",
        "log.csv",
        "-q",
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path("p.json")).unwrap()).unwrap();
    let c = &v["config"];
    assert_eq!(v["task"], "pendulum");
    assert_eq!(
        (v["obs_dim"].as_u64(), v["act_dim"].as_u64()),
        (Some(3), Some(1))
    );
    assert_eq!(c["hidden"], serde_json::json!([64, 64]));
    assert_eq!(
        (c["nsteps"].as_u64(), c["nminibatches"].as_u64()),
        (Some(2048), Some(32))
    );
    assert_eq!(c["noptepochs"].as_u64(), Some(2), "the flag overrides");
    assert_eq!(c["clip_value"], false);
    assert_eq!(c["bootstrap_truncated"], true);
    assert_eq!(c["normalize_obs"], false);
    let lr = d.read("log.csv");
    assert_eq!(lr.f64("lr").unwrap(), &[3e-4, 3e-4]);
    // Pendulum's episodes are 200 steps: 10 end in each rollout of 2048.
    let eps = lr.f64("episodes").unwrap();
    assert_eq!(eps, &[10.0, 10.0]);
    let r = d.run(&["train-ppo", "--pendulum", "--balls", "x", "-o", "q.json"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}
