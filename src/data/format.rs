//! The file-format layer: which formats exist, how to tell them apart, and the two entry
//! points every subcommand uses, [`read_table`] and [`write_table`]. The codecs themselves live
//! in `parquet`, `mcapio` and `csvio`; this module only dispatches, names files in errors and
//! writes atomically.

use std::fmt;
use std::io::{IsTerminal, Read, Write};
use std::path::Path;
use std::str::FromStr;

use anyhow::{anyhow, bail, Context};

use super::table::{ContractError, Table};
use super::{csvio, mcapio, parquet};

/// The on-disk formats of the time-series contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    Parquet,
    Mcap,
    Csv,
}

const PARQUET_MAGIC: &[u8] = b"PAR1";

impl Format {
    pub const ALL: [Format; 3] = [Format::Parquet, Format::Mcap, Format::Csv];

    /// The format a file name implies (`.parquet`/`.pq`, `.mcap`, `.csv`), case-insensitively.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "parquet" | "pq" => Some(Format::Parquet),
            "mcap" => Some(Format::Mcap),
            "csv" => Some(Format::Csv),
            _ => None,
        }
    }

    /// The format of a `--format` value: `parquet` (or `pq`), `mcap`, `csv`.
    pub fn from_name(name: &str) -> Option<Format> {
        match name.to_ascii_lowercase().as_str() {
            "parquet" | "pq" => Some(Format::Parquet),
            "mcap" => Some(Format::Mcap),
            "csv" => Some(Format::Csv),
            _ => None,
        }
    }

    /// Guesses the format from the first bytes: the binary formats have magic numbers, and
    /// anything else is taken for CSV (whose decoder then says what is wrong with it).
    pub fn sniff(bytes: &[u8]) -> Format {
        if bytes.starts_with(PARQUET_MAGIC) {
            Format::Parquet
        } else if bytes.starts_with(::mcap::MAGIC) {
            Format::Mcap
        } else {
            Format::Csv
        }
    }

    /// Whether the format is unfit for a terminal.
    pub fn is_binary(self) -> bool {
        !matches!(self, Format::Csv)
    }

    /// The lower-case name used by `--format`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Parquet => "parquet",
            Format::Mcap => "mcap",
            Format::Csv => "csv",
        }
    }

    /// The usual file extension, without the dot.
    pub fn extension(self) -> &'static str {
        self.name()
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Parquet => "Parquet",
            Format::Mcap => "MCAP",
            Format::Csv => "CSV",
        })
    }
}

impl FromStr for Format {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Format::from_name(s)
            .ok_or_else(|| format!("unknown format `{s}` (expected parquet, mcap or csv)"))
    }
}

/// Why bytes could not become a table, or a table could not become bytes. Each message is one
/// short line; the caller puts the file name in front.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("not a valid Parquet file: {0}")]
    Parquet(String),
    #[error("not a valid MCAP file: {0}")]
    Mcap(String),
    #[error("truncated MCAP file")]
    TruncatedMcap,
    #[error("not a valid CSV file: {0}")]
    Csv(String),
    #[error("line {line}: expected {expected} fields, found {found}")]
    RaggedCsv {
        line: u64,
        expected: usize,
        found: usize,
    },
    #[error("row {row} (line {line}), column `{column}`: cannot parse `{cell}` as a number")]
    BadNumber {
        row: usize,
        line: u64,
        column: String,
        cell: String,
    },
    #[error("column `{column}` has unsupported type {dtype}")]
    UnsupportedType { column: String, dtype: String },
    #[error(
        "column `{column}` has a null at row {row} (only f64 columns may have nulls, read as NaN)"
    )]
    Null { column: String, row: usize },
    #[error("column `{column}`: {message}")]
    BadValue { column: String, message: String },
    #[error("cannot write {format}: {message}")]
    Encode { format: Format, message: String },
    #[error(transparent)]
    Shape(#[from] ContractError),
}

/// The first line of a library's message: some (polars) span several lines, ours are one.
pub(crate) fn one_line(msg: impl fmt::Display) -> String {
    let s = msg.to_string();
    s.lines().next().unwrap_or("").trim().to_string()
}

