//! The MPEG-4 FBA (face and body animation) bitstream, FAP part: ISO/IEC 14496-2's face object
//! with predictive coding and the adaptive arithmetic coder. `docs/formats.md §2` is the exact
//! specification of what this module reads and writes.
//!
//! - [`encode`] turns frames into one FBA object (`0x000001BA`, planes, end code `0x000001B1`).
//!   `fap_quant` 0 is lossless; above 0 each low-level FAP is quantised with `QP·fap_quant`, and the
//!   closed-loop prediction keeps every reconstructed value within `QP·fap_quant/2` of the input.
//! - [`FbaDecoder`] is a push decoder: feed it chunks of any size and take frames out; [`decode`]
//!   is the decoder fed a whole buffer.
//!
//! Not supported (the decoder reports them): BAPs (`fba_paramset_mask` 2 or 3), DCT segment mode
//! (`coding_type` 1), mesh objects and other start codes. Time codes are parsed and ignored: frame
//! times follow the frame numbers and the frame rate.
//!
//! Limits on untrusted input: at most 10 million planes, at most 1 MiB per plane (start code and
//! the coder's read-ahead included), frame numbers that fit `u32`, decoded low-level values within
//! ±[`MAX_FAP_VALUE`](crate::MAX_FAP_VALUE).
//!
//! ```
//! use fap_codec::fba::{self, FbaOptions};
//! use fap_codec::FapFrame;
//!
//! let mut frame = FapFrame::default();
//! frame.set(3, 120); // open_jaw
//! let bytes = fba::encode(&[frame], &FbaOptions::default()).unwrap();
//! let stream = fba::decode(&bytes).unwrap();
//! assert_eq!(stream.frames[0].get(3), Some(120));
//! ```

mod arith;
mod bits;
mod decoder;
mod encoder;
mod error;
mod syntax;

pub use decoder::FbaDecoder;
pub use encoder::encode;
pub use error::{FbaEncodeError, FbaError, FbaErrorKind};

use crate::model::frame::{FapFrame, FrameRate};

/// How to encode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FbaOptions {
    /// 0..=31; 0 is lossless, above 0 low-level FAPs are quantised with `QP·fap_quant` and the
    /// viseme blend and expression intensities with `fap_quant`.
    pub fap_quant: u8,
    /// The frame rate written into every I plane: `(n + s/16)` fps with `n` < 256 and `s` < 16,
    /// optionally times 1000/1001.
    pub fps: FrameRate,
    /// An I plane at least every this many frames (≥ 1).
    pub intra_interval: u32,
}

impl Default for FbaOptions {
    fn default() -> Self {
        FbaOptions { fap_quant: 0, fps: FrameRate::per_second(25), intra_interval: 250 }
    }
}

/// A decoded stream.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FbaStream {
    /// The frame rate of the last I plane (25 when the stream has no plane).
    pub fps: FrameRate,
    /// The `fap_quant` of the last I plane (0 when the stream has no plane).
    pub fap_quant: u8,
    /// The frames, with `time_us` from their number and the frame rate in force.
    pub frames: Vec<FapFrame>,
}

/// Decodes a whole stream: [`FbaDecoder`] fed `bytes`, then finished.
pub fn decode(bytes: &[u8]) -> Result<FbaStream, FbaError> {
    let mut d = FbaDecoder::new();
    d.feed(bytes)?;
    d.finish()?;
    let mut frames = Vec::new();
    while let Some(f) = d.next_frame() {
        frames.push(f);
    }
    Ok(FbaStream { fps: d.fps().unwrap_or(FrameRate::per_second(25)), fap_quant: d.fap_quant().unwrap_or(0), frames })
}

#[cfg(test)]
mod tests;
