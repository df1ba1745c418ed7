//! A message as the flat list of its scalar fields (leaves), for bit-exact
//! comparison: floats by their bits (so -0.0 ≠ 0.0 and NaN payloads count),
//! integers and booleans by value, with the field paths (`header.k`,
//! `c[2]`, `q.left.knee`) computed only when a difference is reported.

use core::fmt;

use serde::ser::{self, Impossible, Serialize};

/// One scalar field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leaf {
    /// An f32 or f64, as the bits of its f64 value.
    F(u64),
    U(u64),
    I(i64),
    B(bool),
}

impl Leaf {
    /// The value as f64 (booleans as 0 or 1).
    pub fn value(self) -> f64 {
        match self {
            Leaf::F(b) => f64::from_bits(b),
            Leaf::U(u) => u as f64,
            Leaf::I(i) => i as f64,
            Leaf::B(b) => f64::from(u8::from(b)),
        }
    }

    /// |a − b|; ∞ when either is NaN and they differ.
    pub fn deviation(self, other: Leaf) -> f64 {
        if self == other {
            return 0.0;
        }
        let d = (self.value() - other.value()).abs();
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    }
}

impl fmt::Display for Leaf {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Leaf::F(b) => write!(f, "{:?} (bits {b:#018x})", f64::from_bits(*b)),
            Leaf::U(u) => write!(f, "{u}"),
            Leaf::I(i) => write!(f, "{i}"),
            Leaf::B(b) => write!(f, "{b}"),
        }
    }
}

/// Why a value cannot be flattened (a type capstep messages do not use).
#[derive(Debug)]
pub struct FlatError(String);

impl fmt::Display for FlatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for FlatError {}
impl ser::Error for FlatError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        FlatError(msg.to_string())
    }
}

/// Appends `v`'s leaves to `out` (cleared first).
pub fn leaves<T: Serialize>(v: &T, out: &mut Vec<Leaf>) -> Result<(), FlatError> {
    out.clear();
    v.serialize(&mut Flat {
        out,
        names: None,
        path: String::new(),
    })
}

/// The field path of each of `v`'s leaves, in [`leaves`] order.
pub fn names<T: Serialize>(v: &T) -> Result<Vec<String>, FlatError> {
    let mut out = Vec::new();
    let mut names = Vec::new();
    v.serialize(&mut Flat {
        out: &mut out,
        names: Some(&mut names),
        path: String::new(),
    })?;
    Ok(names)
}

struct Flat<'a> {
    out: &'a mut Vec<Leaf>,
    names: Option<&'a mut Vec<String>>,
    path: String,
}

impl Flat<'_> {
    fn push(&mut self, l: Leaf) -> Result<(), FlatError> {
        self.out.push(l);
        if let Some(n) = self.names.as_deref_mut() {
            n.push(self.path.clone());
        }
        Ok(())
    }

    fn nested<T: Serialize + ?Sized>(
        &mut self,
        seg: fmt::Arguments<'_>,
        v: &T,
    ) -> Result<(), FlatError> {
        let len = self.path.len();
        if self.names.is_some() {
            use fmt::Write;
            let _ = self.path.write_fmt(seg);
        }
        let r = v.serialize(&mut *self);
        self.path.truncate(len);
        r
    }

    fn unsupported<T>(what: &str) -> Result<T, FlatError> {
        Err(FlatError(format!("cannot compare a {what} field")))
    }
}

/// A sequence being flattened: counts its elements for the paths.
pub struct Seq<'s, 'a> {
    flat: &'s mut Flat<'a>,
    i: usize,
}

impl<'s, 'a> Seq<'s, 'a> {
    fn element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), FlatError> {
        let i = self.i;
        self.i += 1;
        self.flat.nested(format_args!("[{i}]"), v)
    }
}

impl ser::SerializeSeq for Seq<'_, '_> {
    type Ok = ();
    type Error = FlatError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), FlatError> {
        self.element(v)
    }
    fn end(self) -> Result<(), FlatError> {
        Ok(())
    }
}

impl ser::SerializeTuple for Seq<'_, '_> {
    type Ok = ();
    type Error = FlatError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), FlatError> {
        self.element(v)
    }
    fn end(self) -> Result<(), FlatError> {
        Ok(())
    }
}

impl ser::SerializeTupleStruct for Seq<'_, '_> {
    type Ok = ();
    type Error = FlatError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), FlatError> {
        self.element(v)
    }
    fn end(self) -> Result<(), FlatError> {
        Ok(())
    }
}

impl ser::SerializeStruct for Seq<'_, '_> {
    type Ok = ();
    type Error = FlatError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        v: &T,
    ) -> Result<(), FlatError> {
        let dot = if self.flat.path.is_empty() { "" } else { "." };
        self.flat.nested(format_args!("{dot}{key}"), v)
    }
    fn end(self) -> Result<(), FlatError> {
        Ok(())
    }
}

