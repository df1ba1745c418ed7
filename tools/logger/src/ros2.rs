//! The log encoding of every capstep topic: ROS 2 CDR (`cdr`, little endian,
//! XCDR1 with its 4-byte encapsulation header) with a `ros2msg` schema, both
//! derived from the message type's serde form, so that a field added to a
//! message needs no edit here (mcap.dev/spec/registry: `ros2msg` + `cdr`).
//!
//! # Why ROS 2 CDR, not protobuf
//! - One source of truth both ways: serde writes and reads it with the
//!   message structs as they are (the `cdr` crate), and the schema text is
//!   generated from the same serde walk ([`ros2msg`]); protobuf would need a
//!   descriptor and an encoder and decoder beside serde, or the Foxglove
//!   derive, which refuses the nested arrays capstep has and decodes nothing.
//! - Fixed-size arrays are native (`float64[4] c`, no length prefix): every
//!   capstep message has one size, and its encoding is little more than a
//!   copy of the struct's fields.
//! - Floats are their IEEE 754 bits, always written: NaN payloads, ±∞ and
//!   `-0.0` round-trip with no special form. (proto3 leaves out a field equal
//!   to 0, and prost compares `-0.0 == 0.0`: a `-0.0` would come back `+0.0`.)
//! - Foxglove, Python `mcap-ros2-support`, `@foxglove/rosmsg2-serialization`
//!   and Rerun decode it with no capstep code.
//!
//! # The schema
//! A message `capstep/msg/<Type>` lists its fields in declaration order. A
//! nested struct is its own type, named `capstep/<Name>` as a .msg file
//! names it (the ROS 2 parsers reject `capstep/msg/<Name>` in a field), and
//! defined after the main one (80 `=` then `MSG: capstep/<Name>`, as rosbag2
//! writes it). An array of arrays
//! (`[[f64; 3]; 2]`) is one flat fixed array in row-major order
//! (`float64[6] foot_pos`: its CDR bytes are the same). ROS 2 field names
//! are lower-case snake case: a message field that is not gets a clear error
//! here (and in the unit test over every topic), not a log Foxglove rejects.

use std::fmt::{self, Write as _};

use serde::de::DeserializeOwned;
use serde::ser::{self, Impossible, Serialize};

/// Schema encoding of the capstep channels.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of the capstep channels.
pub const MESSAGE_ENCODING: &str = "cdr";
/// The ROS 2 package name of capstep's types.
pub const PACKAGE: &str = "capstep";
/// Line between the definitions of a concatenated ros2msg schema.
const SEPARATOR: &str =
    "================================================================================";

/// Schema name of message `T`: `capstep/msg/<Type>`, e.g. `capstep/msg/Sensors`.
pub fn schema_name<T>() -> String {
    let full = std::any::type_name::<T>();
    let short = full.rsplit("::").next().unwrap_or(full);
    format!("{PACKAGE}/msg/{short}")
}

/// Writes `msg` as CDR (encapsulation header included) into `buf`, cleared first.
pub fn encode<T: Serialize + ?Sized>(msg: &T, buf: &mut Vec<u8>) -> Result<(), cdr::Error> {
    buf.clear();
    cdr::serialize_into::<_, _, _, cdr::CdrLe>(&mut *buf, msg, cdr::Infinite)
}

/// Reads one CDR message (either byte order, as its header says).
pub fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, cdr::Error> {
    cdr::deserialize_from::<_, T, _>(data, cdr::Bounded(data.len() as u64))
}

/// The shape of a serde value: what a ros2msg field type needs, with the
/// value's scalars (for a default).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A primitive: its ros2msg type name (`float64`, `uint32`, `bool`, ...)
    /// and value.
    Prim(&'static str, Scalar),
    Str(String),
    /// A fixed-size array.
    Array(Box<Shape>, usize),
    /// A struct: its Rust name and its fields in order.
    Struct(&'static str, Vec<(&'static str, Shape)>),
}

impl Shape {
    /// The shape of `v`'s serde form.
    pub fn of<T: Serialize + ?Sized>(v: &T) -> Result<Shape, SchemaError> {
        v.serialize(ShapeOf)
    }

