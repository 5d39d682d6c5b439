//! Thrift's compact protocol, the encoding of Parquet's page headers, footer and page indexes,
//! as a small value tree: parse a struct, read or change its fields, serialise it again.
//! The Parquet codec uses it to check page headers before polars sees them and to add the
//! page CRCs that polars does not write. Parsing is bounded by the input (every count is
//! checked against the bytes left, nesting is limited), since the input is untrusted.
//!
//! Serialising is canonical (short field headers, shortest varints), which is what every
//! Thrift library writes, so an unchanged tree serialises to the bytes it was parsed from.

/// Compact-protocol type codes (a struct field's bool carries its value in the code).
mod code {
    pub const TRUE: u8 = 1;
    pub const FALSE: u8 = 2;
    pub const BYTE: u8 = 3;
    pub const I16: u8 = 4;
    pub const I32: u8 = 5;
    pub const I64: u8 = 6;
    pub const DOUBLE: u8 = 7;
    pub const BINARY: u8 = 8;
    pub const LIST: u8 = 9;
    pub const SET: u8 = 10;
    pub const MAP: u8 = 11;
    pub const STRUCT: u8 = 12;
}

#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    Byte(i8),
    I16(i16),
    I32(i32),
    I64(i64),
    /// The bits of an f64, so that a NaN payload survives a round trip.
    Double(u64),
    Binary(Vec<u8>),
    /// A list (or, with `set`, a set) of values of one element type code.
    List {
        set: bool,
        elem: u8,
        items: Vec<Value>,
    },
    Map {
        key: u8,
        value: u8,
        entries: Vec<(Value, Value)>,
    },
    Struct(Struct),
}

/// A struct's fields in the order they were read (ascending ids, as writers emit them).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Struct {
    pub fields: Vec<(i16, Value)>,
}

impl Value {
    /// The type code of this value in a struct field header.
    fn field_code(&self) -> u8 {
        match self {
            Value::Bool(true) => code::TRUE,
            Value::Bool(false) => code::FALSE,
            Value::Byte(_) => code::BYTE,
            Value::I16(_) => code::I16,
            Value::I32(_) => code::I32,
            Value::I64(_) => code::I64,
            Value::Double(_) => code::DOUBLE,
            Value::Binary(_) => code::BINARY,
            Value::List { set: false, .. } => code::LIST,
            Value::List { set: true, .. } => code::SET,
            Value::Map { .. } => code::MAP,
            Value::Struct(_) => code::STRUCT,
        }
    }

    /// The value of any integer type, widened.
    pub fn as_i64(&self) -> Option<i64> {
        match *self {
            Value::Byte(v) => Some(v.into()),
            Value::I16(v) => Some(v.into()),
            Value::I32(v) => Some(v.into()),
            Value::I64(v) => Some(v),
            _ => None,
        }
    }
}

impl Struct {
    /// Parses a struct at the start of `b`; returns it and the number of bytes it took.
    pub fn parse(b: &[u8]) -> Option<(Struct, usize)> {
        let mut r = Reader { b, pos: 0 };
        let s = r.fields(0)?;
        Some((s, r.pos))
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        write_struct(&mut out, self);
        out
    }

    pub fn get(&self, id: i16) -> Option<&Value> {
        self.fields.iter().find(|(i, _)| *i == id).map(|(_, v)| v)
    }

    pub fn get_mut(&mut self, id: i16) -> Option<&mut Value> {
        self.fields
            .iter_mut()
            .find(|(i, _)| *i == id)
            .map(|(_, v)| v)
    }

    /// Sets field `id`, in place if it exists, else at its place in ascending order.
    pub fn set(&mut self, id: i16, v: Value) {
        match self.get_mut(id) {
            Some(old) => *old = v,
            None => {
                let at = self
                    .fields
                    .iter()
                    .position(|(i, _)| *i > id)
                    .unwrap_or(self.fields.len());
                self.fields.insert(at, (id, v));
            }
        }
    }

    /// An integer field of any width.
    pub fn int(&self, id: i16) -> Option<i64> {
        self.get(id)?.as_i64()
    }

    /// Changes an integer field to `v`, keeping its width; `None` if it is absent, not an
    /// integer, or `v` does not fit.
    pub fn set_int(&mut self, id: i16, v: i64) -> Option<()> {
        let slot = self.get_mut(id)?;
        *slot = match slot {
            Value::Byte(_) => Value::Byte(v.try_into().ok()?),
            Value::I16(_) => Value::I16(v.try_into().ok()?),
            Value::I32(_) => Value::I32(v.try_into().ok()?),
            Value::I64(_) => Value::I64(v),
            _ => return None,
        };
        Some(())
    }

    pub fn strukt(&self, id: i16) -> Option<&Struct> {
        match self.get(id)? {
            Value::Struct(s) => Some(s),
            _ => None,
        }
    }

    pub fn strukt_mut(&mut self, id: i16) -> Option<&mut Struct> {
        match self.get_mut(id)? {
            Value::Struct(s) => Some(s),
            _ => None,
        }
    }

