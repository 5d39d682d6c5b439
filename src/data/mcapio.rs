//! MCAP codec (through the `mcap` crate). The layout is a contract that other tools (Foxglove,
//! Python's `mcap`) rely on:
//!
//! - One channel per stream, `message_encoding` `json`, with a schema of encoding `jsonschema`
//!   whose data is a JSON Schema (draft 2020-12) of that channel's message:
//!   - `/pam/joints`: `{"t": f64, "q": [4 x f64]}`, plus `"dq"`, `"q_ref"`, `"dq_ref"` (4 each)
//!     when the columns `dq_0..dq_3` etc. all exist;
//!   - `/pam/pressures`: `{"t", "p": [8]}`;
//!   - `/pam/pressure_des`: `{"t", "p_des": [8]}`;
//!   - `/pam/ball`: `{"t", "position": {"x", "y", "z"}, "velocity": {..}}` from the columns
//!     `ball_x`, `ball_y`, `ball_z` (and `ball_vx`, `ball_vy`, `ball_vz`) of a ball table or
//!     an episode;
//!   - `/pam/racket`: `{"t", "position", "velocity", "normal"}` (objects of x, y, z) from
//!     `racket_x`.., `racket_vx`.., `racket_nx`..;
//!   - `/pam/extra`: `{"t", "<col>": value, ...}` for every other column, written only if there
//!     is one (or if no other channel is written, so that `t` survives).
//!
//!   A group of columns that is only partly present, or not all f64 (say `q_0..q_2` without
//!   `q_3`), goes to `/pam/extra` column by column instead.
//! - Values are JSON numbers, strings and booleans; a non-finite f64 is written as `null` and
//!   read back as NaN (JSON has no NaN or infinity). Finite f64 values round-trip exactly.
//! - One message per row per channel: `sequence` is the row index, `log_time` and
//!   `publish_time` are `round(t * 1e9)` ns (clamped to 0 for negative or NaN `t`; the exact
//!   `t` is in the JSON). Messages are written row by row, so the file is in time order.
//! - `Table.meta` is a Metadata record named `pam`, which also holds two layout keys of ours:
//!   `column_types` (JSON object, column name -> `f64`/`i64`/`u32`/`bool`/`string`, every
//!   column), `extra_columns` (JSON array, the order of the `/pam/extra` columns) and
//!   `column_order` (JSON array, every column in the table's order). They give columns their
//!   types and order back, and the columns of a table without rows. They are stripped on
//!   read, so they are reserved keys in `Table.meta`.
//! - Output is chunked and zstd-compressed, with the crate's default summary section
//!   (statistics, schema, channel, chunk and metadata indexes) and CRCs.
//!
//! Reading gives back the written table, columns in their order. Without `column_order`, or
//! when channels are missing, columns come in canonical order: `t`, `q_*`, `dq_*`, `q_ref_*`,
//! `dq_ref_*`, `p_*`, `p_des_*`, the ball's, the racket's, then the extras. A missing channel means its columns are
//! absent (the contract check names them); messages on other topics are ignored. Without our
//! layout keys (a file from another tool) the columns are inferred from the first message of
//! each channel, extras in sorted order. Every channel must have as many messages as the
//! others, with the same `t`. A channel's rows are its messages in sequence order when the
//! sequence numbers are distinct, else (a writer that leaves them at 0, as the spec allows)
//! in `log_time` order, then file order. Nothing in the summary section is needed: a file
//! without summary, statistics, indexes, chunks or metadata record reads the same.

use std::collections::{BTreeMap, HashMap};
use std::io::Cursor;

use ::mcap::records::{MessageHeader, Metadata, Record};
use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use ::mcap::{McapError, WriteOptions};
use serde_json::{json, Map, Value};

use super::codec::{guard, one_line, DataError, Format};
use super::table::{Column, ColumnData, Table, N_JOINTS, N_MUSCLES};

pub const TOPIC_JOINTS: &str = "/pam/joints";
pub const TOPIC_PRESSURES: &str = "/pam/pressures";
pub const TOPIC_PRESSURE_DES: &str = "/pam/pressure_des";
pub const TOPIC_EXTRA: &str = "/pam/extra";
pub const TOPIC_BALL: &str = "/pam/ball";
pub const TOPIC_RACKET: &str = "/pam/racket";
/// Name of the Metadata record holding `Table.meta`.
pub const METADATA_NAME: &str = "pam";
const KEY_COLUMN_TYPES: &str = "column_types";
const KEY_EXTRA_COLUMNS: &str = "extra_columns";
const KEY_COLUMN_ORDER: &str = "column_order";
/// Keys of the `pam` record that describe the layout, not the table's provenance.
const LAYOUT_KEYS: [&str; 3] = [KEY_COLUMN_TYPES, KEY_EXTRA_COLUMNS, KEY_COLUMN_ORDER];

/// A field of a grouped channel's message.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Field {
    /// `key`: an array of the columns `key_0..key_{n-1}`.
    Array(&'static str, usize),
    /// `key`: an object `{"x", "y", "z"}` of three named columns (Foxglove's Vector3).
    Xyz(&'static str, [&'static str; 3]),
}

