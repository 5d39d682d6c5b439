//! The time-series contract across formats: lossless round trips, extra columns, metadata,
//! stdin/stdout, and MCAP files that Python's `mcap` package reads.

use crate::common::{col, Dir};
use pam::data::{ColumnData, Format, Table};

fn with_extras(t: &mut Table) {
    let n = t.nrows();
    t.set(
        "episode",
        ColumnData::U32((0..n as u32).map(|i| i / 50).collect()),
    );
    t.set(
        "label",
        ColumnData::Str((0..n).map(|i| format!("seg{}", i % 3)).collect()),
    );
    t.set_f64(
        "awkward",
        (0..n).map(|i| (i as f64 + 0.1) / 3.0 * 1e-300).collect(),
    );
}

#[test]
fn parquet_mcap_csv_round_trip_exactly_with_extra_columns() {
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "random",
        "--duration",
        "2",
        "-o",
        "r.parquet",
    ]);
    let mut t = d.read("r.parquet");
    with_extras(&mut t);
    std::fs::write(
        d.path("x.parquet"),
        pam::data::encode(&t, Format::Parquet).unwrap(),
    )
    .unwrap();
    d.ok(&["convert", "x.parquet", "-o", "x.mcap"]);
    d.ok(&["convert", "x.mcap", "-o", "x.csv"]);
    d.ok(&["convert", "x.csv", "-o", "y.parquet"]);
    let m = d.read("x.mcap");
    assert_eq!(
        m.columns, t.columns,
        "parquet -> mcap keeps columns and types"
    );
    assert_eq!(m.meta, t.meta, "and the provenance");
    let back = d.read("y.parquet");
    // CSV keeps every f64 bit for bit, the u32 episode counter and the strings.
    for c in &t.columns {
        let b = back.column(&c.name).unwrap();
        match (&c.data, &b.data) {
            (ColumnData::F64(x), ColumnData::F64(y)) => {
                assert!(
                    x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{}",
                    c.name
                )
            }
            (x, y) => assert_eq!(x, y, "{}", c.name),
        }
    }
}

#[test]
fn stdin_and_stdout_with_dash() {
    let d = Dir::new();
    let csv = d
        .ok(&["record", "--duration", "1", "--format", "csv"])
        .stdout;
    let r = d.run_stdin(&["convert", "-", "-o", "-", "--format", "mcap"], &csv);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.starts_with(b"\x89MCAP0\r\n"));
    let r2 = d.run_stdin(&["convert", "--format", "csv"], &r.stdout);
    assert_eq!(r2.code, 0, "{}", r2.stderr);
    assert_eq!(
        r2.stdout, csv,
        "mcap from stdin (sniffed) back to the same CSV"
    );
}

#[test]
fn mcap_channels_and_python_reader() {
    let d = Dir::new();
    d.ok(&[
        "record",
        "--excite",
        "pid:sine0.1",
        "--duration",
        "1",
        "-o",
        "r.mcap",
    ]);
    if std::env::var_os("PAM_SKIP_PYTHON").is_some() {
        return;
    }
    let script = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    topics = sorted(c.topic for c in s.channels.values())
    assert all(sc.encoding == "jsonschema" for sc in s.schemas.values())
    for sc in s.schemas.values():
        json.loads(sc.data)
    n = 0
    for schema, channel, message in r.iter_messages():
        m = json.loads(message.data)
        assert "t" in m
        n += 1
    meta = {m.name: m.metadata for m in r.iter_metadata()}
    print(",".join(topics), n, meta["pam"]["seed"])
"#;
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(d.path("r.mcap"))
        .output()
        .expect("python3 (set PAM_SKIP_PYTHON=1 to skip this test)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "python mcap failed (pip install mcap): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        stdout.trim(),
        "/pam/joints,/pam/pressure_des,/pam/pressures 300 0"
    );
}

#[test]
fn users_csv_with_comments_and_extra_columns_is_accepted() {
    let d = Dir::new();
    let mut s = String::from("# my robot, 2026-12-01\nt,q_0,q_1,q_2,q_3,p_0,p_1,p_2,p_3,p_4,p_5,p_6,p_7,p_des_0,p_des_1,p_des_2,p_des_3,p_des_4,p_des_5,p_des_6,p_des_7,episode,temp\n");
    for i in 0..300 {
        let t = i as f64 * 0.01;
        let q = (t * 2.0).sin();
        s += &format!(
            "{t},{q},0,0,0,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,1.5,{},{}\n",
            i / 100,
            20.0 + t
        );
    }
    d.write("robot.csv", s.as_bytes());
    d.ok(&["filter", "robot.csv", "--columns", "q_0", "-o", "f.parquet"]);
    let f = d.read("f.parquet");
    assert_eq!(
        f.column("episode").unwrap().data,
        ColumnData::U32((0..300).map(|i| i / 100).collect())
    );
    assert_eq!(col(&f, "temp").len(), 300);
}

#[test]
fn the_csv_example_of_datasets_readme_is_a_valid_recording() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/README.md"))
            .unwrap();
    let block = readme
        .split("```csv\n")
        .nth(1)
        .unwrap()
        .split("```")
        .next()
        .unwrap();
    let d = Dir::new();
    d.write("mine.csv", block.as_bytes());
    d.ok(&["convert", "mine.csv", "-o", "mine.parquet"]);
    let t = d.read("mine.parquet");
    t.validate_contract().unwrap();
    assert_eq!(t.nrows(), 3);
}