    pub fn binary(&self, id: i16) -> Option<&[u8]> {
        match self.get(id)? {
            Value::Binary(b) => Some(b),
            _ => None,
        }
    }

    pub fn list(&self, id: i16) -> Option<&[Value]> {
        match self.get(id)? {
            Value::List { items, .. } => Some(items),
            _ => None,
        }
    }

    pub fn list_mut(&mut self, id: i16) -> Option<&mut Vec<Value>> {
        match self.get_mut(id)? {
            Value::List { items, .. } => Some(items),
            _ => None,
        }
    }
}

struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    const MAX_DEPTH: usize = 16;

    fn left(&self) -> usize {
        self.b.len() - self.pos
    }

    fn byte(&mut self) -> Option<u8> {
        let v = *self.b.get(self.pos)?;
        self.pos += 1;
        Some(v)
    }

    fn take(&mut self, n: u64) -> Option<&[u8]> {
        let n = usize::try_from(n).ok().filter(|&n| n <= self.left())?;
        self.pos += n;
        Some(&self.b[self.pos - n..self.pos])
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

    fn fields(&mut self, depth: usize) -> Option<Struct> {
        if depth > Self::MAX_DEPTH {
            return None;
        }
        let mut s = Struct::default();
        let mut id = 0i16;
        loop {
            let h = self.byte()?;
            if h == 0 {
                return Some(s);
            }
            let delta = h >> 4;
            id = if delta == 0 {
                self.zigzag()?.try_into().ok()?
            } else {
                id.checked_add(delta.into())?
            };
            let v = match h & 0x0f {
                code::TRUE => Value::Bool(true),
                code::FALSE => Value::Bool(false),
                ty => self.value(ty, depth)?,
            };
            s.fields.push((id, v));
        }
    }

    /// A value of type `ty` as stored in a list, set, map or (but for bools) a struct field.
    fn value(&mut self, ty: u8, depth: usize) -> Option<Value> {
        Some(match ty {
            // In a collection a bool is a byte (1 true; writers differ on 0 or 2 for false).
            code::TRUE | code::FALSE => match self.byte()? {
                1 => Value::Bool(true),
                0 | 2 => Value::Bool(false),
                _ => return None,
            },
            code::BYTE => Value::Byte(self.byte()? as i8),
            code::I16 => Value::I16(self.zigzag()?.try_into().ok()?),
            code::I32 => Value::I32(self.zigzag()?.try_into().ok()?),
            code::I64 => Value::I64(self.zigzag()?),
            code::DOUBLE => Value::Double(u64::from_le_bytes(self.take(8)?.try_into().expect("8"))),
            code::BINARY => {
                let n = self.varint()?;
                Value::Binary(self.take(n)?.to_vec())
            }
            code::LIST | code::SET => {
                let h = self.byte()?;
                let n = match h >> 4 {
                    15 => self.varint()?,
                    n => u64::from(n),
                };
                let elem = h & 0x0f;
                let items = self.repeat(n, 1, |r| r.value(elem, depth + 1))?;
                Value::List {
                    set: ty == code::SET,
                    elem,
                    items,
                }
            }
            code::MAP => {
                let n = self.varint()?;
                let kv = if n == 0 { 0 } else { self.byte()? };
                let (key, value) = (kv >> 4, kv & 0x0f);
                let entries = self.repeat(n, 2, |r| {
                    Some((r.value(key, depth + 1)?, r.value(value, depth + 1)?))
                })?;
                Value::Map {
                    key,
                    value,
                    entries,
                }
            }
            code::STRUCT => Value::Struct(self.fields(depth + 1)?),
            _ => return None,
        })
    }

    /// Reads `n` elements of at least `min` bytes each, so that a corrupt count fails at once
    /// instead of allocating for it.
    fn repeat<T>(
        &mut self,
        n: u64,
        min: u64,
        mut f: impl FnMut(&mut Self) -> Option<T>,
    ) -> Option<Vec<T>> {
        if n.checked_mul(min)? > self.left() as u64 {
            return None;
        }
        let mut v = Vec::with_capacity(n as usize);
        for _ in 0..n {
            v.push(f(self)?);
        }
        Some(v)
    }
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn zigzag(out: &mut Vec<u8>, v: i64) {
    varint(out, ((v << 1) ^ (v >> 63)) as u64);
}

fn write_struct(out: &mut Vec<u8>, s: &Struct) {
    let mut last = 0i16;
    for (id, v) in &s.fields {
        let ty = v.field_code();
        let delta = i32::from(*id) - i32::from(last);
        if (1..=15).contains(&delta) {
            out.push(((delta as u8) << 4) | ty);
        } else {
            out.push(ty);
            zigzag(out, (*id).into());
        }
        if !matches!(v, Value::Bool(_)) {
            write_value(out, v);
        }
        last = *id;
    }
    out.push(0);
}

/// A value as stored in a collection (a bool is a byte there).
fn write_value(out: &mut Vec<u8>, v: &Value) {
    match v {
        Value::Bool(b) => out.push(if *b { 1 } else { 2 }),
        Value::Byte(x) => out.push(*x as u8),
        Value::I16(x) => zigzag(out, (*x).into()),
        Value::I32(x) => zigzag(out, (*x).into()),
        Value::I64(x) => zigzag(out, *x),
        Value::Double(bits) => out.extend_from_slice(&bits.to_le_bytes()),
        Value::Binary(b) => {
            varint(out, b.len() as u64);
            out.extend_from_slice(b);
        }
        Value::List { elem, items, .. } => {
            if items.len() < 15 {
                out.push(((items.len() as u8) << 4) | elem);
            } else {
                out.push(0xf0 | elem);
                varint(out, items.len() as u64);
            }
            for x in items {
                write_value(out, x);
            }
        }
        Value::Map {
            key,
            value,
            entries,
        } => {
            varint(out, entries.len() as u64);
            if !entries.is_empty() {
                out.push((key << 4) | value);
            }
            for (k, x) in entries {
                write_value(out, k);
                write_value(out, x);
            }
        }
        Value::Struct(s) => write_struct(out, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn every_kind() -> Struct {
        let inner = Struct {
            fields: vec![(1, Value::I32(-7)), (2, Value::Binary(b"abc".to_vec()))],
        };
        Struct {
            fields: vec![
                (1, Value::Bool(true)),
                (2, Value::Bool(false)),
                (3, Value::Byte(-3)),
                (4, Value::I16(i16::MIN)),
                (5, Value::I32(i32::MAX)),
                (6, Value::I64(i64::MIN)),
                (7, Value::Double((-0.0f64).to_bits())),
                // A long jump in field ids takes the long header form.
                (40, Value::Binary(vec![0; 300])),
                (
                    41,
                    Value::List {
                        set: false,
                        elem: code::TRUE,
                        items: vec![Value::Bool(true), Value::Bool(false)],
                    },
                ),
                (
                    42,
                    Value::List {
                        set: true,
                        elem: code::I64,
                        items: (0..20).map(Value::I64).collect(),
                    },
                ),
                (
                    43,
                    Value::Map {
                        key: code::BINARY,
                        value: code::STRUCT,
                        entries: vec![(Value::Binary(b"k".to_vec()), Value::Struct(inner.clone()))],
                    },
                ),
                (
                    44,
                    Value::Map {
                        key: 0,
                        value: 0,
                        entries: vec![],
                    },
                ),
                (45, Value::Struct(inner)),
            ],
        }
    }

    #[test]
    fn every_type_round_trips_through_bytes() {
        let s = every_kind();
        let bytes = s.to_bytes();
        let (back, used) = Struct::parse(&bytes).unwrap();
        assert_eq!(used, bytes.len());
        assert_eq!(back, s);
        assert_eq!(back.to_bytes(), bytes);
        // A known encoding: field 1 = i32 150 is header 0x15, zigzag varint 300 = ac 02.
        let one = Struct {
            fields: vec![(1, Value::I32(150))],
        };
        assert_eq!(one.to_bytes(), [0x15, 0xac, 0x02, 0x00]);
        // Trailing bytes are left for the caller.
        assert_eq!(Struct::parse(&[0x15, 0xac, 0x02, 0x00, 0xff]).unwrap().1, 4);
    }

    #[test]
    fn set_keeps_ids_ascending_and_set_int_keeps_the_width() {
        let mut s = Struct {
            fields: vec![(1, Value::I32(0)), (5, Value::I64(0))],
        };
        s.set(4, Value::I32(9));
        s.set(9, Value::Bool(true));
        s.set(1, Value::I32(2));
        let ids: Vec<i16> = s.fields.iter().map(|f| f.0).collect();
        assert_eq!(ids, [1, 4, 5, 9]);
        assert_eq!(s.int(1), Some(2));
        assert_eq!(s.set_int(4, 1 << 40), None, "does not fit an i32");
        s.set_int(5, 1 << 40).unwrap();
        assert_eq!(s.get(5), Some(&Value::I64(1 << 40)));
        assert_eq!(s.set_int(9, 1), None, "not an integer");
        assert_eq!(Struct::parse(&s.to_bytes()).unwrap().0, s);
    }

    #[test]
    fn every_truncation_and_corrupt_count_is_refused() {
        let bytes = every_kind().to_bytes();
        for cut in 0..bytes.len() {
            assert!(Struct::parse(&bytes[..cut]).is_none(), "cut at {cut}");
        }
        // A list claiming 2^40 elements in a few bytes fails without allocating them.
        let mut huge = vec![0x19, 0xf5];
        varint(&mut huge, 1 << 40);
        assert!(Struct::parse(&huge).is_none());
        // An i32 field whose varint overflows i32, and a bad type code.
        assert!(Struct::parse(&[0x15, 0xff, 0xff, 0xff, 0xff, 0x7f, 0x00]).is_none());
        assert!(Struct::parse(&[0x1e, 0x00]).is_none());
        // Nesting deeper than the limit.
        let deep = [vec![0x1c; 40], vec![0; 41]].concat();
        assert!(Struct::parse(&deep).is_none());
    }
}