impl Field {
    fn key(self) -> &'static str {
        match self {
            Field::Array(k, _) | Field::Xyz(k, _) => k,
        }
    }

    fn columns(self) -> Vec<String> {
        match self {
            Field::Array(k, n) => (0..n).map(|i| format!("{k}_{i}")).collect(),
            Field::Xyz(_, c) => c.iter().map(|c| c.to_string()).collect(),
        }
    }

    fn schema(self) -> Value {
        match self {
            Field::Array(_, n) => {
                json!({"type": "array", "items": Ty::F64.json_schema(), "minItems": n, "maxItems": n})
            }
            Field::Xyz(..) => json!({
                "type": "object",
                "properties": {
                    "x": Ty::F64.json_schema(),
                    "y": Ty::F64.json_schema(),
                    "z": Ty::F64.json_schema(),
                },
                "required": ["x", "y", "z"],
            }),
        }
    }
}

const XYZ: [&str; 3] = ["x", "y", "z"];

/// A grouped channel: topic, schema name, and its fields. The first field is required for
/// the channel to exist.
struct Group {
    topic: &'static str,
    schema: &'static str,
    fields: &'static [Field],
}

const GROUPS: [Group; 5] = [
    Group {
        topic: TOPIC_JOINTS,
        schema: "pam.Joints",
        fields: &[
            Field::Array("q", N_JOINTS),
            Field::Array("dq", N_JOINTS),
            Field::Array("q_ref", N_JOINTS),
            Field::Array("dq_ref", N_JOINTS),
        ],
    },
    Group {
        topic: TOPIC_PRESSURES,
        schema: "pam.Pressures",
        fields: &[Field::Array("p", N_MUSCLES)],
    },
    Group {
        topic: TOPIC_PRESSURE_DES,
        schema: "pam.PressureDes",
        fields: &[Field::Array("p_des", N_MUSCLES)],
    },
    Group {
        topic: TOPIC_BALL,
        schema: "pam.Ball",
        fields: &[
            Field::Xyz("position", ["ball_x", "ball_y", "ball_z"]),
            Field::Xyz("velocity", ["ball_vx", "ball_vy", "ball_vz"]),
        ],
    },
    Group {
        topic: TOPIC_RACKET,
        schema: "pam.Racket",
        fields: &[
            Field::Xyz("position", ["racket_x", "racket_y", "racket_z"]),
            Field::Xyz("velocity", ["racket_vx", "racket_vy", "racket_vz"]),
            Field::Xyz("normal", ["racket_nx", "racket_ny", "racket_nz"]),
        ],
    },
];

/// A column type, as named in `column_types`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    F64,
    I64,
    U32,
    Bool,
    Str,
}

impl Ty {
    fn of(data: &ColumnData) -> Ty {
        match data {
            ColumnData::F64(_) => Ty::F64,
            ColumnData::I64(_) => Ty::I64,
            ColumnData::U32(_) => Ty::U32,
            ColumnData::Bool(_) => Ty::Bool,
            ColumnData::Str(_) => Ty::Str,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Ty::F64 => "f64",
            Ty::I64 => "i64",
            Ty::U32 => "u32",
            Ty::Bool => "bool",
            Ty::Str => "string",
        }
    }

    fn parse(s: &str) -> Option<Ty> {
        [Ty::F64, Ty::I64, Ty::U32, Ty::Bool, Ty::Str]
            .into_iter()
            .find(|t| t.name() == s)
    }

    fn json_schema(self) -> Value {
        match self {
            Ty::F64 => json!({"type": ["number", "null"]}),
            Ty::I64 => json!({"type": "integer"}),
            Ty::U32 => json!({"type": "integer", "minimum": 0, "maximum": u32::MAX}),
            Ty::Bool => json!({"type": "boolean"}),
            Ty::Str => json!({"type": "string"}),
        }
    }
}

/// Which channel carries which column; the same function decides on write and, from the
/// stored `column_types`, on read.
struct Layout {
    /// Grouped channels that exist: index into `GROUPS`, and the fields present.
    groups: Vec<(usize, Vec<Field>)>,
    /// Columns of `/pam/extra`, in order.
    extra: Vec<(String, Ty)>,
    write_extra: bool,
}

fn layout(cols: &[(String, Ty)]) -> Layout {
    let ty = |name: &str| cols.iter().find(|(n, _)| n == name).map(|(_, t)| *t);
    let complete = |f: Field| f.columns().iter().all(|c| ty(c) == Some(Ty::F64));
    let mut used: Vec<String> = vec!["t".into()];
    let mut groups = Vec::new();
    for (gi, g) in GROUPS.iter().enumerate() {
        if !complete(g.fields[0]) {
            continue;
        }
        let fields: Vec<Field> = g.fields.iter().copied().filter(|&f| complete(f)).collect();
        for f in &fields {
            used.extend(f.columns());
        }
        groups.push((gi, fields));
    }
    let extra: Vec<_> = cols
        .iter()
        .filter(|(n, _)| !used.contains(n))
        .cloned()
        .collect();
    let write_extra = !extra.is_empty() || groups.is_empty();
    Layout {
        groups,
        extra,
        write_extra,
    }
}

fn encode_error(message: impl Into<String>) -> DataError {
    DataError::Encode {
        format: Format::Mcap,
        message: message.into(),
    }
}

