//! Parquet codec (through polars). Column types map one to one: f64 <-> Float64, i64 <->
//! Int64, u32 <-> UInt32, bool <-> Boolean, string <-> String. Files from other tools may also
//! hold Float32 (read as f64), Int8/16/32 (as i64), UInt8/16 (as u32) and UInt64 (as i64 when
//! every value fits). `Table.meta` is the file's key-value metadata, one entry per key.
//! A null reads as NaN in a float column and is an error in any other.

use polars::prelude::{
    self as pl, DataFrame, DataType, KeyValueMetadata, ParquetReader, ParquetWriter, SerReader,
};

use super::format::{guard, one_line, DataError, Format};
use super::table::{Column, ColumnData, Table};

/// Key-value entries that the Parquet/Arrow writers add themselves: not provenance.
const WRITER_KEYS: &[&str] = &["ARROW:schema"];

pub fn encode(table: &Table) -> Result<Vec<u8>, DataError> {
    let err = |e: pl::PolarsError| DataError::Encode {
        format: Format::Parquet,
        message: one_line(e),
    };
    let columns: Vec<pl::Column> = table
        .columns
        .iter()
        .map(|c| {
            let name = c.name.as_str().into();
            match &c.data {
                ColumnData::F64(v) => pl::Column::new(name, v),
                ColumnData::I64(v) => pl::Column::new(name, v),
                ColumnData::U32(v) => pl::Column::new(name, v),
                ColumnData::Bool(v) => pl::Column::new(name, v),
                ColumnData::Str(v) => pl::Column::new(name, v),
            }
        })
        .collect();
    let mut df = DataFrame::new(table.nrows(), columns).map_err(err)?;
    let kv = table
        .meta
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let mut out = Vec::new();
    ParquetWriter::new(&mut out)
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(kv)))
        .finish(&mut df)
        .map_err(err)?;
    Ok(out)
}

/// Never panics: polars is called behind `guard`, since a corrupt file may reach code in it
/// that asserts rather than returns an error.
pub fn decode(bytes: &[u8]) -> Result<Table, DataError> {
    guard(DataError::Parquet, || decode_inner(bytes))
}

fn decode_inner(bytes: &[u8]) -> Result<Table, DataError> {
    let bad = |e: pl::PolarsError| DataError::Parquet(one_line(e));
    // Cheap checks first, so the common "this is not Parquet at all" gets a clear message.
    if bytes.len() < 12 || !bytes.starts_with(b"PAR1") || !bytes.ends_with(b"PAR1") {
        return Err(DataError::Parquet(
            "missing PAR1 magic (truncated or not Parquet)".into(),
        ));
    }
    let mut reader = ParquetReader::new(std::io::Cursor::new(bytes));
    let meta = reader.get_metadata().map_err(bad)?.clone();
    check_pages(bytes, &meta)?;
    let df = reader.finish().map_err(bad)?;

    let mut table = Table::new();
    for kv in meta.key_value_metadata().iter().flatten() {
        if !WRITER_KEYS.contains(&kv.key.as_str()) {
            table
                .meta
                .insert(kv.key.clone(), kv.value.clone().unwrap_or_default());
        }
    }
    for col in df.columns() {
        let name = col.name().to_string();
        let data = column_data(&name, col.as_materialized_series())?;
        table.columns.push(Column { name, data });
    }
    Ok(table)
}

