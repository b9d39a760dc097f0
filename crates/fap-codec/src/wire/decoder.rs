//! The stream decoder: packets in, frames out.

use super::error::{WireError, WireErrorKind};
use super::range_coder::{Prob, RangeDecoder};
use super::syntax::{HeaderState, KEY_FLAG_P0, StreamState, code_header, code_packet};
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
            self.state.header.have_key = false;
            return Err(WireErrorKind::PacketTooLarge { len: packet.len(), limit: MAX_PACKET_LEN });
        }
        let mut dec = RangeDecoder::new(packet);
        // A packet's end is implied: the decoder reads zeros past it, which is what lets the encoder
        // drop the trailing bytes of its final interval.
        let frame = code_packet(&mut dec, &mut self.state, &FapFrame::default(), None)?;
        // Delta packets cannot go backwards by construction; a key packet could claim to.
        if let Some(last) = self.last_seq.filter(|&last| frame.number <= last) {
            self.state.header.have_key = false;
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
        self.state.header.have_key
    }

    /// The frame rate of the last key packet.
    pub fn fps(&self) -> Option<FrameRate> {
        self.state.header.have_key.then_some(self.state.header.key.fps)
    }

    /// The quantiser of the last key packet (0 = lossless).
    pub fn quant(&self) -> Option<u8> {
        self.state.header.have_key.then_some(self.state.header.key.quant)
    }
}

/// A packet's frame number and time, as [`PacketHeaderReader`] reads them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PacketHeader {
    /// The frame's sequence number ([`FapFrame::number`]).
    pub number: u32,
    /// The frame's time in microseconds ([`FapFrame::time_us`]).
    pub time_us: u64,
    /// Whether the packet is a key packet.
    pub key: bool,
    /// The frame rate of the stream's last key packet.
    pub fps: FrameRate,
}

/// Reads every packet's frame number and time without decoding its FAPs: what a relay, a recorder
/// index or a load generator needs of a stream, for a few contexts of state instead of the
/// decoder's 15 KB and a fraction of its time.
///
/// For every packet [`WireDecoder`] accepts, it gives the decoded frame's number and time, and
/// errors where the decoder does in the header (no key packet yet, a number that does not go up, a
/// packet too large). It does not see errors in the rest of a packet: where the decoder fails on
/// a packet's FAPs and then waits for a key packet, this reader goes on with the next packets'
/// numbers.
#[derive(Debug, Default)]
pub struct PacketHeaderReader {
    header: HeaderState,
    last_seq: Option<u32>,
}

impl PacketHeaderReader {
    /// A reader waiting for its first key packet.
    pub fn new() -> Self {
        PacketHeaderReader::default()
    }

    /// Reads the next packet's header. After an error the reader waits for the next key packet.
    pub fn read(&mut self, packet: &[u8]) -> Result<PacketHeader, WireErrorKind> {
        if packet.len() > MAX_PACKET_LEN {
            self.header.have_key = false;
            return Err(WireErrorKind::PacketTooLarge { len: packet.len(), limit: MAX_PACKET_LEN });
        }
        let mut dec = RangeDecoder::new(packet);
        let header = code_header(&mut dec, &mut self.header, &FapFrame::default(), None)?;
        if let Some(last) = self.last_seq.filter(|&last| header.seq <= last) {
            self.header.have_key = false;
            return Err(WireError::invalid(
                "a sequence number above the previous frame's",
                format!("{} after {last}", header.seq),
            ));
        }
        self.last_seq = Some(header.seq);
        let fps = self.header.key.fps;
        Ok(PacketHeader { number: header.seq, time_us: header.time, key: header.key.is_some(), fps })
    }

    /// Whether the reader has a key packet to read deltas against.
    pub fn is_synced(&self) -> bool {
        self.header.have_key
    }
}

/// Whether `packet` is a key packet, without any decoder state (what a server needs to start a late
/// viewer at the right packet).
pub fn is_key_packet(packet: &[u8]) -> bool {
    let mut dec = RangeDecoder::new(packet);
    dec.decode(&mut Prob::with_p0(KEY_FLAG_P0))
}