pub fn encode(table: &Table) -> Result<Vec<u8>, DataError> {
    let t = table
        .f64("t")
        .ok_or_else(|| encode_error("MCAP needs an f64 column `t` for the message times"))?;
    let nrows = table.nrows();
    if u32::try_from(nrows.saturating_sub(1)).is_err() {
        return Err(encode_error("too many rows for MCAP sequence numbers"));
    }
    for key in LAYOUT_KEYS {
        if table.meta.contains_key(key) {
            return Err(encode_error(format!(
                "metadata key `{key}` is reserved for the MCAP layout"
            )));
        }
    }
    let cols: Vec<(String, Ty)> = table
        .columns
        .iter()
        .map(|c| (c.name.clone(), Ty::of(&c.data)))
        .collect();
    let lay = layout(&cols);

    let mut meta = table.meta.clone();
    let types: Map<String, Value> = cols
        .iter()
        .map(|(n, t)| (n.clone(), Value::from(t.name())))
        .collect();
    meta.insert(KEY_COLUMN_TYPES.into(), Value::Object(types).to_string());
    let extra_names: Vec<&str> = lay.extra.iter().map(|(n, _)| n.as_str()).collect();
    meta.insert(KEY_EXTRA_COLUMNS.into(), json!(extra_names).to_string());
    meta.insert(KEY_COLUMN_ORDER.into(), json!(table.names()).to_string());

    let e = |e: McapError| encode_error(one_line(e));
    let options = WriteOptions::new()
        .library(format!(
            "pam/{}; {}",
            env!("CARGO_PKG_VERSION"),
            ::mcap::LIBRARY_IDENTIFIER
        ))
        .compression(Some(::mcap::Compression::Zstd));
    let mut w = options.create(Cursor::new(Vec::new())).map_err(e)?;
    w.write_metadata(&Metadata {
        name: METADATA_NAME.into(),
        metadata: meta,
    })
    .map_err(e)?;

    // One writer per channel: its id and how to render row `i` into a JSON object.
    type Render<'a> = Box<dyn Fn(usize, &mut Vec<u8>) + 'a>;
    let mut specs: Vec<(&str, &str, Value, Render)> = Vec::new();
    for (gi, fields) in &lay.groups {
        let g = &GROUPS[*gi];
        let mut props = Map::new();
        props.insert("t".into(), time_schema());
        let mut arrays: Vec<(Field, Vec<&[f64]>)> = Vec::new();
        for &f in fields {
            props.insert(f.key().into(), f.schema());
            let cols = f
                .columns()
                .iter()
                .map(|c| table.f64(c).expect("layout checked"))
                .collect();
            arrays.push((f, cols));
        }
        let required: Vec<&str> = std::iter::once("t")
            .chain(fields.iter().map(|f| f.key()))
            .collect();
        let render: Render = Box::new(move |row, buf| {
            buf.push(b'{');
            put_key(buf, "t", true);
            put_f64(buf, t[row]);
            for (f, cols) in &arrays {
                put_key(buf, f.key(), false);
                match f {
                    Field::Array(..) => {
                        buf.push(b'[');
                        for (j, c) in cols.iter().enumerate() {
                            if j > 0 {
                                buf.push(b',');
                            }
                            put_f64(buf, c[row]);
                        }
                        buf.push(b']');
                    }
                    Field::Xyz(..) => {
                        buf.push(b'{');
                        for (j, c) in cols.iter().enumerate() {
                            put_key(buf, XYZ[j], j == 0);
                            put_f64(buf, c[row]);
                        }
                        buf.push(b'}');
                    }
                }
            }
            buf.push(b'}');
        });
        specs.push((
            g.topic,
            g.schema,
            object_schema(g.schema, props, &required),
            render,
        ));
    }
    if lay.write_extra {
        let mut props = Map::new();
        props.insert("t".into(), time_schema());
        let mut data: Vec<(&str, &ColumnData)> = Vec::new();
        for (name, ty) in &lay.extra {
            props.insert(name.clone(), ty.json_schema());
            data.push((name, &table.column(name).expect("from the table").data));
        }
        let required: Vec<&str> = std::iter::once("t")
            .chain(extra_names.iter().copied())
            .collect();
        let render: Render = Box::new(move |row, buf| {
            buf.push(b'{');
            put_key(buf, "t", true);
            put_f64(buf, t[row]);
            for (name, d) in &data {
                put_key(buf, name, false);
                match d {
                    ColumnData::F64(v) => put_f64(buf, v[row]),
                    ColumnData::I64(v) => put_json(buf, &v[row]),
                    ColumnData::U32(v) => put_json(buf, &v[row]),
                    ColumnData::Bool(v) => put_json(buf, &v[row]),
                    ColumnData::Str(v) => put_json(buf, &v[row]),
                }
            }
            buf.push(b'}');
        });
        let schema = object_schema("pam.Extra", props, &required);
        specs.push((TOPIC_EXTRA, "pam.Extra", schema, render));
    }
    let mut channels: Vec<(u16, Render)> = Vec::new();
    for (topic, schema_name, schema, render) in specs {
        let sid = w
            .add_schema(schema_name, "jsonschema", schema.to_string().as_bytes())
            .map_err(e)?;
        let cid = w
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(e)?;
        channels.push((cid, render));
    }

    let mut buf = Vec::new();
    for (row, &time) in t.iter().enumerate() {
        // `as` saturates (and maps NaN to 0), which is the clamping we want.
        let ns = if time > 0.0 {
            (time * 1e9).round() as u64
        } else {
            0
        };
        for (channel_id, render) in &channels {
            buf.clear();
            render(row, &mut buf);
            let header = MessageHeader {
                channel_id: *channel_id,
                sequence: row as u32,
                log_time: ns,
                publish_time: ns,
            };
            w.write_to_known_channel(&header, &buf).map_err(e)?;
        }
    }
    w.finish().map_err(e)?;
    Ok(w.into_inner().into_inner())
}