/// Checks the column chunks and page headers against each other and the file size before
/// polars decodes the pages: polars trusts these counts and sizes, and a corrupt one (say a
/// negative `num_values`) makes it attempt an allocation so large that the process aborts,
/// which no `catch_unwind` can stop. Only flat columns are accepted (the table has no other
/// kind), so every page value is one row.
fn check_pages(bytes: &[u8], meta: &pl::FileMetadata) -> Result<(), DataError> {
    let bad = |m: String| DataError::Parquet(m);
    let mut rows = 0usize;
    for rg in &meta.row_groups {
        let n = rg.num_rows();
        rows = rows.saturating_add(n);
        for c in rg.parquet_columns() {
            let name = c.descriptor().path_in_schema.join(".");
            if c.descriptor().path_in_schema.len() != 1
                || c.descriptor().descriptor.max_rep_level != 0
            {
                return Err(DataError::UnsupportedType {
                    column: name,
                    dtype: "nested".into(),
                });
            }
            let start = c.dictionary_page_offset().unwrap_or(c.data_page_offset());
            let len = c.compressed_size();
            let end = start.checked_add(len).unwrap_or(-1);
            if start < 4 || len < 0 || end > bytes.len() as i64 - 8 {
                return Err(bad(format!("column `{name}`: chunk outside the file")));
            }
            if c.num_values() != n as i64 {
                return Err(bad(format!(
                    "column `{name}`: {} values in {n} rows",
                    c.num_values()
                )));
            }
            let mut chunk = &bytes[start as usize..end as usize];
            let mut values = 0i64;
            while !chunk.is_empty() {
                let (h, used) = PageHeader::parse(chunk)
                    .ok_or_else(|| bad(format!("column `{name}`: bad page header")))?;
                let body = chunk.len() - used;
                let sane = |v: i64, max: i64| (0..=max).contains(&v);
                let ok = sane(h.compressed, body as i64)
                    && sane(h.uncompressed, i32::MAX as i64)
                    && match h.kind {
                        // Data page (v1, v2): values count toward the rows.
                        0 | 3 => {
                            values = values.saturating_add(h.num_values);
                            sane(h.num_values, n as i64)
                                && h.v2.iter().all(|&(nulls, nrows, def, rep)| {
                                    sane(nulls, h.num_values)
                                        && sane(nrows, h.num_values)
                                        && sane(
                                            def.saturating_add(rep),
                                            h.compressed.min(h.uncompressed),
                                        )
                                        && sane(def, i64::MAX)
                                        && sane(rep, i64::MAX)
                                })
                        }
                        // Dictionary page: even bit-packed, 8 values take a byte.
                        2 => sane(h.num_values, h.uncompressed.saturating_mul(8) + 8),
                        1 => true, // index page
                        _ => false,
                    };
                if !ok {
                    return Err(bad(format!("column `{name}`: bad page header")));
                }
                chunk = &chunk[used + h.compressed as usize..];
            }
            if values != n as i64 {
                return Err(bad(format!(
                    "column `{name}`: pages hold {values} values, expected {n}"
                )));
            }
        }
    }
    if rows != meta.num_rows {
        return Err(bad(format!(
            "row groups hold {rows} rows, the footer says {}",
            meta.num_rows
        )));
    }
    Ok(())
}

/// The fields of a Parquet page header that `check_pages` needs (-1 when absent).
struct PageHeader {
    kind: i64,
    uncompressed: i64,
    compressed: i64,
    num_values: i64,
    /// Data page v2: num_nulls, num_rows, definition and repetition levels byte lengths.
    v2: Option<(i64, i64, i64, i64)>,
}

impl PageHeader {
    /// Parses a header (Thrift compact protocol) at the start of `b`; returns it and its length.
    fn parse(b: &[u8]) -> Option<(PageHeader, usize)> {
        let mut t = Thrift { b, pos: 0 };
        let mut h = PageHeader {
            kind: -1,
            uncompressed: -1,
            compressed: -1,
            num_values: -1,
            v2: None,
        };
        t.fields(0, &mut |t, id, ty| {
            match (id, ty) {
                (1, 5) => h.kind = t.zigzag()?,
                (2, 5) => h.uncompressed = t.zigzag()?,
                (3, 5) => h.compressed = t.zigzag()?,
                // data_page_header, dictionary_page_header: num_values is field 1.
                (5 | 7, 12) => t.fields(1, &mut |t, id, ty| {
                    match (id, ty) {
                        (1, 5) => h.num_values = t.zigzag()?,
                        _ => t.skip(ty, 2)?,
                    }
                    Some(())
                })?,
                (8, 12) => {
                    let mut v2 = (-1, -1, -1, -1);
                    t.fields(1, &mut |t, id, ty| {
                        match (id, ty) {
                            (1, 5) => h.num_values = t.zigzag()?,
                            (2, 5) => v2.0 = t.zigzag()?,
                            (3, 5) => v2.1 = t.zigzag()?,
                            (5, 5) => v2.2 = t.zigzag()?,
                            (6, 5) => v2.3 = t.zigzag()?,
                            _ => t.skip(ty, 2)?,
                        }
                        Some(())
                    })?;
                    h.v2 = Some(v2);
                }
                _ => t.skip(ty, 1)?,
            }
            Some(())
        })?;
        Some((h, t.pos))
    }
}