    /// Same type (values aside).
    fn same_type(&self, o: &Shape) -> bool {
        match (self, o) {
            (Shape::Prim(a, _), Shape::Prim(b, _)) => a == b,
            (Shape::Str(_), Shape::Str(_)) => true,
            (Shape::Array(a, n), Shape::Array(b, m)) => n == m && a.same_type(b),
            (Shape::Struct(a, f), Shape::Struct(b, g)) => {
                a == b
                    && f.len() == g.len()
                    && f.iter()
                        .zip(g)
                        .all(|(x, y)| x.0 == y.0 && x.1.same_type(&y.1))
            }
            _ => false,
        }
    }

    /// An array of arrays as one flat array (row-major), else itself.
    fn flat(&self) -> Shape {
        match self {
            Shape::Array(inner, n) => match inner.flat() {
                Shape::Array(e, m) => Shape::Array(e, n * m),
                e => Shape::Array(Box::new(e), *n),
            },
            s => s.clone(),
        }
    }
}

/// Why a type has no ros2msg schema.
#[derive(Debug, Clone, PartialEq)]
pub struct SchemaError(pub String);

impl fmt::Display for SchemaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for SchemaError {}
impl ser::Error for SchemaError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        SchemaError(msg.to_string())
    }
}

/// The ros2msg schema text of `T` (from `T::default()`'s serde form).
pub fn ros2msg<T: Serialize + Default>() -> Result<String, SchemaError> {
    let shape = Shape::of(&T::default())?;
    let Shape::Struct(name, fields) = &shape else {
        return Err(SchemaError(format!(
            "{}: a message must be a struct",
            schema_name::<T>()
        )));
    };
    let mut defs: Vec<(&'static str, String)> = Vec::new();
    let main = definition(name, fields, &mut defs)?;
    let mut out = main;
    for (dep, text) in &defs {
        let _ = write!(out, "{SEPARATOR}\nMSG: {PACKAGE}/{dep}\n{text}");
    }
    Ok(out)
}

/// One struct's field lines; nested structs go into `defs` (each once).
fn definition(
    name: &'static str,
    fields: &[(&'static str, Shape)],
    defs: &mut Vec<(&'static str, String)>,
) -> Result<String, SchemaError> {
    let mut out = String::new();
    for (field, shape) in fields {
        check_field_name(name, field)?;
        let ty = field_type(name, field, &shape.flat(), defs)?;
        let _ = writeln!(out, "{ty} {field}");
    }
    Ok(out)
}

fn field_type(
    owner: &'static str,
    field: &str,
    shape: &Shape,
    defs: &mut Vec<(&'static str, String)>,
) -> Result<String, SchemaError> {
    Ok(match shape {
        Shape::Prim(p, _) => (*p).to_owned(),
        Shape::Str(_) => "string".to_owned(),
        Shape::Array(e, n) => format!("{}[{n}]", field_type(owner, field, e, defs)?),
        Shape::Struct(sub, fields) => {
            let text = definition(sub, fields, defs)?;
            match defs.iter().find(|(d, _)| d == sub) {
                Some((_, t)) if *t != text => {
                    return Err(SchemaError(format!(
                        "two different structs are named {sub} ({owner}.{field})"
                    )))
                }
                Some(_) => {}
                None => defs.push((sub, text)),
            }
            format!("{PACKAGE}/{sub}")
        }
    })
}

/// ROS 2 field names: `[a-z][a-z0-9_]*`, no `__`, not ending in `_`.
fn check_field_name(owner: &str, field: &str) -> Result<(), SchemaError> {
    let ok = field.starts_with(|c: char| c.is_ascii_lowercase())
        && field
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !field.contains("__")
        && !field.ends_with('_');
    if ok {
        Ok(())
    } else {
        Err(SchemaError(format!(
            "{owner}.{field}: a ROS 2 field name must be lower-case snake case \
             ([a-z][a-z0-9_]*, no '__', not ending in '_'); rename it or add \
             #[serde(rename = \"...\")]"
        )))
    }
}

/// A primitive value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scalar {
    F(f64),
    I(i64),
    U(u64),
    B(bool),
}

/// A message decoded by a ros2msg schema, field by field.
#[derive(Debug, Clone, PartialEq)]
enum Dyn {
    Scalar(Scalar),
    Str(String),
    Seq(Vec<Dyn>),
    Struct(Vec<(String, Dyn)>),
}

/// A ros2msg field type.
#[derive(Debug, Clone, PartialEq)]
enum FieldType {
    Prim(&'static str),
    Str,
    /// A nested type, by its last name (`Header` of `capstep/msg/Header`).
    Nested(String),
    /// Fixed (`Some(n)`) or variable-length (`None`) array.
    Array(Box<FieldType>, Option<usize>),
}

const PRIMS: [(&str, usize); 14] = [
    ("bool", 1),
    ("byte", 1),
    ("char", 1),
    ("int8", 1),
    ("uint8", 1),
    ("int16", 2),
    ("uint16", 2),
    ("int32", 4),
    ("uint32", 4),
    ("int64", 8),
    ("uint64", 8),
    ("float32", 4),
    ("float64", 8),
    ("float", 8),
];

/// The layout a ros2msg schema describes: how to read a log written with
/// another version of a message, by field name, into today's struct (fields
/// the log lacks take `T::default()`'s values, fields `T` lacks are ignored).
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    main: Vec<(String, FieldType)>,
    types: Vec<(String, Vec<(String, FieldType)>)>,
}

fn short_name(t: &str) -> String {
    t.rsplit('/').next().unwrap_or(t).to_owned()
}

fn parse_type(t: &str) -> Result<FieldType, String> {
    if let Some((base, rest)) = t.split_once('[') {
        let n = rest
            .strip_suffix(']')
            .ok_or_else(|| format!("bad array type {t:?}"))?;
        let len = if n.is_empty() || n.starts_with("<=") {
            None
        } else {
            Some(
                n.parse()
                    .map_err(|_| format!("bad array length in {t:?}"))?,
            )
        };
        return Ok(FieldType::Array(Box::new(parse_type(base)?), len));
    }
    let base = t.split("<=").next().unwrap_or(t);
    if base == "string" || base == "wstring" {
        return Ok(FieldType::Str);
    }
    if let Some((p, _)) = PRIMS.iter().find(|(p, _)| *p == base) {
        return Ok(FieldType::Prim(p));
    }
    if base.is_empty()
        || !base
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
    {
        return Err(format!("bad type {t:?}"));
    }
    Ok(FieldType::Nested(short_name(base)))
}

fn parse_fields(text: &str) -> Result<Vec<(String, FieldType)>, String> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(ty), Some(name)) = (words.next(), words.next()) else {
            return Err(format!("line {}: expected `TYPE NAME`: {raw:?}", i + 1));
        };
        // A constant (`int8 A=1`, `int8 A = 1`) holds no data.
        if name.contains('=') || words.next().is_some_and(|w| w.starts_with('=')) {
            continue;
        }
        out.push((
            name.to_owned(),
            parse_type(ty).map_err(|e| format!("line {}: {e}", i + 1))?,
        ));
    }
    Ok(out)
}

impl Layout {
    /// Parses a concatenated ros2msg schema (the main type, then `MSG:` sections).
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut sections = Vec::new();
        let mut cur = String::new();
        for line in text.lines() {
            if line.len() >= 3 && line.chars().all(|c| c == '=') {
                sections.push(std::mem::take(&mut cur));
            } else {
                cur.push_str(line);
                cur.push('\n');
            }
        }
        sections.push(cur);
        let main = parse_fields(&sections[0])?;
        let mut types = Vec::new();
        for sec in &sections[1..] {
            let sec = sec.trim_start();
            let (head, body) = sec.split_once('\n').unwrap_or((sec, ""));
            let name = head
                .strip_prefix("MSG:")
                .ok_or_else(|| format!("a section starts with {head:?}, not `MSG: <type>`"))?;
            types.push((short_name(name.trim()), parse_fields(body)?));
        }
        Ok(Self { main, types })
    }

    /// Decodes `data` (CDR of this layout) into today's `T`.
    pub fn decode<T: Serialize + DeserializeOwned + Default>(
        &self,
        data: &[u8],
    ) -> Result<T, String> {
        if data.len() < 4 {
            return Err("shorter than the CDR header".into());
        }
        let mut r = Reader {
            data: &data[4..],
            pos: 0,
            little: data[1] & 1 == 1,
        };
        let v = self.read_struct(&self.main, &mut r, 0)?;
        let shape = Shape::of(&T::default()).map_err(|e| e.0)?;
        let mut w = Writer {
            out: vec![0, 1, 0, 0],
            pos: 0,
        };
        w.put(&shape, Some(&v));
        decode::<T>(&w.out).map_err(|e| e.to_string())
    }

    fn read_struct(
        &self,
        fields: &[(String, FieldType)],
        r: &mut Reader<'_>,
        depth: usize,
    ) -> Result<Dyn, String> {
        if depth > 32 {
            return Err("types nested more than 32 deep".into());
        }
        let mut out = Vec::with_capacity(fields.len());
        for (name, ty) in fields {
            out.push((name.clone(), self.read(ty, r, depth)?));
        }
        Ok(Dyn::Struct(out))
    }

    fn read(&self, ty: &FieldType, r: &mut Reader<'_>, depth: usize) -> Result<Dyn, String> {
        Ok(match ty {
            FieldType::Prim(p) => Dyn::Scalar(r.prim(p)?),
            FieldType::Str => {
                let n = r.len()?;
                let b = r.take(n)?;
                Dyn::Str(String::from_utf8_lossy(b.strip_suffix(&[0]).unwrap_or(b)).into_owned())
            }
            FieldType::Nested(n) => {
                let (_, fields) = self
                    .types
                    .iter()
                    .find(|(t, _)| t == n)
                    .ok_or_else(|| format!("type {n} is not defined in the schema"))?;
                self.read_struct(fields, r, depth + 1)?
            }
            FieldType::Array(e, n) => {
                let n = match n {
                    Some(n) => *n,
                    None => r.len()?,
                };
                // Each element takes at least a byte: a bad length ends here.
                if n > r.data.len() {
                    return Err(format!(
                        "an array of {n} elements in {} bytes",
                        r.data.len()
                    ));
                }
                let mut v = Vec::with_capacity(n);
                for _ in 0..n {
                    v.push(self.read(e, r, depth)?);
                }
                Dyn::Seq(v)
            }
        })
    }
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl Reader<'_> {
    fn align(&mut self, n: usize) -> Result<(), String> {
        let pad = (n - self.pos % n) % n;
        self.take(pad).map(|_| ())
    }

    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        if n > self.data.len() {
            return Err("the message ends early".into());
        }
        let (a, b) = self.data.split_at(n);
        self.data = b;
        self.pos += n;
        Ok(a)
    }

    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], String> {
        self.align(N)?;
        let mut b = [0u8; N];
        b.copy_from_slice(self.take(N)?);
        if !self.little {
            b.reverse();
        }
        Ok(b)
    }

    fn len(&mut self) -> Result<usize, String> {
        Ok(u32::from_le_bytes(self.bytes::<4>()?) as usize)
    }

    fn prim(&mut self, p: &str) -> Result<Scalar, String> {
        Ok(match p {
            "bool" => Scalar::B(self.bytes::<1>()?[0] != 0),
            "byte" | "char" | "uint8" => Scalar::U(u64::from(self.bytes::<1>()?[0])),
            "int8" => Scalar::I(i64::from(self.bytes::<1>()?[0] as i8)),
            "int16" => Scalar::I(i64::from(i16::from_le_bytes(self.bytes()?))),
            "uint16" => Scalar::U(u64::from(u16::from_le_bytes(self.bytes()?))),
            "int32" => Scalar::I(i64::from(i32::from_le_bytes(self.bytes()?))),
            "uint32" => Scalar::U(u64::from(u32::from_le_bytes(self.bytes()?))),
            "int64" => Scalar::I(i64::from_le_bytes(self.bytes()?)),
            "uint64" => Scalar::U(u64::from_le_bytes(self.bytes()?)),
            "float32" => Scalar::F(f64::from(f32::from_le_bytes(self.bytes()?))),
            _ => Scalar::F(f64::from_le_bytes(self.bytes()?)),
        })
    }
}

