//! RGB pixels to JPEG, WebP (lossless) or PNG. JPEG goes through `jpeg-encoder` (with its SIMD
//! paths: about 4x faster than `image`'s encoder at 512²), the other two through `image`.

use std::fmt;

use facecast_protocol::ImageFormat;
use image::ExtendedColorType;
use image::ImageEncoder;
use peri_engine::{Rect, Texture};

/// An image that could not be encoded.
#[derive(Debug)]
pub struct EncodeError {
    /// The format.
    pub format: ImageFormat,
    /// Its size.
    pub size: (u32, u32),
    /// The encoder's complaint.
    pub cause: String,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "encoding a {}x{} {}: {}", self.size.0, self.size.1, self.format.as_str(), self.cause)
    }
}

impl std::error::Error for EncodeError {}

/// The pixels of `rect` of `texture`, RGB rows top to bottom.
pub fn crop_rgb(texture: &Texture, rect: Rect) -> Vec<u8> {
    let mut out = Vec::with_capacity(rect.area() * 3);
    let width = texture.width() as usize;
    let pixels = texture.pixels();
    for y in rect.y..rect.y + rect.height {
        let start = y as usize * width + rect.x as usize;
        out.extend_from_slice(pixels[start..start + rect.width as usize].as_flattened());
    }
    out
}

/// Encodes `rgb` (`width` × `height`, 3 bytes a pixel) into `out` (appended).
pub fn encode_rgb(
    rgb: &[u8],
    width: u32,
    height: u32,
    format: ImageFormat,
    jpeg_quality: u8,
    out: &mut Vec<u8>,
) -> Result<(), EncodeError> {
    let error = |cause: String| EncodeError { format, size: (width, height), cause };
    match format {
        ImageFormat::Jpeg => {
            let (w, h) = match (u16::try_from(width), u16::try_from(height)) {
                (Ok(w), Ok(h)) => (w, h),
                _ => return Err(error("JPEG images are at most 65535 pixels a side".into())),
            };
            let encoder = jpeg_encoder::Encoder::new(out, jpeg_quality.clamp(1, 100));
            encoder.encode(rgb, w, h, jpeg_encoder::ColorType::Rgb).map_err(|e| error(e.to_string()))
        }
        ImageFormat::Webp => image::codecs::webp::WebPEncoder::new_lossless(out)
            .encode(rgb, width, height, ExtendedColorType::Rgb8)
            .map_err(|e| error(e.to_string())),
        ImageFormat::Png => image::codecs::png::PngEncoder::new(out)
            .write_image(rgb, width, height, ExtendedColorType::Rgb8)
            .map_err(|e| error(e.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_format_decodes_to_its_size_and_crops_take_the_rectangle() {
        let mut t = Texture::filled(40, 30, [10, 200, 30]);
        t.set(5, 6, [255, 0, 0]);
        let rect = Rect { x: 5, y: 6, width: 3, height: 2 };
        let crop = crop_rgb(&t, rect);
        assert_eq!(crop.len(), 18);
        assert_eq!(&crop[..6], &[255, 0, 0, 10, 200, 30]);
        for format in [ImageFormat::Jpeg, ImageFormat::Webp, ImageFormat::Png] {
            let rgb = crop_rgb(&t, Rect { x: 0, y: 0, width: 40, height: 30 });
            let mut out = Vec::new();
            encode_rgb(&rgb, 40, 30, format, 85, &mut out).unwrap();
            let decoded = image::load_from_memory(&out).unwrap();
            assert_eq!((decoded.width(), decoded.height()), (40, 30), "{format:?}");
        }
    }
}
