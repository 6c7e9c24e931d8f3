//! Protocol-buffer wire primitives over borrowed buffers: no allocation, no panics on any input.
//!
//! Only what FRI uses: varints (wire type 0), 64-bit fixed (1), length-delimited (2) and 32-bit
//! fixed (5, skipped). Groups (3, 4) are rejected.

pub mod framing;

/// Why a datagram was rejected. Small and `Copy`, so the cycle can count and keep it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The data ends inside a field.
    #[error("truncated at byte {offset}")]
    Truncated {
        /// Byte offset in the payload.
        offset: usize,
    },
    /// A varint longer than 10 bytes, or one that does not fit its field.
    #[error("malformed varint at byte {offset}")]
    BadVarint {
        /// Byte offset in the payload.
        offset: usize,
    },
    /// A wire type FRI never uses (groups or undefined), or the wrong one for a known field.
    #[error("wire type {wire_type} not allowed at byte {offset}")]
    BadWireType {
        /// Byte offset of the tag.
        offset: usize,
        /// The wire type found.
        wire_type: u8,
    },
    /// Field number 0 or above 2^29 − 1, which protobuf forbids.
    #[error("invalid field number at byte {offset}")]
    BadFieldNumber {
        /// Byte offset of the tag.
        offset: usize,
    },
    /// A string field that is not UTF-8.
    #[error("a string field at byte {offset} is not UTF-8")]
    BadText {
        /// Byte offset of the string.
        offset: usize,
    },
    /// `messageIdentifier` is not the one this direction expects.
    #[error("message identifier {found:#x}, expected {expected:#x}")]
    WrongIdentifier {
        /// Found identifier.
        found: u32,
        /// Expected identifier.
        expected: u32,
    },
    /// A field the schema or the bridge requires is absent.
    #[error("required field `{field}` missing")]
    MissingField {
        /// Dotted field path.
        field: &'static str,
    },
    /// More values than the field allows.
    #[error("`{field}` has more than {max} values")]
    TooMany {
        /// Dotted field path.
        field: &'static str,
        /// Capacity.
        max: usize,
    },
    /// An enum code outside its definition.
    #[error("`{field}` has undefined value {value}")]
    BadEnum {
        /// Dotted field path.
        field: &'static str,
        /// The value.
        value: u64,
    },
    /// The FRI 2.7 frame around the payload is wrong.
    #[error(transparent)]
    Framing(#[from] framing::FramingError),
}

/// The largest field number protobuf allows.
pub const MAX_FIELD_NUMBER: u32 = (1 << 29) - 1;

/// Protobuf wire types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireType {
    /// Varint.
    Varint,
    /// Little-endian 64-bit.
    Fixed64,
    /// Length-prefixed bytes: strings, nested messages, packed arrays.
    Len,
    /// Little-endian 32-bit.
    Fixed32,
}

/// A reading position in a payload. `base` is the offset of `buf` in the whole payload, so that
/// errors name absolute byte offsets.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    base: usize,
}

impl<'a> Reader<'a> {
    /// Reads `buf` from its start.
    pub fn new(buf: &'a [u8]) -> Self {
        Self {
            buf,
            pos: 0,
            base: 0,
        }
    }

    /// Absolute offset of the next byte.
    pub fn offset(&self) -> usize {
        self.base + self.pos
    }

    /// Whether everything has been read.
    pub fn is_empty(&self) -> bool {
        self.pos >= self.buf.len()
    }

    /// Reads a varint of at most 10 bytes.
    pub fn varint(&mut self) -> Result<u64, DecodeError> {
        let start = self.offset();
        let mut value = 0u64;
        for i in 0..10 {
            let byte = *self
                .buf
                .get(self.pos)
                .ok_or(DecodeError::Truncated { offset: start })?;
            self.pos += 1;
            if i == 9 && byte > 1 {
                return Err(DecodeError::BadVarint { offset: start });
            }
            value |= u64::from(byte & 0x7f) << (7 * i);
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(DecodeError::BadVarint { offset: start })
    }

    /// Reads a varint that must fit 32 bits (protobuf `uint32`).
    pub fn varint_u32(&mut self) -> Result<u32, DecodeError> {
        let start = self.offset();
        u32::try_from(self.varint()?).map_err(|_| DecodeError::BadVarint { offset: start })
    }

    /// Reads a protobuf `int32` (negative values travel sign-extended to 64 bits).
    pub fn varint_i32(&mut self) -> Result<i32, DecodeError> {
        let start = self.offset();
        let raw = self.varint()? as i64;
        i32::try_from(raw).map_err(|_| DecodeError::BadVarint { offset: start })
    }

    /// Reads the next tag, or `None` at the end.
    pub fn tag(&mut self) -> Result<Option<(u32, WireType)>, DecodeError> {
        if self.is_empty() {
            return Ok(None);
        }
        let offset = self.offset();
        let key = self.varint()?;
        let wire_type = match key & 7 {
            0 => WireType::Varint,
            1 => WireType::Fixed64,
            2 => WireType::Len,
            5 => WireType::Fixed32,
            other => {
                return Err(DecodeError::BadWireType {
                    offset,
                    wire_type: other as u8,
                });
            }
        };
        // A key is a u32 and field numbers run from 1 to 2^29 − 1.
        let field = u32::try_from(key)
            .map(|key| key >> 3)
            .map_err(|_| DecodeError::BadFieldNumber { offset })?;
        if field == 0 || field > MAX_FIELD_NUMBER {
            return Err(DecodeError::BadFieldNumber { offset });
        }
        Ok(Some((field, wire_type)))
    }

    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        &self.buf[self.pos.min(self.buf.len())..]
    }