/// Writes today's layout (little-endian CDR), each value from the decoded
/// message where it has one, else the default.
struct Writer {
    out: Vec<u8>,
    pos: usize,
}

impl Writer {
    fn raw(&mut self, b: &[u8]) {
        let n = b.len().max(1);
        let pad = (n - self.pos % n) % n;
        self.out.extend(std::iter::repeat_n(0u8, pad));
        self.out.extend_from_slice(b);
        self.pos += pad + b.len();
    }

    fn put(&mut self, shape: &Shape, v: Option<&Dyn>) {
        match shape {
            Shape::Prim(ty, default) => {
                let s = match v {
                    Some(Dyn::Scalar(s)) => *s,
                    _ => *default,
                };
                self.prim(ty, s, *default);
            }
            Shape::Str(default) => {
                let text = match v {
                    Some(Dyn::Str(t)) => t.as_str(),
                    _ => default.as_str(),
                };
                self.raw(&((text.len() + 1) as u32).to_le_bytes());
                self.out.extend_from_slice(text.as_bytes());
                self.out.push(0);
                self.pos += text.len() + 1;
            }
            Shape::Array(..) => {
                let mut shapes = Vec::new();
                leaf_shapes(shape, &mut shapes);
                let mut values = Vec::new();
                if let Some(v) = v {
                    leaf_values(v, &mut values);
                }
                for (i, s) in shapes.iter().enumerate() {
                    self.put(s, values.get(i).copied());
                }
            }
            Shape::Struct(_, fields) => {
                for (name, s) in fields {
                    let found = match v {
                        Some(Dyn::Struct(f)) => f.iter().find(|(n, _)| n == name).map(|(_, x)| x),
                        _ => None,
                    };
                    self.put(s, found);
                }
            }
        }
    }

