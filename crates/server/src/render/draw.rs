//! The blocking half of a renderer: one [`Player`] per stream and setting, turning a frame into
//! image data frames. No tokio here; `hub` runs it on the blocking pool.

use std::fmt;
use std::sync::Arc;

use bytes::Bytes;
use fap_codec::FapFrame;
use peri_engine::model::ModelError;
use peri_engine::{Blend, DrawOptions, Face, Player, Rect};

use super::encode::{EncodeError, crop_rgb, encode_rgb};
use super::{RenderMode, RenderSettings};
use facecast_protocol::{ImageHeader, ImageKind, StreamId, image_frame};

/// Why a stream could not be rendered.
#[derive(Debug)]
pub enum RenderError {
    /// The face would not make a player.
    Model {
        /// The stream.
        stream: StreamId,
        /// Why.
        cause: ModelError,
    },
    /// An image would not encode.
    Encode {
        /// The stream.
        stream: StreamId,
        /// Why.
        cause: EncodeError,
    },
    /// A texture above 65535 pixels a side has no place in an image frame.
    TooLarge {
        /// The stream.
        stream: StreamId,
        /// The texture's size.
        size: (u32, u32),
    },
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RenderError::Model { stream, cause } => write!(f, "stream {stream}: the face cannot be played: {cause}"),
            RenderError::Encode { stream, cause } => write!(f, "stream {stream}: {cause}"),
            RenderError::TooLarge { stream, size } => {
                write!(f, "stream {stream}: a {}x{} texture is above 65535 pixels a side", size.0, size.1)
            }
        }
    }
}

impl std::error::Error for RenderError {}

/// One image data frame and whether it is a key (a viewer may start at it).
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The data frame.
    pub bytes: Bytes,
    /// Whether a viewer may start from it.
    pub key: bool,
}

/// A stream's renderer for one setting.
#[derive(Debug)]
pub struct StreamRenderer {
    stream: StreamId,
    settings: RenderSettings,
    jpeg_quality: u8,
    player: Player,
    scratch: Vec<u8>,
}

fn side(n: u32) -> u16 {
    u16::try_from(n).unwrap_or(u16::MAX)
}

impl StreamRenderer {
    /// A renderer of `stream` with `face`.
    pub fn new(
        stream: StreamId,
        face: Arc<Face>,
        settings: RenderSettings,
        jpeg_quality: u8,
    ) -> Result<Self, RenderError> {
        let player = Player::new(face).map_err(|cause| RenderError::Model { stream, cause })?;
        if let RenderMode::Texture = settings.mode {
            let t = &player.face().texture;
            if t.width() > u32::from(u16::MAX) || t.height() > u32::from(u16::MAX) {
                return Err(RenderError::TooLarge { stream, size: (t.width(), t.height()) });
            }
        }
        Ok(StreamRenderer { stream, settings, jpeg_quality, player, scratch: Vec::new() })
    }

    fn image(&mut self, kind: ImageKind, frame: u32, rect: Rect, rgb: &[u8]) -> Result<Bytes, RenderError> {
        self.scratch.clear();
        encode_rgb(rgb, rect.width, rect.height, self.settings.format, self.jpeg_quality, &mut self.scratch)
            .map_err(|cause| RenderError::Encode { stream: self.stream, cause })?;
        let header = ImageHeader {
            stream: self.stream,
            kind,
            format: self.settings.format,
            frame,
            rect: [side(rect.x), side(rect.y), side(rect.width), side(rect.height)],
        };
        Ok(Bytes::from(image_frame(&header, &self.scratch)))
    }

    /// Renders `frame`: a `frame` renderer one whole frame; a `texture` renderer the whole
    /// texture when `key` is asked for, else a patch per rectangle that changed (none: nothing).
    pub fn render(&mut self, frame: &FapFrame, key: bool) -> Result<Vec<Rendered>, RenderError> {
        match self.settings.mode {
            RenderMode::Frame { size, .. } => {
                let options = DrawOptions { size: (size, size), ..DrawOptions::default() };
                let drawn = self.player.draw(frame, &options);
                let rect = Rect::new(0, 0, drawn.width(), drawn.height());
                // The whole frame: its pixels are already RGB rows, top to bottom.
                let bytes = self.image(ImageKind::Frame, frame.number, rect, drawn.pixels().as_flattened())?;
                Ok(vec![Rendered { bytes, key: true }])
            }
            RenderMode::Texture => {
                let (texture, changed) = self.player.compose(frame, Blend::Exponent);
                let crops: Vec<(Rect, Vec<u8>)> = if key {
                    let whole = Rect::new(0, 0, texture.width(), texture.height());
                    vec![(whole, crop_rgb(texture, whole))]
                } else {
                    changed.iter().map(|&r| (r, crop_rgb(texture, r))).collect()
                };
                let kind = if key { ImageKind::TextureKey } else { ImageKind::TexturePatch };
                let mut out = Vec::with_capacity(crops.len());
                for (rect, rgb) in crops {
                    let bytes = self.image(kind, frame.number, rect, &rgb)?;
                    out.push(Rendered { bytes, key });
                }
                Ok(out)
            }
        }
    }
}
