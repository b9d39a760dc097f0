//! Writes frames as `.fap` text in either dialect.

use std::fmt::{self, Write as _};

use super::{Dialect, FapHeader, LineEnding};
use crate::model::frame::FapFrame;
use crate::model::high_level::{Expression, Viseme};

/// How to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// The dialect (default: reference, which every player reads).
    pub dialect: Dialect,
    /// Line ends (default: LF).
    pub line_ending: LineEnding,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions { dialect: Dialect::Reference, line_ending: LineEnding::Lf }
    }
}

/// A frame the chosen dialect cannot express.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WriteError {
    /// Greta writes FAP1/FAP2 as one integer: only a single viseme or expression at full weight fits.
    GretaHighLevel {
        /// The frame number.
        frame: u32,
        /// 1 or 2.
        fap: u8,
    },
    /// Frame numbers must increase for every reader to accept the file.
    FrameOrder {
        /// The number that is not above its predecessor.
        frame: u32,
    },
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::GretaHighLevel { frame, fap } => write!(
                f,
                "frame {frame}: the greta dialect writes FAP{fap} as one integer and cannot hold this blend; use the reference dialect"
            ),
            WriteError::FrameOrder { frame } => write!(f, "frame {frame}: frame numbers must increase"),
        }
    }
}

impl std::error::Error for WriteError {}

/// Writes a header and frames. In the reference dialect white space in the name becomes `_`,
/// since the reference reader and Xface read the name as one token.
pub fn write(header: &FapHeader, frames: &[FapFrame], options: &WriteOptions) -> Result<String, WriteError> {
    let eol = match options.line_ending {
        LineEnding::Lf => "\n",
        LineEnding::CrLf => "\r\n",
    };
    let name = match options.dialect {
        Dialect::Reference if header.name.is_empty() => "facecast".to_string(),
        Dialect::Reference => header.name.split_whitespace().collect::<Vec<_>>().join("_"),
        Dialect::Greta => header.name.clone(),
    };
    let mut out = String::with_capacity(64 + frames.len() * 300);
    let _ = write!(out, "{} {} {} {}{eol}", header.version, name, header.fps, frames.len());
    let mut last: Option<u32> = None;
    for frame in frames {
        if last.is_some_and(|l| frame.number <= l) {
            return Err(WriteError::FrameOrder { frame: frame.number });
        }
        last = Some(frame.number);
        for n in 1..=68u8 {
            out.push_str(if frame.mask.contains(n) { "1" } else { "0" });
            out.push(' ');
        }
        if options.dialect == Dialect::Greta {
            out.push_str("0 ");
        }
        out.pop();
        out.push_str(eol);
        let _ = write!(out, "{}", frame.number);
        for n in frame.mask.iter() {
            match (n, options.dialect) {
                (1, Dialect::Reference) => {
                    let v = frame.viseme;
                    let _ = write!(out, " {} {} {} {}", v.select1, v.select2, v.blend, u8::from(v.def));
                }
                (2, Dialect::Reference) => {
                    let e = frame.expression;
                    let _ = write!(
                        out,
                        " {} {} {} {} {} {}",
                        e.select1,
                        e.intensity1,
                        e.select2,
                        e.intensity2,
                        u8::from(e.init_face),
                        u8::from(e.def)
                    );
                }
                (1, Dialect::Greta) => {
                    if frame.viseme != Viseme::greta(frame.viseme.select1) {
                        return Err(WriteError::GretaHighLevel { frame: frame.number, fap: 1 });
                    }
                    let _ = write!(out, " {}", frame.viseme.select1);
                }
                (2, Dialect::Greta) => {
                    if frame.expression != Expression::greta(frame.expression.select1) {
                        return Err(WriteError::GretaHighLevel { frame: frame.number, fap: 2 });
                    }
                    let _ = write!(out, " {}", frame.expression.select1);
                }
                _ => {
                    let _ = write!(out, " {}", frame.values[usize::from(n) - 1]);
                }
            }
        }
        out.push_str(eol);
    }
    Ok(out)
}