    fn prim(&mut self, ty: &str, s: Scalar, default: Scalar) {
        let as_i = |s: Scalar| match s {
            Scalar::I(i) => Some(i),
            Scalar::U(u) => i64::try_from(u).ok(),
            Scalar::B(b) => Some(i64::from(b)),
            Scalar::F(_) => None,
        };
        let int = |s: Scalar| as_i(s).or_else(|| as_i(default)).unwrap_or(0);
        match ty {
            "bool" => self.raw(&[u8::from(int(s) != 0)]),
            "int8" => self.raw(&(int(s) as i8).to_le_bytes()),
            "uint8" => self.raw(&(int(s) as u8).to_le_bytes()),
            "int16" => self.raw(&(int(s) as i16).to_le_bytes()),
            "uint16" => self.raw(&(int(s) as u16).to_le_bytes()),
            "int32" => self.raw(&(int(s) as i32).to_le_bytes()),
            "uint32" => self.raw(&(int(s) as u32).to_le_bytes()),
            "int64" => self.raw(&int(s).to_le_bytes()),
            "uint64" => {
                let u = match s {
                    Scalar::U(u) => u,
                    _ => int(s) as u64,
                };
                self.raw(&u.to_le_bytes())
            }
            _ => {
                let f = match (s, default) {
                    (Scalar::F(f), _) => f,
                    (_, Scalar::F(f)) => f,
                    _ => 0.0,
                };
                if ty == "float32" {
                    self.raw(&(f as f32).to_le_bytes())
                } else {
                    self.raw(&f.to_le_bytes())
                }
            }
        }
    }
}

