//! Errors of the stream format.

use std::fmt;

/// Why a packet or stream file did not decode.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WireErrorKind {
    /// A delta packet arrived before any key packet: a late joiner waits for the next key.
    NoKeyFrame,
    /// The packet is longer than the limit.
    PacketTooLarge {
        /// Its length in bytes.
        len: usize,
        /// The limit.
        limit: usize,
    },
    /// A field holds a value the syntax does not allow.
    Invalid {
        /// Which field, and what it must be.
        expected: &'static str,
        /// What was found.
        found: String,
    },
    /// A stream file does not start with the `FCS1` magic.
    BadMagic,
    /// A stream file ended inside a length prefix or a packet.
    UnexpectedEnd,
}

/// A decoding error, with the packet index and the byte offset (in the stream file, or in the packet).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WireError {
    /// 0-based index of the packet.
    pub packet: u64,
    /// Byte offset where the problem is (of the packet start for errors found inside the range-coded body).
    pub offset: u64,
    /// What is wrong.
    pub kind: WireErrorKind,
}

impl WireError {
    pub(crate) fn invalid(expected: &'static str, found: impl fmt::Display) -> WireErrorKind {
        WireErrorKind::Invalid { expected, found: found.to_string() }
    }
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "byte {} (packet {}): ", self.offset, self.packet)?;
        match &self.kind {
            WireErrorKind::NoKeyFrame => write!(f, "expected a key packet first, found a delta packet"),
            WireErrorKind::PacketTooLarge { len, limit } => {
                write!(f, "expected a packet of at most {limit} bytes, found {len}")
            }
            WireErrorKind::Invalid { expected, found } => write!(f, "expected {expected}, found {found}"),
            WireErrorKind::BadMagic => write!(f, "expected the stream-file magic 'FCS1', found something else"),
            WireErrorKind::UnexpectedEnd => write!(f, "expected the rest of a packet, found end of file"),
        }
    }
}

impl std::error::Error for WireError {}

/// Frames the encoder cannot put into the stream.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WireEncodeError {
    /// Sequence numbers must increase.
    SequenceOrder {
        /// The previous number.
        previous: u32,
        /// The offending one.
        number: u32,
    },
    /// A value beyond ±[`MAX_FAP_VALUE`](crate::MAX_FAP_VALUE).
    ValueOutOfRange {
        /// The frame number.
        frame: u32,
        /// The FAP.
        fap: u8,
        /// The value.
        value: i32,
    },
    /// A viseme or expression field out of its range.
    HighLevelOutOfRange {
        /// The frame number.
        frame: u32,
        /// 1 or 2.
        fap: u8,
    },
    /// Times must stay below 2^62 µs.
    TimeOutOfRange {
        /// The frame number.
        frame: u32,
    },
    /// The stream syntax could not carry a frame that passed the checks (not expected: such a
    /// frame goes in a key packet); no packet was made, and the next one is a key packet.
    Unencodable {
        /// The frame number.
        frame: u32,
    },
    /// The quantiser factor must be 0..=31.
    BadQuant(u8),
    /// Frame rates need a numerator above 0 and a denominator above 0.
    BadFrameRate,
}

impl fmt::Display for WireEncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WireEncodeError::SequenceOrder { previous, number } => {
                write!(f, "frame {number} follows frame {previous}: sequence numbers must increase")
            }
            WireEncodeError::ValueOutOfRange { frame, fap, value } => {
                write!(f, "frame {frame}: FAP{fap} = {value} is beyond ±{}", crate::MAX_FAP_VALUE)
            }
            WireEncodeError::HighLevelOutOfRange { frame, fap } => {
                write!(f, "frame {frame}: a field of FAP{fap} is out of its range")
            }
            WireEncodeError::TimeOutOfRange { frame } => write!(f, "frame {frame}: its time is beyond 2^62 µs"),
            WireEncodeError::Unencodable { frame } => write!(f, "frame {frame}: the stream syntax cannot carry it"),
            WireEncodeError::BadQuant(q) => write!(f, "quantiser {q} is out of 0..=31"),
            WireEncodeError::BadFrameRate => write!(f, "the frame rate must be above 0"),
        }
    }
}

impl std::error::Error for WireEncodeError {}