/// Just enough of Thrift's compact protocol to walk a struct and skip what we do not need.
/// Every read is bounds-checked and nesting is limited: the input is untrusted.
struct Thrift<'a> {
    b: &'a [u8],
    pos: usize,
}

impl Thrift<'_> {
    const MAX_DEPTH: usize = 16;

    fn byte(&mut self) -> Option<u8> {
        let v = *self.b.get(self.pos)?;
        self.pos += 1;
        Some(v)
    }

    fn take(&mut self, n: u64) -> Option<()> {
        let n = usize::try_from(n).ok()?;
        (n <= self.b.len() - self.pos).then(|| self.pos += n)
    }

    fn varint(&mut self) -> Option<u64> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.byte()?;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Some(v);
            }
        }
        None
    }

    fn zigzag(&mut self) -> Option<i64> {
        let v = self.varint()?;
        Some((v >> 1) as i64 ^ -((v & 1) as i64))
    }

    /// Reads a struct's fields up to its stop byte, handing each (id, type) to `f`, which
    /// reads or skips the value.
    fn fields(
        &mut self,
        depth: usize,
        f: &mut dyn FnMut(&mut Self, i64, u8) -> Option<()>,
    ) -> Option<()> {
        if depth > Self::MAX_DEPTH {
            return None;
        }
        let mut id = 0i64;
        loop {
            let h = self.byte()?;
            if h == 0 {
                return Some(());
            }
            let delta = i64::from(h >> 4);
            id = if delta == 0 {
                self.zigzag()?
            } else {
                id + delta
            };
            f(self, id, h & 0x0f)?;
        }
    }

    /// Skips a value of compact type `ty` in a struct field (booleans carry no payload there).
    fn skip(&mut self, ty: u8, depth: usize) -> Option<()> {
        if depth > Self::MAX_DEPTH {
            return None;
        }
        match ty {
            1 | 2 => Some(()),
            _ => self.skip_elem(ty, depth),
        }
    }

    /// Skips a value as it is stored in a list, set or map (booleans take a byte there).
    fn skip_elem(&mut self, ty: u8, depth: usize) -> Option<()> {
        match ty {
            1..=3 => self.take(1),
            4..=6 => self.varint().map(drop),
            7 => self.take(8),
            8 => {
                let n = self.varint()?;
                self.take(n)
            }
            9 | 10 => {
                let h = self.byte()?;
                let n = match h >> 4 {
                    15 => self.varint()?,
                    n => u64::from(n),
                };
                self.repeat(n, |t| t.skip_elem(h & 0x0f, depth + 1))
            }
            11 => {
                let n = self.varint()?;
                if n == 0 {
                    return Some(());
                }
                let kv = self.byte()?;
                self.repeat(n, |t| {
                    t.skip_elem(kv >> 4, depth + 1)?;
                    t.skip_elem(kv & 0x0f, depth + 1)
                })
            }
            12 => self.fields(depth + 1, &mut |t, _, ty| t.skip(ty, depth + 1)),
            _ => None,
        }
    }

    /// Runs `f` `n` times; every element takes at least a byte, so a corrupt count fails fast.
    fn repeat(&mut self, n: u64, mut f: impl FnMut(&mut Self) -> Option<()>) -> Option<()> {
        if n > (self.b.len() - self.pos) as u64 {
            return None;
        }
        (0..n).try_for_each(|_| f(self))
    }
}