/// The elements of an array (of arrays), in row-major order.
fn leaf_shapes<'a>(s: &'a Shape, out: &mut Vec<&'a Shape>) {
    match s {
        Shape::Array(e, n) => {
            for _ in 0..*n {
                leaf_shapes(e, out);
            }
        }
        s => out.push(s),
    }
}

fn leaf_values<'a>(v: &'a Dyn, out: &mut Vec<&'a Dyn>) {
    match v {
        Dyn::Seq(items) => items.iter().for_each(|x| leaf_values(x, out)),
        v => out.push(v),
    }
}

/// Serde serializer that records a value's [`Shape`].
struct ShapeOf;

fn unsupported<T>(what: &str) -> Result<T, SchemaError> {
    Err(SchemaError(format!(
        "a capstep message cannot hold a {what} (no fixed ros2msg type)"
    )))
}

/// The elements of a tuple (fixed array) or the fields of a struct.
struct Parts {
    name: &'static str,
    fields: Vec<(&'static str, Shape)>,
}

impl ser::SerializeTuple for Parts {
    type Ok = Shape;
    type Error = SchemaError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), SchemaError> {
        self.fields.push(("", v.serialize(ShapeOf)?));
        Ok(())
    }
    fn end(self) -> Result<Shape, SchemaError> {
        let n = self.fields.len();
        let mut it = self.fields.into_iter().map(|(_, s)| s);
        let Some(first) = it.next() else {
            return unsupported("zero-length array");
        };
        if it.any(|s| !s.same_type(&first)) {
            return unsupported("tuple of different types");
        }
        Ok(Shape::Array(Box::new(first), n))
    }
}