/// Runs a library call that might panic on hostile input and turns a panic into an error.
/// A last line of defence: the codecs check what they can before calling the library.
pub(crate) fn guard<T>(
    what: impl FnOnce(String) -> DataError,
    f: impl FnOnce() -> Result<T, DataError>,
) -> Result<T, DataError> {
    match quiet_catch_unwind(f) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown error".to_string());
            Err(what(format!("reader failed: {}", one_line(msg))))
        }
    }
}

/// Parses `bytes` as `format`. Never panics, whatever the bytes.
pub fn decode(bytes: &[u8], format: Format) -> Result<Table, DataError> {
    match format {
        Format::Parquet => parquet::decode(bytes),
        Format::Mcap => mcapio::decode(bytes),
        Format::Csv => csvio::decode(bytes),
    }
}

/// Serializes `table` as `format`, entirely in memory.
pub fn encode(table: &Table, format: Format) -> Result<Vec<u8>, DataError> {
    table.check_shape()?;
    match format {
        Format::Parquet => parquet::encode(table),
        Format::Mcap => mcapio::encode(table),
        Format::Csv => csvio::encode(table),
    }
}

thread_local! {
    static QUIET_PANICS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// `catch_unwind` that also keeps the panic message of a library's failure on bad bytes off
/// stderr (the caller turns it into one error line). A hook installed once delegates to the
/// previous one except on a thread inside this function, so real bugs elsewhere still print.
fn quiet_catch_unwind<T>(f: impl FnOnce() -> T) -> std::thread::Result<T> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET_PANICS.with(|q| q.get()) {
                prev(info)
            }
        }));
    });
    QUIET_PANICS.with(|q| q.set(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET_PANICS.with(|q| q.set(false));
    r
}

/// `None` and `-` mean the standard stream.
fn is_std(path: Option<&Path>) -> bool {
    path.is_none_or(|p| p.as_os_str() == "-")
}

fn display_name(path: Option<&Path>, stdio: &str) -> String {
    match path {
        Some(p) if !is_std(Some(p)) => p.display().to_string(),
        _ => stdio.to_string(),
    }
}

/// Reads a table from a file, or from stdin for `None`/`-`. The format is `format` if given,
/// else the file's extension, else sniffed from the content. Checks the table's shape (equal
/// column lengths, unique names) but not the column contract, which is the caller's to choose.
pub fn read_table(path: Option<&Path>, format: Option<Format>) -> anyhow::Result<Table> {
    let name = display_name(path, "<stdin>");
    let bytes = match path {
        Some(p) if !is_std(path) => {
            std::fs::read(p).with_context(|| format!("{name}: cannot read"))?
        }
        _ => {
            let mut buf = Vec::new();
            std::io::stdin()
                .lock()
                .read_to_end(&mut buf)
                .with_context(|| format!("{name}: cannot read"))?;
            buf
        }
    };
    let format = format
        .or_else(|| path.filter(|_| !is_std(path)).and_then(Format::from_path))
        .unwrap_or_else(|| Format::sniff(&bytes));
    let table = decode(&bytes, format).map_err(|e| anyhow!("{name}: {e}"))?;
    table.check_shape().map_err(|e| anyhow!("{name}: {e}"))?;
    Ok(table)
}

/// Reads a time series: [`read_table`], then every contract column present checked for
/// physical plausibility against `limits` (see `check`); the first violation is the error,
/// naming the file, the row and the column.
pub fn read_series(
    path: Option<&Path>,
    format: Option<Format>,
    limits: &super::check::Limits,
) -> anyhow::Result<Table> {
    let table = read_table(path, format)?;
    if let Some(v) = super::check::first(&table, limits) {
        bail!("{}: {v}", display_name(path, "<stdin>"));
    }
    Ok(table)
}

/// Writes a table to a file, or to stdout for `None`/`-`. The format is `format` if given,
/// else the file's extension; stdout needs `format`. Binary formats are refused on a terminal.
///
/// The table is encoded fully in memory before anything is written, then written by
/// [`super::output::write_file`] (atomic replace of a regular file, streaming into a device or
/// FIFO), so a failed run never leaves a partial output. A broken pipe
/// on stdout comes back with the `std::io::Error` (kind `BrokenPipe`) as the root cause, so
/// that `main` can exit quietly when a downstream `head` closes the pipe.
pub fn write_table(
    table: &Table,
    path: Option<&Path>,
    format: Option<Format>,
) -> anyhow::Result<()> {
    let name = display_name(path, "<stdout>");
    let to_stdout = is_std(path);
    let Some(format) = format.or_else(|| path.filter(|_| !to_stdout).and_then(Format::from_path))
    else {
        bail!("cannot tell the output format of {name}; use --format");
    };
    if to_stdout && format.is_binary() && std::io::stdout().is_terminal() {
        bail!(
            "refusing to write binary {format} to a terminal; redirect stdout or use --format csv"
        );
    }
    let bytes = encode(table, format).map_err(|e| anyhow!("{name}: {e}"))?;
    match path {
        Some(p) if !to_stdout => {
            super::output::write_file(p, &bytes).with_context(|| format!("{name}: cannot write"))
        }
        _ => {
            let mut out = std::io::stdout().lock();
            out.write_all(&bytes)
                .and_then(|()| out.flush())
                .with_context(|| format!("{name}: cannot write"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::table::tests::sample;
    use crate::data::ColumnData;

    #[test]
    fn format_names_paths_and_sniffing() {
        assert_eq!(
            Format::from_path(Path::new("a/b.parquet")),
            Some(Format::Parquet)
        );
        assert_eq!(Format::from_path(Path::new("b.PQ")), Some(Format::Parquet));
        assert_eq!(Format::from_path(Path::new("b.mcap")), Some(Format::Mcap));
        assert_eq!(Format::from_path(Path::new("b.csv")), Some(Format::Csv));
        assert_eq!(Format::from_path(Path::new("b.txt")), None);
        assert_eq!(Format::from_path(Path::new("csv")), None);
        for f in Format::ALL {
            assert_eq!(Format::from_name(f.name()), Some(f));
            assert_eq!(f.name().parse::<Format>(), Ok(f));
        }
        assert_eq!(Format::from_name("MCAP"), Some(Format::Mcap));
        assert!("xml".parse::<Format>().is_err());

        let t = sample(3);
        for f in Format::ALL {
            assert_eq!(Format::sniff(&encode(&t, f).unwrap()), f);
        }
        assert_eq!(Format::sniff(b""), Format::Csv);
        assert_eq!(Format::sniff(b"PAR"), Format::Csv);
        assert!(Format::Parquet.is_binary() && Format::Mcap.is_binary());
        assert!(!Format::Csv.is_binary());
    }

    #[test]
    fn files_round_trip_atomically_and_name_themselves_in_errors() {
        let dir = tempfile::tempdir().unwrap();
        let mut t = sample(4);
        t.set("episode", ColumnData::U32(vec![0, 0, 1, 1]));
        t.meta.insert("seed".into(), "7".into());
        for f in Format::ALL {
            let path = dir.path().join(format!("x.{}", f.extension()));
            write_table(&t, Some(&path), None).unwrap();
            let back = read_table(Some(&path), None).unwrap();
            assert_eq!(back.columns, t.columns, "{f}");
            // Sniffed when the name says nothing.
            let odd = dir.path().join(format!("x_{}.dat", f.name()));
            std::fs::copy(&path, &odd).unwrap();
            assert_eq!(read_table(Some(&odd), None).unwrap().columns, t.columns);
        }
        // Unknown extension and no flag: an error, and no file.
        let err = write_table(&t, Some(&dir.path().join("y.dat")), None).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "cannot tell the output format of {}; use --format",
                dir.path().join("y.dat").display()
            )
        );
        // A failing encode leaves nothing behind (duplicate column).
        let mut dup = t.clone();
        dup.columns.push(dup.columns[0].clone());
        let target = dir.path().join("dup.parquet");
        assert!(write_table(&dup, Some(&target), None).is_err());
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.starts_with(".pam-") || n == "dup.parquet")
            .collect();
        assert!(left.is_empty(), "{left:?}");

        let bad = dir.path().join("bad.mcap");
        std::fs::write(&bad, b"\x89MCAP0\r\nxx").unwrap();
        let msg = format!("{:#}", read_table(Some(&bad), None).unwrap_err());
        assert!(msg.starts_with(&format!("{}: ", bad.display())), "{msg}");
        let missing = dir.path().join("missing.csv");
        let msg = format!("{:#}", read_table(Some(&missing), None).unwrap_err());
        assert!(
            msg.starts_with(&format!("{}: cannot read: ", missing.display())),
            "{msg}"
        );
    }
}
