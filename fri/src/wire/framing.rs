//! Datagram framing: FRI ≤ 2.5 sends the bare protobuf; FRI 2.7 sends
//! `u32 LE length | protobuf | u32 LE CRC-32 of the protobuf` (reflected CRC-32, as zlib).

use super::Overflow;

/// How payloads travel in datagrams.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Framing {
    /// FRI 1.x to 2.5: the datagram is the protobuf.
    Bare,
    /// FRI 2.7: length, protobuf, CRC-32.
    LengthCrc,
}

/// Bytes of the 2.7 frame around the payload.
pub const FRAME_OVERHEAD_BYTES: usize = 8;

/// Why a 2.7 frame was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FramingError {
    /// Fewer than the 8 bytes of length and CRC.
    #[error("datagram of {len} bytes is shorter than the FRI 2.7 frame")]
    TooShort {
        /// Datagram length.
        len: usize,
    },
    /// The length field disagrees with the datagram.
    #[error("frame says {declared} payload bytes, the datagram holds {available}")]
    LengthMismatch {
        /// Length field.
        declared: u32,
        /// Payload bytes in the datagram.
        available: usize,
    },
    /// The CRC-32 does not match the payload.
    #[error("CRC-32 {found:#010x}, payload gives {computed:#010x}")]
    BadCrc {
        /// CRC in the frame.
        found: u32,
        /// CRC of the payload.
        computed: u32,
    },
}

impl Framing {
    /// Where the payload starts in an encoded datagram.
    pub const fn payload_offset(self) -> usize {
        match self {
            Self::Bare => 0,
            Self::LengthCrc => 4,
        }
    }

    /// Detects the framing of a first datagram. A frame whose length and CRC both match cannot be
    /// a bare FRI message (its first byte would be field 11 with a group wire type), so a
    /// datagram that is a valid 2.7 frame is one.
    pub fn detect(datagram: &[u8]) -> Self {
        if Self::LengthCrc.unframe(datagram).is_ok() {
            Self::LengthCrc
        } else {
            Self::Bare
        }
    }

    /// The payload of a received datagram.
    pub fn unframe(self, datagram: &[u8]) -> Result<&[u8], FramingError> {
        match self {
            Self::Bare => Ok(datagram),
            Self::LengthCrc => unframe_crc(datagram),
        }
    }

    /// Completes a datagram whose payload of `payload_len` bytes was written at
    /// [`Self::payload_offset`] in `buf`; returns the datagram length.
    pub fn finish(self, buf: &mut [u8], payload_len: usize) -> Result<usize, Overflow> {
        match self {
            Self::Bare => Ok(payload_len),
            Self::LengthCrc => finish_crc(buf, payload_len),
        }
    }
}

fn unframe_crc(datagram: &[u8]) -> Result<&[u8], FramingError> {
    let len = datagram.len();
    if len < FRAME_OVERHEAD_BYTES {
        return Err(FramingError::TooShort { len });
    }
    let declared = u32::from_le_bytes([datagram[0], datagram[1], datagram[2], datagram[3]]);
    let available = len - FRAME_OVERHEAD_BYTES;
    if declared as usize != available {
        return Err(FramingError::LengthMismatch {
            declared,
            available,
        });
    }
    let payload = &datagram[4..4 + available];
    let tail = &datagram[4 + available..];
    let found = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
    let computed = crc32fast::hash(payload);
    if found != computed {
        return Err(FramingError::BadCrc { found, computed });
    }
    Ok(payload)
}

fn finish_crc(buf: &mut [u8], payload_len: usize) -> Result<usize, Overflow> {
    let total = payload_len + FRAME_OVERHEAD_BYTES;
    if total > buf.len() {
        return Err(Overflow {
            capacity: buf.len(),
        });
    }
    let crc = crc32fast::hash(&buf[4..4 + payload_len]);
    buf[..4].copy_from_slice(&(payload_len as u32).to_le_bytes());
    buf[4 + payload_len..total].copy_from_slice(&crc.to_le_bytes());
    Ok(total)
}
