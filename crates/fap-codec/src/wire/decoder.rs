//! The stream decoder: packets in, frames out.

use super::error::{WireError, WireErrorKind};
use super::range_coder::{Prob, RangeDecoder};
use super::syntax::{KEY_FLAG_P0, StreamState, code_packet};
use crate::model::frame::{FapFrame, FrameRate};

/// The largest packet accepted (real packets are a few hundred bytes at most).
pub const MAX_PACKET_LEN: usize = 16 * 1024;

/// Decodes packets in order.
#[derive(Debug, Default)]
pub struct WireDecoder {
    state: StreamState,
    /// The sequence number of the last decoded frame, kept across key packets and errors.
    last_seq: Option<u32>,
}

impl WireDecoder {
    /// A decoder waiting for its first key packet.
    pub fn new() -> Self {
        WireDecoder::default()
    }

    /// Decodes the next packet. After an error the decoder waits for the next key packet.
    pub fn decode(&mut self, packet: &[u8]) -> Result<FapFrame, WireErrorKind> {
        if packet.len() > MAX_PACKET_LEN {
            self.state.have_key = false;
            return Err(WireErrorKind::PacketTooLarge { len: packet.len(), limit: MAX_PACKET_LEN });
        }
        let mut dec = RangeDecoder::new(packet);
        // A packet's end is implied: the decoder reads zeros past it, which is what lets the encoder
        // drop the trailing bytes of its final interval.
        let frame = code_packet(&mut dec, &mut self.state, &FapFrame::default(), None)?;
        // Delta packets cannot go backwards by construction; a key packet could claim to.
        if let Some(last) = self.last_seq.filter(|&last| frame.number <= last) {
            self.state.have_key = false;
            return Err(WireError::invalid(
                "a sequence number above the previous frame's",
                format!("{} after {last}", frame.number),
            ));
        }
        self.last_seq = Some(frame.number);
        Ok(frame)
    }

    /// Whether the decoder has a key packet to decode deltas against.
    pub fn is_synced(&self) -> bool {
        self.state.have_key
    }

    /// The frame rate of the last key packet.
    pub fn fps(&self) -> Option<FrameRate> {
        self.state.have_key.then_some(self.state.key.fps)
    }

    /// The quantiser of the last key packet (0 = lossless).
    pub fn quant(&self) -> Option<u8> {
        self.state.have_key.then_some(self.state.key.quant)
    }
}

/// Whether `packet` is a key packet, without any decoder state (what a server needs to start a late
/// viewer at the right packet).
pub fn is_key_packet(packet: &[u8]) -> bool {
    let mut dec = RangeDecoder::new(packet);
    dec.decode(&mut Prob::with_p0(KEY_FLAG_P0))
}
