//! Parquet codec (through polars). Column types map one to one: f64 <-> Float64, i64 <->
//! Int64, u32 <-> UInt32, bool <-> Boolean, string <-> String. Files from other tools may also
//! hold Float32 (read as f64), Int8/16/32 (as i64), UInt8/16 (as u32) and UInt64 (as i64 when
//! every value fits). A null reads as NaN in a float column and is an error in any other.
//!
//! `Table.meta` is the file's key-value metadata, one entry per key. pam also puts it in the
//! metadata of the Arrow schema (the `ARROW:schema` entry), where pyarrow and pandas look,
//! with a `PANDAS_ATTRS` entry (the same pairs as a JSON object) that pandas >= 2.1 restores
//! as `DataFrame.attrs`, and in both places a `pam:meta_crc32`: the CRC-32 of that JSON.
//! The footer has no checksum of its own; on read the copies must agree and the CRC match.
//!
//! Every page pam writes carries the CRC-32 of its bytes (the optional `crc` of the page
//! header, which polars leaves out; `with_page_crcs` adds it), and every page that carries
//! one, from any writer, is checked on read: a damaged page is an error, not a wrong table.

use std::collections::{BTreeMap, HashMap};

use base64::engine::general_purpose::STANDARD as BASE64;
use base64::Engine as _;
use polars::prelude::{
    self as pl, CompatLevel, DataFrame, DataType, KeyValueMetadata, ParquetReader, ParquetWriter,
    SchemaExt, SerReader,
};

use super::codec::{guard, one_line, DataError, Format};
use super::table::{Column, ColumnData, Table};
use super::thrift::{Struct, Value};

/// The key-value entry of the Arrow schema (an IPC Schema message, base64).
const ARROW_SCHEMA: &str = "ARROW:schema";
/// The Arrow-schema metadata entry from which pandas restores `DataFrame.attrs` (JSON).
const PANDAS_ATTRS: &str = "PANDAS_ATTRS";
/// pam's check of the provenance: the CRC-32 of `Table.meta` as a JSON object (keys sorted,
/// as in `PANDAS_ATTRS`), 8 hex digits. A reserved key of `Table.meta`.
pub const META_CRC: &str = "pam:meta_crc32";
/// Key-value entries that the writers add themselves: not provenance.
const WRITER_KEYS: &[&str] = &[ARROW_SCHEMA, META_CRC];

pub fn encode(table: &Table) -> Result<Vec<u8>, DataError> {
    if table.meta.contains_key(META_CRC) {
        return Err(encode_error(format!(
            "metadata key `{META_CRC}` is reserved for Parquet"
        )));
    }
    let df = data_frame(table)?;
    let out = write_polars(df, &table.meta, None)?;
    with_page_crcs(&out).map_err(|e| encode_error(e.to_string()))
}

fn encode_error(message: String) -> DataError {
    DataError::Encode {
        format: Format::Parquet,
        message,
    }
}

fn data_frame(table: &Table) -> Result<DataFrame, DataError> {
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
    DataFrame::new(table.nrows(), columns).map_err(|e| encode_error(one_line(e)))
}

/// The file polars writes for `df`, with `meta` as key-value metadata and in the Arrow schema,
/// without page CRCs. `sizes` (rows per row group, bytes per page) replaces polars' defaults,
/// for tests of files with many row groups and pages.
fn write_polars(
    mut df: DataFrame,
    meta: &BTreeMap<String, String>,
    sizes: Option<(usize, usize)>,
) -> Result<Vec<u8>, DataError> {
    let mut pairs: Vec<(String, String)> =
        meta.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    pairs.push((META_CRC.into(), meta_crc(meta)));
    // Our own `ARROW:schema` entry, so polars does not add its own without the metadata.
    let kv = std::iter::once((ARROW_SCHEMA.to_string(), arrow_schema(&df, &pairs, meta)))
        .chain(pairs)
        .collect();
    let mut out = Vec::new();
    let mut writer = ParquetWriter::new(&mut out);
    if let Some((rows, page)) = sizes {
        writer = writer
            .with_row_group_size(Some(rows))
            .with_data_page_size(Some(page));
    }
    writer
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(kv)))
        .finish(&mut df)
        .map_err(|e| encode_error(one_line(e)))?;
    Ok(out)
}

/// The `pam:meta_crc32` of a table's metadata.
fn meta_crc(meta: &BTreeMap<String, String>) -> String {
    let json = serde_json::to_string(meta).expect("strings serialize");
    format!("{:08x}", crc32fast::hash(json.as_bytes()))
}

/// The `ARROW:schema` value polars would write for `df` (the schema it writes with, as an
/// IPC message behind the legacy 8-byte prefix, base64), with the key-value `pairs` as the
/// schema's custom metadata, and `meta` as JSON in `PANDAS_ATTRS` (unless `meta` holds a
/// `PANDAS_ATTRS` of its own, from a pandas file, which is kept).
fn arrow_schema(
    df: &DataFrame,
    pairs: &[(String, String)],
    meta: &BTreeMap<String, String>,
) -> String {
    use polars_arrow::io::ipc::write::{default_ipc_fields, schema_to_bytes};
    let mut schema = df.schema().to_arrow(CompatLevel::newest());
    let md = schema.metadata_mut();
    for (k, v) in pairs {
        md.insert(k.as_str().into(), v.as_str().into());
    }
    if !meta.contains_key(PANDAS_ATTRS) {
        let attrs = serde_json::to_string(meta).expect("strings serialize");
        md.insert(PANDAS_ATTRS.into(), attrs.into());
    }
    let ipc = schema_to_bytes(&schema, &default_ipc_fields(schema.iter_values()), None);
    let mut framed = Vec::with_capacity(ipc.len() + 8);
    framed.extend_from_slice(&[0xff; 4]); // continuation marker, then the message length
    framed.extend_from_slice(&(ipc.len() as u32).to_le_bytes());
    framed.extend_from_slice(&ipc);
    BASE64.encode(framed)
}

