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
    /// Which numbers the frames are written with (default: their own).
    pub numbering: Numbering,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions { dialect: Dialect::Reference, line_ending: LineEnding::Lf, numbering: Numbering::Keep }
    }
}

/// Which numbers the frames are written with. Either way the header's frame count is one above
/// the last number written, so every number is below it: Xface's reader allocates `count` frames
/// and stores each frame at its number, and the reference encoder reads frames by number up to
/// `count`. Gaps are kept and counted: frames 0, 5, 9 declare 10.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Numbering {
    /// Each frame keeps its number (which is its time, `number / fps`), so the file reads back to
    /// the same frames. Frames 1..=52 declare 53.
    #[default]
    Keep,
    /// Every number less the first frame's, so the file starts at 0 (gaps kept, times shifted):
    /// frames 1..=52 become 0..=51 and declare 52. For a clip cut from late in a stream, whose
    /// kept numbers would make a reader allocate all the frames before it.
    FromZero,
}

impl Numbering {
    /// What is subtracted from each frame number.
    fn offset(self, frames: &[FapFrame]) -> u32 {
        match (self, frames.first()) {
            (Numbering::FromZero, Some(first)) => first.number,
            _ => 0,
        }
    }
}

/// The frame count a header declares for `frames` written with `numbering`: one above the last
/// number written (0 when there are none), which counts the gaps between numbers as frames.
pub fn header_count(frames: &[FapFrame], numbering: Numbering) -> u64 {
    let offset = numbering.offset(frames);
    frames.last().map_or(0, |last| u64::from(last.number.saturating_sub(offset)) + 1)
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
/// since the reference reader and Xface read the name as one token. The header's frame count is
/// [`header_count`] (`header.declared_frames` is not used); frame numbers are as
/// [`WriteOptions::numbering`] says.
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
    // Checked first: the count and the renumbering both rest on rising numbers.
    for pair in frames.windows(2) {
        if pair[1].number <= pair[0].number {
            return Err(WriteError::FrameOrder { frame: pair[1].number });
        }
    }
    let offset = options.numbering.offset(frames);
    let count = header_count(frames, options.numbering);
    let mut out = String::with_capacity(64 + frames.len() * 300);
    let _ = write!(out, "{} {} {} {count}{eol}", header.version, name, header.fps);
    for frame in frames {
        for n in 1..=68u8 {
            out.push_str(if frame.mask.contains(n) { "1" } else { "0" });
            out.push(' ');
        }
        if options.dialect == Dialect::Greta {
            out.push_str("0 ");
        }
        out.pop();
        out.push_str(eol);
        let _ = write!(out, "{}", frame.number - offset);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::text::{ParseOptions, parse};

    /// A reference-dialect file numbered from 1, as VREng writes them: three frames, 1..=3, moving
    /// FAP31 (raise_l_i_eyebrow) and FAP51 (lower_t_midlip_o).
    fn numbered_from_one() -> String {
        let mask =
            |on: &[usize]| (1..=68).map(|n| if on.contains(&n) { "1" } else { "0" }).collect::<Vec<_>>().join(" ");
        let m = mask(&[31, 51]);
        format!("2.1 joy.fap 10 3\n{m}\n1 0 0\n{m}\n2 19 -14\n{m}\n3 38 -23\n")
    }

    fn numbers(text: &str) -> (u64, Vec<u32>) {
        let file = parse(text.as_bytes(), &ParseOptions::default()).unwrap();
        (file.header.declared_frames, file.frames.iter().map(|f| f.number).collect())
    }

    #[test]
    fn a_file_numbered_from_one_declares_one_above_its_last_number_and_reads_back_the_same() {
        let file = parse(numbered_from_one().as_bytes(), &ParseOptions::default()).unwrap();
        let written = write(&file.header, &file.frames, &WriteOptions::default()).unwrap();
        let (count, written_numbers) = numbers(&written);
        assert_eq!(count, 4, "{written}");
        assert!(written_numbers.iter().all(|&n| u64::from(n) < count), "{written_numbers:?} against {count}");
        let back = parse(written.as_bytes(), &ParseOptions::default()).unwrap();
        assert_eq!(back.frames, file.frames);
        assert_eq!(written_numbers, [1, 2, 3]);
    }

    #[test]
    fn from_zero_shifts_every_number_by_the_first_and_declares_the_span() {
        let file = parse(numbered_from_one().as_bytes(), &ParseOptions::default()).unwrap();
        let options = WriteOptions { numbering: Numbering::FromZero, ..WriteOptions::default() };
        let written = write(&file.header, &file.frames, &options).unwrap();
        assert_eq!(numbers(&written), (3, vec![0, 1, 2]));
        let back = parse(written.as_bytes(), &ParseOptions::default()).unwrap();
        for (a, b) in file.frames.iter().zip(&back.frames) {
            assert_eq!((a.mask, a.values), (b.mask, b.values));
        }
    }

    #[test]
    fn gaps_are_kept_and_counted() {
        let mut frames = [FapFrame::default(); 3];
        for (f, n) in frames.iter_mut().zip([3, 8, 12]) {
            f.number = n;
        }
        let header = FapHeader::new("gaps", crate::FrameRate::per_second(25), 3);
        assert_eq!(numbers(&write(&header, &frames, &WriteOptions::default()).unwrap()), (13, vec![3, 8, 12]));
        let options = WriteOptions { numbering: Numbering::FromZero, ..WriteOptions::default() };
        assert_eq!(numbers(&write(&header, &frames, &options).unwrap()), (10, vec![0, 5, 9]));
        assert_eq!(header_count(&[], Numbering::Keep), 0);
        assert_eq!(header_count(&frames[2..], Numbering::FromZero), 1);
    }

    #[test]
    fn a_file_numbered_from_zero_without_gaps_is_written_as_before() {
        let mut frames = [FapFrame::default(); 4];
        for (n, f) in frames.iter_mut().enumerate() {
            f.number = n as u32;
        }
        let header = FapHeader::new("plain", crate::FrameRate::per_second(25), 4);
        for numbering in [Numbering::Keep, Numbering::FromZero] {
            let options = WriteOptions { numbering, ..WriteOptions::default() };
            assert_eq!(numbers(&write(&header, &frames, &options).unwrap()), (4, vec![0, 1, 2, 3]));
        }
    }

    #[test]
    fn falling_numbers_are_refused_before_anything_is_written() {
        let mut frames = [FapFrame::default(); 2];
        frames[0].number = 5;
        frames[1].number = 2;
        let header = FapHeader::new("x", crate::FrameRate::per_second(25), 2);
        let options = WriteOptions { numbering: Numbering::FromZero, ..WriteOptions::default() };
        assert_eq!(write(&header, &frames, &options), Err(WriteError::FrameOrder { frame: 2 }));
        assert_eq!(header_count(&frames, Numbering::FromZero), 1, "no overflow on bad input");
    }
}
