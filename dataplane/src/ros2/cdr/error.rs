//! What can go wrong encoding or decoding CDR: [`CdrError`] and the faults of one field.

/// Why a CDR message could not be decoded (or a value could not be encoded).
///
/// Message-level faults (truncation, encapsulation, trailing bytes) carry byte counts;
/// a fault of one field's value carries the field's path from the message root, such as
/// `header.frame_id` or `points[2].x`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The message ends before a field does. `needed` and `len` count whole-message bytes,
    /// encapsulation header included.
    #[error("CDR message truncated: a field needs {needed} bytes, the message has {len}")]
    Truncated {
        /// Bytes the next field needs the message to have.
        needed: usize,
        /// Bytes the message has.
        len: usize,
    },
    /// The encapsulation header is not XCDR1 (`00 01` little-endian or `00 00` big-endian).
    #[error("unsupported CDR encapsulation {id:02x?} (expected 00 01 or 00 00)")]
    BadEncapsulation {
        /// The representation id found (the first two bytes).
        id: [u8; 2],
    },
    /// More bytes follow the last field than padding explains.
    #[error("{count} unexpected bytes after the last field")]
    TrailingBytes {
        /// How many bytes follow the last field.
        count: usize,
    },
    /// One field's value is refused, by the encoder and the decoder alike.
    #[error("field {field}: {fault}")]
    BadField {
        /// The field's path from the message root, e.g. `pose.position.x`, `data[3]`.
        field: String,
        /// What is wrong with it.
        fault: FieldFault,
    },
}

impl CdrError {
    /// A fault of the value being written or read; the enclosing fields add their names
    /// through [`in_field`](Self::in_field) as the error travels out.
    pub fn field_fault(fault: FieldFault) -> CdrError {
        CdrError::BadField {
            field: String::new(),
            fault,
        }
    }

    /// Prefixes a field fault's path with `name`, the field of the enclosing struct that
    /// held the faulty value (`x` becomes `position.x`). Other errors pass unchanged.
    /// Called by the code [`ros_message!`](crate::ros_message) generates.
    #[must_use]
    pub fn in_field(self, name: &str) -> CdrError {
        self.map_path(|path| match path.chars().next() {
            None => name.to_owned(),
            Some('[') => format!("{name}{path}"),
            Some(_) => format!("{name}.{path}"),
        })
    }

    /// Prefixes a field fault's path with the element index `[index]` of a sequence or
    /// array.
    #[must_use]
    pub fn at_index(self, index: usize) -> CdrError {
        self.map_path(|path| match path.chars().next() {
            None | Some('[') => format!("[{index}]{path}"),
            Some(_) => format!("[{index}].{path}"),
        })
    }

    fn map_path(self, prefix: impl FnOnce(&str) -> String) -> CdrError {
        match self {
            CdrError::BadField { field, fault } => CdrError::BadField {
                field: prefix(&field),
                fault,
            },
            other => other,
        }
    }
}

/// What is wrong with one field's value (see [`CdrError::BadField`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FieldFault {
    /// A `float32` or `float64` is NaN or infinite.
    #[error("not finite")]
    NonFinite,
    /// A `builtin_interfaces/msg/Time` has `nanosec` of 1e9 or more (a normalised ROS time
    /// has it below 1e9).
    #[error("nanosec {nanosec} is not below 1e9")]
    BadNanosec {
        /// The value found.
        nanosec: u32,
    },
    /// A `string` is malformed or too long.
    #[error("bad string: {0}")]
    BadString(StringFault),
    /// A sequence has more elements than the message's limits allow.
    #[error("sequence of {len} elements, more than {max}")]
    SequenceTooLong {
        /// Elements in the sequence (the count field, when decoding).
        len: usize,
        /// The limit ([`CdrLimits::max_sequence_len`](super::CdrLimits::max_sequence_len)).
        max: usize,
    },
    /// A `bool` byte is neither 0 nor 1.
    #[error("bool byte {value} is neither 0 nor 1")]
    BadBool {
        /// The byte found.
        value: u8,
    },
}

/// What is wrong with a CDR string (see [`FieldFault::BadString`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StringFault {
    /// The length field is 0, which leaves no room for the NUL terminator.
    #[error("length 0 (the length counts the NUL terminator)")]
    ZeroLength,
    /// The string is longer than the message's limit
    /// ([`CdrLimits::max_string_len`](super::CdrLimits::max_string_len)).
    #[error("{len} bytes, more than {max}")]
    TooLong {
        /// Length in bytes, NUL terminator not counted.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// The last byte counted by the length is not NUL.
    #[error("missing NUL terminator")]
    NotTerminated,
    /// A NUL appears before the terminator.
    #[error("NUL inside the string")]
    InteriorNul,
    /// The bytes are not UTF-8.
    #[error("not UTF-8")]
    NotUtf8,
}

impl From<StringFault> for FieldFault {
    fn from(fault: StringFault) -> Self {
        FieldFault::BadString(fault)
    }
}
