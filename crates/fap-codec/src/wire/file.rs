//! The stream file (`.fcs`): the packets of one stream, each behind its length, so that a recording
//! can be replayed exactly as it was sent.
//!
//! ```text
//! "FCS1"  name_len (LEB128)  name (UTF-8)  { packet_len (LEB128)  packet }*
//! ```

use std::collections::VecDeque;

use super::decoder::{MAX_PACKET_LEN, WireDecoder};
use super::encoder::{WireEncoder, WireOptions};
use super::error::{WireEncodeError, WireError, WireErrorKind};
use crate::model::frame::{FapFrame, FrameRate};

/// The first four bytes of a stream file.
pub const MAGIC: &[u8; 4] = b"FCS1";
/// The longest stream name accepted.
pub const MAX_NAME_LEN: usize = 4096;

/// Appends `v` as LEB128.
pub fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Reads a LEB128 number of at most 3 bytes (< 2^21) from the front of `data`:
/// `Ok(None)` when more bytes are needed.
fn get_varint(data: &[u8]) -> Result<Option<(u64, usize)>, ()> {
    let mut v = 0u64;
    for (i, &b) in data.iter().enumerate().take(3) {
        v |= u64::from(b & 0x7F) << (7 * i);
        if b & 0x80 == 0 {
            return Ok(Some((v, i + 1)));
        }
    }
    if data.len() >= 3 { Err(()) } else { Ok(None) }
}

/// Encodes frames into a whole stream file.
pub fn encode_file(
    name: &str,
    fps: FrameRate,
    frames: &[FapFrame],
    options: WireOptions,
) -> Result<Vec<u8>, WireEncodeError> {
    let mut enc = WireEncoder::new(fps, options)?;
    let mut out = Vec::with_capacity(16 + frames.len() * 24);
    out.extend_from_slice(MAGIC);
    let name = truncate_utf8(name, MAX_NAME_LEN);
    put_varint(&mut out, name.len() as u64);
    out.extend_from_slice(name.as_bytes());
    for frame in frames {
        let packet = enc.encode(frame)?;
        put_varint(&mut out, packet.len() as u64);
        out.extend_from_slice(&packet);
    }
    Ok(out)
}

fn truncate_utf8(s: &str, max: usize) -> &str {
    let mut end = s.len().min(max);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// A whole decoded stream file.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamFile {
    /// The stream's name.
    pub name: String,
    /// The frame rate of the first key packet (25 if there is no packet).
    pub fps: FrameRate,
    /// The quantiser of the first key packet.
    pub quant: u8,
    /// The frames.
    pub frames: Vec<FapFrame>,
    /// The packet sizes in bytes, in order.
    pub packet_sizes: Vec<usize>,
}

/// Decodes a whole stream file held in memory.
pub fn decode_file(bytes: &[u8]) -> Result<StreamFile, WireError> {
    let mut d = StreamFileDecoder::new();
    d.feed(bytes)?;
    d.finish()?;
    let mut frames = Vec::new();
    while let Some(f) = d.next_frame() {
        frames.push(f);
    }
    Ok(StreamFile {
        name: d.name.clone().unwrap_or_default(),
        fps: d.first_fps.unwrap_or(FrameRate::per_second(25)),
        quant: d.first_quant.unwrap_or(0),
        frames,
        packet_sizes: d.packet_sizes.clone(),
    })
}

/// A push decoder for stream files: feed any chunks, take frames as packets complete.
#[derive(Debug, Default)]
pub struct StreamFileDecoder {
    buf: Vec<u8>,
    /// Offset in the file of `buf[0]`.
    base: u64,
    name: Option<String>,
    decoder: WireDecoder,
    packets: u64,
    ready: VecDeque<FapFrame>,
    packet_sizes: Vec<usize>,
    first_fps: Option<FrameRate>,
    first_quant: Option<u8>,
    failed: Option<WireError>,
}

impl StreamFileDecoder {
    /// A decoder at the start of a file.
    pub fn new() -> Self {
        StreamFileDecoder::default()
    }

    /// The stream name, once the file header has arrived.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// The frame rate of the first key packet, once it has been decoded.
    pub fn fps(&self) -> Option<FrameRate> {
        self.first_fps
    }

    /// The next decoded frame.
    pub fn next_frame(&mut self) -> Option<FapFrame> {
        self.ready.pop_front()
    }

    fn fail(&mut self, offset: u64, kind: WireErrorKind) -> WireError {
        let e = WireError { packet: self.packets, offset, kind };
        self.failed = Some(e.clone());
        e
    }

    /// Feeds the next chunk.
    pub fn feed(&mut self, chunk: &[u8]) -> Result<(), WireError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        self.buf.extend_from_slice(chunk);
        let mut pos = 0usize;
        let result = self.drain(&mut pos);
        self.buf.drain(..pos);
        self.base += pos as u64;
        result
    }

    fn drain(&mut self, pos: &mut usize) -> Result<(), WireError> {
        if self.name.is_none() {
            let have = self.buf.len();
            if have < MAGIC.len() {
                if !MAGIC.starts_with(&self.buf) {
                    return Err(self.fail(0, WireErrorKind::BadMagic));
                }
                return Ok(());
            }
            if &self.buf[..4] != MAGIC {
                return Err(self.fail(0, WireErrorKind::BadMagic));
            }
            let Some((len, n)) = get_varint(&self.buf[4..]).map_err(|()| self.fail(4, too_long_name()))? else {
                return Ok(());
            };
            if len as usize > MAX_NAME_LEN {
                return Err(self.fail(4, too_long_name()));
            }
            let end = 4 + n + len as usize;
            if have < end {
                return Ok(());
            }
            let name = match std::str::from_utf8(&self.buf[4 + n..end]) {
                Ok(name) => name.to_string(),
                Err(_) => {
                    let kind = WireError::invalid("a UTF-8 stream name", "invalid UTF-8");
                    return Err(self.fail((4 + n) as u64, kind));
                }
            };
            self.name = Some(name);
            *pos = end;
        }
        loop {
            let at = self.base + *pos as u64;
            let Some((len, n)) = get_varint(&self.buf[*pos..])
                .map_err(|()| self.fail(at, WireError::invalid("a packet length below 2^21", "a longer prefix")))?
            else {
                return Ok(());
            };
            let len = len as usize;
            if len > MAX_PACKET_LEN {
                return Err(self.fail(at, WireErrorKind::PacketTooLarge { len, limit: MAX_PACKET_LEN }));
            }
            if self.buf.len() < *pos + n + len {
                return Ok(());
            }
            let start = *pos + n;
            let frame = self.decoder.decode(&self.buf[start..start + len]);
            let frame = frame.map_err(|kind| self.fail(self.base + start as u64, kind))?;
            if self.first_fps.is_none() {
                self.first_fps = self.decoder.fps();
                self.first_quant = self.decoder.quant();
            }
            self.packet_sizes.push(len);
            self.ready.push_back(frame);
            self.packets += 1;
            *pos = start + len;
        }
    }

    /// Ends the input: an error if it stopped inside the header or a packet.
    pub fn finish(&mut self) -> Result<(), WireError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        if self.name.is_none() {
            return Err(self.fail(
                self.base + self.buf.len() as u64,
                if self.buf.len() < 4 { WireErrorKind::BadMagic } else { WireErrorKind::UnexpectedEnd },
            ));
        }
        if !self.buf.is_empty() {
            return Err(self.fail(self.base, WireErrorKind::UnexpectedEnd));
        }
        Ok(())
    }
}

fn too_long_name() -> WireErrorKind {
    WireError::invalid("a stream name of at most 4096 bytes", "a longer one")
}
