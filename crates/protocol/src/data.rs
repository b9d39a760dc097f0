//! Data frames, binary (`docs/protocol.md`, "Data"). Server → client: a stream tag (the stream id
//! as LEB128) and one packet of `docs/wire-format.md`, or tag 0 and a rendered image. Client →
//! server data is a bare packet, since a participant publishes exactly one stream.
//!
//! ```text
//! 00           tag 0: an image (stream ids start at 1, so 0 is never a stream's tag)
//! LEB128       the stream id
//! u8           kind: 1 frame, 2 texture key (the whole texture), 3 texture patch
//! u8           format: 1 jpeg, 2 webp, 3 png
//! u32 LE       the frame number it shows
//! u16 LE x 4   x, y, width, height: where it goes (a frame: 0, 0, its size)
//! ...          the image file
//! ```

use std::fmt;

use crate::control::StreamId;
use crate::view::ImageFormat;

/// The most bytes of a stream tag (LEB128 of a `u32`).
pub const MAX_TAG_BYTES: usize = 5;

/// The tag that starts every image data frame.
pub const IMAGE_TAG: StreamId = 0;

/// Appends `stream` as LEB128 (the shortest form) and then `packet` to `out`.
pub fn write_data_frame(stream: StreamId, packet: &[u8], out: &mut Vec<u8>) {
    out.reserve(packet.len() + MAX_TAG_BYTES);
    let mut v = stream;
    loop {
        let byte = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(byte);
            break;
        }
        out.push(byte | 0x80);
    }
    out.extend_from_slice(packet);
}

/// A server → client data frame: the tag then the packet.
pub fn data_frame(stream: StreamId, packet: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(packet.len() + MAX_TAG_BYTES);
    write_data_frame(stream, packet, &mut out);
    out
}

/// A data frame that does not start with a valid tag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TagError {
    /// The byte offset at which the tag broke off or overflowed.
    pub offset: usize,
}

impl fmt::Display for TagError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "byte {}: expected a stream tag (LEB128, at most 5 bytes), found the end or an overflow", self.offset)
    }
}

impl std::error::Error for TagError {}

/// Splits a server → client data frame into its stream tag and packet. A tag whose fifth byte
/// still has the high bit set, that runs past the end, or whose value is above 2^32 − 1 is
/// refused; a longer form than the shortest reads as its value.
pub fn split_data_frame(frame: &[u8]) -> Result<(StreamId, &[u8]), TagError> {
    let mut value: u64 = 0;
    for (i, &b) in frame.iter().enumerate().take(MAX_TAG_BYTES) {
        value |= u64::from(b & 0x7f) << (7 * i);
        if b & 0x80 == 0 {
            let id = StreamId::try_from(value).map_err(|_| TagError { offset: i })?;
            return Ok((id, &frame[i + 1..]));
        }
    }
    Err(TagError { offset: frame.len().min(MAX_TAG_BYTES) })
}

/// What an image is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageKind {
    /// A whole rendered frame (`frame` mode).
    Frame,
    /// The whole composed texture (`texture` mode); patches that follow apply to it.
    TextureKey,
    /// A changed rectangle of the composed texture.
    TexturePatch,
}

impl ImageKind {
    /// Every kind, by code.
    pub const ALL: [ImageKind; 3] = [ImageKind::Frame, ImageKind::TextureKey, ImageKind::TexturePatch];

    /// Its code in image data frames.
    pub fn code(self) -> u8 {
        match self {
            ImageKind::Frame => 1,
            ImageKind::TextureKey => 2,
            ImageKind::TexturePatch => 3,
        }
    }

    /// The kind of a code.
    pub fn from_code(code: u8) -> Option<ImageKind> {
        ImageKind::ALL.into_iter().find(|k| k.code() == code)
    }

    /// Its name (`frame`, `texture_key`, `texture_patch`), as the browser's modules name it.
    pub fn as_str(self) -> &'static str {
        match self {
            ImageKind::Frame => "frame",
            ImageKind::TextureKey => "texture_key",
            ImageKind::TexturePatch => "texture_patch",
        }
    }
}

/// An image data frame's header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageHeader {
    /// The stream it shows.
    pub stream: StreamId,
    /// What it is.
    pub kind: ImageKind,
    /// Its file format.
    pub format: ImageFormat,
    /// The frame number it shows.
    pub frame: u32,
    /// Where it goes: x, y, width, height.
    pub rect: [u16; 4],
}

/// The bytes after the stream id, before the image: kind, format, frame number, rectangle.
const FIXED: usize = 1 + 1 + 4 + 8;

/// Builds an image data frame around an encoded image.
pub fn image_frame(header: &ImageHeader, image: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(1 + MAX_TAG_BYTES + FIXED + image.len());
    write_data_frame(IMAGE_TAG, &[], &mut out);
    write_data_frame(header.stream, &[header.kind.code(), header.format.code()], &mut out);
    out.extend_from_slice(&header.frame.to_le_bytes());
    for n in header.rect {
        out.extend_from_slice(&n.to_le_bytes());
    }
    out.extend_from_slice(image);
    out
}