/// Never panics. polars is called behind `guard`, since a corrupt file may reach code in it
/// that asserts rather than returns an error; our own checks run outside it, so that a bug
/// in them shows as the panic it is instead of passing for bad input.
pub fn decode(bytes: &[u8]) -> Result<Table, DataError> {
    let bad = |e: pl::PolarsError| DataError::Parquet(one_line(e));
    // Cheap checks first, so the common "this is not Parquet at all" gets a clear message.
    if bytes.len() < 12 || !bytes.starts_with(b"PAR1") || !bytes.ends_with(b"PAR1") {
        return Err(DataError::Parquet(
            "missing PAR1 magic (truncated or not Parquet)".into(),
        ));
    }
    let (reader, meta) = guard(DataError::Parquet, || {
        // On this thread, not polars' pool: a panic of polars' on a corrupt page then stays
        // behind `guard` without a message on stderr (the guard quiets this thread only).
        // No slower on pam's files (50 MB, 2 cores: 150-180 ms serial, 200-270 parallel).
        let mut reader = ParquetReader::new(std::io::Cursor::new(bytes))
            .read_parallel(pl::ParallelStrategy::None);
        let meta = reader.get_metadata().map_err(bad)?.clone();
        Ok((reader, meta))
    })?;
    check_pages(bytes, &meta)?;
    let mut kv: BTreeMap<String, String> = BTreeMap::new();
    for e in meta.key_value_metadata().iter().flatten() {
        kv.insert(e.key.clone(), e.value.clone().unwrap_or_default());
    }
    let names: Vec<&str> = meta.schema().fields().iter().map(|f| f.name()).collect();
    let arrow_keys = check_arrow_schema(&kv, &names)?;
    let columns = guard(DataError::Parquet, || {
        let df = reader.finish().map_err(bad)?;
        df.columns()
            .iter()
            .map(|col| {
                let name = col.name().to_string();
                let data = column_data(&name, col.as_materialized_series())?;
                Ok(Column { name, data })
            })
            .collect::<Result<Vec<_>, DataError>>()
    })?;

    let crc = kv.remove(META_CRC);
    kv.retain(|k, _| !WRITER_KEYS.contains(&k.as_str()));
    // pam's PANDAS_ATTRS lives in the Arrow schema; a tool that rewrites the file from the
    // Arrow schema (pyarrow) also copies it into the key-value metadata, where it is only a
    // mirror of the other entries, not provenance.
    if kv.get(PANDAS_ATTRS).is_some_and(|a| mirrors(a, &kv)) {
        kv.remove(PANDAS_ATTRS);
    }
    // The CRC covers what pam wrote: with an Arrow schema, the pairs in its metadata (a tool
    // may add pairs to the key-value list only, as pyarrow's `add_key_value_metadata` does);
    // without one (its key damaged, say), every pair. So it survives a rewrite by pyarrow,
    // which keeps the Arrow schema's metadata, but not a damaged footer.
    let covered: BTreeMap<String, String> = match &arrow_keys {
        Some(keys) => kv
            .iter()
            .filter(|(k, _)| keys.contains(k))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect(),
        None => kv.clone(),
    };
    if crc.is_some_and(|c| c != meta_crc(&covered)) {
        return Err(DataError::Parquet(
            "footer: the metadata fails its CRC check: the footer is damaged".into(),
        ));
    }
    let table = Table { columns, meta: kv };
    table.check_shape()?;
    Ok(table)
}

/// Whether `attrs` is a JSON object of exactly the entries of `kv` other than PANDAS_ATTRS.
fn mirrors(attrs: &str, kv: &BTreeMap<String, String>) -> bool {
    let Ok(parsed) = serde_json::from_str::<BTreeMap<String, String>>(attrs) else {
        return false;
    };
    parsed.len() + 1 == kv.len() && parsed.iter().all(|(k, v)| kv.get(k) == Some(v))
}

/// The footer holds the column names twice (the Parquet schema and the Arrow schema) and,
/// in pam's files, the provenance twice (key-value metadata and the Arrow schema's metadata)
/// and once more as JSON (`PANDAS_ATTRS`). The footer has no checksum, so these copies are
/// what can tell a damaged footer from a good one: they must agree. Files from other tools
/// pass as long as they are consistent (pyarrow writes the schema metadata into both places;
/// an Arrow schema without metadata, as polars writes it, has nothing to compare).
/// Returns the keys of the Arrow schema's metadata, if the file has an Arrow schema.
fn check_arrow_schema(
    kv: &BTreeMap<String, String>,
    names: &[&str],
) -> Result<Option<Vec<String>>, DataError> {
    use polars_arrow::io::ipc::read::deserialize_schema;
    let bad = |m: String| DataError::Parquet(format!("footer: {m}"));
    let Some(encoded) = kv.get(ARROW_SCHEMA) else {
        return Ok(None);
    };
    let raw = BASE64
        .decode(encoded)
        .map_err(|_| bad(format!("{ARROW_SCHEMA} is not base64")))?;
    // After the continuation marker comes the message length (pyarrow, polars); without the
    // marker the message starts at once (as polars reads it).
    let ipc = match raw.strip_prefix(&[0xff; 4]) {
        Some(rest) => rest
            .get(4..)
            .ok_or_else(|| bad(format!("{ARROW_SCHEMA} is truncated")))?,
        None => &raw[..],
    };
    let (schema, _, custom) = guard(DataError::Parquet, || {
        deserialize_schema(ipc).map_err(|e| bad(format!("{ARROW_SCHEMA}: {}", one_line(e))))
    })?;
    let arrow_names: Vec<&str> = schema.iter_names().map(|n| n.as_str()).collect();
    if arrow_names != names {
        return Err(bad(
            "the Parquet and Arrow schemas name the columns differently".into(),
        ));
    }
    let custom = custom.unwrap_or_default();
    for (k, v) in &custom {
        let (k, v) = (k.as_str(), v.as_str());
        // pam's PANDAS_ATTRS is in the Arrow schema only (checked below); any other entry
        // must be in the key-value list with the same value.
        let pams_attrs = k == PANDAS_ATTRS && !kv.contains_key(k);
        if !pams_attrs && kv.get(k).map(String::as_str) != Some(v) {
            return Err(bad(format!(
                "metadata `{k}` differs between the key-value pairs and the Arrow schema"
            )));
        }
    }
    if let Some(v) = custom
        .get(PANDAS_ATTRS)
        .filter(|_| !kv.contains_key(PANDAS_ATTRS))
    {
        // pam's copy of the provenance for pandas: every string in it must agree.
        let attrs: serde_json::Map<String, serde_json::Value> = serde_json::from_str(v)
            .map_err(|_| bad(format!("{PANDAS_ATTRS} in the Arrow schema is not JSON")))?;
        for (a, x) in attrs {
            if x.as_str()
                .is_some_and(|x| kv.get(&a).map(String::as_str) != Some(x))
            {
                return Err(bad(format!(
                    "metadata `{a}` differs between the key-value pairs and {PANDAS_ATTRS}"
                )));
            }
        }
    }
    Ok(Some(custom.into_keys().map(|k| k.to_string()).collect()))
}