    /// Reads a little-endian double.
    pub fn fixed64_f64(&mut self) -> Result<f64, DecodeError> {
        let bytes = self.take(8)?;
        let mut raw = [0u8; 8];
        raw.copy_from_slice(bytes);
        Ok(f64::from_le_bytes(raw))
    }

    /// Reads a length prefix and returns a reader over that many bytes.
    pub fn nested(&mut self) -> Result<Reader<'a>, DecodeError> {
        let start = self.offset();
        let len = self.varint()?;
        let len = usize::try_from(len).map_err(|_| DecodeError::Truncated { offset: start })?;
        let base = self.offset();
        let buf = self.take(len)?;
        Ok(Reader { buf, pos: 0, base })
    }

    /// Skips the value of a field of `wire_type`.
    pub fn skip(&mut self, wire_type: WireType) -> Result<(), DecodeError> {
        match wire_type {
            WireType::Varint => self.varint().map(drop),
            WireType::Fixed64 => self.take(8).map(drop),
            WireType::Len => self.nested().map(drop),
            WireType::Fixed32 => self.take(4).map(drop),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let offset = self.offset();
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.buf.len())
            .ok_or(DecodeError::Truncated { offset })?;
        let bytes = &self.buf[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }
}

/// Checks that a known field came with the wire type the schema gives it.
pub fn expect_wire(found: WireType, expected: WireType, offset: usize) -> Result<(), DecodeError> {
    if found == expected {
        Ok(())
    } else {
        Err(DecodeError::BadWireType {
            offset,
            wire_type: found as u8,
        })
    }
}

/// The output buffer is too small for the message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the message needs more than the {capacity} bytes of the output buffer")]
pub struct Overflow {
    /// Bytes available.
    pub capacity: usize,
}

/// Writes protobuf fields into a borrowed buffer.
pub struct Writer<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl<'a> Writer<'a> {
    /// Writes from the start of `buf`.
    pub fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, len: 0 }
    }

    /// Bytes written.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing has been written.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Writes a varint.
    pub fn varint(&mut self, mut value: u64) -> Result<(), Overflow> {
        loop {
            let byte = (value & 0x7f) as u8;
            value >>= 7;
            if value == 0 {
                return self.byte(byte);
            }
            self.byte(byte | 0x80)?;
        }
    }

    /// Writes a field key.
    pub fn tag(&mut self, field: u32, wire_type: WireType) -> Result<(), Overflow> {
        let code = match wire_type {
            WireType::Varint => 0,
            WireType::Fixed64 => 1,
            WireType::Len => 2,
            WireType::Fixed32 => 5,
        };
        self.varint(u64::from(field) << 3 | code)
    }

    /// Writes a varint field.
    pub fn uint_field(&mut self, field: u32, value: u64) -> Result<(), Overflow> {
        self.tag(field, WireType::Varint)?;
        self.varint(value)
    }

    /// Writes a little-endian double without a key.
    pub fn f64_raw(&mut self, value: f64) -> Result<(), Overflow> {
        for byte in value.to_le_bytes() {
            self.byte(byte)?;
        }
        Ok(())
    }

    /// Writes the key and length prefix of a nested message of `len` bytes.
    pub fn nested_header(&mut self, field: u32, len: usize) -> Result<(), Overflow> {
        self.tag(field, WireType::Len)?;
        self.varint(len as u64)
    }

    fn byte(&mut self, byte: u8) -> Result<(), Overflow> {
        let capacity = self.buf.len();
        let slot = self.buf.get_mut(self.len).ok_or(Overflow { capacity })?;
        *slot = byte;
        self.len += 1;
        Ok(())
    }
}

/// Bytes of a varint.
pub const fn varint_len(value: u64) -> usize {
    let bits = 64 - (value | 1).leading_zeros() as usize;
    bits.div_ceil(7)
}

/// Bytes of a field key.
pub const fn tag_len(field: u32) -> usize {
    varint_len((field as u64) << 3)
}

/// Bytes of a length-delimited field with `len` bytes of content, key included.
pub const fn len_field_len(field: u32, len: usize) -> usize {
    tag_len(field) + varint_len(len as u64) + len
}
