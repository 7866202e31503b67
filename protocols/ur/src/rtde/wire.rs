//! The RTDE wire types (big-endian) and values of those types.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireType {
    Bool,
    Uint8,
    Uint32,
    Uint64,
    Int32,
    Double,
    Vector3d,
    Vector6d,
    Vector6Int32,
    Vector6Uint32,
}

impl WireType {
    /// The name used in setup replies.
    pub fn name(self) -> &'static str {
        match self {
            WireType::Bool => "BOOL",
            WireType::Uint8 => "UINT8",
            WireType::Uint32 => "UINT32",
            WireType::Uint64 => "UINT64",
            WireType::Int32 => "INT32",
            WireType::Double => "DOUBLE",
            WireType::Vector3d => "VECTOR3D",
            WireType::Vector6d => "VECTOR6D",
            WireType::Vector6Int32 => "VECTOR6INT32",
            WireType::Vector6Uint32 => "VECTOR6UINT32",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        [
            WireType::Bool,
            WireType::Uint8,
            WireType::Uint32,
            WireType::Uint64,
            WireType::Int32,
            WireType::Double,
            WireType::Vector3d,
            WireType::Vector6d,
            WireType::Vector6Int32,
            WireType::Vector6Uint32,
        ]
        .into_iter()
        .find(|t| t.name() == name)
    }

    /// Bytes on the wire.
    pub fn size(self) -> usize {
        match self {
            WireType::Bool | WireType::Uint8 => 1,
            WireType::Uint32 | WireType::Int32 => 4,
            WireType::Uint64 | WireType::Double => 8,
            WireType::Vector3d => 24,
            WireType::Vector6d => 48,
            WireType::Vector6Int32 | WireType::Vector6Uint32 => 24,
        }
    }

    /// The value a variable has before anything set it.
    pub fn zero(self) -> Value {
        match self {
            WireType::Bool => Value::Bool(false),
            WireType::Uint8 => Value::Uint8(0),
            WireType::Uint32 => Value::Uint32(0),
            WireType::Uint64 => Value::Uint64(0),
            WireType::Int32 => Value::Int32(0),
            WireType::Double => Value::Double(0.0),
            WireType::Vector3d => Value::Vector3d([0.0; 3]),
            WireType::Vector6d => Value::Vector6d([0.0; 6]),
            WireType::Vector6Int32 => Value::Vector6Int32([0; 6]),
            WireType::Vector6Uint32 => Value::Vector6Uint32([0; 6]),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    Uint8(u8),
    Uint32(u32),
    Uint64(u64),
    Int32(i32),
    Double(f64),
    Vector3d([f64; 3]),
    Vector6d([f64; 6]),
    Vector6Int32([i32; 6]),
    Vector6Uint32([u32; 6]),
}

/// A data package's body does not match its recipe.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WireError {
    pub expected: usize,
    pub got: usize,
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "expected {} bytes of values, got {}",
            self.expected, self.got
        )
    }
}

impl std::error::Error for WireError {}

impl Value {
    pub fn wire_type(&self) -> WireType {
        match self {
            Value::Bool(_) => WireType::Bool,
            Value::Uint8(_) => WireType::Uint8,
            Value::Uint32(_) => WireType::Uint32,
            Value::Uint64(_) => WireType::Uint64,
            Value::Int32(_) => WireType::Int32,
            Value::Double(_) => WireType::Double,
            Value::Vector3d(_) => WireType::Vector3d,
            Value::Vector6d(_) => WireType::Vector6d,
            Value::Vector6Int32(_) => WireType::Vector6Int32,
            Value::Vector6Uint32(_) => WireType::Vector6Uint32,
        }
    }

    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Value::Bool(b) => out.push(u8::from(*b)),
            Value::Uint8(v) => out.push(*v),
            Value::Uint32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Uint64(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Int32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Double(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Vector3d(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6d(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6Int32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6Uint32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
        }
    }

    /// Decodes one value of type `t` from the front of `bytes` (which must hold it).
    pub fn decode(t: WireType, bytes: &[u8]) -> Result<Value, WireError> {
        if bytes.len() < t.size() {
            return Err(WireError {
                expected: t.size(),
                got: bytes.len(),
            });
        }
        let u32_at =
            |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let u64_at = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[i..i + 8]);
            u64::from_be_bytes(b)
        };
        let f64_at = |i: usize| f64::from_bits(u64_at(i));
        Ok(match t {
            WireType::Bool => Value::Bool(bytes[0] != 0),
            WireType::Uint8 => Value::Uint8(bytes[0]),
            WireType::Uint32 => Value::Uint32(u32_at(0)),
            WireType::Uint64 => Value::Uint64(u64_at(0)),
            WireType::Int32 => Value::Int32(u32_at(0) as i32),
            WireType::Double => Value::Double(f64_at(0)),
            WireType::Vector3d => Value::Vector3d(std::array::from_fn(|i| f64_at(8 * i))),
            WireType::Vector6d => Value::Vector6d(std::array::from_fn(|i| f64_at(8 * i))),
            WireType::Vector6Int32 => {
                Value::Vector6Int32(std::array::from_fn(|i| u32_at(4 * i) as i32))
            }
            WireType::Vector6Uint32 => Value::Vector6Uint32(std::array::from_fn(|i| u32_at(4 * i))),
        })
    }

    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Double(v) => Some(*v),
            _ => None,
        }
    }

    pub fn as_i32(&self) -> Option<i32> {
        match self {
            Value::Int32(v) => Some(*v),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_encode_big_endian_with_their_type_sizes() {
        let mut out = Vec::new();
        Value::Int32(-2).encode(&mut out);
        Value::Double(1.5).encode(&mut out);
        Value::Bool(true).encode(&mut out);
        Value::Uint32(0x0102_0304).encode(&mut out);
        assert_eq!(
            out,
            [
                0xff, 0xff, 0xff, 0xfe, 0x3f, 0xf8, 0, 0, 0, 0, 0, 0, 1, 1, 2, 3, 4
            ]
        );
        assert_eq!(
            Value::decode(WireType::Int32, &out[..4]),
            Ok(Value::Int32(-2))
        );
        assert_eq!(
            Value::decode(WireType::Double, &out[4..12]),
            Ok(Value::Double(1.5))
        );
        assert_eq!(
            Value::decode(WireType::Vector6d, &out),
            Err(WireError {
                expected: 48,
                got: 17
            })
        );
        let v = Value::Vector6Int32([1, -1, 2, -2, 3, -3]);
        let mut b = Vec::new();
        v.encode(&mut b);
        assert_eq!(b.len(), WireType::Vector6Int32.size());
        assert_eq!(Value::decode(WireType::Vector6Int32, &b), Ok(v));
        assert_eq!(WireType::from_name("VECTOR6D"), Some(WireType::Vector6d));
        assert_eq!(WireType::from_name("NOT_FOUND"), None);
    }
}
