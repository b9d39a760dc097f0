//! Animated WebP: the RIFF container (`VP8X` + `ANIM` + one `ANMF` per frame) around lossless `VP8L`
//! frames. `image` encodes single lossless frames; the container is small enough to write here.

use std::io::Cursor;

use image::ExtendedColorType;
use image::codecs::webp::WebPEncoder;
use peri_engine::Texture;

/// An animation being collected; written whole by [`AnimatedWebp::finish`].
#[derive(Debug)]
pub struct AnimatedWebp {
    canvas: (u32, u32),
    /// The `ANMF` chunks, each complete.
    frames: Vec<u8>,
}

fn u24(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes()[..3]);
}

fn chunk(out: &mut Vec<u8>, tag: &[u8; 4], payload: &[u8]) {
    out.extend_from_slice(tag);
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(payload);
    if payload.len() % 2 == 1 {
        out.push(0);
    }
}

impl AnimatedWebp {
    /// An empty animation on a canvas of `canvas` pixels.
    pub fn new(canvas: (u32, u32)) -> Self {
        AnimatedWebp { canvas, frames: Vec::new() }
    }

    /// Adds a frame covering the canvas, shown for `duration_ms` (at most 2^24 − 1).
    pub fn push(&mut self, image: &Texture, duration_ms: u32) -> Result<(), String> {
        let rgb: Vec<u8> = image.pixels().iter().flatten().copied().collect();
        let mut still = Vec::new();
        WebPEncoder::new_lossless(Cursor::new(&mut still))
            .encode(&rgb, image.width(), image.height(), ExtendedColorType::Rgb8)
            .map_err(|e| e.to_string())?;
        let vp8l = find_chunk(&still, b"VP8L").ok_or("the WebP encoder wrote no VP8L chunk")?;
        let mut anmf = Vec::with_capacity(16 + vp8l.len());
        u24(&mut anmf, 0); // x / 2
        u24(&mut anmf, 0); // y / 2
        u24(&mut anmf, image.width() - 1);
        u24(&mut anmf, image.height() - 1);
        u24(&mut anmf, duration_ms.min((1 << 24) - 1));
        anmf.push(0b10); // do not blend with the previous frame; do not dispose
        anmf.extend_from_slice(vp8l);
        chunk(&mut self.frames, b"ANMF", &anmf);
        Ok(())
    }

    /// The whole file.
    pub fn finish(self) -> Vec<u8> {
        let mut body = b"WEBP".to_vec();
        let mut vp8x = vec![0b10, 0, 0, 0]; // animation
        u24(&mut vp8x, self.canvas.0 - 1);
        u24(&mut vp8x, self.canvas.1 - 1);
        chunk(&mut body, b"VP8X", &vp8x);
        let anim = [0, 0, 0, 255, 0, 0]; // background black (B, G, R, A), loop forever
        chunk(&mut body, b"ANIM", &anim);
        body.extend_from_slice(&self.frames);
        let mut out = b"RIFF".to_vec();
        out.extend_from_slice(&(body.len() as u32).to_le_bytes());
        out.extend_from_slice(&body);
        out
    }
}

/// The whole chunk (tag, size, payload, padding) with tag `tag` in a RIFF WebP file.
fn find_chunk<'a>(file: &'a [u8], tag: &[u8; 4]) -> Option<&'a [u8]> {
    let mut at = 12;
    while at + 8 <= file.len() {
        let size = u32::from_le_bytes(file[at + 4..at + 8].try_into().ok()?) as usize;
        let end = (at + 8).checked_add(size + size % 2)?.min(file.len());
        if &file[at..at + 4] == tag {
            return Some(&file[at..end]);
        }
        at = end;
    }
    None
}

#[cfg(test)]
mod tests {
    use image::AnimationDecoder;

    use super::*;

    #[test]
    fn an_animation_decodes_to_its_frames_and_durations() {
        let mut anim = AnimatedWebp::new((5, 3));
        let a = Texture::filled(5, 3, [200, 10, 10]);
        let mut b = Texture::filled(5, 3, [0, 90, 250]);
        b.set(4, 2, [1, 2, 3]);
        anim.push(&a, 40).unwrap();
        anim.push(&b, 120).unwrap();
        let bytes = anim.finish();
        let decoder = image::codecs::webp::WebPDecoder::new(Cursor::new(bytes)).unwrap();
        assert!(decoder.has_animation());
        let frames: Vec<_> = decoder.into_frames().collect_frames().unwrap();
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[0].delay().numer_denom_ms(), (40, 1));
        assert_eq!(frames[1].delay().numer_denom_ms(), (120, 1));
        assert_eq!(frames[0].buffer().get_pixel(0, 0).0, [200, 10, 10, 255]);
        assert_eq!(frames[1].buffer().get_pixel(4, 2).0, [1, 2, 3, 255]);
        assert_eq!(frames[1].buffer().get_pixel(0, 0).0, [0, 90, 250, 255]);
    }
}