fn time_schema() -> Value {
    json!({"type": ["number", "null"], "description": "time since the start of the recording, s"})
}

fn object_schema(title: &str, properties: Map<String, Value>, required: &[&str]) -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

fn put_key(buf: &mut Vec<u8>, key: &str, first: bool) {
    if !first {
        buf.push(b',');
    }
    put_json(buf, key);
    buf.push(b':');
}

fn put_json<T: serde::Serialize + ?Sized>(buf: &mut Vec<u8>, v: &T) {
    serde_json::to_writer(&mut *buf, v).expect("plain values serialize into a Vec");
}

/// serde_json prints the shortest representation that parses back to the same f64.
fn put_f64(buf: &mut Vec<u8>, x: f64) {
    if x.is_finite() {
        put_json(buf, &x);
    } else {
        buf.extend_from_slice(b"null");
    }
}

/// Never panics: the sans-io reader is bounded by the input length, and runs behind
/// `guard` in case the library has a panic path for some corrupt input. Building the table
/// (our code) runs outside it, so that a bug there shows as the panic it is.
pub fn decode(bytes: &[u8]) -> Result<Table, DataError> {
    let (messages, meta) = guard(DataError::Mcap, || read_records(bytes))?;
    let table = build_table(messages, meta)?;
    // Another tool's `/pam/extra` may hold a column that a grouped channel holds too.
    table.check_shape()?;
    Ok(table)
}

fn read_error(e: McapError) -> DataError {
    match e {
        McapError::UnexpectedEof | McapError::BadFooter => DataError::TruncatedMcap,
        e => DataError::Mcap(one_line(e)),
    }
}

/// A message of one of our channels as read, in file order.
struct RawMsg {
    sequence: u32,
    log_time: u64,
    data: Vec<u8>,
}
type Messages = Vec<RawMsg>;
/// One message parsed: (its label in errors, JSON object). The label is the sequence number
/// when sequences identify the rows, else the row.
type Msg = (u64, Map<String, Value>);

/// The messages of our channels by topic, and the `pam` metadata record's entries.
type Records = (HashMap<&'static str, Messages>, BTreeMap<String, String>);

/// The messages of our channels and the `pam` metadata, read by the `mcap` crate.
fn read_records(bytes: &[u8]) -> Result<Records, DataError> {
    if !bytes.starts_with(::mcap::MAGIC) {
        return Err(DataError::Mcap("missing MCAP magic".into()));
    }
    // A record can be no longer than the file, except one inside a compressed chunk; the
    // limit bounds what a corrupt length field can make the reader allocate.
    let limit = bytes.len().max(64 << 20);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(limit)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true),
    );
    let mut rest = bytes;
    let mut topics: HashMap<u16, String> = HashMap::new();
    let mut messages: HashMap<&'static str, Messages> = HashMap::new();
    let mut meta: BTreeMap<String, String> = BTreeMap::new();
    let ours = |topic: &str| {
        [
            TOPIC_JOINTS,
            TOPIC_PRESSURES,
            TOPIC_PRESSURE_DES,
            TOPIC_BALL,
            TOPIC_RACKET,
            TOPIC_EXTRA,
        ]
        .into_iter()
        .find(|t| *t == topic)
    };
    while let Some(event) = reader.next_event() {
        match event.map_err(read_error)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                match ::mcap::parse_record(opcode, data).map_err(read_error)? {
                    Record::Channel(c) => {
                        if let Some(topic) = ours(&c.topic) {
                            messages.entry(topic).or_default();
                        }
                        topics.insert(c.id, c.topic);
                    }
                    Record::Message { header, data } => {
                        let topic = topics.get(&header.channel_id).ok_or_else(|| {
                            DataError::Mcap(format!(
                                "message on unknown channel {}",
                                header.channel_id
                            ))
                        })?;
                        if let Some(topic) = ours(topic) {
                            let v = messages.entry(topic).or_default();
                            v.push(RawMsg {
                                sequence: header.sequence,
                                log_time: header.log_time,
                                data: data.into_owned(),
                            });
                        }
                    }
                    Record::Metadata(m) if m.name == METADATA_NAME => meta.extend(m.metadata),
                    _ => {}
                }
            }
        }
    }
    Ok((messages, meta))
}

fn mcap_err(msg: impl Into<String>) -> DataError {
    DataError::Mcap(msg.into())
}

/// The layout stored by our writer, if the file has it, and the table's column order.
fn stored_layout(
    meta: &mut BTreeMap<String, String>,
) -> Result<Option<(Layout, Vec<String>)>, DataError> {
    let types = meta.remove(KEY_COLUMN_TYPES);
    let extra = meta.remove(KEY_EXTRA_COLUMNS);
    let order = meta.remove(KEY_COLUMN_ORDER);
    let Some(types) = types else {
        return Ok(None);
    };
    let parse_names = |key: &str, s: Option<String>| -> Result<Vec<String>, DataError> {
        s.map_or(Ok(Vec::new()), |s| {
            serde_json::from_str(&s)
                .map_err(|_| mcap_err(format!("bad `{key}` in the `pam` metadata")))
        })
    };
    let extra_order = parse_names(KEY_EXTRA_COLUMNS, extra)?;
    let order = parse_names(KEY_COLUMN_ORDER, order)?;
    let bad = || mcap_err(format!("bad `{KEY_COLUMN_TYPES}` in the `pam` metadata"));
    let types: BTreeMap<String, String> = serde_json::from_str(&types).map_err(|_| bad())?;
    let mut cols = Vec::new();
    for (name, ty) in types {
        cols.push((name, Ty::parse(&ty).ok_or_else(bad)?));
    }
    let mut lay = layout(&cols);
    // Listed extras in their stored order; any others (sorted already) after them.
    lay.extra.sort_by_key(|(n, _)| {
        extra_order
            .iter()
            .position(|o| o == n)
            .unwrap_or(usize::MAX)
    });
    Ok(Some((lay, order)))
}

