//! The one error type of the wire contract.

use core::fmt;

/// Why a message was rejected. Small and `Copy`, so the RT loop can count and record it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MessageError {
    /// The sender was built against another [`crate::LAYOUT_VERSION`].
    LayoutVersion {
        /// Version found in the header.
        found: u16,
        /// Version this build expects.
        expected: u16,
    },
    /// The header names another message kind than the type being read.
    WrongKind {
        /// Kind code found in the header.
        found: u16,
        /// Kind code of the type being read.
        expected: u16,
    },
    /// A count or a slice exceeds the fixed capacity of its array.
    TooLong {
        /// Field name.
        field: &'static str,
        /// Length given.
        len: u32,
        /// Capacity of the field.
        capacity: u32,
    },
    /// A value is NaN or infinite.
    NonFinite {
        /// Field name.
        field: &'static str,
        /// Index within the field.
        index: usize,
    },
    /// A value is finite but outside its valid range.
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Index within the field.
        index: usize,
    },
    /// An enumeration code is unknown.
    UnknownCode {
        /// Field name.
        field: &'static str,
        /// The code found.
        code: u32,
    },
    /// Two fields that must agree do not (for example joint counts of state and command).
    Inconsistent {
        /// What disagrees.
        what: &'static str,
    },
}

impl fmt::Display for MessageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::LayoutVersion { found, expected } => write!(
                f,
                "message layout version {found}, expected {expected}: peers are built from different versions of shm-types"
            ),
            Self::WrongKind { found, expected } => {
                write!(f, "message kind {found}, expected {expected}")
            }
            Self::TooLong {
                field,
                len,
                capacity,
            } => write!(
                f,
                "field `{field}` has {len} entries, capacity is {capacity}"
            ),
            Self::NonFinite { field, index } => {
                write!(f, "field `{field}[{index}]` is not finite")
            }
            Self::OutOfRange { field, index } => {
                write!(f, "field `{field}[{index}]` is out of range")
            }
            Self::UnknownCode { field, code } => {
                write!(f, "field `{field}` has unknown code {code}")
            }
            Self::Inconsistent { what } => write!(f, "inconsistent message: {what}"),
        }
    }
}

impl core::error::Error for MessageError {}
