//! Readers refuse implausible data (naming file, row and column, with the flag that relaxes
//! the rule), `pam check` reports a file's facts and every violation, and `pam calibrate`
//! refuses what it cannot fit.

use crate::common::Dir;

/// A CSV recording of `n` rows at 100 Hz with `edit(row, column) -> Some(value)` applied.
fn csv(n: usize, edit: impl Fn(usize, &str) -> Option<String>) -> String {
    let cols = pam::data::Table::required_columns();
    let mut s = cols.join(",") + "\n";
    for i in 0..n {
        let t = i as f64 * 0.01;
        let row: Vec<String> = cols
            .iter()
            .map(|c| {
                edit(i, c).unwrap_or_else(|| match c.as_str() {
                    "t" => format!("{t}"),
                    c if c.starts_with("q_") => format!("{}", (t * 3.0).sin() * 0.5),
                    _ => "1.5".into(),
                })
            })
            .collect();
        s += &(row.join(",") + "\n");
    }
    s
}

fn refused(d: &Dir, args: &[&str], needle: &str) {
    let r = d.run(args);
    assert_eq!(r.code, 1, "{args:?}: {}", r.stderr);
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(r.stderr.contains(needle), "`{needle}` in {}", r.stderr);
}

#[test]
fn implausible_values_are_refused_with_row_and_column_and_can_be_relaxed() {
    let d = Dir::new();
    d.write(
        "bar.csv",
        csv(200, |i, c| (i == 42 && c == "p_3").then(|| "73875".into())).as_bytes(),
    );
    refused(
        &d,
        &["convert", "bar.csv", "-o", "x.parquet"],
        "bar.csv: row 42, column `p_3`: 73875 bar is outside the plausible range -0.5 to 10 bar (relax with --pressure-range)",
    );
    assert!(!d.path("x.parquet").exists());
    d.ok(&[
        "convert",
        "bar.csv",
        "-o",
        "x.parquet",
        "--pressure-range=-1,100000",
    ]);

    d.write(
        "neg.csv",
        csv(200, |_, c| c.starts_with("p_des_").then(|| "-5".into())).as_bytes(),
    );
    refused(
        &d,
        &["filter", "neg.csv"],
        "row 0, column `p_des_0`: -5 bar",
    );

    d.write(
        "deg.csv",
        csv(200, |i, c| {
            (c == "q_1").then(|| format!("{}", i as f64 * 0.5))
        })
        .as_bytes(),
    );
    refused(
        &d,
        &["fit-gp", "deg.csv", "-o", "m.json"],
        "column `q_1`: 6.5 rad is beyond the plausible ±6.2832 rad",
    );

    // A 1000 s gap inside one episode; an episode column there makes it a boundary.
    let gap =
        |i: usize, c: &str| (c == "t" && i >= 100).then(|| format!("{}", i as f64 * 0.01 + 1000.0));
    d.write("gap.csv", csv(200, gap).as_bytes());
    refused(
        &d,
        &["filter", "gap.csv", "-o", "f.csv"],
        "row 100, column `t`: a gap of 1000.01 s (100001 sample periods of 0.01 s)",
    );
    d.ok(&["filter", "gap.csv", "-o", "f.csv", "--max-gap", "200000"]);
    // pam check lists it and exits 1; a clean file passes.
    let r = d.run(&["check", "gap.csv", "bar.csv"]);
    assert_eq!(r.code, 1);
    let out = String::from_utf8(r.stdout).unwrap();
    assert!(
        out.contains("gap.csv: CSV, 200 rows, 21 columns — FAILS"),
        "{out}"
    );
    assert!(
        out.contains("gaps: 1 steps above 1.5 periods; largest 1000.0100 s at row 100"),
        "{out}"
    );
    assert!(out.contains("violation: row 42, column `p_3`"), "{out}");
    assert!(
        r.stderr.contains("2 of 2 files break the contract"),
        "{}",
        r.stderr
    );

    d.ok(&[
        "-q",
        "record",
        "--duration",
        "2",
        "--seed",
        "4",
        "-o",
        "ok.mcap",
    ]);
    let r = d.ok(&["check", "ok.mcap", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let f = &v[0];
    assert_eq!(f["ok"], true);
    assert_eq!(f["rows"], 200);
    assert_eq!(f["format"], "MCAP");
    assert!((f["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-6);
    assert_eq!(f["gaps"], 0);
    assert_eq!(f["provenance"]["seed"], "4");
    assert!(f["missing"].as_array().unwrap().is_empty());
    // Parquet: every page carries a verified CRC.
    d.ok(&["-q", "convert", "ok.mcap", "-o", "ok.parquet"]);
    let r = d.ok(&["check", "ok.parquet"]);
    let out = String::from_utf8(r.stdout).unwrap();
    let line = out.lines().find(|l| l.contains("page checksums")).unwrap();
    let (with, pages): (usize, usize) = {
        let w: Vec<&str> = line.split_whitespace().collect();
        (w[2].parse().unwrap(), w[4].parse().unwrap())
    };
    assert!(pages >= 21 && with == pages, "{line}");
    // A file that is not a recording at all: the reader's error, exit 1.
    d.write("junk.parquet", b"PAR1 not really PAR1");
    let r = d.run(&["check", "junk.parquet"]);
    assert_eq!(r.code, 1);
    assert!(String::from_utf8_lossy(&r.stdout).contains("junk.parquet: not a valid Parquet"));
}

#[test]
fn a_subsample_is_no_gappy_recording() {
    let d = Dir::new();
    d.ok(&[
        "-q",
        "record",
        "--duration",
        "5",
        "--seed",
        "2",
        "-o",
        "r.parquet",
    ]);
    d.ok(&[
        "-q",
        "subsample",
        "r.parquet",
        "-n",
        "40",
        "--method",
        "random",
        "-o",
        "s.parquet",
    ]);
    // Its gaps are expected: every reader accepts it.
    d.ok(&["-q", "convert", "s.parquet", "-o", "s.csv"]);
    d.ok(&["check", "s.parquet"]);
}

#[test]
fn calibrate_refuses_what_it_cannot_fit() {
    let d = Dir::new();
    d.write("two.csv", csv(2, |_, _| None).as_bytes());
    refused(
        &d,
        &["calibrate", "two.csv", "--preset", "ideal", "-o", "m.json"],
        "two.csv: too few rows to calibrate",
    );
    d.write("short.csv", csv(60, |_, _| None).as_bytes());
    refused(
        &d,
        &[
            "calibrate",
            "short.csv",
            "--preset",
            "ideal",
            "--free",
            "viscous.damping[0]",
            "--horizon",
            "100",
            "-o",
            "m.json",
        ],
        "not more than --horizon 100",
    );
    refused(
        &d,
        &[
            "calibrate",
            "short.csv",
            "--preset",
            "ideal",
            "--free",
            "viscous.damping",
            "--fix",
            "viscous.damping[2]",
            "-o",
            "m.json",
        ],
        "--fix viscous.damping[2] and --free viscous.damping name the same parameter",
    );
    assert!(!d.path("m.json").exists());
}

#[test]
fn filter_names_the_file_and_keeps_the_time_axis() {
    let d = Dir::new();
    d.write("r.csv", csv(100, |_, _| None).as_bytes());
    refused(&d, &["filter", "r.csv", "--cutoff", "80"], "r.csv: ");
    refused(
        &d,
        &["filter", "r.csv", "--columns", "t,q_0"],
        "--columns names `t`",
    );
}
