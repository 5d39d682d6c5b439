//! The time-series contract across formats: lossless round trips, extra columns, metadata,
//! stdin/stdout, CSV dialects, and interop with Python: MCAP files that Python's `mcap`
//! package reads and writes, Parquet that pyarrow and pandas read (checksums, provenance) and
//! write (`common::python` makes the environment).

use std::collections::BTreeMap;

use crate::common::{col, run_python, skip_python, Dir};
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
    if skip_python() {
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
    let stdout = run_python(script, &[&d.path("r.mcap")]);
    assert_eq!(
        stdout.trim(),
        "/pam/joints,/pam/pressure_des,/pam/pressures 300 0"
    );
}

/// pyarrow verifies every page checksum of pam's Parquet and sees the provenance in the Arrow
/// schema, pandas in `attrs`; a file pyarrow rewrites from it reads back with the same
/// provenance; and a flipped bit in a page is refused by both pyarrow and pam.
#[test]
fn pyarrow_and_pandas_read_pam_parquet_with_checksums_and_provenance() {
    let d = Dir::new();
    d.ok(&["record", "--duration", "1", "-o", "r.parquet"]);
    if skip_python() {
        return;
    }
    let ours = d.read("r.parquet");
    let script = r#"
import json, sys
import pyarrow.parquet as pq, pandas as pd
src, rewritten, damaged = sys.argv[1:4]
t = pq.read_table(src, page_checksum_verification=True)
md = {k.decode(): v.decode() for k, v in t.schema.metadata.items()}
attrs = pd.read_parquet(src).attrs
pq.write_table(t, rewritten)
# The last byte of the second column's chunk is inside its last page.
c = pq.ParquetFile(src).metadata.row_group(0).column(1)
b = bytearray(open(src, "rb").read())
b[(c.dictionary_page_offset or c.data_page_offset) + c.total_compressed_size - 1] ^= 0x04
open(damaged, "wb").write(b)
try:
    pq.read_table(damaged, page_checksum_verification=True)
    refused = "accepted"
except OSError as e:
    refused = "refused: " + str(e).splitlines()[0]
print(json.dumps({"schema": md, "attrs": attrs, "rows": t.num_rows, "damaged": refused}))
"#;
    let out = run_python(
        script,
        &[
            &d.path("r.parquet"),
            &d.path("rewritten.parquet"),
            &d.path("damaged.parquet"),
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["rows"], 100);
    let schema: BTreeMap<String, String> = serde_json::from_value(v["schema"].clone()).unwrap();
    for (k, val) in &ours.meta {
        assert_eq!(schema.get(k), Some(val), "schema.metadata[{k}]");
    }
    assert!(ours.meta.contains_key("seed") && ours.meta.contains_key("command"));
    let attrs: BTreeMap<String, String> = serde_json::from_value(v["attrs"].clone()).unwrap();
    assert_eq!(attrs, ours.meta, "pandas attrs are the provenance");
    let damaged = v["damaged"].as_str().unwrap();
    assert!(
        damaged.starts_with("refused") && damaged.contains("CRC"),
        "{damaged}"
    );

    let back = d.read("rewritten.parquet");
    assert_eq!(
        back.meta, ours.meta,
        "pyarrow's rewrite keeps the provenance exactly"
    );
    assert_eq!(back.columns, ours.columns);

    let r = d.run(&["convert", "damaged.parquet", "-o", "damaged.csv"]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr
            .starts_with("pam: error: damaged.parquet: not a valid Parquet file: column `")
            && r.stderr
                .contains("fails its CRC check: the page is damaged")
            && r.stderr.lines().count() == 1,
        "{}",
        r.stderr
    );
    assert!(!d.files().contains(&"damaged.csv".to_string()));
}

/// A contract table that pyarrow writes with page checksums: pam reads it, and refuses it
/// after one flipped bit in a data page, naming the column.
#[test]
fn pam_checks_the_page_checksums_of_pyarrow_files() {
    if skip_python() {
        return;
    }
    let d = Dir::new();
    let script = r#"
import math, sys
import pyarrow as pa, pyarrow.parquet as pq
good, damaged = sys.argv[1:3]
n = 200
cols = {"t": [i * 0.01 for i in range(n)]}
for j in range(4):
    cols[f"q_{j}"] = [math.sin(i * 0.01 + j) for i in range(n)]
for j in range(8):
    cols[f"p_{j}"] = [1.0 + 0.001 * i for i in range(n)]
    cols[f"p_des_{j}"] = [1.5] * n
t = pa.table(cols).replace_schema_metadata({"source": "pyarrow"})
pq.write_table(t, good, write_page_checksum=True, compression="zstd")
c = pq.ParquetFile(good).metadata.row_group(0).column(1)
b = bytearray(open(good, "rb").read())
b[(c.dictionary_page_offset or c.data_page_offset) + c.total_compressed_size - 3] ^= 0x40
open(damaged, "wb").write(b)
"#;
    run_python(
        script,
        &[&d.path("good.parquet"), &d.path("damaged.parquet")],
    );
    d.ok(&["convert", "good.parquet", "-o", "good.csv"]);
    let t = d.read("good.csv");
    let times: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
    assert_eq!(col(&t, "t"), times.as_slice());
    assert_eq!(col(&t, "q_2")[7], (7.0f64 * 0.01 + 2.0).sin());
    assert_eq!(
        d.read("good.parquet")
            .meta
            .get("source")
            .map(String::as_str),
        Some("pyarrow")
    );

    let r = d.run(&["convert", "damaged.parquet", "-o", "damaged.csv"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.starts_with(
            "pam: error: damaged.parquet: not a valid Parquet file: column `q_0`: page "
        ) && r.stderr.contains("fails its CRC check"),
        "{}",
        r.stderr
    );
    assert!(!d.files().contains(&"damaged.csv".to_string()));
}

/// Python's `mcap` writes every sequence as 0 unless told otherwise; with its defaults (chunks,
/// summary) and with everything optional left out (no chunks, summary, statistics, indexes
/// or metadata record), pam reads the rows in log-time order.
#[test]
fn pam_reads_python_mcap_without_sequence_numbers() {
    if skip_python() {
        return;
    }
    let d = Dir::new();
    let script = r#"
import json, math, sys
from mcap.writer import Writer, IndexType
n = 50
order = [(i * 17) % n for i in range(n)]  # rows out of time order in the file
for path, options in [
    (sys.argv[1], {}),
    (sys.argv[2], dict(use_chunking=False, use_statistics=False, use_summary_offsets=False,
                       index_types=IndexType.NONE, repeat_channels=False, repeat_schemas=False)),
]:
    with open(path, "wb") as f:
        w = Writer(f, **options)
        w.start()
        schema = w.register_schema("s", "jsonschema", b"{}")
        ch = {topic: w.register_channel(topic, "json", schema)
              for topic in ["/pam/joints", "/pam/pressures", "/pam/pressure_des"]}
        for i in order:
            t = i * 0.01
            ns = round(t * 1e9)
            msgs = {"/pam/joints": {"t": t, "q": [math.sin(t + j) for j in range(4)]},
                    "/pam/pressures": {"t": t, "p": [1.0 + t] * 8},
                    "/pam/pressure_des": {"t": t, "p_des": [1.5] * 8}}
            for topic, m in msgs.items():
                w.add_message(ch[topic], log_time=ns, data=json.dumps(m).encode(),
                              publish_time=ns)
        w.finish()
"#;
    run_python(script, &[&d.path("default.mcap"), &d.path("minimal.mcap")]);
    let times: Vec<f64> = (0..50).map(|i| i as f64 * 0.01).collect();
    for name in ["default.mcap", "minimal.mcap"] {
        let out = format!("{name}.parquet");
        d.ok(&["convert", name, "-o", &out]);
        let t = d.read(&out);
        t.validate_contract().unwrap();
        assert_eq!(col(&t, "t"), times.as_slice(), "{name}");
        let q1: Vec<f64> = times.iter().map(|t| (t + 1.0).sin()).collect();
        assert_eq!(col(&t, "q_1"), q1.as_slice(), "{name}");
        assert_eq!(col(&t, "p_3")[20], 1.0 + 20.0 * 0.01, "{name}");
    }
}

#[test]
fn semicolon_csv_converts_and_a_decimal_comma_is_named() {
    let d = Dir::new();
    let mut names = vec!["t".to_string()];
    names.extend((0..4).map(|i| format!("q_{i}")));
    names.extend((0..8).map(|i| format!("p_{i}")));
    names.extend((0..8).map(|i| format!("p_des_{i}")));
    let mut s = format!("# exported with a German locale\n{}\n", names.join(";"));
    for i in 0..20 {
        let row: Vec<String> = (0..names.len())
            .map(|j| format!("{}", i as f64 * 0.01 + j as f64 * 0.1))
            .collect();
        s += &(row.join(";") + "\n");
    }
    d.write("semi.csv", s.as_bytes());
    d.ok(&["convert", "semi.csv", "-o", "semi.parquet"]);
    let t = d.read("semi.parquet");
    assert_eq!(t.names(), names);
    assert_eq!(col(&t, "p_0")[3], 0.03 + 5.0 * 0.1);
    t.validate_contract().unwrap();

    d.write("de.csv", s.replace("0.03", "0,03").as_bytes());
    let r = d.run(&["convert", "de.csv", "-o", "de.parquet"]);
    assert_eq!(r.code, 1);
    assert_eq!(
        r.stderr,
        "pam: error: de.csv: column `t`: row 3 (line 6): `0,03` has a decimal comma; write \
         numbers with a decimal point\n"
    );
    assert!(!d.files().contains(&"de.parquet".to_string()));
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