fn build_table(
    mut messages: HashMap<&'static str, Messages>,
    mut meta: BTreeMap<String, String>,
) -> Result<Table, DataError> {
    let (stored, order) = match stored_layout(&mut meta)? {
        Some((lay, order)) => (Some(lay), order),
        None => (None, Vec::new()),
    };
    let mut table = Table {
        columns: Vec::new(),
        meta,
    };
    // (topic, t) of the first channel read: the others must agree with it row by row.
    let mut time: Option<(&str, Vec<f64>)> = None;
    let mut check_time = |topic: &'static str, t: Vec<f64>, table: &mut Table| {
        match &time {
            None => {
                table.columns.push(Column {
                    name: "t".into(),
                    data: ColumnData::F64(t.clone()),
                });
                time = Some((topic, t));
            }
            Some((first, t0)) => {
                if t0.len() != t.len() {
                    return Err(mcap_err(format!(
                        "{topic} has {} messages but {first} has {}",
                        t.len(),
                        t0.len()
                    )));
                }
                if let Some(row) = (0..t.len()).find(|&i| t[i].to_bits() != t0[i].to_bits()) {
                    return Err(mcap_err(format!(
                        "{topic}: `t` differs from {first} at row {row}"
                    )));
                }
            }
        }
        Ok(())
    };

    for (gi, g) in GROUPS.iter().enumerate() {
        let Some(raw) = messages.remove(g.topic) else {
            continue;
        };
        let msgs = parse_messages(g.topic, raw)?;
        let fields: Vec<Field> = match &stored {
            Some(lay) => lay
                .groups
                .iter()
                .find(|(i, _)| *i == gi)
                .map(|(_, f)| f.clone())
                .unwrap_or_default(),
            // Another tool's file: the arrays (of any length) and objects the first message has.
            None => msgs.first().map_or_else(Vec::new, |(_, m)| {
                g.fields
                    .iter()
                    .filter_map(|&f| match f {
                        Field::Array(k, _) => Some(Field::Array(k, m.get(k)?.as_array()?.len())),
                        Field::Xyz(k, _) => m.get(k)?.as_object().map(|_| f),
                    })
                    .collect()
            }),
        };
        if msgs.is_empty() && stored.is_none() {
            continue;
        }
        check_time(g.topic, times(g.topic, &msgs)?, &mut table)?;
        for f in fields {
            let key = f.key();
            let names = f.columns();
            let mut cols = vec![Vec::with_capacity(msgs.len()); names.len()];
            for (seq, m) in &msgs {
                let values: Vec<&Value> = match f {
                    Field::Array(_, n) => {
                        let arr = m.get(key).and_then(Value::as_array).ok_or_else(|| {
                            mcap_err(format!("{} message {seq}: missing array `{key}`", g.topic))
                        })?;
                        if arr.len() != n {
                            return Err(mcap_err(format!(
                                "{} message {seq}: `{key}` has {} values, expected {n}",
                                g.topic,
                                arr.len()
                            )));
                        }
                        arr.iter().collect()
                    }
                    Field::Xyz(..) => {
                        let obj = m.get(key).and_then(Value::as_object);
                        let got: Option<Vec<&Value>> =
                            obj.and_then(|o| XYZ.iter().map(|c| o.get(*c)).collect());
                        got.ok_or_else(|| {
                            mcap_err(format!(
                                "{} message {seq}: missing object `{key}` with x, y, z",
                                g.topic
                            ))
                        })?
                    }
                };
                for (c, v) in cols.iter_mut().zip(values) {
                    c.push(to_f64(v).ok_or_else(|| {
                        mcap_err(format!(
                            "{} message {seq}: `{key}` holds a non-number",
                            g.topic
                        ))
                    })?);
                }
            }
            for (name, c) in names.into_iter().zip(cols) {
                table.columns.push(Column {
                    name,
                    data: ColumnData::F64(c),
                });
            }
        }
    }

    if let Some(raw) = messages.remove(TOPIC_EXTRA) {
        let msgs = parse_messages(TOPIC_EXTRA, raw)?;
        let extra: Vec<(String, Option<Ty>)> = match &stored {
            Some(lay) => lay
                .extra
                .iter()
                .map(|(n, t)| (n.clone(), Some(*t)))
                .collect(),
            None => msgs.first().map_or_else(Vec::new, |(_, m)| {
                m.keys()
                    .filter(|k| *k != "t")
                    .map(|k| (k.clone(), None))
                    .collect()
            }),
        };
        if !(msgs.is_empty() && stored.is_none()) {
            check_time(TOPIC_EXTRA, times(TOPIC_EXTRA, &msgs)?, &mut table)?;
            for (name, ty) in extra {
                let mut values = Vec::with_capacity(msgs.len());
                for (seq, m) in &msgs {
                    values.push(m.get(&name).ok_or_else(|| {
                        mcap_err(format!("{TOPIC_EXTRA} message {seq}: missing `{name}`"))
                    })?);
                }
                let ty = match ty {
                    Some(t) => t,
                    None => infer(&name, &values)?,
                };
                let data = convert(&name, ty, &values, &msgs)?;
                table.columns.push(Column { name, data });
            }
        }
    }
    // Our own files come back in the writer's column order, when every column is there.
    // (Not if a channel was dropped, say by `mcap filter`: then canonical order.)
    let mut sorted_order: Vec<&str> = order.iter().map(String::as_str).collect();
    let mut sorted_names = table.names();
    sorted_order.sort_unstable();
    sorted_names.sort_unstable();
    if !order.is_empty() && sorted_order == sorted_names {
        let mut cols = std::mem::take(&mut table.columns);
        for name in &order {
            let i = cols
                .iter()
                .position(|c| &c.name == name)
                .expect("same names");
            table.columns.push(cols.swap_remove(i));
        }
    }
    Ok(table)
}

