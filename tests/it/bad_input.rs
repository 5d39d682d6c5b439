//! Bad input: one line on stderr naming the file and the problem, exit 1, no output file.

use crate::common::Dir;

/// Runs a failing command and checks the contract of failure.
fn fails(d: &Dir, args: &[&str], file: &str, problem: &str) {
    let before = d.files();
    let r = d.run(args);
    assert_eq!(r.code, 1, "pam {args:?} should fail: {}", r.stderr);
    let lines: Vec<&str> = r.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {:?}", r.stderr);
    assert!(lines[0].starts_with("pam: error: "), "{}", lines[0]);
    assert!(lines[0].contains(file), "names {file}: {}", lines[0]);
    assert!(lines[0].contains(problem), "says `{problem}`: {}", lines[0]);
    assert!(!lines[0].contains("panicked"));
    assert_eq!(d.files(), before, "no output file left behind");
}

fn recording(d: &Dir) -> String {
    d.ok(&["record", "--duration", "1", "--format", "csv"]);
    String::from_utf8(
        d.ok(&["record", "--duration", "1", "--format", "csv"])
            .stdout,
    )
    .unwrap()
}

/// The recording as CSV with one edit to the cell at (row, column).
fn edit(csv: &str, row: usize, column: &str, value: &str) -> String {
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let idx = lines[0].split(',').position(|c| c == column).unwrap();
    let mut cells: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
    cells[idx] = value.to_string();
    lines[row + 1] = cells.join(",");
    lines.join("\n") + "\n"
}

