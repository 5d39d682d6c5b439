//! CSV codec (through the `csv` crate): a header row of column names, then one row per record.
//!
//! CSV has no types and carries no metadata: `Table.meta` is not written, and is empty on
//! read. Column types are inferred on read:
//! - every cell a number (`NaN`, `inf`, `-inf` included; an empty cell is NaN): f64, except a
//!   column named `episode` whose cells are all integers that fit, which is u32;
//! - every cell `true`/`false` (any case): bool;
//! - otherwise: string. For the contract's f64 columns (`t`, `q_i`, `dq_i`, `q_ref_i`,
//!   `dq_ref_i`, `p_i`, `p_des_i`) a non-number is an error naming the row and column instead.
//!
//! So i64 and u32 columns other than `episode` come back as f64 (exact up to 2^53), and a
//! string column whose cells all look like numbers comes back as f64.
//! f64 values are written in the shortest form that parses back to the same bits: Rust's
//! `{}` Display, or `{:e}` for magnitudes below 1e-5 or from 1e16 on (Display would spell out
//! hundreds of digits). Lines starting with `#` are comments, so files can be annotated.

use std::borrow::Cow;

use csv::{ErrorKind, Position, ReaderBuilder, StringRecord, WriterBuilder};

use super::format::{one_line, DataError, Format};
use super::table::{Column, ColumnData, Table, N_JOINTS, N_MUSCLES};

pub fn encode(table: &Table) -> Result<Vec<u8>, DataError> {
    if table.columns.is_empty() {
        return Ok(Vec::new());
    }
    let err = |e: csv::Error| DataError::Encode {
        format: Format::Csv,
        message: one_line(e),
    };
    // The comment option makes the writer quote a first cell starting with `#`, which the
    // reader would otherwise skip as a comment.
    let mut w = WriterBuilder::new()
        .comment(Some(b'#'))
        .from_writer(Vec::new());
    w.write_record(table.names()).map_err(err)?;
    let mut cell = String::new();
    for row in 0..table.nrows() {
        for c in &table.columns {
            cell.clear();
            use std::fmt::Write;
            match &c.data {
                ColumnData::F64(v) => write_f64(&mut cell, v[row]),
                ColumnData::I64(v) => write!(cell, "{}", v[row]).expect("String"),
                ColumnData::U32(v) => write!(cell, "{}", v[row]).expect("String"),
                ColumnData::Bool(v) => write!(cell, "{}", v[row]).expect("String"),
                ColumnData::Str(v) => cell.push_str(&v[row]),
            }
            w.write_field(&cell).map_err(err)?;
        }
        w.write_record(None::<&[u8]>).map_err(err)?;
    }
    w.into_inner().map_err(|e| DataError::Encode {
        format: Format::Csv,
        message: one_line(e.error()),
    })
}

fn write_f64(out: &mut String, x: f64) {
    use std::fmt::Write;
    let a = x.abs();
    if x.is_nan() {
        out.push_str("NaN");
    } else if a == 0.0 || a.is_infinite() || (1e-5..1e16).contains(&a) {
        write!(out, "{x}").expect("String");
    } else {
        write!(out, "{x:e}").expect("String");
    }
}

/// Names that the contract says are f64: a non-number in them is a user's typo, not a label.
fn is_contract_f64(name: &str) -> bool {
    let indexed = |prefix: &str, n: usize| {
        // `q_01` is not `q_1`: the index must be spelled canonically.
        name.strip_prefix(prefix)
            .and_then(|s| {
                s.parse::<usize>()
                    .ok()
                    .filter(|&i| i < n && s == i.to_string())
            })
            .is_some()
    };
    name == "t"
        || indexed("q_", N_JOINTS)
        || indexed("dq_", N_JOINTS)
        || indexed("q_ref_", N_JOINTS)
        || indexed("dq_ref_", N_JOINTS)
        || indexed("p_", N_MUSCLES)
        || indexed("p_des_", N_MUSCLES)
}