impl<'s, 'a> ser::Serializer for &'s mut Flat<'a> {
    type Ok = ();
    type Error = FlatError;
    type SerializeSeq = Seq<'s, 'a>;
    type SerializeTuple = Seq<'s, 'a>;
    type SerializeTupleStruct = Seq<'s, 'a>;
    type SerializeTupleVariant = Impossible<(), FlatError>;
    type SerializeMap = Impossible<(), FlatError>;
    type SerializeStruct = Seq<'s, 'a>;
    type SerializeStructVariant = Impossible<(), FlatError>;

    fn serialize_bool(self, v: bool) -> Result<(), FlatError> {
        self.push(Leaf::B(v))
    }
    fn serialize_i8(self, v: i8) -> Result<(), FlatError> {
        self.push(Leaf::I(v.into()))
    }
    fn serialize_i16(self, v: i16) -> Result<(), FlatError> {
        self.push(Leaf::I(v.into()))
    }
    fn serialize_i32(self, v: i32) -> Result<(), FlatError> {
        self.push(Leaf::I(v.into()))
    }
    fn serialize_i64(self, v: i64) -> Result<(), FlatError> {
        self.push(Leaf::I(v))
    }
    fn serialize_u8(self, v: u8) -> Result<(), FlatError> {
        self.push(Leaf::U(v.into()))
    }
    fn serialize_u16(self, v: u16) -> Result<(), FlatError> {
        self.push(Leaf::U(v.into()))
    }
    fn serialize_u32(self, v: u32) -> Result<(), FlatError> {
        self.push(Leaf::U(v.into()))
    }
    fn serialize_u64(self, v: u64) -> Result<(), FlatError> {
        self.push(Leaf::U(v))
    }
    fn serialize_f32(self, v: f32) -> Result<(), FlatError> {
        self.push(Leaf::F(f64::from(v).to_bits()))
    }
    fn serialize_f64(self, v: f64) -> Result<(), FlatError> {
        self.push(Leaf::F(v.to_bits()))
    }
    fn serialize_char(self, _: char) -> Result<(), FlatError> {
        Flat::unsupported("char")
    }
    fn serialize_str(self, _: &str) -> Result<(), FlatError> {
        Flat::unsupported("string")
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<(), FlatError> {
        Flat::unsupported("bytes")
    }
    fn serialize_none(self) -> Result<(), FlatError> {
        Flat::unsupported("None")
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<(), FlatError> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), FlatError> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), FlatError> {
        Ok(())
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        i: u32,
        _: &'static str,
    ) -> Result<(), FlatError> {
        self.push(Leaf::U(i.into()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<(), FlatError> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), FlatError> {
        Flat::unsupported("enum")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Seq<'s, 'a>, FlatError> {
        Ok(Seq { flat: self, i: 0 })
    }
    fn serialize_tuple(self, _: usize) -> Result<Seq<'s, 'a>, FlatError> {
        Ok(Seq { flat: self, i: 0 })
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Seq<'s, 'a>, FlatError> {
        Ok(Seq { flat: self, i: 0 })
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, FlatError> {
        Flat::unsupported("enum")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, FlatError> {
        Flat::unsupported("map")
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Seq<'s, 'a>, FlatError> {
        Ok(Seq { flat: self, i: 0 })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, FlatError> {
        Flat::unsupported("enum")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use capstep_interfaces::{JointTargets, State};

    #[test]
    fn leaves_and_names_line_up() {
        let mut s = State::default();
        s.header.k = 7;
        s.c = [0.1, -0.0, 2.0, 3.0];
        s.lambda = -1;
        s.valid = true;
        let mut out = Vec::new();
        leaves(&s, &mut out).unwrap();
        let n = names(&s).unwrap();
        assert_eq!(out.len(), n.len());
        assert_eq!(n[0], "header.k");
        assert_eq!(out[0], Leaf::U(7));
        let c1 = n.iter().position(|p| p == "c[1]").unwrap();
        assert_eq!(out[c1], Leaf::F((-0.0f64).to_bits()));
        let l = n.iter().position(|p| p == "lambda").unwrap();
        assert_eq!(out[l], Leaf::I(-1));
        // 3 header + 4 c + λ + 2 flags + steps + 4 swing + 3 rpy.
        assert_eq!(out.len(), 18);
        let jt = names(&JointTargets::default()).unwrap();
        assert!(jt.contains(&"q.left.knee".to_owned()), "{jt:?}");
    }

    #[test]
    fn deviation_sees_signed_zero_and_nan() {
        let z = Leaf::F(0.0f64.to_bits());
        let nz = Leaf::F((-0.0f64).to_bits());
        assert_ne!(z, nz);
        assert_eq!(z.deviation(nz), 0.0);
        let nan = Leaf::F(f64::NAN.to_bits());
        assert_eq!(nan.deviation(z), f64::INFINITY);
        assert_eq!(
            Leaf::F(1.5f64.to_bits()).deviation(Leaf::F(1.25f64.to_bits())),
            0.25
        );
        assert_eq!(Leaf::U(3).deviation(Leaf::U(5)), 2.0);
    }
}
