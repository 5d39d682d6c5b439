//! The file-format layer: the entry points every subcommand uses, [`read_table`],
//! [`read_series`] and [`write_table`], and the in-memory [`decode`] and [`encode`]. The
//! formats and the codecs' error live in `codec`, the codecs in `parquet`, `mcapio` and
//! `csvio`; this module only dispatches, names files in errors and writes atomically.

use std::io::{IsTerminal, Read, Write};
use std::path::Path;

pub use super::codec::{DataError, Format, UnknownFormat};
use super::table::{ContractError, Table};
use super::{csvio, mcapio, parquet};

/// Why a file (or a standard stream) could not be read as a table or written from one; each
/// message names the file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{file}: cannot read")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {error}")]
    Decode { file: String, error: DataError },
    #[error("{file}: {error}")]
    Shape { file: String, error: ContractError },
    /// A contract column's value is implausible (see `check`).
    #[error("{file}: {violation}")]
    Implausible { file: String, violation: String },
    #[error("cannot tell the output format of {file}; use --format")]
    NoFormat { file: String },
    #[error("refusing to write binary {0} to a terminal; redirect stdout or use --format csv")]
    BinaryToTerminal(Format),
    #[error("{file}: {error}")]
    Encode { file: String, error: DataError },
    #[error("{file}: cannot write")]
    Write {
        file: String,
        #[source]
        source: std::io::Error,
    },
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
pub fn read_table(path: Option<&Path>, format: Option<Format>) -> Result<Table, FileError> {
    let file = display_name(path, "<stdin>");
    let read = match path {
        Some(p) if !is_std(path) => std::fs::read(p),
        _ => {
            let mut buf = Vec::new();
            std::io::stdin().lock().read_to_end(&mut buf).map(|_| buf)
        }
    };
    let bytes = match read {
        Ok(b) => b,
        Err(source) => return Err(FileError::Read { file, source }),
    };
    let format = format
        .or_else(|| path.filter(|_| !is_std(path)).and_then(Format::from_path))
        .unwrap_or_else(|| Format::sniff(&bytes));
    let table = match decode(&bytes, format) {
        Ok(t) => t,
        Err(error) => return Err(FileError::Decode { file, error }),
    };
    match table.check_shape() {
        Ok(()) => Ok(table),
        Err(error) => Err(FileError::Shape { file, error }),
    }
}

/// Reads a time series: [`read_table`], then every contract column present checked for
/// physical plausibility against `limits` (see `check`); the first violation is the error,
/// naming the file, the row and the column.
pub fn read_series(
    path: Option<&Path>,
    format: Option<Format>,
    limits: &super::check::Limits,
) -> Result<Table, FileError> {
    let table = read_table(path, format)?;
    if let Some(v) = super::check::first(&table, limits) {
        return Err(FileError::Implausible {
            file: display_name(path, "<stdin>"),
            violation: v.to_string(),
        });
    }
    Ok(table)
}

/// The format an output gets: `format` if given, else the file's extension, else CSV on
/// stdout (`None`/`-`); refused when it cannot be told, or when it is binary and stdout is a
/// terminal. [`write_table`] asks it, and a command asks it before any work.
pub fn output_format(path: Option<&Path>, format: Option<Format>) -> Result<Format, FileError> {
    let to_stdout = is_std(path);
    let format = match (format, path.filter(|_| !to_stdout)) {
        (Some(f), _) => f,
        (None, None) => Format::Csv,
        (None, Some(p)) => Format::from_path(p).ok_or_else(|| FileError::NoFormat {
            file: p.display().to_string(),
        })?,
    };
    if to_stdout && format.is_binary() && std::io::stdout().is_terminal() {
        return Err(FileError::BinaryToTerminal(format));
    }
    Ok(format)
}

/// Writes a table to a file, or to stdout for `None`/`-`. The format is `format` if given,
/// else the file's extension, else CSV on stdout ([`output_format`]). Binary formats are
/// refused on a terminal.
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
) -> Result<(), FileError> {
    let format = output_format(path, format)?;
    let file = display_name(path, "<stdout>");
    let to_stdout = is_std(path);
    let bytes = match encode(table, format) {
        Ok(b) => b,
        Err(error) => return Err(FileError::Encode { file, error }),
    };
    let written = match path {
        Some(p) if !to_stdout => super::output::write_file(p, &bytes),
        _ => {
            let mut out = std::io::stdout().lock();
            out.write_all(&bytes).and_then(|()| out.flush())
        }
    };
    written.map_err(|source| FileError::Write { file, source })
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

    /// The flag, else the extension, else CSV on stdout; a name that says nothing is refused.
    #[test]
    fn an_output_gets_the_flag_the_extension_or_csv_on_stdout() {
        let p = |s: &'static str| Some(Path::new(s));
        assert_eq!(output_format(None, None).unwrap(), Format::Csv);
        assert_eq!(output_format(p("-"), None).unwrap(), Format::Csv);
        assert_eq!(output_format(p("x.mcap"), None).unwrap(), Format::Mcap);
        assert_eq!(
            output_format(p("x.dat"), Some(Format::Parquet)).unwrap(),
            Format::Parquet
        );
        assert!(matches!(
            output_format(p("x.dat"), None),
            Err(FileError::NoFormat { file }) if file == "x.dat"
        ));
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
        // The reason is the error's source, as `main` prints the chain.
        let msg = format!(
            "{:#}",
            anyhow::Error::from(read_table(Some(&missing), None).unwrap_err())
        );
        assert!(
            msg.starts_with(&format!("{}: cannot read: ", missing.display())),
            "{msg}"
        );
    }
}
