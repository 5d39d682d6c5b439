//! A seeded, bounded fuzz test of the three readers, run with the unit tests: mutations of
//! valid files (bit flips, byte overwrites, truncations, insertions, splices of two files,
//! random bytes behind the right magic). Whatever the bytes, `decode` returns: an error of one
//! line, or a table of consistent shape. A panic in our own code fails the test; a panic in a
//! library that `format::guard` turns into an error is counted (`reader failed:`), since it
//! is a library's bug we can only contain.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};

use super::format::{decode, encode, Format};
use super::table::tests::sample;
use super::table::{ColumnData, Table};
use crate::rng::Rng;

/// Valid tables of every column type, with and without rows and metadata.
fn corpus() -> Vec<Table> {
    let mut a = sample(40);
    a.set(
        "episode",
        ColumnData::U32((0..40).map(|i| i / 10).collect()),
    );
    a.set(
        "i",
        ColumnData::I64((0..40).map(|i| i * 1_000_003 - 7).collect()),
    );
    a.set(
        "ok",
        ColumnData::Bool((0..40).map(|i| i % 3 == 0).collect()),
    );
    a.set(
        "label",
        ColumnData::Str(
            (0..40)
                .map(|i| format!("seg {}, \"{}\"", i % 4, i))
                .collect(),
        ),
    );
    a.meta.insert("seed".into(), "7".into());
    a.meta.insert("command".into(), "pam record -o x".into());
    let mut only_t = Table::new();
    only_t.set_f64("t", vec![0.0, 0.5, 1.0]);
    vec![a.clone(), sample(3), only_t, a.take_rows(&[])]
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Mutation {
    BitFlips,
    Overwrite,
    Truncate,
    Insert,
    Splice,
    RandomWithMagic,
}

const MUTATIONS: [Mutation; 6] = [
    Mutation::BitFlips,
    Mutation::Overwrite,
    Mutation::Truncate,
    Mutation::Insert,
    Mutation::Splice,
    Mutation::RandomWithMagic,
];

fn mutate(rng: &mut Rng, m: Mutation, a: &[u8], b: &[u8], format: Format) -> Vec<u8> {
    let mut x = a.to_vec();
    let pos = |rng: &mut Rng, n: usize| rng.below(n.max(1));
    match m {
        Mutation::BitFlips => {
            for _ in 0..1 + rng.below(8) {
                let i = pos(rng, x.len());
                if let Some(byte) = x.get_mut(i) {
                    *byte ^= 1 << rng.below(8);
                }
            }
        }
        Mutation::Overwrite => {
            for _ in 0..1 + rng.below(4) {
                let i = pos(rng, x.len());
                if let Some(byte) = x.get_mut(i) {
                    // Often a byte that means something: 0, 0xff, a varint edge, a delimiter.
                    *byte = match rng.below(6) {
                        0 => 0,
                        1 => 0xff,
                        2 => 0x80,
                        3 => b',',
                        4 => b'\n',
                        _ => rng.below(256) as u8,
                    };
                }
            }
        }
        Mutation::Truncate => x.truncate(pos(rng, x.len())),
        Mutation::Insert => {
            let i = pos(rng, x.len() + 1);
            let n = 1 + rng.below(16);
            let junk: Vec<u8> = (0..n).map(|_| rng.below(256) as u8).collect();
            x.splice(i..i, junk);
        }
        Mutation::Splice => {
            let (i, j) = (pos(rng, a.len()), pos(rng, b.len()));
            x.truncate(i);
            x.extend_from_slice(&b[j..]);
        }
        Mutation::RandomWithMagic => {
            let n = rng.below(600);
            let body: Vec<u8> = match format {
                // Text-like bytes give the CSV reader more than invalid UTF-8 to chew on.
                Format::Csv => (0..n)
                    .map(|_| b"0123456789.,;|\t\n\"#-eEinfa tq_"[rng.below(29)])
                    .collect(),
                _ => (0..n).map(|_| rng.below(256) as u8).collect(),
            };
            x = match format {
                Format::Parquet => [&b"PAR1"[..], &body, b"PAR1"].concat(),
                Format::Mcap => [::mcap::MAGIC, &body].concat(),
                Format::Csv => body,
            };
        }
    }
    x
}

/// Bit-exact equality of two tables, NaN payloads included.
fn same(a: &Table, b: &Table) -> bool {
    a.meta == b.meta
        && a.names() == b.names()
        && a.columns
            .iter()
            .zip(&b.columns)
            .all(|(x, y)| match (&x.data, &y.data) {
                (ColumnData::F64(u), ColumnData::F64(v)) => {
                    u.len() == v.len() && u.iter().zip(v).all(|(p, q)| p.to_bits() == q.to_bits())
                }
                (u, v) => u == v,
            })
}

#[derive(Debug, Default)]
struct Outcomes {
    ok: usize,
    errors: usize,
    /// Errors that are a library's panic caught by `guard`.
    guarded: usize,
}

#[test]
fn readers_never_panic_and_return_consistent_tables() {
    const CASES_PER_FORMAT: usize = 2000;
    let start = std::time::Instant::now();
    let mut failures: Vec<String> = Vec::new();
    let mut report: BTreeMap<(&str, Mutation), Outcomes> = BTreeMap::new();
    for format in Format::ALL {
        let tables = corpus();
        let files: Vec<Vec<u8>> = tables.iter().map(|t| encode(t, format).unwrap()).collect();
        let mut rng = Rng::stream(2026, format as u64);
        for case in 0..CASES_PER_FORMAT {
            let m = MUTATIONS[case % MUTATIONS.len()];
            let source = rng.below(files.len());
            let a = &files[source];
            let b = &files[rng.below(files.len())];
            let bytes = mutate(&mut rng, m, a, b, format);
            let o = report.entry((format.name(), m)).or_default();
            match catch_unwind(AssertUnwindSafe(|| decode(&bytes, format))) {
                Err(_) => failures.push(format!("{format} {m:?} case {case}: panicked")),
                Ok(Err(e)) => {
                    let msg = e.to_string();
                    o.errors += 1;
                    if msg.contains("reader failed:") {
                        o.guarded += 1;
                    }
                    if msg.contains('\n') || msg.trim().is_empty() {
                        failures.push(format!("{format} {m:?} case {case}: message {msg:?}"));
                    }
                }
                Ok(Ok(t)) => {
                    o.ok += 1;
                    if let Err(e) = t.check_shape() {
                        failures.push(format!("{format} {m:?} case {case}: {e}"));
                    }
                    // The binary formats carry checksums: damage in place or inserted bytes
                    // are refused, or landed where they do not change the table (an index
                    // that polars does not read, say).
                    let in_place = matches!(
                        m,
                        Mutation::BitFlips | Mutation::Overwrite | Mutation::Insert
                    );
                    if in_place && format != Format::Csv && !same(&t, &tables[source]) {
                        failures.push(format!("{format} {m:?} case {case}: silently changed"));
                    }
                }
            }
        }
    }
    let elapsed = start.elapsed();
    for ((f, m), o) in &report {
        eprintln!("{f:8} {m:?}: {o:?}");
    }
    eprintln!("{} cases in {elapsed:?}", 3 * CASES_PER_FORMAT);
    assert!(
        failures.is_empty(),
        "{} failures: {failures:#?}",
        failures.len()
    );
    // Every mutation must reach the readers' error paths, or the test proves little.
    for ((f, m), o) in &report {
        assert!(o.errors > 0, "{f} {m:?} never failed to decode: {o:?}");
    }
    // The guard is the last line of defence, not the way bad input is found: the readers'
    // own checks catch nearly everything before a library can panic on it.
    let guarded: usize = report.values().map(|o| o.guarded).sum();
    let errors: usize = report.values().map(|o| o.errors).sum();
    assert!(
        guarded * 50 < errors,
        "{guarded} of {errors} errors were library panics"
    );
}