impl ser::SerializeStruct for Parts {
    type Ok = Shape;
    type Error = SchemaError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        v: &T,
    ) -> Result<(), SchemaError> {
        let shape = v.serialize(ShapeOf).map_err(|e| {
            if e.0.starts_with("a capstep message") {
                SchemaError(format!("{}.{key}: {}", self.name, e.0))
            } else {
                e
            }
        })?;
        self.fields.push((key, shape));
        Ok(())
    }
    fn end(self) -> Result<Shape, SchemaError> {
        Ok(Shape::Struct(self.name, self.fields))
    }
}

impl ser::Serializer for ShapeOf {
    type Ok = Shape;
    type Error = SchemaError;
    type SerializeSeq = Impossible<Shape, SchemaError>;
    type SerializeTuple = Parts;
    type SerializeTupleStruct = Impossible<Shape, SchemaError>;
    type SerializeTupleVariant = Impossible<Shape, SchemaError>;
    type SerializeMap = Impossible<Shape, SchemaError>;
    type SerializeStruct = Parts;
    type SerializeStructVariant = Impossible<Shape, SchemaError>;

    fn serialize_bool(self, v: bool) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("bool", Scalar::B(v)))
    }
    fn serialize_i8(self, v: i8) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("int8", Scalar::I(v as i64)))
    }
    fn serialize_i16(self, v: i16) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("int16", Scalar::I(v as i64)))
    }
    fn serialize_i32(self, v: i32) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("int32", Scalar::I(v as i64)))
    }
    fn serialize_i64(self, v: i64) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("int64", Scalar::I(v)))
    }
    fn serialize_u8(self, v: u8) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("uint8", Scalar::U(v as u64)))
    }
    fn serialize_u16(self, v: u16) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("uint16", Scalar::U(v as u64)))
    }
    fn serialize_u32(self, v: u32) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("uint32", Scalar::U(v as u64)))
    }
    fn serialize_u64(self, v: u64) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("uint64", Scalar::U(v)))
    }
    fn serialize_f32(self, v: f32) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("float32", Scalar::F(v as f64)))
    }
    fn serialize_f64(self, v: f64) -> Result<Shape, SchemaError> {
        Ok(Shape::Prim("float64", Scalar::F(v)))
    }
    fn serialize_char(self, _: char) -> Result<Shape, SchemaError> {
        unsupported("char")
    }
    fn serialize_str(self, v: &str) -> Result<Shape, SchemaError> {
        Ok(Shape::Str(v.to_owned()))
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Shape, SchemaError> {
        unsupported("byte string")
    }
    fn serialize_none(self) -> Result<Shape, SchemaError> {
        unsupported("Option")
    }
    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<Shape, SchemaError> {
        unsupported("Option")
    }
    fn serialize_unit(self) -> Result<Shape, SchemaError> {
        unsupported("unit")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Shape, SchemaError> {
        unsupported("unit struct")
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<Shape, SchemaError> {
        unsupported("enum")
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<Shape, SchemaError> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Shape, SchemaError> {
        unsupported("enum")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, SchemaError> {
        unsupported("variable-length sequence")
    }
    fn serialize_tuple(self, len: usize) -> Result<Parts, SchemaError> {
        Ok(Parts {
            name: "",
            fields: Vec::with_capacity(len),
        })
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, SchemaError> {
        unsupported("tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, SchemaError> {
        unsupported("enum")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, SchemaError> {
        unsupported("map")
    }
    fn serialize_struct(self, name: &'static str, len: usize) -> Result<Parts, SchemaError> {
        Ok(Parts {
            name,
            fields: Vec::with_capacity(len),
        })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, SchemaError> {
        unsupported("enum")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::bus::{visit_topic, TopicVisitor};
    use capstep_interfaces::{GroundTruth, Message, ProcessEvent, Sensors, State, TOPICS};

    #[test]
    fn schema_follows_the_struct() {
        assert_eq!(schema_name::<Sensors>(), "capstep/msg/Sensors");
        let s = ros2msg::<State>().unwrap();
        let main: Vec<&str> = s.split(SEPARATOR).next().unwrap().lines().collect();
        assert_eq!(main[0], "capstep/Header header");
        assert!(main.contains(&"float64[4] c"), "{s}");
        assert!(main.contains(&"int8 lambda"), "{s}");
        assert!(main.contains(&"bool valid"), "{s}");
        assert!(main.contains(&"uint32 steps"), "{s}");
        assert!(s.contains(&format!(
            "{SEPARATOR}\nMSG: capstep/Header\nuint64 k\nfloat64 t\nuint64 stamp_ns\n"
        )));
        // An array of arrays is one flat array; Legs and LegJoints once each.
        let g = ros2msg::<GroundTruth>().unwrap();
        assert!(g.contains("\nfloat64[6] foot_pos\n"), "{g}");
        assert!(g.contains("\nfloat64[8] foot_quat\n"), "{g}");
        assert!(g.contains("\nbool[2] contact\n"), "{g}");
        assert_eq!(g.matches("MSG: capstep/LegJoints").count(), 1, "{g}");
        assert!(g.contains("capstep/Legs torque"), "{g}");
        let e = ros2msg::<ProcessEvent>().unwrap();
        assert!(e.contains("\nuint8[16] process\n"), "{e}");
    }

    struct Check;
    impl TopicVisitor for Check {
        type Output = Result<String, SchemaError>;
        fn visit<T: Message>(self) -> Self::Output {
            ros2msg::<T>()
        }
    }

    /// Every capstep topic has a schema, so a field added to a message with a
    /// name or type ROS 2 cannot carry fails here, with its name.
    #[test]
    fn every_topic_has_a_ros2msg_schema() {
        for topic in TOPICS {
            let s = visit_topic(topic, Check).unwrap();
            assert!(s.is_ok(), "{topic}: {s:?}");
        }
        assert!(ros2msg::<ProcessEvent>().is_ok());
        #[derive(serde::Serialize, Default)]
        #[allow(non_snake_case)]
        struct Bad {
            C: f64,
        }
        let err = ros2msg::<Bad>().unwrap_err().0;
        assert!(err.contains("Bad.C") && err.contains("snake case"), "{err}");
        #[derive(serde::Serialize, Default)]
        struct Seq {
            v: Vec<f64>,
        }
        let err = ros2msg::<Seq>().unwrap_err().0;
        assert!(err.contains("Seq.v") && err.contains("sequence"), "{err}");
    }

    /// A log of an older State (no `trunk_rpy`, an extra field `old`) reads
    /// into today's struct by field name; a field it lacks is the default.
    #[test]
    fn an_older_layout_decodes_by_field_name() {
        #[derive(serde::Serialize, Default)]
        struct Header {
            k: u64,
            t: f64,
            stamp_ns: u64,
        }
        #[derive(serde::Serialize, Default)]
        struct State {
            header: Header,
            old: u8,
            c: [f64; 4],
            lambda: i8,
            support_exchange: bool,
            valid: bool,
            steps: u32,
            swing_foot: [f64; 4],
        }
        let old = State {
            header: Header {
                k: 7,
                t: 0.035,
                stamp_ns: 9,
            },
            old: 3,
            c: [0.1, f64::from_bits(0x7ff8_0000_0000_0001), -0.0, 4.0],
            lambda: -1,
            support_exchange: true,
            valid: true,
            steps: 12,
            swing_foot: [1.0, 2.0, 3.0, 4.0],
        };
        let text = ros2msg::<State>().unwrap();
        let mut buf = Vec::new();
        encode(&old, &mut buf).unwrap();
        let layout = Layout::parse(&text).unwrap();
        let s: capstep_interfaces::State = layout.decode(&buf).unwrap();
        assert_eq!((s.header.k, s.header.t, s.header.stamp_ns), (7, 0.035, 9));
        assert_eq!(s.c[1].to_bits(), 0x7ff8_0000_0000_0001);
        assert_eq!(s.c[2].to_bits(), (-0.0f64).to_bits());
        assert_eq!(
            (s.lambda, s.support_exchange, s.valid, s.steps),
            (-1, true, true, 12)
        );
        assert_eq!(s.swing_foot, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.trunk_rpy, [0.0; 3]);
        // Today's layout decodes the same way as the plain decoder.
        let g = GroundTruth {
            foot_pos: [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
            contact: [true, false],
            ..Default::default()
        };
        encode(&g, &mut buf).unwrap();
        let layout = Layout::parse(&ros2msg::<GroundTruth>().unwrap()).unwrap();
        assert_eq!(layout.decode::<GroundTruth>(&buf).unwrap(), g);
        // Bad schemas and cut messages are errors.
        assert!(Layout::parse("float64[x] a").is_err());
        assert!(Layout::parse("a\n===\nfloat64 b").is_err());
        assert!(layout.decode::<GroundTruth>(&buf[..20]).is_err());
        let missing = Layout::parse("capstep/Nope n").unwrap();
        assert!(missing.decode::<GroundTruth>(&buf).is_err());
    }

    #[test]
    fn cdr_round_trips_every_bit() {
        let bits = [
            f64::NAN.to_bits(),
            0x7ff8_0000_0000_0001,
            0xfff8_0000_0000_0001,
            0x7ff0_0000_0000_0001,
            f64::INFINITY.to_bits(),
            f64::NEG_INFINITY.to_bits(),
            (-0.0f64).to_bits(),
            1,
        ];
        let mut g = GroundTruth::default();
        g.header.k = u64::MAX;
        g.com = [f64::from_bits(bits[0]), f64::from_bits(bits[1]), 0.1 + 0.2];
        g.foot_pos = [
            [f64::from_bits(bits[2]), f64::from_bits(bits[3]), 1.0],
            [
                f64::from_bits(bits[4]),
                f64::from_bits(bits[5]),
                f64::from_bits(bits[6]),
            ],
        ];
        g.torque.right.ankle_roll = f64::from_bits(bits[7]);
        g.contact = [true, false];
        let mut buf = Vec::new();
        encode(&g, &mut buf).unwrap();
        // Little-endian encapsulation header, then the fields.
        assert_eq!(&buf[..4], &[0, 1, 0, 0]);
        assert_eq!(&buf[4..12], &u64::MAX.to_le_bytes());
        let back: GroundTruth = decode(&buf).unwrap();
        let mut a = Vec::new();
        let mut b = Vec::new();
        crate::leaves::leaves(&g, &mut a).unwrap();
        crate::leaves::leaves(&back, &mut b).unwrap();
        assert_eq!(a, b);
        // Every message of a topic has one size.
        let mut other = Vec::new();
        encode(&GroundTruth::default(), &mut other).unwrap();
        assert_eq!(other.len(), buf.len());
        // A cut message is an error, not a panic.
        assert!(decode::<GroundTruth>(&buf[..buf.len() - 3]).is_err());
        assert!(decode::<GroundTruth>(&[]).is_err());
    }
}