/// A data frame that is not a well-formed image frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageFrameError {
    /// The byte offset where it broke.
    pub offset: usize,
    /// What was expected there.
    pub expected: &'static str,
}

impl fmt::Display for ImageFrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "image frame, byte {}: expected {}", self.offset, self.expected)
    }
}

impl std::error::Error for ImageFrameError {}

/// A server → client data frame, parsed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataFrame<'a> {
    /// A packet of a stream.
    Packet {
        /// The stream (never 0).
        stream: StreamId,
        /// The packet, `docs/wire-format.md`.
        packet: &'a [u8],
    },
    /// A rendered image.
    Image {
        /// Its header.
        header: ImageHeader,
        /// The image file.
        image: &'a [u8],
    },
}

/// Why a data frame could not be parsed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataFrameError {
    /// The tag is broken.
    Tag(TagError),
    /// The tag is 0 and what follows is not an image header.
    Image(ImageFrameError),
}

impl fmt::Display for DataFrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DataFrameError::Tag(e) => e.fmt(f),
            DataFrameError::Image(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for DataFrameError {}

/// Parses a server → client data frame: a packet, or (tag 0) an image.
pub fn parse_data_frame(frame: &[u8]) -> Result<DataFrame<'_>, DataFrameError> {
    let (tag, rest) = split_data_frame(frame).map_err(DataFrameError::Tag)?;
    if tag != IMAGE_TAG {
        return Ok(DataFrame::Packet { stream: tag, packet: rest });
    }
    let error = |offset, expected| DataFrameError::Image(ImageFrameError { offset, expected });
    let at = frame.len() - rest.len();
    let (stream, rest) = split_data_frame(rest).map_err(|e| error(at + e.offset, "a stream id"))?;
    let at = frame.len() - rest.len();
    if rest.len() < FIXED {
        return Err(error(at, "kind, format, frame number and rectangle (14 bytes)"));
    }
    let kind = ImageKind::from_code(rest[0]).ok_or(error(at, "a kind of 1 to 3"))?;
    let format = ImageFormat::from_code(rest[1]).ok_or(error(at + 1, "a format of 1 to 3"))?;
    let frame_number = u32::from_le_bytes([rest[2], rest[3], rest[4], rest[5]]);
    let rect = std::array::from_fn(|i| u16::from_le_bytes([rest[6 + 2 * i], rest[7 + 2 * i]]));
    let header = ImageHeader { stream, kind, format, frame: frame_number, rect };
    Ok(DataFrame::Image { header, image: &rest[FIXED..] })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_frames_round_trip_their_tag() {
        for id in [0, 1, 127, 128, 300, 16_383, 16_384, u32::MAX] {
            let f = data_frame(id, &[9, 8, 7]);
            assert_eq!(split_data_frame(&f), Ok((id, &[9u8, 8, 7][..])), "{id}");
        }
        assert_eq!(data_frame(1, &[0xfc]), [0x01, 0xfc]);
        assert_eq!(data_frame(300, &[]), [0xac, 0x02]);
        assert_eq!(data_frame(u32::MAX, &[]), [0xff, 0xff, 0xff, 0xff, 0x0f]);
        assert_eq!(split_data_frame(&[0x81, 0x00, 7]), Ok((1, &[7u8][..])), "a longer form reads as its value");
        assert_eq!(split_data_frame(&[0x80, 0x80]), Err(TagError { offset: 2 }));
        assert_eq!(split_data_frame(&[0xff, 0xff, 0xff, 0xff, 0x7f]), Err(TagError { offset: 4 }));
        assert_eq!(split_data_frame(&[0x80; 6]), Err(TagError { offset: 5 }));
        assert_eq!(split_data_frame(&[]), Err(TagError { offset: 0 }));
    }

    #[test]
    fn the_documented_image_layout_round_trips() {
        let header = ImageHeader {
            stream: 1,
            kind: ImageKind::TexturePatch,
            format: ImageFormat::Png,
            frame: 300,
            rect: [10, 20, 64, 32],
        };
        let f = image_frame(&header, b"PNG");
        assert_eq!(f, [0, 1, 3, 3, 0x2c, 1, 0, 0, 10, 0, 20, 0, 64, 0, 32, 0, b'P', b'N', b'G']);
        assert_eq!(parse_data_frame(&f), Ok(DataFrame::Image { header, image: b"PNG" }));
        let packet = data_frame(1, &[0xfc]);
        assert_eq!(parse_data_frame(&packet), Ok(DataFrame::Packet { stream: 1, packet: &[0xfc] }));
        let short = parse_data_frame(&f[..10]);
        assert!(matches!(short, Err(DataFrameError::Image(ImageFrameError { offset: 2, .. }))), "{short:?}");
        let mut bad = f.clone();
        bad[2] = 9;
        let e = parse_data_frame(&bad).unwrap_err();
        assert_eq!(e.to_string(), "image frame, byte 2: expected a kind of 1 to 3");
        bad[2] = 3;
        bad[3] = 0;
        assert_eq!(parse_data_frame(&bad).unwrap_err().to_string(), "image frame, byte 3: expected a format of 1 to 3");
        assert!(matches!(parse_data_frame(&[0x80]), Err(DataFrameError::Tag(TagError { offset: 1 }))));
    }
}
