//! Writing rendered frames: one PNG, an animated GIF or WebP, or a folder of PNGs.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use fap_codec::{FapFrame, FrameRate};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};
use peri_engine::Texture;

use super::webp::AnimatedWebp;

/// What `--out` asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// One frame.
    Png,
    /// An animated GIF.
    Gif,
    /// An animated WebP (lossless).
    Webp,
    /// A folder of PNGs.
    Folder,
}

impl OutputKind {
    /// By extension; a path without one (or an existing folder) is a folder.
    pub fn of(path: &Path) -> Result<OutputKind, String> {
        if path.is_dir() {
            return Ok(OutputKind::Folder);
        }
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("png") => Ok(OutputKind::Png),
            Some("gif") => Ok(OutputKind::Gif),
            Some("webp") => Ok(OutputKind::Webp),
            None => Ok(OutputKind::Folder),
            Some(other) => Err(format!(
                "{}: expected an output ending in .png, .gif or .webp, or a folder, found '.{other}'",
                path.display()
            )),
        }
    }
}

/// An output being written.
pub struct Output {
    path: PathBuf,
    size: (u32, u32),
    fps: FrameRate,
    frames: usize,
    /// The previous frame, kept until the next one tells how long it shows.
    pending: Option<(u64, Texture)>,
    sink: Sink,
}

enum Sink {
    Png,
    Folder,
    /// The encoder and the bytes it writes (the file is written whole at the end, so that a
    /// write error is reported).
    Gif(Box<GifEncoder<SharedBytes>>, SharedBytes),
    Webp(AnimatedWebp),
}

fn io(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

impl Output {
    /// Opens the output (creating the file or the folder).
    pub fn create(kind: OutputKind, path: &Path, size: (u32, u32), fps: FrameRate) -> Result<Output, String> {
        let sink = match kind {
            OutputKind::Png => Sink::Png,
            OutputKind::Folder => {
                std::fs::create_dir_all(path).map_err(|e| io(path, e))?;
                Sink::Folder
            }
            OutputKind::Gif => {
                File::create(path).map_err(|e| io(path, e))?;
                let bytes = SharedBytes::default();
                let mut gif = GifEncoder::new_with_speed(bytes.clone(), 10);
                gif.set_repeat(Repeat::Infinite).map_err(|e| io(path, e))?;
                Sink::Gif(Box::new(gif), bytes)
            }
            OutputKind::Webp => {
                // Fail now rather than after rendering if the file cannot be written.
                File::create(path).map_err(|e| io(path, e))?;
                Sink::Webp(AnimatedWebp::new(size))
            }
        };
        Ok(Output { path: path.to_path_buf(), size, fps, frames: 0, pending: None, sink })
    }

    /// Adds the image of `frame` (at `index` in the file).
    pub fn push(&mut self, frame: &FapFrame, index: usize, image: &Texture) -> Result<(), String> {
        let start = self.fps.frame_time_us(u64::from(frame.number));
        match &mut self.sink {
            Sink::Png => write_png(&self.path, image)?,
            Sink::Folder => write_png(&self.path.join(format!("frame_{index:05}.png")), image)?,
            Sink::Gif(..) | Sink::Webp(_) => {
                if let Some((t, previous)) = self.pending.take() {
                    self.animate(t, start, &previous)?;
                }
                self.pending = Some((start, image.clone()));
            }
        }
        self.frames += 1;
        Ok(())
    }

    /// Writes one animation frame shown from `start` to `end` (µs).
    fn animate(&mut self, start: u64, end: u64, image: &Texture) -> Result<(), String> {
        match &mut self.sink {
            Sink::Gif(gif, _) => {
                // GIF counts centiseconds: round both ends so that delays never drift.
                let cs = |t: u64| (t + 5_000) / 10_000;
                let delay = (cs(end).saturating_sub(cs(start))).max(1) as u32;
                let rgba = RgbaImage::from_fn(image.width(), image.height(), |x, y| {
                    let [r, g, b] = image.get(x, y);
                    image::Rgba([r, g, b, 255])
                });
                let frame = Frame::from_parts(rgba, 0, 0, Delay::from_numer_denom_ms(delay * 10, 1));
                gif.encode_frame(frame).map_err(|e| io(&self.path, e))
            }
            Sink::Webp(webp) => {
                let ms = |t: u64| (t + 500) / 1_000;
                let duration = (ms(end).saturating_sub(ms(start))).max(1) as u32;
                webp.push(image, duration).map_err(|e| io(&self.path, e))
            }
            Sink::Png | Sink::Folder => Ok(()),
        }
    }

    /// Finishes the file; returns a line saying what was written.
    pub fn finish(mut self) -> Result<String, String> {
        if let Some((t, last)) = self.pending.take() {
            // The last frame shows for one frame period.
            let period = self.fps.frame_time_us(1).max(1);
            self.animate(t, t + period, &last)?;
        }
        let (w, h) = self.size;
        match self.sink {
            Sink::Gif(gif, bytes) => {
                drop(gif); // writes the trailer
                std::fs::write(&self.path, bytes.take()).map_err(|e| io(&self.path, e))?;
            }
            Sink::Webp(webp) => std::fs::write(&self.path, webp.finish()).map_err(|e| io(&self.path, e))?,
            Sink::Png | Sink::Folder => {}
        }
        let bytes = if self.path.is_dir() {
            std::fs::read_dir(&self.path)
                .map_err(|e| io(&self.path, e))?
                .flatten()
                .filter_map(|e| e.metadata().ok())
                .map(|m| m.len())
                .sum()
        } else {
            std::fs::metadata(&self.path).map_err(|e| io(&self.path, e))?.len()
        };
        let what = if self.frames == 1 { "1 frame".to_string() } else { format!("{} frames", self.frames) };
        Ok(format!("wrote {}: {what}, {w}×{h}, {:.1} KiB", self.path.display(), bytes as f64 / 1024.0))
    }
}

fn write_png(path: &Path, image: &Texture) -> Result<(), String> {
    let bytes = peri_engine::face::texture_png(image);
    std::fs::write(path, bytes).map_err(|e| io(path, e))
}

/// A byte buffer the GIF encoder writes into and the output takes back at the end.
#[derive(Clone, Default)]
pub struct SharedBytes(Arc<Mutex<Vec<u8>>>);

impl SharedBytes {
    fn take(&self) -> Vec<u8> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

impl Write for SharedBytes {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
