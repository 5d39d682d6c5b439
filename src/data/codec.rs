//! The names every codec shares: the formats of the time-series contract and how to tell
//! them apart, the error of bytes that cannot become a table (or a table that cannot become
//! bytes), and the guard that turns a library's panic on hostile bytes into that error. The
//! codecs (`parquet`, `mcapio`, `csvio`) and the dispatch (`format`) import them from here.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use super::table::ContractError;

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

/// A `--format` value that names no format.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unknown format `{0}` (expected parquet, mcap or csv)")]
pub struct UnknownFormat(pub String);

impl FromStr for Format {
    type Err = UnknownFormat;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Format::from_name(s).ok_or_else(|| UnknownFormat(s.to_string()))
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
