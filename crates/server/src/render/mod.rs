//! The rendered viewer modes, `texture` and `frame` (`docs/protocol.md`).
//!
//! A renderer is one stream drawn (or composed) with one setting; it exists only while at least
//! one viewer watches that stream with that setting, and every such viewer gets the same image
//! bytes. It reads the stream's latest frame from the room's `watch` feed, so a renderer that
//! falls behind skips to the newest frame (latest wins) and the publisher never waits for it; it
//! draws on the blocking pool, at most one draw per core at a time, one draw in flight per
//! renderer. A viewer's queue is bounded as for packets.
//!
//! - this file: the settings a hello asks for, checked against [`Limits`].
//! - `hub`: the registry of renderers, their tasks, and the viewer side that follows a room's streams.
//! - `draw`: the blocking half, a [`peri_engine::Player`] turning frames into image data frames.
//! - `encode`: RGB to JPEG (`jpeg-encoder`), lossless WebP or PNG (`image`).
//!
//! The image data frame's layout, the modes, formats and frame sizes are `facecast_protocol`'s.

mod draw;
pub(crate) mod encode;
mod hub;

use std::fmt;

pub use draw::StreamRenderer;
pub use encode::{crop_rgb, encode_rgb};
pub use hub::RenderHub;

use crate::config::Limits;
use facecast_protocol::{Hello, ImageFormat, MIN_FRAME_SIZE, ViewMode, frame_size};

/// What a renderer makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RenderMode {
    /// Whole frames, `size` pixels square, at most `fps` a second (`None`: the stream's rate,
    /// within `max_render_fps`).
    Frame {
        /// Width and height.
        size: u32,
        /// The rate asked for.
        fps: Option<u32>,
    },
    /// The composed texture's changed rectangles, at the stream's rate.
    Texture,
}

/// One renderer's setting: viewers with equal settings share a renderer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RenderSettings {
    /// What it makes.
    pub mode: RenderMode,
    /// The image format.
    pub format: ImageFormat,
}

/// What a viewer's hello asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewRequest {
    /// The mode.
    pub mode: ViewMode,
    /// For `texture` and `frame`: the renderer setting.
    pub render: Option<RenderSettings>,
}

/// A hello field that names something the server does not offer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModeError {
    /// The hello's field: `mode`, `size`, `fps` or `format`.
    pub field: &'static str,
    /// What was wrong, and what is allowed.
    pub message: String,
}

impl fmt::Display for ModeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "hello field '{}': {}", self.field, self.message)
    }
}

impl std::error::Error for ModeError {}

impl ViewRequest {
    /// Reads and checks the viewer fields of `hello`.
    pub fn from_hello(hello: &Hello, limits: &Limits) -> Result<ViewRequest, ModeError> {
        let error = |field, message: String| ModeError { field, message };
        let name = hello.mode.as_deref();
        let mode = ViewMode::parse(name)
            .ok_or_else(|| error("mode", format!("'{}': expected fap, texture or frame", name.unwrap_or_default())))?;
        let only_for = |field: &'static str, present: bool, modes: &str| {
            if present { Err(error(field, format!("only mode {modes} takes a {field}"))) } else { Ok(()) }
        };
        match mode {
            ViewMode::Fap => {
                only_for("size", hello.size.is_some(), "frame")?;
                only_for("fps", hello.fps.is_some(), "frame")?;
                only_for("format", hello.format.is_some(), "texture or frame")?;
                return Ok(ViewRequest { mode, render: None });
            }
            ViewMode::Texture => {
                only_for("size", hello.size.is_some(), "frame")?;
                only_for("fps", hello.fps.is_some(), "frame")?;
            }
            ViewMode::Frame => {}
        }
        let format = ImageFormat::parse(hello.format.as_deref()).ok_or_else(|| {
            error("format", format!("'{}': expected jpeg, webp or png", hello.format.as_deref().unwrap_or_default()))
        })?;
        let render_mode = match mode {
            ViewMode::Frame => {
                let size = hello.size.unwrap_or(limits.default_render_size);
                if !(MIN_FRAME_SIZE..=limits.max_render_size).contains(&size) {
                    let max = limits.max_render_size;
                    return Err(error("size", format!("{size}: expected {MIN_FRAME_SIZE} to {max} pixels")));
                }
                if let Some(fps) = hello.fps
                    && !(1..=limits.max_render_fps).contains(&fps)
                {
                    let max = limits.max_render_fps;
                    return Err(error("fps", format!("{fps}: expected 1 to {max} frames a second")));
                }
                RenderMode::Frame { size: frame_size(size, limits.max_render_size), fps: hello.fps }
            }
            _ => RenderMode::Texture,
        };
        Ok(ViewRequest { mode, render: Some(RenderSettings { mode: render_mode, format }) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(json: &str) -> Result<ViewRequest, ModeError> {
        let hello: Hello = serde_json::from_str(json).unwrap();
        ViewRequest::from_hello(&hello, &Limits::default())
    }

    #[test]
    fn hellos_name_their_mode_and_settings_within_the_limits() {
        assert_eq!(request("{}").unwrap(), ViewRequest { mode: ViewMode::Fap, render: None });
        let frame = request(r#"{"mode":"frame"}"#).unwrap();
        let expected = RenderSettings { mode: RenderMode::Frame { size: 256, fps: None }, format: ImageFormat::Jpeg };
        assert_eq!(frame.render, Some(expected));
        let webp = request(r#"{"mode":"frame","size":512,"fps":12,"format":"webp"}"#).unwrap();
        assert_eq!(webp.render.unwrap().mode, RenderMode::Frame { size: 512, fps: Some(12) });
        let texture = request(r#"{"mode":"texture","format":"png"}"#).unwrap();
        assert_eq!(texture.render, Some(RenderSettings { mode: RenderMode::Texture, format: ImageFormat::Png }));
        for (json, field) in [
            (r#"{"mode":"movie"}"#, "mode"),
            (r#"{"mode":"frame","size":5000}"#, "size"),
            (r#"{"mode":"frame","size":2}"#, "size"),
            (r#"{"mode":"frame","fps":0}"#, "fps"),
            (r#"{"mode":"frame","fps":31}"#, "fps"),
            (r#"{"mode":"frame","format":"gif"}"#, "format"),
            (r#"{"mode":"texture","size":64}"#, "size"),
            (r#"{"size":64}"#, "size"),
            (r#"{"format":"png"}"#, "format"),
        ] {
            assert_eq!(request(json).unwrap_err().field, field, "{json}");
        }
        let sized = |size: u32| match request(&format!(r#"{{"mode":"frame","size":{size}}}"#)).unwrap().render {
            Some(RenderSettings { mode: RenderMode::Frame { size, .. }, .. }) => size,
            other => panic!("{other:?}"),
        };
        assert_eq!([16, 17, 100, 256, 257, 1000, 1024].map(sized), [16, 24, 128, 256, 384, 1024, 1024]);
        let e = request(r#"{"mode":"frame","size":5000}"#).unwrap_err();
        assert_eq!(e.to_string(), "hello field 'size': 5000: expected 16 to 1024 pixels");
    }
}
