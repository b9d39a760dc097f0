//! The stream encoder: frames in, packets out.

use super::error::WireEncodeError;
use super::range_coder::RangeEncoder;
use super::syntax::{KeyParams, MAX_TIME_US, StreamState, code_packet, delta_carries};
use crate::model::frame::{FapFrame, FrameRate, MAX_FAP_VALUE};

/// Choices for the encoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WireOptions {
    /// 0 for lossless; 1..=31 quantises FAP n with step `QP(n) × quant` (the FBA table's steps).
    pub quant: u8,
    /// A key packet at least every this many frames (0: only the first, and on request).
    pub key_interval: u32,
}

impl Default for WireOptions {
    /// Lossless, a key packet every 250 frames (10 s at 25 fps).
    fn default() -> Self {
        WireOptions { quant: 0, key_interval: 250 }
    }
}

/// Encodes a stream of frames, one packet each.
#[derive(Debug)]
pub struct WireEncoder {
    options: WireOptions,
    fps: FrameRate,
    state: StreamState,
    since_key: u32,
    key_requested: bool,
    last_number: Option<u32>,
}

impl WireEncoder {
    /// An encoder for frames at `fps` (used to predict timestamps).
    pub fn new(fps: FrameRate, options: WireOptions) -> Result<Self, WireEncodeError> {
        if options.quant > 31 {
            return Err(WireEncodeError::BadQuant(options.quant));
        }
        if fps.numerator == 0 || fps.denominator == 0 {
            return Err(WireEncodeError::BadFrameRate);
        }
        Ok(WireEncoder {
            options,
            fps,
            state: StreamState::default(),
            since_key: 0,
            key_requested: true,
            last_number: None,
        })
    }

    /// Makes the next packet a key packet (for a viewer that joined late or lost packets).
    pub fn request_key(&mut self) {
        self.key_requested = true;
    }

    /// Encodes one frame; `frame.number` is the sequence number and must increase.
    pub fn encode(&mut self, frame: &FapFrame) -> Result<Vec<u8>, WireEncodeError> {
        let mut packet = Vec::with_capacity(48);
        self.encode_into(frame, &mut packet)?;
        Ok(packet)
    }

    /// Like [`encode`](Self::encode), but writes the packet into `packet` (replacing what it held),
    /// so that a sender can reuse one buffer for every frame. On error `packet` is left empty.
    pub fn encode_into(&mut self, frame: &FapFrame, packet: &mut Vec<u8>) -> Result<(), WireEncodeError> {
        packet.clear();
        self.check(frame)?;
        // A frame a delta packet cannot carry exactly (a time beyond the time residual's reach of
        // the predicted one, or a number whose predicted time is past the syntax's range) goes
        // in a key packet, which carries any number and any time below 2^62 µs.
        let key = self.key_requested
            || (self.options.key_interval > 0 && self.since_key >= self.options.key_interval)
            || !delta_carries(&self.state.header, frame);
        let params = key.then_some(KeyParams { quant: self.options.quant, fps: self.fps });
        let mut enc = RangeEncoder::with_buffer(std::mem::take(packet));
        if code_packet(&mut enc, &mut self.state, frame, params).is_err() {
            // Not expected for a checked frame; never hand out the partial packet, and start
            // again at a key packet (the state now needs one).
            self.key_requested = true;
            return Err(WireEncodeError::Unencodable { frame: frame.number });
        }
        self.since_key = if key { 1 } else { self.since_key + 1 };
        self.key_requested = false;
        self.last_number = Some(frame.number);
        *packet = enc.finish();
        Ok(())
    }

    fn check(&self, frame: &FapFrame) -> Result<(), WireEncodeError> {
        if let Some(previous) = self.last_number
            && frame.number <= previous
        {
            return Err(WireEncodeError::SequenceOrder { previous, number: frame.number });
        }
        if frame.time_us >= MAX_TIME_US {
            return Err(WireEncodeError::TimeOutOfRange { frame: frame.number });
        }
        // One pass over all values first (cheap, and true for every real frame); the mask only
        // matters when some value is out of range.
        let largest = frame.values.iter().map(|v| v.unsigned_abs()).max().unwrap_or(0);
        if largest > MAX_FAP_VALUE as u32 {
            for n in frame.mask.iter().filter(|&n| n >= 3) {
                let value = frame.values[usize::from(n) - 1];
                if value.unsigned_abs() > MAX_FAP_VALUE as u32 {
                    return Err(WireEncodeError::ValueOutOfRange { frame: frame.number, fap: n, value });
                }
            }
        }
        if frame.mask.contains(1) && !frame.viseme.is_valid() {
            return Err(WireEncodeError::HighLevelOutOfRange { frame: frame.number, fap: 1 });
        }
        if frame.mask.contains(2) && !frame.expression.is_valid() {
            return Err(WireEncodeError::HighLevelOutOfRange { frame: frame.number, fap: 2 });
        }
        Ok(())
    }
}
