//! [`CdrType`] for the field types ROS 2 messages are built of: the primitives, strings,
//! sequences (`Vec<T>`) and fixed-size arrays (`[T; N]`). The wire form of each is in the
//! table of the [`cdr`](super) module docs.

use std::borrow::Cow;

use super::{CdrError, CdrReader, CdrType, CdrWriter, FieldFault};

/// Integers: `N` bytes aligned to `N`, any value.
macro_rules! integer {
    ($($t:ty),* $(,)?) => {$(
        impl CdrType for $t {
            const MIN_WIRE_LEN: usize = size_of::<$t>();

            fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
                w.primitive(self.to_le_bytes());
                Ok(())
            }

            fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
                r.primitive().map(<$t>::from_le_bytes)
            }
        }
    )*};
}

integer!(i8, i16, u16, i32, u32, i64, u64);

/// `uint8`, `byte`, `char`: one byte; sequences and arrays of them are copied as a block.
impl CdrType for u8 {
    const MIN_WIRE_LEN: usize = 1;

    fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        w.raw(&[*self]);
        Ok(())
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        r.primitive().map(u8::from_le_bytes)
    }

    fn write_all(items: &[Self], w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        w.raw(items);
        Ok(())
    }

    fn read_vec(count: usize, r: &mut CdrReader<'_>) -> Result<Vec<Self>, CdrError> {
        r.raw(count).map(<[u8]>::to_vec)
    }

    fn read_all(slots: &mut [Self], r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        slots.copy_from_slice(r.raw(slots.len())?);
        Ok(())
    }
}

/// Floats: `N` bytes aligned to `N`; NaN and infinities are refused both ways.
macro_rules! float {
    ($($t:ty),* $(,)?) => {$(
        impl CdrType for $t {
            const MIN_WIRE_LEN: usize = size_of::<$t>();

            fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
                finite(*self)?;
                w.primitive(self.to_le_bytes());
                Ok(())
            }

            fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
                r.primitive().map(<$t>::from_le_bytes).and_then(finite)
            }
        }
    )*};
}

float!(f32, f64);

fn finite<F: Into<f64> + Copy>(value: F) -> Result<F, CdrError> {
    if value.into().is_finite() {
        Ok(value)
    } else {
        Err(CdrError::field_fault(FieldFault::NonFinite))
    }
}

/// `bool`: one byte, 0 or 1; any other byte is refused.
impl CdrType for bool {
    const MIN_WIRE_LEN: usize = 1;

    fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        w.raw(&[u8::from(*self)]);
        Ok(())
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        match r.primitive::<1>()? {
            [0] => Ok(false),
            [1] => Ok(true),
            [value] => Err(CdrError::field_fault(FieldFault::BadBool { value })),
        }
    }
}

/// `string` (see [`CdrWriter::string`] and [`CdrReader::string`] for what is refused).
impl CdrType for String {
    /// Length and NUL.
    const MIN_WIRE_LEN: usize = 5;

    fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        w.string(self)
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        r.string()
    }
}

/// `string`, borrowed when encoding (a real-time loop can publish a `&'static str`
/// without allocating); decoding yields `Cow::Owned`.
impl CdrType for Cow<'static, str> {
    /// Length and NUL.
    const MIN_WIRE_LEN: usize = 5;

    fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        w.string(self)
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        r.string().map(Cow::Owned)
    }
}

/// `T[]` (unbounded sequence): `uint32` count within
/// [`CdrLimits::max_sequence_len`](super::CdrLimits::max_sequence_len), then the elements.
impl<T: CdrType> CdrType for Vec<T> {
    /// The count.
    const MIN_WIRE_LEN: usize = 4;

    fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        w.sequence_len(self.len())?;
        T::write_all(self, w)
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let count = r.sequence_len(T::MIN_WIRE_LEN)?;
        T::read_vec(count, r)
    }
}

/// `T[N]` (fixed-size array): the `N` elements, no count.
impl<T: CdrType + Default, const N: usize> CdrType for [T; N] {
    const MIN_WIRE_LEN: usize = N * T::MIN_WIRE_LEN;

    fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        T::write_all(self, w)
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let mut items: [T; N] = std::array::from_fn(|_| T::default());
        T::read_all(&mut items, r)?;
        Ok(items)
    }
}