fn column_data(name: &str, s: &pl::Series) -> Result<ColumnData, DataError> {
    let bad = |e: pl::PolarsError| DataError::Parquet(format!("column `{name}`: {}", one_line(e)));
    let null = |row: usize| DataError::Null {
        column: name.to_string(),
        row,
    };
    // Values of a non-float column, with the first null reported by row.
    fn no_nulls<T>(
        it: impl Iterator<Item = Option<T>>,
        null: impl Fn(usize) -> DataError,
    ) -> Result<Vec<T>, DataError> {
        it.enumerate()
            .map(|(row, v)| v.ok_or_else(|| null(row)))
            .collect()
    }
    Ok(match s.dtype() {
        DataType::Float64 | DataType::Float32 => {
            let s = s.cast(&DataType::Float64).map_err(bad)?;
            let ca = s.f64().map_err(bad)?;
            ColumnData::F64(ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        }
        DataType::Int64 | DataType::Int32 | DataType::Int16 | DataType::Int8 => {
            let s = s.cast(&DataType::Int64).map_err(bad)?;
            ColumnData::I64(no_nulls(s.i64().map_err(bad)?.iter(), null)?)
        }
        DataType::UInt32 | DataType::UInt16 | DataType::UInt8 => {
            let s = s.cast(&DataType::UInt32).map_err(bad)?;
            ColumnData::U32(no_nulls(s.u32().map_err(bad)?.iter(), null)?)
        }
        DataType::UInt64 => {
            let v = no_nulls(s.u64().map_err(bad)?.iter(), null)?;
            let v = v
                .into_iter()
                .enumerate()
                .map(|(row, x)| {
                    i64::try_from(x).map_err(|_| DataError::BadValue {
                        column: name.to_string(),
                        message: format!("value {x} at row {row} does not fit in i64"),
                    })
                })
                .collect::<Result<_, _>>()?;
            ColumnData::I64(v)
        }
        DataType::Boolean => ColumnData::Bool(no_nulls(s.bool().map_err(bad)?.iter(), null)?),
        DataType::String => ColumnData::Str(no_nulls(
            s.str().map_err(bad)?.iter().map(|v| v.map(str::to_string)),
            null,
        )?),
        other => {
            return Err(DataError::UnsupportedType {
                column: name.to_string(),
                dtype: other.to_string(),
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::table::tests::sample;

    /// All five column types and floats that a lossy codec would change.
    pub(crate) fn awkward() -> Table {
        let mut t = sample(6);
        t.set_f64(
            "x",
            vec![
                1e-300,
                -0.0,
                0.1 + 0.2,
                1.0 / 3.0,
                f64::MAX,
                f64::MIN_POSITIVE,
            ],
        );
        t.set(
            "i",
            ColumnData::I64(vec![i64::MIN, -1, 0, 1, 1 << 60, i64::MAX]),
        );
        t.set("episode", ColumnData::U32(vec![0, 0, 1, 1, u32::MAX, 2]));
        t.set(
            "ok",
            ColumnData::Bool(vec![true, false, true, true, false, false]),
        );
        t.set(
            "label",
            ColumnData::Str(
                ["a", "", "with, comma", "quote \"q\"", "é\nline", "#x"]
                    .map(String::from)
                    .to_vec(),
            ),
        );
        t.meta.insert("seed".into(), "42".into());
        t.meta.insert("history".into(), "pam a\npam b".into());
        t
    }

    fn assert_bits_eq(a: &Table, b: &Table) {
        assert_eq!(a.names(), b.names());
        for (x, y) in a.columns.iter().zip(&b.columns) {
            match (&x.data, &y.data) {
                (ColumnData::F64(u), ColumnData::F64(v)) => {
                    let bits = |w: &[f64]| w.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(u), bits(v), "column {}", x.name);
                }
                (u, v) => assert_eq!(u, v, "column {}", x.name),
            }
        }
    }

    #[test]
    fn round_trip_is_bit_exact_with_metadata() {
        let t = awkward();
        let back = decode(&encode(&t).unwrap()).unwrap();
        assert_bits_eq(&t, &back);
        assert_eq!(back.meta, t.meta);

        let empty = t.take_rows(&[]);
        let back = decode(&encode(&empty).unwrap()).unwrap();
        assert_eq!(back, empty);

        let mut nothing = Table::new();
        nothing.meta.insert("k".into(), "v".into());
        assert_eq!(decode(&encode(&nothing).unwrap()).unwrap(), nothing);
    }

    #[test]
    fn nan_and_infinities_survive() {
        let mut t = Table::new();
        t.set_f64("v", vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        let back = decode(&encode(&t).unwrap()).unwrap();
        let v = back.f64("v").unwrap();
        assert!(v[0].is_nan() && v[1] == f64::INFINITY && v[2] == f64::NEG_INFINITY);
    }

    #[test]
    fn other_types_are_widened_or_named() {
        let df = DataFrame::new(
            2,
            vec![
                pl::Column::new("f".into(), [1.5f32, 2.0]),
                pl::Column::new("i".into(), [-3i32, 4]),
                pl::Column::new("big".into(), [1u64, 2]),
                pl::Column::new("nf".into(), [Some(1.0f64), None]),
            ],
        )
        .unwrap();
        let mut out = Vec::new();
        ParquetWriter::new(&mut out)
            .finish(&mut df.clone())
            .unwrap();
        let t = decode(&out).unwrap();
        assert_eq!(t.column("f").unwrap().data, ColumnData::F64(vec![1.5, 2.0]));
        assert_eq!(t.column("i").unwrap().data, ColumnData::I64(vec![-3, 4]));
        assert_eq!(t.column("big").unwrap().data, ColumnData::I64(vec![1, 2]));
        assert!(t.f64("nf").unwrap()[1].is_nan());

        let mut df =
            DataFrame::new(2, vec![pl::Column::new("n".into(), [Some(1i64), None])]).unwrap();
        let mut out = Vec::new();
        ParquetWriter::new(&mut out).finish(&mut df).unwrap();
        let e = decode(&out).unwrap_err().to_string();
        assert!(e.contains("`n`") && e.contains("row 1"), "{e}");

        let mut df = DataFrame::new(1, vec![pl::Column::new("big".into(), [u64::MAX])]).unwrap();
        let mut out = Vec::new();
        ParquetWriter::new(&mut out).finish(&mut df).unwrap();
        let e = decode(&out).unwrap_err().to_string();
        assert!(e.contains("`big`") && e.contains("i64"), "{e}");
    }

    #[test]
    fn truncated_and_garbage_are_errors() {
        let bytes = encode(&awkward()).unwrap();
        for cut in [
            0,
            3,
            4,
            8,
            100,
            bytes.len() / 2,
            bytes.len() - 9,
            bytes.len() - 1,
        ] {
            let e = decode(&bytes[..cut]).unwrap_err();
            assert!(e.to_string().starts_with("not a valid Parquet file"), "{e}");
        }
        // Damage inside a valid frame: flip bytes all over the file.
        let mut rng = crate::rng::Rng::new(1);
        for _ in 0..40 {
            let mut b = bytes.clone();
            for _ in 0..8 {
                let i = 4 + rng.below(b.len() - 8);
                b[i] ^= 1u8 << rng.below(8);
            }
            let _ = decode(&b); // Ok or Err, never a panic.
        }
        let mut garbage = b"PAR1".to_vec();
        garbage.extend((0..500).map(|i| (i * 37 % 251) as u8));
        garbage.extend(b"PAR1");
        assert!(decode(&garbage).is_err());
    }
}