/// Checks the column chunks and page headers against each other and the file size before
/// polars decodes the pages: polars trusts these counts and sizes, and a corrupt one (say a
/// negative `num_values`) makes it attempt an allocation so large that the process aborts,
/// which no `catch_unwind` can stop. Only flat columns are accepted (the table has no other
/// kind), so every page value is one row. A page whose header carries a CRC must match it.
fn check_pages(bytes: &[u8], meta: &pl::FileMetadata) -> Result<(usize, usize), DataError> {
    let bad = |m: String| DataError::Parquet(m);
    let mut rows = 0usize;
    let (mut pages, mut with_crc) = (0usize, 0usize);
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
            for page in 1.. {
                if chunk.is_empty() {
                    break;
                }
                let (h, used) = PageHeader::parse(chunk)
                    .ok_or_else(|| bad(format!("column `{name}`: bad page header")))?;
                let body = chunk.len() - used;
                let sane = |v: i64, max: i64| (0..=max).contains(&v);
                let ok = sane(h.compressed, body as i64)
                    && sane(h.uncompressed, i32::MAX as i64)
                    && h.known_encodings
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
                let (page_bytes, rest) = chunk[used..].split_at(h.compressed as usize);
                pages += 1;
                with_crc += usize::from(h.crc.is_some());
                if h.crc.is_some_and(|crc| crc != page_crc(page_bytes)) {
                    let at = end as usize - chunk.len();
                    return Err(bad(format!(
                        "column `{name}`: page {page} (at byte {at}) fails its CRC check: the page is damaged"
                    )));
                }
                chunk = rest;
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
    Ok((pages, with_crc))
}

/// How many pages a Parquet file has and how many carry a CRC, all of which verified (for
/// `pam check`); the same errors as [`decode`] for a damaged file.
pub fn page_checksums(bytes: &[u8]) -> Result<(usize, usize), DataError> {
    let bad = |e: pl::PolarsError| DataError::Parquet(one_line(e));
    if bytes.len() < 12 || !bytes.starts_with(b"PAR1") || !bytes.ends_with(b"PAR1") {
        return Err(DataError::Parquet(
            "missing PAR1 magic (truncated or not Parquet)".into(),
        ));
    }
    let meta = guard(DataError::Parquet, || {
        let mut reader = ParquetReader::new(std::io::Cursor::new(bytes))
            .read_parallel(pl::ParallelStrategy::None);
        Ok(reader.get_metadata().map_err(bad)?.clone())
    })?;
    check_pages(bytes, &meta)
}

/// The fields of a Parquet page header that `check_pages` needs (-1 when absent).
struct PageHeader {
    kind: i64,
    uncompressed: i64,
    compressed: i64,
    num_values: i64,
    /// Data page v2: num_nulls, num_rows, definition and repetition levels byte lengths.
    v2: Option<(i64, i64, i64, i64)>,
    /// The CRC-32 of the page's bytes after the header, if the writer gave one.
    crc: Option<i32>,
    /// Whether every encoding the header names is one of the format's (polars unwraps them).
    known_encodings: bool,
}

impl PageHeader {
    /// Parses a header (Thrift compact protocol) at the start of `b`; returns it and its length.
    fn parse(b: &[u8]) -> Option<(PageHeader, usize)> {
        let (s, used) = Struct::parse(b)?;
        let int = |s: &Struct, id| s.int(id).unwrap_or(-1);
        // data_page_header, dictionary_page_header, data_page_header_v2: num_values is field 1.
        let sub = [5, 7, 8].into_iter().find_map(|id| s.strukt(id));
        let v2 = s
            .strukt(8)
            .map(|d| (int(d, 2), int(d, 3), int(d, 5), int(d, 6)));
        let crc = match s.get(4) {
            None => None,
            Some(Value::I32(c)) => Some(*c),
            Some(_) => return None,
        };
        // Encoding fields: data page v1 (value, definition and repetition levels), dictionary
        // page, data page v2. Known: PLAIN 0, then 2 (PLAIN_DICTIONARY) to 9 (BYTE_STREAM_SPLIT).
        let encodings = [(5, 2), (5, 3), (5, 4), (7, 2), (8, 4)];
        let known_encodings = encodings.iter().all(|&(h, f)| {
            s.strukt(h)
                .and_then(|d| d.get(f))
                .is_none_or(|e| e.as_i64().is_some_and(|e| e == 0 || (2..=9).contains(&e)))
        });
        let h = PageHeader {
            kind: int(&s, 1),
            uncompressed: int(&s, 2),
            compressed: int(&s, 3),
            num_values: sub.map_or(-1, |d| int(d, 1)),
            v2,
            crc,
            known_encodings,
        };
        Some((h, used))
    }
}

/// The page CRC of the Parquet format: the CRC-32 of zlib and gzip (the crc32fast crate's) of
/// the page's bytes as stored after its header, compressed, as a signed 32-bit integer.
fn page_crc(body: &[u8]) -> i32 {
    crc32fast::hash(body) as i32
}

/// The footer (FileMetaData) of a file with valid magic and footer length, and where it starts.
fn footer(b: &[u8]) -> Option<(Struct, usize)> {
    let n = b.len();
    let len = u32::from_le_bytes(b.get(n.checked_sub(8)?..n - 4)?.try_into().ok()?) as usize;
    let start = n.checked_sub(8 + len).filter(|&s| s >= 4)?;
    let (fmd, used) = Struct::parse(&b[start..n - 8])?;
    (used == len).then_some((fmd, start))
}

/// A replacement of `old` bytes of the file by `new` ones.
struct Edit {
    at: usize,
    old: usize,
    new: Vec<u8>,
}

/// A layout of polars' file that the CRC pass does not know: a bug, not bad input.
#[derive(Debug, thiserror::Error)]
enum LayoutError {
    #[error("cannot parse the footer polars wrote")]
    Footer,
    #[error("offset {0} points inside a rewritten structure")]
    Inside(i64),
    #[error("unexpected layout: {0}")]
    Unexpected(&'static str),
}

/// Where an old offset of the file lands after `edits` (sorted and disjoint): shifted by the
/// growth of every edit before it. An offset strictly inside an edited range has no image.
fn moved(edits: &[Edit], x: i64) -> Result<i64, LayoutError> {
    let mut shift = 0i64;
    for e in edits {
        let (a, b) = (e.at as i64, (e.at + e.old) as i64);
        if x <= a {
            break;
        }
        if x < b {
            return Err(LayoutError::Inside(x));
        }
        shift += e.new.len() as i64 - e.old as i64;
    }
    Ok(x + shift)
}

/// Thrift field ids of the Parquet format (parquet.thrift) that `with_page_crcs` rewrites.
mod field {
    // FileMetaData
    pub const ROW_GROUPS: i16 = 4;
    // RowGroup
    pub const COLUMNS: i16 = 1;
    pub const RG_TOTAL_BYTE_SIZE: i16 = 2;
    pub const RG_FILE_OFFSET: i16 = 5;
    pub const RG_TOTAL_COMPRESSED_SIZE: i16 = 6;
    // ColumnChunk
    pub const CC_FILE_OFFSET: i16 = 2;
    pub const META_DATA: i16 = 3;
    pub const OFFSET_INDEX_OFFSET: i16 = 4;
    pub const OFFSET_INDEX_LENGTH: i16 = 5;
    pub const COLUMN_INDEX_OFFSET: i16 = 6;
    // ColumnMetaData
    pub const TOTAL_UNCOMPRESSED_SIZE: i16 = 6;
    pub const TOTAL_COMPRESSED_SIZE: i16 = 7;
    pub const DATA_PAGE_OFFSET: i16 = 9;
    pub const INDEX_PAGE_OFFSET: i16 = 10;
    pub const DICTIONARY_PAGE_OFFSET: i16 = 11;
    pub const BLOOM_FILTER_OFFSET: i16 = 14;
    // PageHeader
    pub const COMPRESSED_PAGE_SIZE: i16 = 3;
    pub const CRC: i16 = 4;
    // OffsetIndex and its PageLocation
    pub const PAGE_LOCATIONS: i16 = 1;
    pub const LOC_OFFSET: i16 = 1;
    pub const LOC_COMPRESSED_PAGE_SIZE: i16 = 2;
}

/// Something in the data section to rewrite, by its old position.
enum Site {
    /// A page header: gains its CRC.
    Page { body: usize },
    /// The copy of a chunk's ColumnMetaData that polars writes after the chunk's pages.
    ChunkMeta { rg: usize, col: usize, len: usize },
    /// A column chunk's offset index: its page locations move.
    OffsetIndex { rg: usize, col: usize },
}

/// Gives every page header in a file that polars wrote the CRC that polars leaves out, and
/// moves every offset and size in the file that the longer headers shift: in the footer, the
/// copies of the column metadata after each chunk, and the offset indexes. The column indexes
/// hold no offsets and are copied as they are. Fails (a bug, not bad input) on a layout it
/// does not know rather than write a file whose offsets are wrong.
fn with_page_crcs(b: &[u8]) -> Result<Vec<u8>, LayoutError> {
    use field::*;
    let (mut fmd, fstart) = footer(b).ok_or(LayoutError::Footer)?;
    let bad = LayoutError::Unexpected;
    let chunk_meta = |fmd: &Struct, rg: usize, col: usize| -> Option<(Struct, Struct)> {
        let Value::Struct(g) = fmd.list(ROW_GROUPS)?.get(rg)? else {
            return None;
        };
        let Value::Struct(c) = g.list(COLUMNS)?.get(col)? else {
            return None;
        };
        Some((c.clone(), c.strukt(META_DATA)?.clone()))
    };
    let n_groups = fmd.list(ROW_GROUPS).map_or(0, <[Value]>::len);

    // Every site in the file, found from the old footer.
    let mut sites: Vec<(usize, Site)> = Vec::new();
    let mut growth_at: HashMap<usize, i64> = HashMap::new(); // page start -> header growth
    let mut chunk_range: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    for rg in 0..n_groups {
        for col in 0.. {
            let Some((cc, md)) = chunk_meta(&fmd, rg, col) else {
                break;
            };
            let start = md
                .int(DICTIONARY_PAGE_OFFSET)
                .filter(|&o| o > 0)
                .or(md.int(DATA_PAGE_OFFSET))
                .ok_or_else(|| bad("a chunk without pages"))?;
            let len = md
                .int(TOTAL_COMPRESSED_SIZE)
                .ok_or_else(|| bad("chunk size"))?;
            let (start, end) = (start as usize, (start + len) as usize);
            if end > fstart {
                return Err(bad("chunk past the footer"));
            }
            let mut pos = start;
            while pos < end {
                let (h, used) = Struct::parse(&b[pos..end]).ok_or_else(|| bad("page header"))?;
                let body = h
                    .int(COMPRESSED_PAGE_SIZE)
                    .ok_or_else(|| bad("page size"))? as usize;
                sites.push((pos, Site::Page { body }));
                pos += used + body;
            }
            if pos != end {
                return Err(bad("pages overrun their chunk"));
            }
            chunk_range.insert((rg, col), (start, end));
            if let Some((_, len)) = Struct::parse(&b[end..fstart]).filter(|(s, _)| *s == md) {
                sites.push((end, Site::ChunkMeta { rg, col, len }));
            }
            if let Some(o) = cc.int(OFFSET_INDEX_OFFSET) {
                sites.push((o as usize, Site::OffsetIndex { rg, col }));
            }
        }
    }
    sites.sort_by_key(|(at, _)| *at);

    // The new ColumnMetaData of a chunk, given the edits up to its end, and its growth.
    let patch_meta = |md: &Struct, edits: &[Edit], growth: i64| -> Result<Struct, LayoutError> {
        let mut md = md.clone();
        for id in [
            DATA_PAGE_OFFSET,
            INDEX_PAGE_OFFSET,
            DICTIONARY_PAGE_OFFSET,
            BLOOM_FILTER_OFFSET,
        ] {
            if let Some(x) = md.int(id) {
                md.set_int(id, moved(edits, x)?)
                    .ok_or_else(|| bad("offset width"))?;
            }
        }
        for id in [TOTAL_COMPRESSED_SIZE, TOTAL_UNCOMPRESSED_SIZE] {
            let x = md.int(id).ok_or_else(|| bad("chunk sizes"))?;
            md.set_int(id, x + growth)
                .ok_or_else(|| bad("size width"))?;
        }
        Ok(md)
    };
    let chunk_growth = |rg: usize, col: usize, growth_at: &HashMap<usize, i64>| -> i64 {
        let (s, e) = chunk_range[&(rg, col)];
        growth_at
            .iter()
            .filter(|(&p, _)| (s..e).contains(&p))
            .map(|(_, g)| g)
            .sum()
    };

    // Rewrite the sites in file order: each one's new bytes depend only on what lies before it.
    let mut edits: Vec<Edit> = Vec::new();
    for (at, site) in sites {
        if edits.last().is_some_and(|e| e.at + e.old > at) {
            return Err(bad("overlapping structures"));
        }
        let edit = match site {
            Site::Page { body } => {
                let (mut h, used) = Struct::parse(&b[at..]).expect("parsed above");
                let crc = page_crc(&b[at + used..at + used + body]);
                h.set(CRC, Value::I32(crc));
                let new = h.to_bytes();
                growth_at.insert(at, new.len() as i64 - used as i64);
                Edit { at, old: used, new }
            }
            Site::ChunkMeta { rg, col, len } => {
                let (_, md) = chunk_meta(&fmd, rg, col).expect("found above");
                let md = patch_meta(&md, &edits, chunk_growth(rg, col, &growth_at))?;
                Edit {
                    at,
                    old: len,
                    new: md.to_bytes(),
                }
            }
            Site::OffsetIndex { rg, col } => {
                let (cc, _) = chunk_meta(&fmd, rg, col).expect("found above");
                let len = cc
                    .int(OFFSET_INDEX_LENGTH)
                    .ok_or_else(|| bad("index length"))?;
                let raw = b
                    .get(at..at + len as usize)
                    .filter(|_| at + len as usize <= fstart)
                    .ok_or_else(|| bad("offset index outside the file"))?;
                let (mut idx, used) = Struct::parse(raw).ok_or_else(|| bad("offset index"))?;
                if used != raw.len() {
                    return Err(bad("offset index length"));
                }
                for loc in idx
                    .list_mut(PAGE_LOCATIONS)
                    .ok_or_else(|| bad("page locations"))?
                {
                    let Value::Struct(loc) = loc else {
                        return Err(bad("page location"));
                    };
                    let off = loc.int(LOC_OFFSET).ok_or_else(|| bad("page offset"))?;
                    let size = loc
                        .int(LOC_COMPRESSED_PAGE_SIZE)
                        .ok_or_else(|| bad("page size"))?;
                    let g = growth_at
                        .get(&(off as usize))
                        .ok_or_else(|| bad("offset index names no page"))?;
                    loc.set_int(LOC_OFFSET, moved(&edits, off)?)
                        .and_then(|()| loc.set_int(LOC_COMPRESSED_PAGE_SIZE, size + g))
                        .ok_or_else(|| bad("page location width"))?;
                }
                Edit {
                    at,
                    old: used,
                    new: idx.to_bytes(),
                }
            }
        };
        edits.push(edit);
    }

    // The footer, now that every edit is known.
    let Some(Value::List { items: groups, .. }) = fmd.get_mut(ROW_GROUPS) else {
        return Err(bad("row groups"));
    };
    for (rg, g) in groups.iter_mut().enumerate() {
        let Value::Struct(g) = g else {
            return Err(bad("row group"));
        };
        let mut group_growth = 0;
        for (col, c) in g
            .list_mut(COLUMNS)
            .ok_or_else(|| bad("columns"))?
            .iter_mut()
            .enumerate()
        {
            let Value::Struct(c) = c else {
                return Err(bad("column chunk"));
            };
            let growth = chunk_growth(rg, col, &growth_at);
            group_growth += growth;
            let md = c.strukt(META_DATA).ok_or_else(|| bad("column metadata"))?;
            let new = patch_meta(md, &edits, growth)?;
            // polars sets file_offset to data_page_offset + total_compressed_size (where it
            // writes the metadata copy when the chunk has no dictionary page); keep its rule.
            if let Some(fo) = c.int(CC_FILE_OFFSET) {
                let old_end = md.int(DATA_PAGE_OFFSET).unwrap_or(0)
                    + md.int(TOTAL_COMPRESSED_SIZE).unwrap_or(0);
                let fo = if fo == old_end {
                    new.int(DATA_PAGE_OFFSET).unwrap_or(0)
                        + new.int(TOTAL_COMPRESSED_SIZE).unwrap_or(0)
                } else {
                    moved(&edits, fo)?
                };
                c.set_int(CC_FILE_OFFSET, fo)
                    .ok_or_else(|| bad("file offset width"))?;
            }
            c.set(META_DATA, Value::Struct(new));
            if let Some(o) = c.int(OFFSET_INDEX_OFFSET) {
                let e = edits
                    .iter()
                    .find(|e| e.at == o as usize)
                    .expect("an edit site");
                let len = e.new.len() as i64;
                c.set_int(OFFSET_INDEX_OFFSET, moved(&edits, o)?)
                    .and_then(|()| c.set_int(OFFSET_INDEX_LENGTH, len))
                    .ok_or_else(|| bad("offset index width"))?;
            }
            if let Some(o) = c.int(COLUMN_INDEX_OFFSET) {
                c.set_int(COLUMN_INDEX_OFFSET, moved(&edits, o)?)
                    .ok_or_else(|| bad("column index width"))?;
            }
        }
        for id in [RG_TOTAL_BYTE_SIZE, RG_TOTAL_COMPRESSED_SIZE] {
            if let Some(x) = g.int(id) {
                g.set_int(id, x + group_growth)
                    .ok_or_else(|| bad("row group size"))?;
            }
        }
        if let Some(x) = g.int(RG_FILE_OFFSET) {
            g.set_int(RG_FILE_OFFSET, moved(&edits, x)?)
                .ok_or_else(|| bad("row group offset"))?;
        }
    }

    let mut out = Vec::with_capacity(b.len() + edits.iter().map(|e| e.new.len()).sum::<usize>());
    let mut at = 0;
    for e in &edits {
        out.extend_from_slice(&b[at..e.at]);
        out.extend_from_slice(&e.new);
        at = e.at + e.old;
    }
    out.extend_from_slice(&b[at..fstart]);
    let footer = fmd.to_bytes();
    let len = u32::try_from(footer.len()).map_err(|_| bad("footer too large"))?;
    out.extend_from_slice(&footer);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(b"PAR1");
    Ok(out)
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

    fn list(s: &Struct, id: i16) -> Vec<&Struct> {
        s.list(id)
            .unwrap_or_default()
            .iter()
            .map(|v| match v {
                Value::Struct(s) => s,
                v => panic!("not a struct: {v:?}"),
            })
            .collect()
    }

    /// Walks a file from its footer and asserts what the Parquet format says every offset and
    /// size means (independently of how `with_page_crcs` computes them), and that every page
    /// header carries a right CRC (`crcs`) or none. Returns the number of pages.
    fn assert_layout(b: &[u8], crcs: bool) -> usize {
        let (fmd, fstart) = footer(b).unwrap();
        let mut pages = 0;
        for rg in list(&fmd, 4) {
            let (mut bytes, mut compressed, mut first) = (0, 0, None);
            for cc in list(rg, 1) {
                let md = cc.strukt(3).unwrap();
                let (dict, dpo) = (md.int(11), md.int(9).unwrap());
                let (tcs, tus) = (md.int(7).unwrap(), md.int(6).unwrap());
                let start = dict.unwrap_or(dpo);
                first.get_or_insert(start);
                let (mut pos, mut uncompressed, mut data_pages) = (start as usize, 0, vec![]);
                while pos < (start + tcs) as usize {
                    let (h, used) = Struct::parse(&b[pos..]).unwrap();
                    let body = h.int(3).unwrap() as usize;
                    let is_dict = h.int(1) == Some(2);
                    assert_eq!(
                        is_dict,
                        dict == Some(pos as i64),
                        "dictionary page at {pos}"
                    );
                    if !is_dict && data_pages.is_empty() {
                        assert_eq!(pos as i64, dpo, "data_page_offset");
                    }
                    if !is_dict {
                        data_pages.push((pos as i64, (used + body) as i64));
                    }
                    match h.get(4) {
                        Some(Value::I32(c)) => {
                            assert!(crcs);
                            assert_eq!(*c, page_crc(&b[pos + used..pos + used + body]));
                        }
                        None => assert!(!crcs, "page at {pos} has no CRC"),
                        v => panic!("crc {v:?}"),
                    }
                    uncompressed += used as i64 + h.int(2).unwrap();
                    pos += used + body;
                    pages += 1;
                }
                assert_eq!(pos as i64, start + tcs, "total_compressed_size");
                assert_eq!(uncompressed, tus, "total_uncompressed_size");
                assert_eq!(cc.int(2), Some(dpo + tcs), "file_offset (polars' rule)");
                let (copy, _) = Struct::parse(&b[pos..fstart]).unwrap();
                assert_eq!(&copy, md, "the metadata copy after the chunk");
                let (oio, oil) = (cc.int(4).unwrap() as usize, cc.int(5).unwrap() as usize);
                let (oi, used) = Struct::parse(&b[oio..oio + oil]).unwrap();
                assert_eq!(used, oil, "offset_index_length");
                let locs: Vec<(i64, i64)> = list(&oi, 1)
                    .iter()
                    .map(|l| (l.int(1).unwrap(), l.int(2).unwrap()))
                    .collect();
                assert_eq!(locs, data_pages, "offset index page locations");
                let (cio, cil) = (cc.int(6).unwrap() as usize, cc.int(7).unwrap() as usize);
                assert_eq!(
                    Struct::parse(&b[cio..cio + cil]).unwrap().1,
                    cil,
                    "column index"
                );
                bytes += tus;
                compressed += tcs;
            }
            assert_eq!(rg.int(2), Some(bytes), "row group total_byte_size");
            assert_eq!(
                rg.int(6),
                Some(compressed),
                "row group total_compressed_size"
            );
            assert_eq!(rg.int(5), first, "row group file_offset");
        }
        pages
    }

    #[test]
    fn page_crcs_are_written_and_every_offset_moves_with_them() {
        // Dictionary pages (strings), many row groups and many pages per chunk.
        let t = awkward();
        let n = 5000;
        let mut big = Table::new();
        big.set_f64("x", (0..n).map(|i| (i as f64).sqrt()).collect());
        big.set(
            "s",
            ColumnData::Str((0..n).map(|i| format!("s{}", i % 7)).collect()),
        );
        big.set("u", ColumnData::U32((0..n as u32).collect()));
        big.meta.insert("k".into(), "v".into());
        for (table, sizes) in [(&t, None), (&big, Some((1500, 2000)))] {
            let raw = write_polars(data_frame(table).unwrap(), &table.meta, sizes).unwrap();
            let pages = assert_layout(&raw, false);
            let with = with_page_crcs(&raw).unwrap();
            assert_eq!(assert_layout(&with, true), pages);
            assert_eq!(decode(&with).unwrap(), *table);
            // The rewrite is deterministic and changes nothing but page headers and offsets.
            assert_eq!(with_page_crcs(&raw).unwrap(), with);
            assert_eq!(with_page_crcs(&with).unwrap().len(), with.len());
            if sizes.is_some() {
                let (fmd, _) = footer(&with).unwrap();
                assert!(list(&fmd, 4).len() >= 3, "row groups");
                assert!(pages > 4 * 3 * 2, "{pages} pages");
            }
        }
        assert_eq!(
            encode(&t).unwrap(),
            with_page_crcs(&write_polars(data_frame(&t).unwrap(), &t.meta, None).unwrap()).unwrap()
        );
    }

    #[test]
    fn a_damaged_page_is_refused_by_name() {
        // The CRC-32 of zlib and gzip: its check value, as a signed 32-bit integer.
        assert_eq!(page_crc(b"123456789"), 0xcbf4_3926_u32 as i32);
        let mut t = Table::new();
        t.set_f64("a", vec![1.0; 100]);
        t.set_f64("b", (0..100).map(f64::from).collect());
        let bytes = encode(&t).unwrap();
        let (fmd, _) = footer(&bytes).unwrap();
        let md = list(&fmd, 4)[0].list(1).unwrap()[1].clone();
        let Value::Struct(cc) = md else { panic!() };
        let dpo = cc.strukt(3).unwrap().int(9).unwrap() as usize;
        let (_, used) = Struct::parse(&bytes[dpo..]).unwrap();
        let mut b = bytes.clone();
        b[dpo + used + 3] ^= 0x10;
        assert_eq!(
            decode(&b).unwrap_err().to_string(),
            format!("not a valid Parquet file: column `b`: page 1 (at byte {dpo}) fails its CRC check: the page is damaged")
        );
        // A CRC over the wrong bytes is as bad as damaged bytes.
        let mut h = Struct::parse(&bytes[dpo..]).unwrap().0;
        h.set(4, Value::I32(page_crc(b"other")));
        let b = [&bytes[..dpo], &h.to_bytes(), &bytes[dpo + used..]].concat();
        assert!(decode(&b)
            .unwrap_err()
            .to_string()
            .contains("column `b`: page 1"));
    }

    /// The footer of `bytes` with `f` applied to its key-value list, re-serialised.
    fn with_kv(bytes: &[u8], f: impl FnOnce(&mut Vec<Value>)) -> Vec<u8> {
        let (mut fmd, start) = footer(bytes).unwrap();
        f(fmd.list_mut(5).unwrap());
        let footer = fmd.to_bytes();
        [
            &bytes[..start],
            &footer,
            &(footer.len() as u32).to_le_bytes(),
            b"PAR1",
        ]
        .concat()
    }

    fn kv(key: &str, value: &str) -> Value {
        Value::Struct(Struct {
            fields: vec![
                (1, Value::Binary(key.as_bytes().to_vec())),
                (2, Value::Binary(value.as_bytes().to_vec())),
            ],
        })
    }

    fn arrow_metadata(bytes: &[u8]) -> (Vec<String>, BTreeMap<String, String>) {
        let (fmd, _) = footer(bytes).unwrap();
        let entry = list(&fmd, 5)
            .into_iter()
            .find(|e| e.binary(1) == Some(ARROW_SCHEMA.as_bytes()))
            .unwrap();
        let raw = BASE64.decode(entry.binary(2).unwrap()).unwrap();
        assert_eq!(&raw[..4], &[0xff; 4]);
        let (schema, _, md) = polars_arrow::io::ipc::read::deserialize_schema(&raw[8..]).unwrap();
        let fields = schema
            .iter_values()
            .map(|f| format!("{}: {:?}", f.name, f.dtype))
            .collect();
        let md = md
            .unwrap_or_default()
            .into_iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        (fields, md)
    }

    #[test]
    fn the_arrow_schema_carries_the_provenance_and_must_agree() {
        let t = awkward();
        let bytes = encode(&t).unwrap();
        let (fields, md) = arrow_metadata(&bytes);
        // The schema polars writes itself, plus our metadata.
        let mut plain = Vec::new();
        ParquetWriter::new(&mut plain)
            .finish(&mut data_frame(&t).unwrap())
            .unwrap();
        let (polars_fields, polars_md) = arrow_metadata(&plain);
        assert_eq!(fields, polars_fields);
        assert!(polars_md.is_empty());
        let json = serde_json::to_string(&t.meta).unwrap();
        let mut expected = t.meta.clone();
        expected.insert(PANDAS_ATTRS.into(), json.clone());
        let crc = format!("{:08x}", crc32fast::hash(json.as_bytes()));
        expected.insert(META_CRC.into(), crc);
        assert_eq!(md, expected);
        let attrs: BTreeMap<String, String> = serde_json::from_str(&md[PANDAS_ATTRS]).unwrap();
        assert_eq!(attrs, t.meta);
        // The file's own key-value pairs: the table's, the Arrow schema and the CRC.
        let (fmd, _) = footer(&bytes).unwrap();
        let keys: Vec<&[u8]> = list(&fmd, 5).iter().map(|e| e.binary(1).unwrap()).collect();
        assert_eq!(
            keys,
            [&b"ARROW:schema"[..], b"history", b"seed", b"pam:meta_crc32"]
        );
        assert_eq!(decode(&bytes).unwrap().meta, t.meta);
        let mut reserved = t.clone();
        reserved.meta.insert(META_CRC.into(), "0".into());
        assert!(encode(&reserved)
            .unwrap_err()
            .to_string()
            .contains("reserved"));

        // A key-value pair changed, lost or renamed behind the Arrow schema's back is refused.
        let seed_to = |v: &'static str| {
            with_kv(&bytes, move |l| {
                for e in l.iter_mut() {
                    if let Value::Struct(s) = e {
                        if s.binary(1) == Some(b"seed") {
                            s.set(2, Value::Binary(v.as_bytes().to_vec()));
                        }
                    }
                }
            })
        };
        let e = decode(&seed_to("43")).unwrap_err().to_string();
        assert_eq!(
            e,
            "not a valid Parquet file: footer: metadata `seed` differs between the key-value \
             pairs and the Arrow schema"
        );
        let dropped = with_kv(&bytes, |l| {
            l.retain(|e| !matches!(e, Value::Struct(s) if s.binary(1) == Some(b"history")))
        });
        assert!(decode(&dropped)
            .unwrap_err()
            .to_string()
            .contains("metadata `history` differs"));
        // A pair only in the key-value list (added by another tool) is provenance like any.
        let added = with_kv(&bytes, |l| l.push(kv("note", "later")));
        let mut more = t.meta.clone();
        more.insert("note".into(), "later".into());
        assert_eq!(decode(&added).unwrap().meta, more);
        // Without the Arrow schema to compare with (here its key is damaged), the CRC covers
        // every pair, and the damaged key is one of them.
        let renamed = with_kv(&bytes, |l| {
            if let Value::Struct(s) = &mut l[0] {
                s.set(1, Value::Binary(b"CRROW:schema".to_vec()));
            }
        });
        assert_eq!(
            decode(&renamed).unwrap_err().to_string(),
            "not a valid Parquet file: footer: the metadata fails its CRC check: the footer is \
             damaged"
        );
        // pyarrow rewriting the file copies PANDAS_ATTRS into the key-value list: a mirror,
        // dropped on read; a PANDAS_ATTRS of other content is someone's provenance, kept.
        let mirror = with_kv(&bytes, |l| l.push(kv(PANDAS_ATTRS, &json)));
        assert_eq!(decode(&mirror).unwrap().meta, t.meta);
        let mut with_attrs = t.meta.clone();
        with_attrs.insert(PANDAS_ATTRS.into(), json);
        assert!(mirrors(&with_attrs[PANDAS_ATTRS], &with_attrs));
        let mut other = with_attrs.clone();
        other.insert(PANDAS_ATTRS.into(), r#"{"seed":"42"}"#.into());
        assert!(!mirrors(&other[PANDAS_ATTRS], &other));
        assert!(!mirrors("not json", &other));
    }
}

/// What single-bit flips of a Parquet file do, by the region of the file they land in: the
/// measurement behind the page CRCs (see `flips_inside_pages_are_refused`).
#[cfg(test)]
pub(crate) mod census {
    use std::collections::BTreeMap;
    use std::ops::Range;

    use super::*;
    use crate::data::thrift::Struct;

    #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
    pub enum Region {
        Magic,
        PageHeader,
        DataPageBody,
        DictPageBody,
        /// The copy of the column metadata that polars writes after each column chunk.
        ChunkMeta,
        ColumnIndex,
        OffsetIndex,
        Footer,
        Tail,
        Other,
    }

    /// The regions of a well-formed file, found by walking its footer and page headers.
    pub fn regions(b: &[u8]) -> Vec<(Range<usize>, Region)> {
        let n = b.len();
        let flen = u32::from_le_bytes(b[n - 8..n - 4].try_into().unwrap()) as usize;
        let fstart = n - 8 - flen;
        let (fmd, _) = Struct::parse(&b[fstart..n - 8]).unwrap();
        let mut out = vec![
            (0..4, Region::Magic),
            (fstart..n - 8, Region::Footer),
            (n - 8..n, Region::Tail),
        ];
        for rg in fmd.list(4).unwrap() {
            let crate::data::thrift::Value::Struct(rg) = rg else {
                panic!()
            };
            for cc in rg.list(1).unwrap() {
                let crate::data::thrift::Value::Struct(cc) = cc else {
                    panic!()
                };
                let md = cc.strukt(3).unwrap();
                let start = md.int(11).filter(|&o| o > 0).unwrap_or(md.int(9).unwrap()) as usize;
                let end = start + md.int(7).unwrap() as usize;
                let mut pos = start;
                while pos < end {
                    let (h, used) = Struct::parse(&b[pos..]).unwrap();
                    let body = h.int(3).unwrap() as usize;
                    out.push((pos..pos + used, Region::PageHeader));
                    let kind = if h.int(1) == Some(2) {
                        Region::DictPageBody
                    } else {
                        Region::DataPageBody
                    };
                    out.push((pos + used..pos + used + body, kind));
                    pos += used + body;
                }
                if let Some((_, used)) = Struct::parse(&b[end..fstart]).filter(|(m, _)| m == md) {
                    out.push((end..end + used, Region::ChunkMeta));
                }
                for (off, len, r) in [(6, 7, Region::ColumnIndex), (4, 5, Region::OffsetIndex)] {
                    if let (Some(o), Some(l)) = (cc.int(off), cc.int(len)) {
                        out.push((o as usize..(o + l) as usize, r));
                    }
                }
            }
        }
        out.sort_by_key(|(r, _)| r.start);
        out
    }

    /// Outcome counts of one region: refused, read back unchanged, read back different.
    #[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
    pub struct Counts {
        pub refused: usize,
        pub same: usize,
        pub different: usize,
    }

    /// Bit-exact equality of two tables (NaN payloads included) and their metadata.
    pub fn same(a: &Table, b: &Table) -> bool {
        a.meta == b.meta
            && a.names() == b.names()
            && a.columns
                .iter()
                .zip(&b.columns)
                .all(|(x, y)| match (&x.data, &y.data) {
                    (ColumnData::F64(u), ColumnData::F64(v)) => {
                        u.len() == v.len()
                            && u.iter().zip(v).all(|(p, q)| p.to_bits() == q.to_bits())
                    }
                    (u, v) => u == v,
                })
    }

    /// Flips one bit at each of `count` positions spread evenly over the file (a seeded
    /// position within each of `count` equal slices) and decodes the result.
    pub fn flips(
        bytes: &[u8],
        original: &Table,
        count: usize,
        seed: u64,
    ) -> BTreeMap<Region, Counts> {
        let regions = regions(bytes);
        let mut rng = crate::rng::Rng::new(seed);
        let mut out: BTreeMap<Region, Counts> = BTreeMap::new();
        for k in 0..count {
            let lo = k * bytes.len() / count;
            let hi = ((k + 1) * bytes.len() / count).max(lo + 1);
            let pos = lo + rng.below(hi - lo);
            let region = regions
                .iter()
                .find(|(r, _)| r.contains(&pos))
                .map_or(Region::Other, |(_, k)| *k);
            let mut b = bytes.to_vec();
            b[pos] ^= 1 << rng.below(8);
            let c = out.entry(region).or_default();
            match decode(&b) {
                Err(_) => c.refused += 1,
                Ok(t) if same(&t, original) => c.same += 1,
                Ok(_) => c.different += 1,
            }
        }
        out
    }

    /// A recording as `pam record` writes it: noisy signals (so pages compress little, as
    /// real data does), an episode counter and provenance of the usual size.
    pub fn recording(n: usize) -> Table {
        let mut rng = crate::rng::Rng::new(11);
        let mut t = Table::new();
        t.set_f64("t", (0..n).map(|i| i as f64 * 0.01).collect());
        for name in (0..4)
            .map(|i| format!("q_{i}"))
            .chain((0..4).map(|i| format!("dq_{i}")))
            .chain((0..8).map(|i| format!("p_{i}")))
            .chain((0..8).map(|i| format!("p_des_{i}")))
        {
            let mut x = 0.0;
            t.set_f64(
                &name,
                (0..n)
                    .map(|_| {
                        x += 0.01 * rng.normal();
                        x
                    })
                    .collect(),
            );
        }
        t.set(
            "episode",
            ColumnData::U32((0..n as u32).map(|i| i / 100).collect()),
        );
        t.meta.insert("seed".into(), "1".into());
        t.meta.insert(
            "command".into(),
            "pam record --excite slow --duration 2 -o r.parquet".into(),
        );
        t.meta.insert("pam_version".into(), "0.1.0".into());
        t.meta.insert(
            "plant".into(),
            (0..40)
                .map(|i| format!("param_{i} = {}\n", 0.1 * i as f64))
                .collect(),
        );
        t
    }

    /// The measurement of issue 11: of 400 single-bit flips spread over a recording (and 400
    /// over a small table with dictionary pages), how many decode to a different table without
    /// an error. Before the page CRCs it was 323 of 400 on the recording (315 of the 328 in
    /// data page bodies, 8 of 42 in the footer). `--nocapture` prints the census.
    #[test]
    fn flips_inside_pages_are_refused() {
        for (name, t) in [
            ("recording", recording(200)),
            ("awkward", super::tests::awkward()),
        ] {
            let bytes = encode(&t).unwrap();
            let census = flips(&bytes, &t, 400, 5);
            eprintln!("{name}: {} bytes", bytes.len());
            for (r, c) in &census {
                eprintln!("  {r:?}: {c:?}");
            }
            for (r, c) in &census {
                assert_eq!(c.different, 0, "{name}: {r:?} {c:?}");
                if matches!(r, Region::DataPageBody | Region::DictPageBody) {
                    assert_eq!(c.same, 0, "{name}: a page flip read without error: {c:?}");
                }
            }
            let body = census.get(&Region::DataPageBody).map_or(0, |c| c.refused);
            assert!(
                name != "recording" || body >= 200,
                "{body} flips in data pages"
            );
        }
    }
}