/// The input without its comment lines, and the input line number of each line kept (`None`
/// when there was no comment). We strip comments ourselves rather than with the csv crate's
/// `comment` option because its positions leave comment lines out, which would make the
/// line numbers in error messages wrong.
fn strip_comments(bytes: &[u8]) -> (Cow<'_, [u8]>, Option<Vec<u64>>) {
    #[derive(PartialEq)]
    enum S {
        FieldStart,
        Unquoted,
        Quoted,
        QuoteInQuoted,
    }
    let mut state = S::FieldStart;
    let mut lines = Vec::new();
    let mut comments = Vec::new(); // (start, end) byte ranges of comment lines
    let mut start = 0;
    for (no, line) in (1u64..).zip(bytes.split_inclusive(|&b| b == b'\n')) {
        let range = (start, start + line.len());
        start = range.1;
        // A `#` opens a comment only at the start of a record, not inside a quoted field.
        if state != S::Quoted && line.first() == Some(&b'#') {
            comments.push(range);
            continue;
        }
        lines.push(no);
        for &b in line {
            state = match (state, b) {
                (S::FieldStart, b'"') | (S::QuoteInQuoted, b'"') => S::Quoted,
                (S::Quoted, b'"') => S::QuoteInQuoted,
                (S::Quoted, _) => S::Quoted,
                (_, b',' | b'\n') => S::FieldStart,
                _ => S::Unquoted,
            };
        }
    }
    if comments.is_empty() {
        return (Cow::Borrowed(bytes), None);
    }
    let mut out = Vec::with_capacity(bytes.len());
    let mut at = 0;
    for (a, b) in comments {
        out.extend_from_slice(&bytes[at..a]);
        at = b;
    }
    out.extend_from_slice(&bytes[at..]);
    (Cow::Owned(out), Some(lines))
}

/// The input line of a record, from the csv crate's position in the comment-free text.
fn line_of(lines: &Option<Vec<u64>>, pos: Option<&Position>) -> u64 {
    let Some(p) = pos else { return 0 };
    match lines {
        Some(l) => l.get(p.line() as usize - 1).copied().unwrap_or(p.line()),
        None => p.line(),
    }
}

fn read_error(lines: &Option<Vec<u64>>, e: csv::Error) -> DataError {
    match e.kind() {
        ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => DataError::RaggedCsv {
            line: line_of(lines, pos.as_ref()),
            expected: *expected_len as usize,
            found: *len as usize,
        },
        ErrorKind::Utf8 { pos, .. } => DataError::Csv(match pos {
            Some(p) => format!("line {}: invalid UTF-8", line_of(lines, Some(p))),
            None => "invalid UTF-8".into(),
        }),
        _ => DataError::Csv(one_line(e)),
    }
}

