//! What went wrong in an FBA stream (decoding) or with frames the stream cannot carry (encoding).

use std::fmt;

use crate::model::frame::FrameRate;

/// A decoding error: what was wrong and the byte offset (from the start of the stream) where the
/// decoder found it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FbaError {
    /// Byte offset of the problem, counted from the first byte fed.
    pub offset: u64,
    /// What was wrong.
    pub kind: FbaErrorKind,
}

/// The kinds of decoding errors.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FbaErrorKind {
    /// The data stopped before the syntax element `expected` was complete.
    UnexpectedEnd {
        /// The element the decoder was reading.
        expected: &'static str,
    },
    /// The stream does not begin with `fba_object_start_code` 0x000001BA.
    NotAnFbaObject {
        /// The first bytes, up to four.
        found: Vec<u8>,
    },
    /// A start code this decoder does not implement (mesh objects, other objects).
    UnsupportedStartCode {
        /// The byte after 0x000001.
        code: u8,
    },
    /// A marker bit (or the time code's marker) was 0.
    Marker {
        /// Which marker.
        what: &'static str,
    },
    /// The bit after 22 zero bits was 0: start-code emulation stuffing is broken.
    Stuffing,
    /// `fba_paramset_mask` was 0 (nothing), 2 or 3 (BAPs, not supported).
    ParamSet {
        /// The 2-bit value.
        value: u8,
    },
    /// `coding_type` 1: DCT segment mode, not supported.
    DctNotSupported,
    /// A P plane came before any I plane, so no mask or ranges are in force.
    NoIntraPlane,
    /// The first I plane has no frame rate (`is_frame_rate` 0).
    NoFrameRate,
    /// `frame_rate` and `seconds` are both 0.
    ZeroFrameRate,
    /// The frame number (previous + 1 + skip) does not fit 32 bits.
    FrameNumberOverflow,
    /// More planes than the decoder accepts.
    TooManyFrames {
        /// The limit.
        limit: u64,
    },
    /// A plane (with its start code and the coder's read-ahead) is longer than the limit.
    PlaneTooLarge {
        /// The limit in bytes.
        limit: u64,
    },
    /// An arithmetic-coded symbol lies beyond its alphabet (a split alphabet's unused tail).
    SymbolOutOfRange {
        /// The FAP (1..=68) whose symbol it was.
        fap: u8,
    },
    /// A decoded value is outside what the model allows (a selector outside 0..=14 or 0..=6, or
    /// a low-level value beyond [`MAX_FAP_VALUE`](crate::MAX_FAP_VALUE)).
    ValueOutOfRange {
        /// The FAP (1..=68).
        fap: u8,
        /// The value decoded.
        value: i64,
    },
    /// Bytes follow the end code.
    TrailingData {
        /// The first of them.
        byte: u8,
    },
    /// [`FbaDecoder::feed`](super::FbaDecoder::feed) was called after `finish`.
    FedAfterFinish,
}

impl FbaError {
    pub(crate) fn new(offset: u64, kind: FbaErrorKind) -> Self {
        FbaError { offset, kind }
    }
}

fn hex_bytes(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "end of data".into();
    }
    let mut s = String::from("0x");
    for b in bytes {
        s.push_str(&format!("{b:02X}"));
    }
    s
}

