//! The `.fap` text format: a header line, then two lines per frame (a mask line of 0/1 entries and a
//! value line that starts with the frame number).
//!
//! Real players write it in two dialects ([`Dialect`]), which [`TextDecoder`] tells apart by the
//! length of the first mask line:
//! - **reference** (the MPEG-4 reference codec, Xface, VREng): 68 mask entries; FAP1 as 4 integers
//!   (`select1 select2 blend def`), FAP2 as 6 (`select1 intensity1 select2 intensity2 init_face def`);
//! - **greta**: 69 mask entries (the last is always 0); FAP1 and FAP2 as one integer each.
//!
//! Both readers accept `#` comment lines, blank lines, CRLF, trailing blanks, a header name with
//! spaces (fps and frame count are the last two tokens), frame numbers that jump, and float values
//! (rounded to the nearest integer and counted in [`FapFile::rounded_values`]).

mod decoder;
mod error;
mod writer;

pub use decoder::{ParseOptions, TextDecoder, parse};
pub use error::{TextError, TextErrorKind};
pub use writer::{Numbering, WriteError, WriteOptions, header_count, write};

use crate::model::frame::{FapFrame, FrameRate};

/// The two syntaxes real `.fap` files come in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dialect {
    /// 68-entry masks, FAP1 as 4 integers and FAP2 as 6: the reference codec, Xface and VREng.
    Reference,
    /// 69-entry masks, FAP1 and FAP2 as one integer each: Greta.
    Greta,
}

impl Dialect {
    /// How many entries a mask line holds.
    pub fn mask_len(self) -> usize {
        match self {
            Dialect::Reference => 68,
            Dialect::Greta => 69,
        }
    }

    /// The lower-case name used on the command line and in `inspect` output.
    pub fn name(self) -> &'static str {
        match self {
            Dialect::Reference => "reference",
            Dialect::Greta => "greta",
        }
    }

    /// Parses `reference` (also `xface`, `vreng`) or `greta`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "reference" | "xface" | "vreng" => Some(Dialect::Reference),
            "greta" => Some(Dialect::Greta),
            _ => None,
        }
    }
}

/// How lines end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum LineEnding {
    /// `\n`.
    #[default]
    Lf,
    /// `\r\n`, as Xface writes.
    CrLf,
}

/// The header line: `version name fps frame_count`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FapHeader {
    /// The version token as written (`2.1`, `2.2`).
    pub version: String,
    /// The name: everything between the version and the fps, single-spaced (may be empty).
    pub name: String,
    /// Frames per second.
    pub fps: FrameRate,
    /// The frame count the header declares (real files do not always hold that many).
    pub declared_frames: u64,
}

impl FapHeader {
    /// A header for `frames` frames at `fps`, version 2.1.
    pub fn new(name: &str, fps: FrameRate, frames: u64) -> Self {
        FapHeader { version: "2.1".into(), name: name.into(), fps, declared_frames: frames }
    }
}

/// A whole parsed `.fap` file.
#[derive(Clone, Debug, PartialEq)]
pub struct FapFile {
    /// The header line.
    pub header: FapHeader,
    /// The dialect found (or forced).
    pub dialect: Dialect,
    /// The line ending of the first line.
    pub line_ending: LineEnding,
    /// The frames in file order.
    pub frames: Vec<FapFrame>,
    /// How many values were written as non-integral floats and rounded.
    pub rounded_values: u64,
}