/// Parses the JSON of each message and puts them in row order: by sequence when the
/// sequences tell the messages apart (pam writes the row index), else by log time and then
/// file order, since the spec lets a writer leave every sequence at 0 (Python's `mcap` does
/// unless told otherwise). Either way the channels must then agree on `t` row by row, which
/// `build_table` checks.
fn parse_messages(topic: &str, mut raw: Messages) -> Result<Vec<Msg>, DataError> {
    let mut seqs: Vec<u32> = raw.iter().map(|m| m.sequence).collect();
    seqs.sort_unstable();
    let by_sequence = seqs.windows(2).all(|w| w[0] != w[1]);
    if by_sequence {
        raw.sort_by_key(|m| m.sequence);
    } else {
        raw.sort_by_key(|m| m.log_time); // stable: file order among equal times
    }
    raw.into_iter()
        .enumerate()
        .map(|(row, m)| {
            let label = if by_sequence {
                m.sequence.into()
            } else {
                row as u64
            };
            match serde_json::from_slice(&m.data) {
                Ok(Value::Object(o)) => Ok((label, o)),
                Ok(_) => Err(mcap_err(format!(
                    "{topic} message {label}: not a JSON object"
                ))),
                Err(e) => Err(mcap_err(format!("{topic} message {label}: bad JSON: {e}"))),
            }
        })
        .collect()
}

fn to_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Null => Some(f64::NAN),
        v => v.as_f64(),
    }
}

fn times(topic: &str, msgs: &[Msg]) -> Result<Vec<f64>, DataError> {
    msgs.iter()
        .map(|(seq, m)| {
            m.get("t")
                .and_then(to_f64)
                .ok_or_else(|| mcap_err(format!("{topic} message {seq}: missing number `t`")))
        })
        .collect()
}

/// The type of an extra column in a file without our layout keys: numbers are f64 (the
/// contract's type) except an all-integer `episode`, which is u32, as in CSV.
fn infer(name: &str, values: &[&Value]) -> Result<Ty, DataError> {
    if values.iter().all(|v| v.is_number() || v.is_null()) {
        let episode = name == "episode"
            && values
                .iter()
                .all(|v| v.as_u64().is_some_and(|x| x <= u32::MAX as u64));
        Ok(if episode && !values.is_empty() {
            Ty::U32
        } else {
            Ty::F64
        })
    } else if values.iter().all(|v| v.is_boolean()) {
        Ok(Ty::Bool)
    } else if values.iter().all(|v| v.is_string()) {
        Ok(Ty::Str)
    } else {
        Err(DataError::BadValue {
            column: name.into(),
            message: "mixes JSON types".into(),
        })
    }
}