pub fn decode(bytes: &[u8]) -> Result<Table, DataError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes); // Excel's BOM
    let (text, lines) = strip_comments(bytes);
    let mut r = ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_reader(&text[..]);
    let names: Vec<String> = r
        .headers()
        .map_err(|e| read_error(&lines, e))?
        .iter()
        .map(String::from)
        .collect();
    let records: Vec<StringRecord> = r
        .records()
        .collect::<Result<_, _>>()
        .map_err(|e| read_error(&lines, e))?;
    let line = |row: usize| line_of(&lines, records[row].position());

    let mut table = Table::new();
    for (j, name) in names.into_iter().enumerate() {
        let cells = || records.iter().map(move |r| &r[j]);
        let numbers: Result<Vec<f64>, usize> = cells()
            .enumerate()
            .map(|(row, c)| match c.trim() {
                "" => Ok(f64::NAN),
                c => c.parse().map_err(|_| row),
            })
            .collect();
        let data = match numbers {
            Ok(v) => {
                let episode: Option<Vec<u32>> = (name == "episode" && !v.is_empty())
                    .then(|| cells().map(|c| c.trim().parse().ok()).collect())
                    .flatten();
                match episode {
                    Some(e) => ColumnData::U32(e),
                    None => ColumnData::F64(v),
                }
            }
            Err(row) if is_contract_f64(&name) => {
                return Err(DataError::BadNumber {
                    row,
                    line: line(row),
                    column: name,
                    cell: records[row][j].to_string(),
                })
            }
            Err(_) => {
                let bools: Option<Vec<bool>> = cells()
                    .map(|c| match c.trim().to_ascii_lowercase().as_str() {
                        "true" => Some(true),
                        "false" => Some(false),
                        _ => None,
                    })
                    .collect();
                match bools {
                    Some(b) => ColumnData::Bool(b),
                    None => ColumnData::Str(cells().map(String::from).collect()),
                }
            }
        };
        table.columns.push(Column { name, data });
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::table::tests::sample;

    #[test]
    fn round_trip_keeps_f64_bits_and_the_documented_types() {
        let mut t = sample(6);
        let awkward = [1e-300, -0.0, 0.1 + 0.2, 1.0 / 3.0, f64::MAX, -1.5e16];
        t.set_f64("x", awkward.to_vec());
        t.set_f64(
            "special",
            vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e-5, 9e15, 0.0],
        );
        t.set("i", ColumnData::I64(vec![-3, -1, 0, 1, 1 << 52, 7]));
        t.set("episode", ColumnData::U32(vec![0, 0, 1, 1, u32::MAX, 2]));
        t.set("u", ColumnData::U32(vec![5; 6]));
        t.set(
            "ok",
            ColumnData::Bool(vec![true, false, true, true, false, false]),
        );
        let labels = ["a", "", "with, comma", "quote \"q\"", "é\nline", "#x"];
        t.set("label", ColumnData::Str(labels.map(String::from).to_vec()));
        let bytes = encode(&t).unwrap();
        let back = decode(&bytes).unwrap();
        assert_eq!(back.names(), t.names());
        for c in &t.columns {
            let b = &back.column(&c.name).unwrap().data;
            match (&c.data, b) {
                (ColumnData::F64(u), ColumnData::F64(v)) => {
                    let bits = |w: &[f64]| w.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                    if c.name == "special" {
                        assert!(v[0].is_nan());
                        assert_eq!(bits(&u[1..]), bits(&v[1..]));
                    } else {
                        assert_eq!(bits(u), bits(v), "{}", c.name);
                    }
                }
                (ColumnData::I64(u), ColumnData::F64(v)) => {
                    assert_eq!(u.iter().map(|&x| x as f64).collect::<Vec<_>>(), *v)
                }
                (ColumnData::U32(u), ColumnData::F64(v)) if c.name == "u" => {
                    assert_eq!(u.iter().map(|&x| x as f64).collect::<Vec<_>>(), *v)
                }
                (a, b) => assert_eq!(a, b, "{}", c.name),
            }
        }
        assert!(back.meta.is_empty());
        let text = String::from_utf8(bytes).unwrap();
        assert!(
            text.contains(",1e-300,NaN,") && text.contains(",-0,inf,"),
            "{text}"
        );
        assert_eq!(
            decode(&encode(&t.take_rows(&[])).unwrap()).unwrap().nrows(),
            0
        );
    }

    #[test]
    fn comments_blanks_and_number_forms() {
        let csv = "# made by hand\nt,q_0,name,flag\n0,1.5,a,true\n# a note\n1e-3, nan ,b,False\n2,,3,TRUE\n";
        let t = decode(csv.as_bytes()).unwrap();
        assert_eq!(t.f64("t").unwrap(), &[0.0, 1e-3, 2.0]);
        let q = t.f64("q_0").unwrap();
        assert!(q[0] == 1.5 && q[1].is_nan() && q[2].is_nan());
        assert_eq!(
            t.column("name").unwrap().data,
            ColumnData::Str(vec!["a".into(), "b".into(), "3".into()])
        );
        assert_eq!(
            t.column("flag").unwrap().data,
            ColumnData::Bool(vec![true, false, true])
        );
        let t = decode(b"v\ninf\n-inf\n+Infinity\nNaN\n").unwrap();
        let v = t.f64("v").unwrap();
        assert!(v[0] == f64::INFINITY && v[1] == f64::NEG_INFINITY && v[2] == f64::INFINITY);
        assert!(v[3].is_nan());
        assert!(decode(b"").unwrap().columns.is_empty());
    }

    #[test]
    fn errors_name_the_row_column_and_line() {
        let e = decode(b"t,q_0\n0,1\n# c\n1,abc\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "row 1 (line 4), column `q_0`: cannot parse `abc` as a number"
        );
        let e = decode(b"t,q_0\n0,1\n1\n").unwrap_err();
        assert_eq!(e.to_string(), "line 3: expected 2 fields, found 1");
        // A quoted cell over two lines, a `#` inside it, and a comment: lines still count.
        let e = decode(b"# c\nt,s\n0,\"a\n#b\"\n# c\n1,x,y\n").unwrap_err();
        assert_eq!(e.to_string(), "line 6: expected 2 fields, found 3");
        let t = decode(b"t,s\n0,\"a\n#b\"\n").unwrap();
        assert_eq!(
            t.column("s").unwrap().data,
            ColumnData::Str(vec!["a\n#b".into()])
        );
        assert!(decode(b"t\n\xff\n")
            .unwrap_err()
            .to_string()
            .contains("UTF-8"));
        // Not a contract column: a label, not an error.
        let t = decode(b"t,q_9\n0,abc\n").unwrap();
        assert!(matches!(t.column("q_9").unwrap().data, ColumnData::Str(_)));
    }

    #[test]
    fn contract_names() {
        for n in [
            "t", "q_0", "q_3", "dq_1", "q_ref_2", "dq_ref_3", "p_7", "p_des_0",
        ] {
            assert!(is_contract_f64(n), "{n}");
        }
        for n in ["q_4", "p_8", "q_01", "episode", "q_", "tt"] {
            assert!(!is_contract_f64(n), "{n}");
        }
    }
}
