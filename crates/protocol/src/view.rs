//! How a viewer asks for the faces (`docs/protocol.md`, "WebSocket sessions"): the mode, and for
//! the rendered modes the image format and the frame sizes a `size` snaps to.

/// A viewer's `mode`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ViewMode {
    /// Each stream's packets; the viewer draws the faces itself. The default.
    #[default]
    Fap,
    /// The packets (for geometry) and the PERI-composed texture: once whole, then what changes.
    Texture,
    /// Whole frames the server draws, no packets.
    Frame,
}

impl ViewMode {
    /// Every mode, in the documented order.
    pub const ALL: [ViewMode; 3] = [ViewMode::Fap, ViewMode::Texture, ViewMode::Frame];

    /// Its name in hellos.
    pub fn as_str(self) -> &'static str {
        match self {
            ViewMode::Fap => "fap",
            ViewMode::Texture => "texture",
            ViewMode::Frame => "frame",
        }
    }

    /// The mode a hello names (`None`: `fap`); `None` for a name the protocol does not have.
    pub fn parse(name: Option<&str>) -> Option<ViewMode> {
        let name = name.unwrap_or("fap");
        ViewMode::ALL.into_iter().find(|m| m.as_str() == name)
    }

    /// Whether its viewers get the streams' packets (`fap` and `texture`).
    pub fn gets_packets(self) -> bool {
        !matches!(self, ViewMode::Frame)
    }
}

/// An image format a `texture` or `frame` viewer can ask for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ImageFormat {
    /// Lossy, at `limits.jpeg_quality`; the default.
    #[default]
    Jpeg,
    /// Lossless WebP.
    Webp,
    /// PNG.
    Png,
}

impl ImageFormat {
    /// Every format, by code.
    pub const ALL: [ImageFormat; 3] = [ImageFormat::Jpeg, ImageFormat::Webp, ImageFormat::Png];

    /// Its name in hellos.
    pub fn as_str(self) -> &'static str {
        match self {
            ImageFormat::Jpeg => "jpeg",
            ImageFormat::Webp => "webp",
            ImageFormat::Png => "png",
        }
    }

    /// The format a hello names (`None`: JPEG); `None` for a name the protocol does not have.
    pub fn parse(name: Option<&str>) -> Option<ImageFormat> {
        let name = name.unwrap_or("jpeg");
        ImageFormat::ALL.into_iter().find(|f| f.as_str() == name)
    }

    /// Its code in image data frames.
    pub fn code(self) -> u8 {
        match self {
            ImageFormat::Jpeg => 1,
            ImageFormat::Webp => 2,
            ImageFormat::Png => 3,
        }
    }

    /// The format of a code.
    pub fn from_code(code: u8) -> Option<ImageFormat> {
        ImageFormat::ALL.into_iter().find(|f| f.code() == code)
    }

    /// Its media type (`image/jpeg`, …).
    pub fn media_type(self) -> &'static str {
        match self {
            ImageFormat::Jpeg => "image/jpeg",
            ImageFormat::Webp => "image/webp",
            ImageFormat::Png => "image/png",
        }
    }
}

/// The smallest `size` a `frame` viewer may ask for.
pub const MIN_FRAME_SIZE: u32 = 16;

/// The sizes a `frame` renderer draws: a `size` asked for snaps up to the next of these (within
/// `max_render_size`, which is the largest), so that viewers asking for nearby sizes share one
/// renderer and a stream has at most this many `frame` sizes drawn for a format and rate.
pub const FRAME_SIZES: [u32; 13] = [16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024];

/// The size drawn for a viewer asking for `asked` (`MIN_FRAME_SIZE..=max`): the smallest of
/// [`FRAME_SIZES`] at least `asked`, or `max` when none of them within `max` is.
pub fn frame_size(asked: u32, max: u32) -> u32 {
    FRAME_SIZES.into_iter().find(|&s| s >= asked && s <= max).unwrap_or(max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_codes_round_trip() {
        for mode in ViewMode::ALL {
            assert_eq!(ViewMode::parse(Some(mode.as_str())), Some(mode));
        }
        assert_eq!((ViewMode::parse(None), ViewMode::parse(Some("movie"))), (Some(ViewMode::Fap), None));
        for format in ImageFormat::ALL {
            assert_eq!(ImageFormat::parse(Some(format.as_str())), Some(format));
            assert_eq!(ImageFormat::from_code(format.code()), Some(format));
        }
        assert_eq!((ImageFormat::parse(None), ImageFormat::parse(Some("gif"))), (Some(ImageFormat::Jpeg), None));
        assert_eq!(ImageFormat::from_code(0), None);
    }

    #[test]
    fn sizes_snap_up_within_the_maximum() {
        let snapped = [16, 17, 100, 256, 257, 1000, 1024].map(|s| frame_size(s, 1024));
        assert_eq!(snapped, [16, 24, 128, 256, 384, 1024, 1024]);
        assert_eq!((frame_size(300, 300), frame_size(200, 300), frame_size(20, 20)), (300, 256, 20));
    }
}
