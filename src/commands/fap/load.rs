//! Reading any FAP file into frames, and writing frames in any format: the one place that knows
//! which codec goes with which file.

use std::path::Path;

use face_capture::GapPolicy;
use face_capture::livelink::csv;
use fap_codec::text::{self, Dialect, FapHeader, LineEnding, Numbering, ParseOptions, WriteOptions};
use fap_codec::{FapFrame, FrameRate, fba, wire};

/// The three file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.fap` text.
    Text,
    /// `.fba` MPEG-4 bitstream.
    Fba,
    /// `.fcs` facecast stream file.
    Stream,
    /// A Live Link Face CSV take (read only).
    LiveLink,
}

impl Format {
    /// The format an output path asks for, by its extension.
    pub fn from_extension(path: &Path) -> Result<Format, String> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("fap") => Ok(Format::Text),
            Some("fba") => Ok(Format::Fba),
            Some("fcs") => Ok(Format::Stream),
            _ => Err(format!(
                "{}: expected a file name ending in .fap, .fba or .fcs, found '{}'",
                path.display(),
                path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()
            )),
        }
    }

    /// The format of file content, by its first bytes.
    fn sniff(bytes: &[u8]) -> Format {
        if csv::sniff(bytes) {
            Format::LiveLink
        } else if bytes.starts_with(&[0, 0, 1, 0xBA]) {
            Format::Fba
        } else if bytes.starts_with(wire::MAGIC) {
            Format::Stream
        } else {
            Format::Text
        }
    }
}

/// A file read into frames, with what its format told about it.
#[derive(Debug)]
pub struct Loaded {
    /// The format found.
    pub format: Format,
    /// For text files: the dialect.
    pub dialect: Option<Dialect>,
    /// For text files: the line ending.
    pub line_ending: Option<LineEnding>,
    /// The header: read from text files, made up (name, fps, count) for the others.
    pub header: FapHeader,
    /// Whether `header.version` came from the file.
    pub has_version: bool,
    /// The frames.
    pub frames: Vec<FapFrame>,
    /// Non-integral text values that were rounded.
    pub rounded_values: u64,
    /// The file's size in bytes.
    pub size: usize,
    /// For Live Link takes: what the take held besides its frames.
    pub take: Option<TakeInfo>,
}

/// What a Live Link Face take says about itself, and what reading it made up.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TakeInfo {
    /// The count column as spelled.
    pub count_column: String,
    /// The rate the timecodes count at.
    pub timecode_rate: u32,
    /// Whether the take was too short to show it (60, the app's, was assumed).
    pub timecode_rate_assumed: bool,
    /// Rows in the file.
    pub rows: usize,
    /// Rows where the face was lost: the last face held, then eased to neutral.
    pub lost_rows: usize,
    /// Frame numbers no row had (the app dropped them), filled the same way.
    pub dropped_frames: usize,
    /// Lost or dropped frames not written: the face was away long enough to reach neutral.
    pub skipped_frames: usize,
    /// Whether the take has head rotations (not all 0).
    pub head_rotation: bool,
    /// Whether the take has eye rotations (not all 0).
    pub eye_rotation: bool,
}

/// Reads and decodes `path`; errors are one line naming the file and the place.
pub fn load(path: &Path) -> Result<Loaded, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let size = bytes.len();
    let stem = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    match Format::sniff(&bytes) {
        Format::Text => {
            let file = text::parse(&bytes, &ParseOptions::default()).map_err(|e| format!("{}:{e}", path.display()))?;
            Ok(Loaded {
                format: Format::Text,
                dialect: Some(file.dialect),
                line_ending: Some(file.line_ending),
                header: file.header,
                has_version: true,
                frames: file.frames,
                rounded_values: file.rounded_values,
                size,
                take: None,
            })
        }
        Format::Fba => {
            let stream = fba::decode(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(Loaded {
                format: Format::Fba,
                dialect: None,
                line_ending: None,
                header: FapHeader::new(&stem, stream.fps, stream.frames.len() as u64),
                has_version: false,
                frames: stream.frames,
                rounded_values: 0,
                size,
                take: None,
            })
        }
        Format::Stream => {
            let file = wire::decode_file(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            let name = if file.name.is_empty() { stem } else { file.name };
            Ok(Loaded {
                format: Format::Stream,
                dialect: None,
                line_ending: None,
                header: FapHeader::new(&name, file.fps, file.frames.len() as u64),
                has_version: false,
                frames: file.frames,
                rounded_values: 0,
                size,
                take: None,
            })
        }
        Format::LiveLink => {
            let take = csv::parse(&bytes).map_err(|e| format!("{}:{e}", path.display()))?;
            let made = take.frames(&GapPolicy::STANDARD);
            let info = TakeInfo {
                count_column: take.count_column.clone(),
                timecode_rate: take.timecode_rate,
                timecode_rate_assumed: take.timecode_rate_assumed,
                rows: take.rows.len(),
                lost_rows: made.lost,
                dropped_frames: made.dropped,
                skipped_frames: made.skipped,
                head_rotation: take.head_rotation,
                eye_rotation: take.eye_rotation,
            };
            let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            Ok(Loaded {
                format: Format::LiveLink,
                dialect: None,
                line_ending: None,
                header: FapHeader::new(&stem, take.fps, made.frames.len() as u64),
                has_version: false,
                frames: made.frames,
                rounded_values: 0,
                size,
                take: Some(info),
            })
        }
    }
}

/// Encodes frames as `format`. `quant` 0 is lossless; `dialect` and `numbering` apply to text.
pub fn encode(
    format: Format,
    header: &FapHeader,
    frames: &[FapFrame],
    dialect: Dialect,
    numbering: Numbering,
    quant: u8,
) -> Result<Vec<u8>, String> {
    match format {
        Format::Text => {
            let opts = WriteOptions { dialect, numbering, ..WriteOptions::default() };
            text::write(header, frames, &opts).map(String::into_bytes).map_err(|e| e.to_string())
        }
        Format::Fba => {
            let opts = fba::FbaOptions { fap_quant: quant, fps: header.fps, ..fba::FbaOptions::default() };
            fba::encode(frames, &opts).map_err(|e| format!("cannot write .fba: {e}"))
        }
        Format::LiveLink => Err("Live Link Face CSV is read, not written: write .fap, .fba or .fcs".to_string()),
        Format::Stream => {
            let opts = wire::WireOptions { quant, ..wire::WireOptions::default() };
            wire::encode_file(&header.name, header.fps, frames, opts).map_err(|e| format!("cannot write .fcs: {e}"))
        }
    }
}

/// The bits a format spends per frame on these frames, and what that is in kbit/s at `fps`.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Rate {
    /// Total bytes.
    pub bytes: usize,
    /// Bits per frame.
    pub bits_per_frame: f64,
    /// Kilobits per second at the file's frame rate.
    pub kbit_per_s: f64,
}

impl Rate {
    /// The rate of `bytes` over `frames` frames at `fps`.
    pub fn of(bytes: usize, frames: usize, fps: FrameRate) -> Rate {
        let bpf = if frames == 0 { 0.0 } else { bytes as f64 * 8.0 / frames as f64 };
        Rate { bytes, bits_per_frame: bpf, kbit_per_s: bpf * fps.as_f64() / 1000.0 }
    }
}