fn convert(name: &str, ty: Ty, values: &[&Value], msgs: &[Msg]) -> Result<ColumnData, DataError> {
    fn all<T>(
        values: &[&Value],
        msgs: &[Msg],
        name: &str,
        ty: Ty,
        f: impl Fn(&Value) -> Option<T>,
    ) -> Result<Vec<T>, DataError> {
        values
            .iter()
            .zip(msgs)
            .map(|(v, (seq, _))| {
                f(v).ok_or_else(|| DataError::BadValue {
                    column: name.into(),
                    message: format!("message {seq}: `{v}` is not a {}", ty.name()),
                })
            })
            .collect()
    }
    Ok(match ty {
        Ty::F64 => ColumnData::F64(all(values, msgs, name, ty, to_f64)?),
        Ty::I64 => ColumnData::I64(all(values, msgs, name, ty, Value::as_i64)?),
        Ty::U32 => ColumnData::U32(all(values, msgs, name, ty, |v| {
            v.as_u64().and_then(|x| u32::try_from(x).ok())
        })?),
        Ty::Bool => ColumnData::Bool(all(values, msgs, name, ty, Value::as_bool)?),
        Ty::Str => ColumnData::Str(all(values, msgs, name, ty, |v| {
            v.as_str().map(str::to_string)
        })?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::table::tests::sample;

    fn awkward() -> Table {
        let mut t = sample(6);
        for i in 0..N_JOINTS {
            t.set_f64(&format!("dq_{i}"), vec![0.5; 6]);
        }
        // Only part of the q_ref group: goes to /pam/extra.
        t.set_f64("q_ref_0", vec![1.0; 6]);
        t.set_f64(
            "x",
            vec![
                1e-300,
                -0.0,
                0.1 + 0.2,
                1.0 / 3.0,
                f64::MAX,
                -f64::MIN_POSITIVE,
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
                ["a", "", "b,c", "\"q\"", "é\n", "{}"]
                    .map(String::from)
                    .to_vec(),
            ),
        );
        t.set_f64("whole", vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        t.meta.insert("seed".into(), "42".into());
        t.meta.insert("history".into(), "pam a\npam b".into());
        t
    }

    fn bits(t: &Table) -> Vec<(String, Vec<u64>)> {
        t.columns
            .iter()
            .filter_map(|c| match &c.data {
                ColumnData::F64(v) => {
                    Some((c.name.clone(), v.iter().map(|x| x.to_bits()).collect()))
                }
                _ => None,
            })
            .collect()
    }

    #[test]
    fn round_trip_is_bit_exact_with_metadata() {
        let t = awkward();
        let bytes = encode(&t).unwrap();
        let back = decode(&bytes).unwrap();
        assert_eq!(back.names(), t.names());
        assert_eq!(bits(&back), bits(&t));
        assert_eq!(back, t);
        assert_eq!(back.meta, t.meta);

        // No rows: the columns still come back, from the stored layout.
        let empty = t.take_rows(&[]);
        assert_eq!(decode(&encode(&empty).unwrap()).unwrap(), empty);

        // Only `t`: kept through /pam/extra.
        let mut only_t = Table::new();
        only_t.set_f64("t", vec![0.0, 1.0]);
        assert_eq!(decode(&encode(&only_t).unwrap()).unwrap(), only_t);
    }

    #[test]
    fn keeps_column_order_and_reads_non_finite_as_nan() {
        let mut t = Table::new();
        t.set("episode", ColumnData::U32(vec![3, 4]));
        t.set_f64("z", vec![f64::INFINITY, f64::NAN]);
        let s = sample(2);
        for c in s.columns.iter().rev() {
            t.set(&c.name, c.data.clone());
        }
        let back = decode(&encode(&t).unwrap()).unwrap();
        assert_eq!(back.names(), t.names());
        assert!(back.f64("z").unwrap().iter().all(|x| x.is_nan()));
        assert_eq!(
            back.column("episode").unwrap().data,
            ColumnData::U32(vec![3, 4])
        );
    }

    #[test]
    fn negative_time_is_clamped_in_the_header_only() {
        let mut t = sample(3);
        t.set_f64("t", vec![-1.0, 0.5, 2.0]);
        let bytes = encode(&t).unwrap();
        let mut times = Vec::new();
        for m in ::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == TOPIC_JOINTS {
                times.push((m.sequence, m.log_time, m.publish_time));
                assert_eq!(m.channel.message_encoding, "json");
                let schema = m.channel.schema.as_ref().unwrap();
                assert_eq!(schema.encoding, "jsonschema");
                let s: Value = serde_json::from_slice(&schema.data).unwrap();
                assert_eq!(s["properties"]["q"]["maxItems"], 4);
            }
        }
        assert_eq!(
            times,
            [
                (0, 0, 0),
                (1, 500_000_000, 500_000_000),
                (2, 2_000_000_000, 2_000_000_000)
            ]
        );
        assert_eq!(decode(&bytes).unwrap().f64("t").unwrap(), &[-1.0, 0.5, 2.0]);
    }

    #[test]
    fn foreign_files_without_layout_keys_are_inferred() {
        let mut w = WriteOptions::new().create(Cursor::new(Vec::new())).unwrap();
        let sid = w.add_schema("x", "jsonschema", b"{}").unwrap();
        let mut add = |topic| w.add_channel(sid, topic, "json", &BTreeMap::new()).unwrap();
        let channels = [
            (
                add(TOPIC_EXTRA),
                [
                    r#"{"t":0,"episode":1,"b":"x","v":null}"#,
                    r#"{"t":1,"episode":2,"b":"y","v":2}"#,
                ],
            ),
            (add("/other"), [r#"{"t":5}"#, "not json"]),
            (
                add(TOPIC_PRESSURE_DES),
                [r#"{"t":0,"p_des":[1,2]}"#, r#"{"t":1,"p_des":[3,null]}"#],
            ),
            (
                add(TOPIC_JOINTS),
                [r#"{"t":0,"q":[0.5]}"#, r#"{"t":1,"q":[1.5]}"#],
            ),
        ];
        // Rows in reverse: the sequence, not the file position, is the row.
        for i in [1, 0] {
            for (ch, msgs) in &channels {
                let h = MessageHeader {
                    channel_id: *ch,
                    sequence: i,
                    log_time: 0,
                    publish_time: 0,
                };
                w.write_to_known_channel(&h, msgs[i as usize].as_bytes())
                    .unwrap();
            }
        }
        w.finish().unwrap();
        let t = decode(&w.into_inner().into_inner()).unwrap();
        assert_eq!(
            t.names(),
            ["t", "q_0", "p_des_0", "p_des_1", "b", "episode", "v"]
        );
        assert_eq!(t.f64("t").unwrap(), &[0.0, 1.0]);
        assert_eq!(t.f64("q_0").unwrap(), &[0.5, 1.5]);
        assert!(t.f64("p_des_1").unwrap()[1].is_nan());
        assert_eq!(
            t.column("episode").unwrap().data,
            ColumnData::U32(vec![1, 2])
        );
        assert_eq!(
            t.column("b").unwrap().data,
            ColumnData::Str(vec!["x".into(), "y".into()])
        );
        assert!(t.f64("v").unwrap()[0].is_nan());
    }

    /// A foreign writer's minimal file: no chunks, summary, statistics, indexes or metadata
    /// record, and every sequence 0. Rows follow log_time, then file order.
    #[test]
    fn files_without_sequences_or_summary_are_read_in_time_order() {
        let plain = || {
            WriteOptions::new()
                .use_chunks(false)
                .emit_summary_records(false)
                .emit_summary_offsets(false)
                .emit_statistics(false)
                .emit_message_indexes(false)
                .emit_chunk_indexes(false)
                .emit_metadata_indexes(false)
                .repeat_channels(false)
                .repeat_schemas(false)
                .create(Cursor::new(Vec::new()))
                .unwrap()
        };
        // (t, log_time) in file order: out of time order, with a tie at 2 ns.
        let joints = [(1.0, 1), (0.0, 0), (2.0, 2), (2.5, 2), (3.0, 3)];
        let write = |pressures: [(f64, u64); 5]| {
            let mut w = plain();
            let sid = w.add_schema("x", "jsonschema", b"{}").unwrap();
            let cj = w
                .add_channel(sid, TOPIC_JOINTS, "json", &BTreeMap::new())
                .unwrap();
            let cp = w
                .add_channel(sid, TOPIC_PRESSURES, "json", &BTreeMap::new())
                .unwrap();
            let h = |channel_id, log_time| MessageHeader {
                channel_id,
                sequence: 0,
                log_time,
                publish_time: log_time,
            };
            for ((t, ns), (pt, pns)) in joints.into_iter().zip(pressures) {
                let q = format!(r#"{{"t":{t},"q":[{}]}}"#, 10.0 * t);
                w.write_to_known_channel(&h(cj, ns), q.as_bytes()).unwrap();
                let p = format!(r#"{{"t":{pt},"p":[{}]}}"#, -pt);
                w.write_to_known_channel(&h(cp, pns), p.as_bytes()).unwrap();
            }
            w.finish().unwrap();
            w.into_inner().into_inner()
        };
        // Another file order, but the tie (2.0 before 2.5) in the same order.
        let bytes = write([(0.0, 0), (2.0, 2), (1.0, 1), (2.5, 2), (3.0, 3)]);
        let summary = ::mcap::Summary::read(&bytes).unwrap();
        assert!(summary.is_none_or(|s| s.stats.is_none() && s.chunk_indexes.is_empty()));
        let t = decode(&bytes).unwrap();
        assert_eq!(t.f64("t").unwrap(), &[0.0, 1.0, 2.0, 2.5, 3.0]);
        assert_eq!(t.f64("q_0").unwrap(), &[0.0, 10.0, 20.0, 25.0, 30.0]);
        assert_eq!(t.f64("p_0").unwrap(), &[-0.0, -1.0, -2.0, -2.5, -3.0]);
        assert!(t.meta.is_empty());
        // The tie in the other order: the channels disagree on `t`, refused rather than
        // guessed.
        let e = decode(&write([(0.0, 0), (2.5, 2), (1.0, 1), (2.0, 2), (3.0, 3)]))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "not a valid MCAP file: /pam/pressures: `t` differs from /pam/joints at row 2"
        );
    }

    #[test]
    fn channels_that_disagree_are_errors() {
        let mut t = sample(3);
        t.set_f64("extra", vec![1.0; 3]);
        let bytes = encode(&t).unwrap();
        // Drop the /pam/extra messages of row 2 by rewriting the file without them.
        let mut w = WriteOptions::new().create(Cursor::new(Vec::new())).unwrap();
        for m in ::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if !(m.channel.topic == TOPIC_EXTRA && m.sequence == 2) {
                w.write(&m).unwrap();
            }
        }
        w.finish().unwrap();
        let e = decode(&w.into_inner().into_inner())
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "not a valid MCAP file: /pam/extra has 2 messages but /pam/joints has 3"
        );
    }

    #[test]
    fn truncated_and_garbage_are_errors() {
        let bytes = encode(&awkward()).unwrap();
        for cut in [
            0,
            5,
            8,
            9,
            20,
            100,
            bytes.len() / 3,
            bytes.len() / 2,
            bytes.len() - 9,
            bytes.len() - 1,
        ] {
            assert!(decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        assert_eq!(
            decode(&bytes[..bytes.len() / 2]).unwrap_err().to_string(),
            "truncated MCAP file"
        );
        let mut rng = crate::rng::Rng::new(2);
        for _ in 0..60 {
            let mut b = bytes.clone();
            for _ in 0..4 {
                let i = 8 + rng.below(b.len() - 16);
                b[i] ^= 1u8 << rng.below(8);
            }
            let _ = decode(&b); // Ok or Err, never a panic.
        }
        let mut garbage = ::mcap::MAGIC.to_vec();
        garbage.extend((0..2000).map(|_| rng.below(256) as u8));
        assert!(decode(&garbage).is_err());
        assert!(decode(b"not mcap").is_err());
    }

    #[test]
    fn encode_needs_t_and_reserves_layout_keys() {
        let mut t = Table::new();
        t.set_f64("x", vec![1.0]);
        assert!(encode(&t).unwrap_err().to_string().contains("`t`"));
        let mut t = sample(2);
        t.meta.insert(KEY_COLUMN_TYPES.into(), "{}".into());
        assert!(encode(&t).unwrap_err().to_string().contains("reserved"));
    }
}
