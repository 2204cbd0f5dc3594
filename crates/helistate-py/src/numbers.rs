//! The little-endian numbers of the logs' binary records (ULog, DataFlash), read as f64.

/// A number's binary type.
#[derive(Clone, Copy, PartialEq)]
pub enum Number {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    /// IEEE 754 binary16.
    F16,
    F32,
    F64,
}

impl Number {
    /// Bytes it takes.
    pub fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 | Self::F16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
        }
    }

    /// The value at the start of `b` as f64 — integers rounded to the nearest double (exact up
    /// to 2⁵³: µs stamps are), as Python's `float()` of them — or `None` if `b` is shorter.
    pub fn read(self, b: &[u8]) -> Option<f64> {
        fn take<const K: usize>(b: &[u8]) -> Option<[u8; K]> {
            b.get(..K)?.try_into().ok()
        }
        Some(match self {
            Self::I8 => f64::from(i8::from_le_bytes(take(b)?)),
            Self::U8 => f64::from(take::<1>(b)?[0]),
            Self::I16 => f64::from(i16::from_le_bytes(take(b)?)),
            Self::U16 => f64::from(u16::from_le_bytes(take(b)?)),
            Self::I32 => f64::from(i32::from_le_bytes(take(b)?)),
            Self::U32 => f64::from(u32::from_le_bytes(take(b)?)),
            #[allow(clippy::cast_precision_loss)]
            Self::I64 => i64::from_le_bytes(take(b)?) as f64,
            #[allow(clippy::cast_precision_loss)]
            Self::U64 => u64::from_le_bytes(take(b)?) as f64,
            Self::F16 => half_to_f64(u16::from_le_bytes(take(b)?)),
            Self::F32 => f64::from(f32::from_le_bytes(take(b)?)),
            Self::F64 => f64::from_le_bytes(take(b)?),
        })
    }
}

/// IEEE 754 binary16 → f64 (Python's `struct` format `e`).
fn half_to_f64(h: u16) -> f64 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = i32::from((h >> 10) & 0x1f);
    let fraction = f64::from(h & 0x3ff);
    match exponent {
        0 => sign * fraction * 2f64.powi(-24),
        31 if fraction == 0.0 => sign * f64::INFINITY,
        31 => f64::NAN,
        e => sign * (1.0 + fraction / 1024.0) * 2f64.powi(e - 15),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_decode() {
        assert_eq!(half_to_f64(0x3c00), 1.0);
        assert_eq!(half_to_f64(0xc000), -2.0);
        assert_eq!(half_to_f64(0x0001), 2f64.powi(-24));
        assert!(half_to_f64(0x7e00).is_nan());
    }

    #[test]
    fn a_short_record_is_none() {
        assert_eq!(Number::U32.read(&[1, 0, 0]), None);
        assert_eq!(Number::I16.read(&[0xfe, 0xff, 9]), Some(-2.0));
        assert_eq!(Number::U64.read(&7u64.to_le_bytes()), Some(7.0));
    }
}
