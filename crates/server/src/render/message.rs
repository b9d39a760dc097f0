//! The image data frame (`docs/protocol.md`, "Data: rendered images"): built once per image and
//! shared by every viewer of its renderer, like a packet's data frame.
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

use bytes::Bytes;

use super::encode::ImageFormat;
use crate::protocol::{StreamId, data_frame, split_data_frame};

/// The tag that starts every image data frame.
pub const IMAGE_TAG: StreamId = 0;

/// What an image is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// A whole rendered frame (`frame` mode).
    Frame,
    /// The whole composed texture (`texture` mode); patches that follow apply to it.
    TextureKey,
    /// A changed rectangle of the composed texture.
    TexturePatch,
}

impl ImageKind {
    fn code(self) -> u8 {
        match self {
            ImageKind::Frame => 1,
            ImageKind::TextureKey => 2,
            ImageKind::TexturePatch => 3,
        }
    }

    fn from_code(code: u8) -> Option<ImageKind> {
        match code {
            1 => Some(ImageKind::Frame),
            2 => Some(ImageKind::TextureKey),
            3 => Some(ImageKind::TexturePatch),
            _ => None,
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

/// The bytes after the tag, before the stream id: the size of the fixed part.
const FIXED: usize = 1 + 1 + 4 + 8;

/// Builds an image data frame around an encoded image.
pub fn image_frame(header: &ImageHeader, image: &[u8]) -> Bytes {
    let mut body = Vec::with_capacity(5 + FIXED + image.len());
    let mut v = header.stream;
    loop {
        let byte = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            body.push(byte);
            break;
        }
        body.push(byte | 0x80);
    }
    body.push(header.kind.code());
    body.push(header.format.code());
    body.extend_from_slice(&header.frame.to_le_bytes());
    for n in header.rect {
        body.extend_from_slice(&n.to_le_bytes());
    }
    body.extend_from_slice(image);
    data_frame(IMAGE_TAG, &body)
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

/// Splits an image data frame into its header and image; `Ok(None)` for a packet's data frame.
pub fn split_image_frame(frame: &[u8]) -> Result<Option<(ImageHeader, &[u8])>, ImageFrameError> {
    let error = |offset, expected| ImageFrameError { offset, expected };
    let (tag, rest) = split_data_frame(frame).map_err(|e| error(e.offset, "a tag"))?;
    if tag != IMAGE_TAG {
        return Ok(None);
    }
    let at = frame.len() - rest.len();
    let (stream, rest) = split_data_frame(rest).map_err(|e| error(at + e.offset, "a stream id"))?;
    let at = frame.len() - rest.len();
    if rest.len() < FIXED {
        return Err(error(at, "kind, format, frame number and rectangle (14 bytes)"));
    }
    let kind = ImageKind::from_code(rest[0]).ok_or(error(at, "a kind of 1 to 3"))?;
    let format = ImageFormat::from_code(rest[1]).ok_or(error(at + 1, "a format of 1 to 3"))?;
    let frame_number = u32::from_le_bytes([rest[2], rest[3], rest[4], rest[5]]);
    let mut rect = [0u16; 4];
    for (i, r) in rect.iter_mut().enumerate() {
        *r = u16::from_le_bytes([rest[6 + 2 * i], rest[7 + 2 * i]]);
    }
    Ok(Some((ImageHeader { stream, kind, format, frame: frame_number, rect }, &rest[FIXED..])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_layout_round_trips() {
        let header = ImageHeader {
            stream: 1,
            kind: ImageKind::TexturePatch,
            format: ImageFormat::Png,
            frame: 300,
            rect: [10, 20, 64, 32],
        };
        let f = image_frame(&header, b"PNG");
        assert_eq!(&f[..], &[0, 1, 3, 3, 0x2c, 1, 0, 0, 10, 0, 20, 0, 64, 0, 32, 0, b'P', b'N', b'G']);
        assert_eq!(split_image_frame(&f), Ok(Some((header, &b"PNG"[..]))));
        assert_eq!(split_image_frame(&data_frame(1, &[0xfc])), Ok(None));
        assert_eq!(split_image_frame(&f[..10]).unwrap_err().offset, 2);
        let mut bad = f.to_vec();
        bad[2] = 9;
        assert_eq!(split_image_frame(&bad).unwrap_err().expected, "a kind of 1 to 3");
    }
}
