//! Well-formedness of the FRI fields the bridge does not use. They are not decoded into values,
//! but their wire types, UTF-8 names, packed arrays and nested messages are checked against the
//! schema, so that a datagram is either accepted whole or rejected, as a full protobuf decoder
//! (prost, in the tests) would.

use crate::wire::{DecodeError, Reader, WireType, expect_wire};

/// How a field is encoded.
#[derive(Clone, Copy)]
pub enum Kind {
    /// A varint (integers, enums).
    Varint,
    /// A double.
    Fixed64,
    /// Doubles, packed or one per key.
    Doubles,
    /// A UTF-8 string.
    Text,
    /// A nested message of these fields.
    Message(&'static [(u32, Kind)]),
}

/// `TimeStamp`.
pub const TIMESTAMP: &[(u32, Kind)] = &[(1, Kind::Varint), (2, Kind::Varint)];
/// `CartesianVector`.
pub const CARTESIAN_VECTOR: &[(u32, Kind)] = &[(1, Kind::Doubles)];
/// `QuaternionTransformation` (and 1.x's `Transformation`, same numbers).
pub const TRANSFORMATION: &[(u32, Kind)] = &[
    (1, Kind::Text),
    (2, Kind::Doubles),
    (3, Kind::Message(TIMESTAMP)),
];
/// `FriIOValue`.
pub const IO_VALUE: &[(u32, Kind)] = &[
    (1, Kind::Text),
    (2, Kind::Varint),
    (3, Kind::Varint),
    (4, Kind::Varint),
    (5, Kind::Fixed64),
];
/// `RedundancyInformation`.
pub const REDUNDANCY: &[(u32, Kind)] = &[(1, Kind::Varint), (2, Kind::Fixed64)];
/// `MessageEndOf`.
pub const END_OF: &[(u32, Kind)] = &[];

/// Checks one field's value of `kind` (the key has been read; `at` is its offset).
pub fn check(
    reader: &mut Reader<'_>,
    wire: WireType,
    kind: Kind,
    at: usize,
) -> Result<(), DecodeError> {
    match kind {
        Kind::Varint => {
            expect_wire(wire, WireType::Varint, at)?;
            reader.varint().map(drop)
        }
        Kind::Fixed64 => {
            expect_wire(wire, WireType::Fixed64, at)?;
            reader.fixed64_f64().map(drop)
        }
        Kind::Doubles => match wire {
            WireType::Fixed64 => reader.fixed64_f64().map(drop),
            WireType::Len => {
                let mut packed = reader.nested()?;
                while !packed.is_empty() {
                    packed.fixed64_f64()?;
                }
                Ok(())
            }
            other => Err(DecodeError::BadWireType {
                offset: at,
                wire_type: other as u8,
            }),
        },
        Kind::Text => {
            expect_wire(wire, WireType::Len, at)?;
            let text = reader.nested()?;
            let start = text.offset();
            std::str::from_utf8(text.rest())
                .map(drop)
                .map_err(|_| DecodeError::BadText { offset: start })
        }
        Kind::Message(fields) => {
            expect_wire(wire, WireType::Len, at)?;
            message(&mut reader.nested()?, fields)
        }
    }
}

/// Checks every field of a nested message; unknown fields are skipped.
pub fn message(reader: &mut Reader<'_>, fields: &[(u32, Kind)]) -> Result<(), DecodeError> {
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        match fields.iter().find(|(number, _)| *number == field) {
            Some(&(_, kind)) => check(reader, wire, kind, at)?,
            None => reader.skip(wire)?,
        }
    }
    Ok(())
}
