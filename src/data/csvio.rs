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
//!
//! The delimiter is `,` on write. On read it is sniffed from the header and the first rows:
//! `,`, `;`, tab or `|`, whichever splits them all into the same number (at least two) of
//! fields. When two do, or none does and the header does not tell either, the file is refused
//! rather than read as one column. A decimal comma (`1,5` in a `;` file) is refused by name:
//! it is not a number to pam, and would otherwise make a column of strings.

use std::borrow::Cow;

use csv::{ErrorKind, Position, ReaderBuilder, StringRecord, WriterBuilder};

use super::codec::{one_line, DataError, Format};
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
fn strip_comments(bytes: &[u8], delim: u8) -> (Cow<'_, [u8]>, Option<Vec<u64>>) {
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
                (_, b'\n') => S::FieldStart,
                (_, b) if b == delim => S::FieldStart,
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

/// The delimiters a CSV file may use, as named in messages.
const DELIMITERS: [(u8, &str); 4] = [(b',', "`,`"), (b';', "`;`"), (b'\t', "tab"), (b'|', "`|`")];

/// The delimiter of a CSV file, from the header and up to 20 rows after it (see the module
/// docs for the rule).
fn sniff_delimiter(bytes: &[u8]) -> Result<u8, DataError> {
    const ROWS: usize = 20;
    // Enough lines for the header and the rows, with room for comments between them.
    let mut end = 0;
    for line in bytes.split_inclusive(|&b| b == b'\n').take(4 * (ROWS + 1)) {
        end += line.len();
    }
    let sample = &bytes[..end];
    // Field counts of the first records (the last one may be cut off, so it is dropped).
    let counts = |delim: u8| -> Vec<usize> {
        let (text, _) = strip_comments(sample, delim);
        let mut c: Vec<usize> = ReaderBuilder::new()
            .delimiter(delim)
            .has_headers(false)
            .flexible(true)
            .from_reader(&text[..])
            .records()
            .take(ROWS + 2)
            .map_while(Result::ok)
            .map(|r| r.len())
            .collect();
        if end < bytes.len() || c.len() > ROWS + 1 {
            c.pop();
        }
        c
    };
    struct Split {
        delim: u8,
        name: &'static str,
        /// Rows (after the header) with as many fields as the header, and rows sampled.
        matching: usize,
        rows: usize,
    }
    let split: Vec<Split> = DELIMITERS
        .iter()
        .filter_map(|&(delim, name)| {
            let c = counts(delim);
            let header = *c.first()?;
            (header >= 2).then(|| Split {
                delim,
                name,
                matching: c[1..].iter().filter(|&&n| n == header).count(),
                rows: c.len() - 1,
            })
        })
        .collect();
    let names = |v: &[&Split]| v.iter().map(|s| s.name).collect::<Vec<_>>().join(" and ");
    let even: Vec<&Split> = split.iter().filter(|s| s.matching == s.rows).collect();
    match even.as_slice() {
        [one] => return Ok(one.delim),
        [] => {}
        many => {
            return Err(DataError::Csv(format!(
                "cannot tell the delimiter: {} both split the header and the first rows evenly",
                names(many)
            )))
        }
    }
    // None splits every row like the header: one column if none splits the header, else the
    // best match, whose reader then names the first line that does not fit.
    let Some(best) = split.iter().map(|s| s.matching).max() else {
        return Ok(b',');
    };
    let top: Vec<&Split> = split.iter().filter(|s| s.matching == best).collect();
    match top.as_slice() {
        [one] => Ok(one.delim),
        _ => Err(DataError::Csv(format!(
            "cannot tell the delimiter: {} both split the header but not the rows alike",
            names(&top)
        ))),
    }
}

/// `1,5` or `-0,25e3`: a number written with a decimal comma (digits on both sides).
fn decimal_comma(cell: &str) -> bool {
    let c = cell.trim();
    let Some((int, frac)) = c.split_once(',') else {
        return false;
    };
    int.ends_with(|ch: char| ch.is_ascii_digit())
        && frac.starts_with(|ch: char| ch.is_ascii_digit())
        && format!("{int}.{frac}").parse::<f64>().is_ok()
}

pub fn decode(bytes: &[u8]) -> Result<Table, DataError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes); // Excel's BOM
    let delim = sniff_delimiter(bytes)?;
    let (text, lines) = strip_comments(bytes, delim);
    let mut r = ReaderBuilder::new()
        .delimiter(delim)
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
        // Only a non-comma file can hold an unquoted decimal comma. It is refused where it
        // made the column fail as numbers: the first failing cell has one, or every cell is a
        // number with or without one (the user's locale, not a column of strings).
        if let (Err(first), false) = (&numbers, delim == b',') {
            let numeric = |c: &str| c.trim().is_empty() || c.trim().parse::<f64>().is_ok();
            let at = cells().position(decimal_comma);
            if let Some(row) =
                at.filter(|&r| r == *first || cells().all(|c| numeric(c) || decimal_comma(c)))
            {
                return Err(DataError::BadValue {
                    column: name,
                    message: format!(
                        "row {row} (line {}): `{}` has a decimal comma; write numbers with a \
                         decimal point",
                        line(row),
                        records[row][j].trim()
                    ),
                });
            }
        }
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
    // A header naming a column twice would make a table that no command can use.
    table.check_shape()?;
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
    fn the_delimiter_is_sniffed_from_the_header_and_rows() {
        let expect = |t: &Table| {
            assert_eq!(t.names(), ["t", "q_0", "label"]);
            assert_eq!(t.f64("t").unwrap(), &[0.0, 0.01]);
            assert_eq!(t.f64("q_0").unwrap(), &[1.5, -2.0]);
            assert_eq!(
                t.column("label").unwrap().data,
                ColumnData::Str(vec!["a,b".into(), "c;d|e".into()])
            );
        };
        for d in [",", ";", "\t", "|"] {
            // A comment with other delimiters in it, quotes, and text holding the others.
            let quoted = |s: &str| {
                if s.contains(d) {
                    format!("\"{s}\"")
                } else {
                    s.into()
                }
            };
            let csv = format!(
                "# made; by, hand|\tx\nt{d}q_0{d}label\n0{d}1.5{d}{}\n0.01{d}-2{d}{}\n",
                quoted("a,b"),
                quoted("c;d|e")
            );
            expect(&decode(csv.as_bytes()).unwrap_or_else(|e| panic!("{d:?}: {e}")));
        }
        // One column has no delimiter to find; pam's own output is plain commas.
        assert_eq!(decode(b"v\n1\n2\n").unwrap().f64("v").unwrap(), &[1.0, 2.0]);
        let t = decode(b"a;b\n").unwrap();
        assert_eq!(t.names(), ["a", "b"]);
        // Ragged rows still get the line that does not fit, in the delimiter the header has.
        let e = decode(b"t;q_0\n0;1\n1\n").unwrap_err();
        assert_eq!(e.to_string(), "line 3: expected 2 fields, found 1");
        // Two delimiters that split everything alike, or none that splits the rows alike.
        let e = decode(b"a,b;c\n1,2;3\n").unwrap_err().to_string();
        assert_eq!(
            e,
            "not a valid CSV file: cannot tell the delimiter: `,` and `;` both split the \
             header and the first rows evenly"
        );
        let e = decode(b"a,b;c\n1,2\n1;2\n").unwrap_err().to_string();
        assert!(e.contains("cannot tell the delimiter: `,` and `;` both split the header but not the rows alike"), "{e}");
    }

    #[test]
    fn a_decimal_comma_is_named() {
        let e = decode(b"# de-DE\nt;q_0;temp\n0;1,5;20\n0,01;2;20,5\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "column `t`: row 1 (line 4): `0,01` has a decimal comma; write numbers with a \
             decimal point"
        );
        // Also where the column would otherwise have become strings (not a contract name).
        let e = decode(b"x;temp\n1;20\n2; 20,5\n").unwrap_err().to_string();
        assert!(
            e.starts_with("column `temp`: row 1 (line 3): `20,5` has a decimal comma"),
            "{e}"
        );
        // A label column of words is still a label; a quoted `1,5` in a comma file is text.
        let t = decode(b"x;name\n1;ab\n2;1,5\n").unwrap();
        assert!(matches!(t.column("name").unwrap().data, ColumnData::Str(_)));
        let t = decode(b"x,name\n1,\"1,5\"\n").unwrap();
        assert_eq!(
            t.column("name").unwrap().data,
            ColumnData::Str(vec!["1,5".into()])
        );
        for (cell, dc) in [
            ("1,5", true),
            ("-0,25e3", true),
            (" 3,0 ", true),
            ("1,", false),
            (",5", false),
            ("1,2,3", false),
            ("a,b", false),
            ("1.5", false),
        ] {
            assert_eq!(decimal_comma(cell), dc, "{cell}");
        }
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