impl fmt::Display for FbaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "byte {}: ", self.offset)?;
        match &self.kind {
            FbaErrorKind::UnexpectedEnd { expected } => {
                write!(f, "expected {expected}, found end of data")
            }
            FbaErrorKind::NotAnFbaObject { found } => {
                write!(f, "expected fba_object_start_code 0x000001BA, found {}", hex_bytes(found))
            }
            FbaErrorKind::UnsupportedStartCode { code } => {
                let what = match code {
                    0xBC => "mesh object, not supported",
                    0xBD => "mesh object plane, not supported",
                    0xBA => "a second fba_object, not supported",
                    _ => "not supported",
                };
                write!(
                    f,
                    "expected fba_object_plane_start_code 0x000001BB or end code 0x000001B1, \
                     found start code 0x000001{code:02X} ({what})"
                )
            }
            FbaErrorKind::Marker { what } => write!(f, "expected {what} 1, found 0"),
            FbaErrorKind::Stuffing => {
                write!(f, "expected the stuffing bit 1 after 22 zero bits, found 0")
            }
            FbaErrorKind::ParamSet { value } => {
                let why = if *value == 0 { "no parameters" } else { "BAPs, not supported" };
                write!(f, "expected fba_paramset_mask 1 (FAPs), found {value} ({why})")
            }
            FbaErrorKind::DctNotSupported => {
                write!(f, "expected coding_type 0 (predictive), found 1 (DCT segment mode not supported)")
            }
            FbaErrorKind::NoIntraPlane => write!(f, "expected an I plane first, found a P plane"),
            FbaErrorKind::NoFrameRate => {
                write!(f, "expected is_frame_rate 1 in the first I plane, found 0")
            }
            FbaErrorKind::ZeroFrameRate => write!(f, "expected a frame rate above 0, found 0"),
            FbaErrorKind::FrameNumberOverflow => {
                write!(f, "expected a frame number up to {}, found a larger skip", u32::MAX)
            }
            FbaErrorKind::TooManyFrames { limit } => {
                write!(f, "expected at most {limit} planes, found more")
            }
            FbaErrorKind::PlaneTooLarge { limit } => {
                write!(f, "expected a plane of at most {limit} bytes, found a longer one")
            }
            FbaErrorKind::SymbolOutOfRange { fap } => {
                write!(f, "expected a FAP{fap} symbol inside its alphabet, found one beyond it")
            }
            FbaErrorKind::ValueOutOfRange { fap, value } => {
                write!(f, "expected a FAP{fap} value inside its range, found {value}")
            }
            FbaErrorKind::TrailingData { byte } => {
                write!(f, "expected end of data after the end code, found byte 0x{byte:02X}")
            }
            FbaErrorKind::FedAfterFinish => {
                write!(f, "expected no input after finish(), found more")
            }
        }
    }
}

impl std::error::Error for FbaError {}

/// Frames or options the FBA stream cannot carry. `frame` is the frame's index in the input slice.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FbaEncodeError {
    /// `fap_quant` above 31.
    FapQuant {
        /// The value given.
        fap_quant: u8,
    },
    /// `intra_interval` 0.
    IntraInterval,
    /// The rate is not `(frame_rate + seconds/16)·(1000/1001 or 1)` with an 8-bit `frame_rate`
    /// and a 4-bit `seconds`.
    FrameRate {
        /// The rate given.
        fps: FrameRate,
    },
    /// More frames than a decoder accepts.
    TooManyFrames {
        /// The limit.
        limit: u64,
    },
    /// Frame numbers must increase.
    FrameOrder {
        /// Index in the input.
        frame: usize,
        /// Its number, not above the previous one.
        number: u32,
    },
    /// A viseme or expression field is outside its range (selectors 0..=14 / 0..=6, weights 0..=63).
    HighLevel {
        /// Index in the input.
        frame: usize,
        /// 1 or 2.
        fap: u8,
    },
    /// A low-level value does not fit the FBA range even with the widest new range (31·60 units).
    ValueOutOfRange {
        /// Index in the input.
        frame: usize,
        /// The FAP (3..=68).
        fap: u8,
        /// The value.
        value: i32,
        /// The largest magnitude that fits at this `fap_quant`.
        limit: i64,
    },
    /// A plane would exceed the decoder's plane limit (a gap of tens of millions of frame numbers).
    PlaneTooLarge {
        /// Index in the input.
        frame: usize,
    },
}

impl fmt::Display for FbaEncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FbaEncodeError::FapQuant { fap_quant } => {
                write!(f, "fap_quant {fap_quant}: expected 0..=31")
            }
            FbaEncodeError::IntraInterval => write!(f, "intra_interval 0: expected at least 1"),
            FbaEncodeError::FrameRate { fps } => write!(
                f,
                "frame rate {fps}: FBA writes (n + s/16) fps with n < 256 and s < 16, optionally times 1000/1001"
            ),
            FbaEncodeError::TooManyFrames { limit } => write!(f, "more than {limit} frames"),
            FbaEncodeError::FrameOrder { frame, number } => {
                write!(f, "frame {frame}: number {number} is not above the previous frame's")
            }
            FbaEncodeError::HighLevel { frame, fap } => {
                write!(f, "frame {frame}: FAP{fap} has a field outside its coding range")
            }
            FbaEncodeError::ValueOutOfRange { frame, fap, value, limit } => {
                write!(f, "frame {frame}: FAP{fap} value {value} is outside the FBA range (±{limit} at this fap_quant)")
            }
            FbaEncodeError::PlaneTooLarge { frame } => {
                write!(f, "frame {frame}: the plane would exceed the 1 MiB plane limit (frame-number gap too large)")
            }
        }
    }
}

impl std::error::Error for FbaEncodeError {}
