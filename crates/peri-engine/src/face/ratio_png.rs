//! A ratio image as a 16-bit greyscale PNG: each sample is `32768 + log2(R) × 1024`
//! (`docs/model-format.md` §4), so ratio 1 is mid-grey and the file is the engine's storage, exactly.

use std::io::Cursor;

use image::{ImageDecoder, ImageEncoder, ImageFormat};

use super::MAX_IMAGE_SIDE;
use crate::peri::{PeriError, RatioImage};

/// The sample that stores ratio 1.
pub const ZERO: u16 = 32768;

/// Why a ratio PNG could not be read.
#[derive(Clone, Debug, PartialEq)]
pub enum RatioPngError {
    /// Not a PNG, or a broken one.
    Decode(String),
    /// A PNG, but not 16-bit greyscale.
    NotGrey16(String),
    /// Wider or taller than [`MAX_IMAGE_SIDE`].
    TooLarge(u32, u32),
    /// A sample beyond ±3 octaves.
    Ratio(PeriError),
}

impl std::fmt::Display for RatioPngError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RatioPngError::Decode(m) => write!(f, "not a readable PNG: {m}"),
            RatioPngError::NotGrey16(kind) => {
                write!(f, "expected a 16-bit greyscale PNG (log ratios), found {kind}")
            }
            RatioPngError::TooLarge(w, h) => {
                write!(f, "{w}×{h} is larger than the {MAX_IMAGE_SIDE}×{MAX_IMAGE_SIDE} a ratio image may be")
            }
            RatioPngError::Ratio(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RatioPngError {}

/// Encodes a ratio image.
pub fn encode(ratio: &RatioImage) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(ratio.logs().len() * 2);
    for &l in ratio.logs() {
        bytes.extend_from_slice(&((i32::from(l) + i32::from(ZERO)) as u16).to_ne_bytes());
    }
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Best,
        image::codecs::png::FilterType::Adaptive,
    )
    .write_image(&bytes, ratio.width(), ratio.height(), image::ExtendedColorType::L16)
    .expect("encoding into memory cannot fail for a well-sized buffer");
    out
}

/// Decodes a ratio image.
pub fn decode(png: &[u8]) -> Result<RatioImage, RatioPngError> {
    let decoder =
        image::codecs::png::PngDecoder::new(Cursor::new(png)).map_err(|e| RatioPngError::Decode(e.to_string()))?;
    let (w, h) = decoder.dimensions();
    if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(RatioPngError::TooLarge(w, h));
    }
    if decoder.color_type() != image::ColorType::L16 {
        return Err(RatioPngError::NotGrey16(format!("{:?}", decoder.original_color_type())));
    }
    let mut bytes = vec![0u8; decoder.total_bytes() as usize];
    decoder.read_image(&mut bytes).map_err(|e| RatioPngError::Decode(e.to_string()))?;
    // Decoders and encoders of `image` take 16-bit samples in native byte order.
    let logs: Vec<i16> = bytes
        .chunks_exact(2)
        .map(|c| (i32::from(u16::from_ne_bytes([c[0], c[1]])) - i32::from(ZERO)).clamp(-32768, 32767) as i16)
        .collect();
    RatioImage::from_logs(w, h, logs).map_err(RatioPngError::Ratio)
}

/// Whether `bytes` start like a PNG (for telling a ratio PNG from another file in messages).
pub fn looks_like_png(bytes: &[u8]) -> bool {
    image::guess_format(bytes).ok() == Some(ImageFormat::Png)
}