#[test]
fn missing_required_column() {
    let d = Dir::new();
    let csv = recording(&d);
    let cut: String = csv
        .lines()
        .map(|l| l.split(',').filter(|_| true).collect::<Vec<_>>())
        .map(|cells| {
            let mut c = cells.clone();
            c.remove(7); // p_2
            c.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n");
    d.write("in.csv", cut.as_bytes());
    fails(
        &d,
        &["filter", "in.csv", "-o", "out.parquet"],
        "in.csv",
        "missing required column `p_2`",
    );
}

#[test]
fn nan_and_infinite_values() {
    let d = Dir::new();
    let csv = recording(&d);
    d.write("nan.csv", edit(&csv, 5, "q_1", "NaN").as_bytes());
    fails(
        &d,
        &["subsample", "nan.csv", "-n", "5", "-o", "out.csv"],
        "nan.csv",
        "row 5, column `q_1`: non-finite value (NaN)",
    );
    d.write("inf.csv", edit(&csv, 7, "p_4", "inf").as_bytes());
    fails(
        &d,
        &["filter", "inf.csv", "-o", "out.csv"],
        "inf.csv",
        "non-finite",
    );
}

#[test]
fn empty_table() {
    let d = Dir::new();
    let csv = recording(&d);
    d.write(
        "empty.csv",
        (csv.lines().next().unwrap().to_string() + "\n").as_bytes(),
    );
    fails(
        &d,
        &["filter", "empty.csv", "-o", "out.csv"],
        "empty.csv",
        "empty",
    );
}

#[test]
fn non_increasing_time() {
    let d = Dir::new();
    let csv = recording(&d);
    d.write("t.csv", edit(&csv, 10, "t", "0.05").as_bytes());
    fails(
        &d,
        &["subsample", "t.csv", "-n", "3", "-o", "out.csv"],
        "t.csv",
        "row 10, column `t`: not strictly increasing",
    );
}

#[test]
fn truncated_or_corrupt_parquet_and_mcap() {
    let d = Dir::new();
    d.ok(&["record", "--duration", "1", "-o", "r.parquet"]);
    d.ok(&["record", "--duration", "1", "-o", "r.mcap"]);
    for (src, ext) in [("r.parquet", "parquet"), ("r.mcap", "mcap")] {
        let bytes = std::fs::read(d.path(src)).unwrap();
        d.write(&format!("cut.{ext}"), &bytes[..bytes.len() / 2]);
        let mut bad = bytes.clone();
        let n = bad.len();
        for b in &mut bad[n / 3..n / 3 + 64] {
            *b ^= 0x5a;
        }
        d.write(&format!("bad.{ext}"), &bad);
        fails(
            &d,
            &["filter", &format!("cut.{ext}"), "-o", "o.csv"],
            &format!("cut.{ext}"),
            "",
        );
        fails(
            &d,
            &["filter", &format!("bad.{ext}"), "-o", "o.csv"],
            &format!("bad.{ext}"),
            "",
        );
    }
    fails(
        &d,
        &["filter", "nope.parquet", "-o", "o.csv"],
        "nope.parquet",
        "cannot read",
    );
}

#[test]
fn unknown_effect_or_out_of_range_parameter_in_a_plant_file() {
    let d = Dir::new();
    d.write("warp.toml", b"[effects.warp_drive]\nenabled = true\n");
    fails(
        &d,
        &["record", "--plant", "warp.toml", "-o", "o.parquet"],
        "warp.toml",
        "unknown effect `warp_drive`",
    );
    d.write("range.toml", b"[effects.delay]\ndelay_ms = 5000\n");
    fails(
        &d,
        &["record", "--plant", "range.toml", "-o", "o.parquet"],
        "range.toml",
        "delay.delay_ms",
    );
    d.write("param.toml", b"[effects.thermal]\nheat = 1\n");
    fails(
        &d,
        &["record", "--plant", "param.toml", "-o", "o.parquet"],
        "param.toml",
        "no parameter `heat`",
    );
    d.write("syntax.toml", b"[effects.delay\n");
    fails(
        &d,
        &["plant", "--plant", "syntax.toml"],
        "syntax.toml",
        "line 1",
    );
    fails(
        &d,
        &["record", "--without", "warp", "-o", "o.parquet"],
        "--without",
        "unknown effect `warp`",
    );
    fails(
        &d,
        &["record", "--with", "hysteresis=strong", "-o", "o.parquet"],
        "--with hysteresis=strong",
        "must be a number",
    );
    fails(
        &d,
        &["record", "--with", "hysteresis=500", "-o", "o.parquet"],
        "--with",
        "hysteresis.scale",
    );
}

#[test]
fn with_effect_equals_scale_sets_its_strength() {
    let d = Dir::new();
    let r = d.ok(&[
        "plant",
        "--preset",
        "ideal",
        "--with",
        "hysteresis=2.5",
        "--format",
        "toml",
    ]);
    let toml = String::from_utf8(r.stdout).unwrap();
    let block = toml.split("[effects.hysteresis]").nth(1).unwrap();
    let block = block.split("[effects.").next().unwrap();
    assert!(block.contains("enabled = true"), "{block}");
    assert!(block.contains("scale = 2.5"), "{block}");
}

#[test]
fn an_existing_output_survives_a_failed_run() {
    let d = Dir::new();
    d.write("out.csv", b"precious\n");
    d.write("bad.csv", b"t,q_0\n0,1\n");
    let r = d.run(&["filter", "bad.csv", "-o", "out.csv"]);
    assert_eq!(r.code, 1);
    assert_eq!(std::fs::read(d.path("out.csv")).unwrap(), b"precious\n");
}

/// Ball flights (issue 16): a flight of the wrong shape, a non-finite sample in a ball
/// table, a ball set none of whose flights reaches the robot. Each names its file, and
/// nothing is written.
#[test]
fn bad_ball_flights() {
    let d = Dir::new();
    let row = |y: f64| format!("[1.0, {y}, 0.2, 0.1, -4.0, 0.5]");
    let flight = |n: usize, y0: f64| {
        let rows: Vec<String> = (0..n).map(|k| row(y0 - 0.04 * k as f64)).collect();
        format!("{{\"ob\": [{}]}}", rows.join(", "))
    };
    std::fs::create_dir(d.path("set")).unwrap();
    std::fs::write(d.path("set/a.json"), flight(40, 3.0)).unwrap();
    std::fs::write(
        d.path("set/b.json"),
        "{\"ob\": [[1.0, 3.0, 0.2, 0.1, -4.0]]}",
    )
    .unwrap();
    let out = [
        "-o",
        "out.parquet",
        "--episodes",
        "ep.mcap",
        "--plot",
        "f.svg",
    ];
    let args = |input: &'static str| -> Vec<&'static str> {
        let mut a = vec!["replay-balls", input];
        a.extend(out);
        a
    };
    fails(&d, &args("set"), "b.json", "sample 0: 5 numbers");
    std::fs::remove_file(d.path("set/b.json")).unwrap();
    // Flights that end 1.4 m before the robot's hitting plane.
    fails(
        &d,
        &args("set"),
        "set",
        "no flight reaches the robot's hitting plane",
    );
    let mut csv = String::from("t,ball_x,ball_y,ball_z,ball_vx,ball_vy,ball_vz,flight\n");
    for f in 0..2 {
        for k in 0..80 {
            let vz = if f == 1 && k == 30 {
                "NaN".to_string()
            } else {
                "0.5".to_string()
            };
            csv += &format!(
                "{},1.0,{},0.2,0.1,-4.0,{vz},{f}\n",
                k as f64 * 0.01,
                3.0 - 0.04 * k as f64
            );
        }
    }
    d.write("nan.csv", csv.as_bytes());
    fails(
        &d,
        &args("nan.csv"),
        "nan.csv",
        "flight 1 (rows 80..): sample 30: vz is not finite",
    );
    // A bad plant for the episodes is refused before any output is written.
    let flights = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/ball-flights");
    let mut a = vec!["replay-balls", flights, "--plant", "no-such-arm.toml"];
    a.extend(out);
    fails(&d, &a, "no-such-arm.toml", "cannot read");
    d.write("odd.csv", b"t,x,y\n0,1,2\n");
    fails(&d, &args("odd.csv"), "odd.csv", "no f64 column `ball_x`");
}
