//! `pam replay-balls` through the binary on the real flights of datasets/ball-flights
//! (issue 16): the spread report, the drag, the launcher's simulated flights against the
//! recorded ones at the hitting plane, ball tables, and episodes as time series and MCAP.

use crate::common::{run_python, skip_python, Dir};
use pam::world::flights::flights_from_table;

fn flights_dir() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/ball-flights").to_string()
}

fn json(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).expect("a JSON report")
}

/// The 20 recorded flights: the drag fitted (0.38 within its error), the spread at the
/// hitting plane as Fig. 4.2 describes (tens of cm in x and z), and 200 flights drawn from
/// the launcher model that the two-sample test cannot tell from the recorded ones there;
/// a launcher flown with half the drag is told apart (the test can fail). Same seed, same
/// bytes.
#[test]
fn simulated_flights_cross_the_hitting_plane_like_the_recorded_ones() {
    let d = Dir::new();
    let dir = flights_dir();
    let args = |cd: Option<&str>, out: &str| -> Vec<String> {
        let mut a: Vec<String> = ["replay-balls", &dir, "--simulate", "200", "--seed", "1"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        match cd {
            Some(cd) => a.extend(["--drag-coefficient".into(), cd.into()]),
            None => a.push("--fit-drag".into()),
        }
        a.extend(["--report-format", "json", "-q", "-o", out].map(String::from));
        a
    };
    let run = |cd: Option<&str>, out: &str| {
        let a = args(cd, out);
        json(
            &d.ok(&a.iter().map(String::as_str).collect::<Vec<_>>())
                .stdout,
        )
    };
    let r = run(None, "sim.parquet");
    assert_eq!(r["flights"], 20);
    let cd = r["drag_fit"]["coefficient"].as_f64().unwrap();
    let se = r["drag_fit"]["standard_error"].as_f64().unwrap();
    assert!((cd - 0.38).abs() < 3.0 * se && se < 0.02, "{cd} +- {se}");
    let rec = &r["recorded"];
    assert_eq!(rec["crossing"][0]["n"], 20);
    let spread_x =
        rec["crossing"][0]["max"].as_f64().unwrap() - rec["crossing"][0]["min"].as_f64().unwrap();
    assert!((0.2..0.6).contains(&spread_x), "{spread_x}");
    let test = &r["simulated"]["test"];
    assert_eq!(test["n"], serde_json::json!([20, 200]));
    let p = test["p_value"].as_f64().unwrap();
    assert!(
        p > 0.05,
        "simulated and recorded differ at the hitting plane: {test}"
    );

    let sim = d.read("sim.parquet");
    let flights = flights_from_table(&sim).unwrap();
    assert_eq!(flights.len(), 200);
    assert!(flights.iter().all(|f| f.states.last().unwrap().p[1] < 0.0));

    let first = std::fs::read(d.path("sim.parquet")).unwrap();
    let again = run(None, "sim.parquet");
    assert_eq!(again, r);
    let second = std::fs::read(d.path("sim.parquet")).unwrap();
    assert!(first == second, "same seed, same bytes");

    let wrong = run(Some("0.19"), "wrong.parquet");
    let p = wrong["simulated"]["test"]["p_value"].as_f64().unwrap();
    assert!(p < 0.01, "half the drag is not detected: p = {p}");
}

/// The JSON flights written as a ball table (CSV, MCAP) and read back give the same report;
/// the MCAP has the ball's channel with its schema; a plot is an SVG with both views.
#[test]
fn ball_tables_round_trip_the_flights_and_the_report() {
    let d = Dir::new();
    let dir = flights_dir();
    let from_json = json(
        &d.ok(&[
            "replay-balls",
            &dir,
            "--report-format",
            "json",
            "-q",
            "-o",
            "f.csv",
            "--plot",
            "f.svg",
        ])
        .stdout,
    );
    d.ok(&["replay-balls", "f.csv", "-q", "-o", "f.mcap"]);
    for file in ["f.csv", "f.mcap"] {
        let r = json(
            &d.ok(&["replay-balls", file, "--report-format", "json"])
                .stdout,
        );
        assert_eq!(r["recorded"], from_json["recorded"], "{file}");
        assert_eq!(r["flights"], 20);
    }
    let svg = std::fs::read_to_string(d.path("f.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("top view") && svg.contains("side view"));
    let text = String::from_utf8(d.ok(&["replay-balls", "f.mcap"]).stdout).unwrap();
    assert!(
        text.contains("hitting plane y = 0.1175 m (20 of 20 flights"),
        "{text}"
    );
    if skip_python() {
        return;
    }
    let script = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    schemas = {s.name: json.loads(s.data) for s in r.get_summary().schemas.values()}
    assert schemas["pam.Ball"]["properties"]["position"]["required"] == ["x", "y", "z"]
    ys = [json.loads(m.data)["position"]["y"] for _, c, m in r.iter_messages(topics=["/pam/ball"])]
    print(len(ys), repr(ys[0]))
"#;
    let out = run_python(script, &[&d.path("f.mcap")]);
    let f = d.read("f.csv");
    let (n, y0) = out.trim().split_once(' ').unwrap();
    assert_eq!(n.parse::<usize>().unwrap(), f.nrows());
    assert_eq!(y0.parse::<f64>().unwrap(), f.f64("ball_y").unwrap()[0]);
}

/// Episodes of the arm at rest against each recorded flight: one time series in the
/// contract with the ball's and the racket's columns, an episode label per flight, the
/// reward of Eq. 4.3 (minus the closest distance, no hit) on each episode's last row; in
/// MCAP the ball and the racket are channels Foxglove can plot (Python's reader decodes
/// them with their schemas). Same seed, same bytes.
#[test]
fn episodes_are_written_as_time_series_and_mcap() {
    let d = Dir::new();
    let dir = flights_dir();
    let args = [
        "replay-balls",
        &dir,
        "-q",
        "--episodes",
        "ep.parquet",
        "--episode-plot",
        "ep.svg",
        "--seed",
        "3",
    ];
    d.ok(&args);
    d.ok(&["check", "ep.parquet"]);
    let t = d.read("ep.parquet");
    let episode = t.numeric("episode").unwrap();
    assert_eq!(episode.last().copied(), Some(19.0));
    let reward = t.f64("reward").unwrap();
    let (bx, by, bz) = (
        t.f64("ball_x").unwrap(),
        t.f64("ball_y").unwrap(),
        t.f64("ball_z").unwrap(),
    );
    let (rx, ry, rz) = (
        t.f64("racket_x").unwrap(),
        t.f64("racket_y").unwrap(),
        t.f64("racket_z").unwrap(),
    );
    let mut closest = f64::INFINITY;
    for i in 0..t.nrows() {
        let dist =
            ((bx[i] - rx[i]).powi(2) + (by[i] - ry[i]).powi(2) + (bz[i] - rz[i]).powi(2)).sqrt();
        closest = closest.min(dist);
        let last = i + 1 == t.nrows() || episode[i + 1] != episode[i];
        if last {
            assert!(
                (reward[i] + closest).abs() < 1e-9,
                "row {i}: {} vs -{closest}",
                reward[i]
            );
            closest = f64::INFINITY;
        } else {
            assert_eq!(reward[i], 0.0);
        }
    }
    let svg = std::fs::read_to_string(d.path("ep.svg")).unwrap();
    assert!(svg.contains("racket") && svg.contains("b_des"));
    let first = std::fs::read(d.path("ep.parquet")).unwrap();
    d.ok(&args);
    let second = std::fs::read(d.path("ep.parquet")).unwrap();
    assert!(first == second, "same seed, same bytes");
    d.ok(&[
        "replay-balls",
        &dir,
        "-q",
        "--episodes",
        "ep.mcap",
        "--seed",
        "3",
    ]);
    let m = d.read("ep.mcap");
    assert_eq!(m.f64("racket_nz"), t.f64("racket_nz"));
    if skip_python() {
        return;
    }
    let script = r#"
import json, sys
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    topics = sorted(c.topic for c in s.channels.values())
    n = 0
    for schema, channel, message in r.iter_messages(topics=["/pam/racket"]):
        m = json.loads(message.data)
        assert schema.encoding == "jsonschema" and channel.message_encoding == MessageEncoding.JSON
        assert set(m["normal"]) == {"x", "y", "z"}
        n += 1
    print(",".join(topics), n)
"#;
    let out = run_python(script, &[&d.path("ep.mcap")]);
    assert_eq!(
        out.trim(),
        format!(
            "/pam/ball,/pam/extra,/pam/joints,/pam/pressure_des,/pam/pressures,/pam/racket {}",
            t.nrows()
        )
    );
}
