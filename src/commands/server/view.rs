//! `facecast view`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, ValueEnum};
use facecast_client::{ImageFormat, ImageKind, ViewMode, ViewOptions, ViewSettings};
use fap_codec::text::{Dialect, FapHeader, Numbering};

use crate::commands::fap::load::{self, Format};
use crate::out::outln;

/// `facecast view` arguments.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The server, as http://HOST:PORT.
    #[arg(long)]
    url: String,
    /// The room to watch.
    #[arg(long)]
    room: String,
    /// Whose stream to collect (may be left out when the room has one stream, or gets its first).
    #[arg(long, value_name = "NAME")]
    stream: Option<String>,
    /// How the faces come: fap (the stream itself), texture (the stream and the PERI-composed
    /// texture as changed rectangles) or frame (whole frames rendered by the server).
    #[arg(long, value_enum, default_value_t = ModeArg::Fap)]
    mode: ModeArg,
    /// frame mode: the images' side in pixels (the server's default and limit apply).
    #[arg(long, value_name = "PX")]
    size: Option<u32>,
    /// frame mode: the most images a second.
    #[arg(long, value_name = "N")]
    fps: Option<u32>,
    /// texture and frame modes: the image format.
    #[arg(long, value_enum)]
    format: Option<FormatArg>,
    /// Stop after this many frames (frame mode: images; texture mode: frames, and not before the
    /// whole texture came; default: when the participant leaves).
    #[arg(long, value_name = "N")]
    frames: Option<usize>,
    /// Write the frames here (.fap, .fba or .fcs, by extension) instead of listing them. In the
    /// texture and frame modes, a folder for the images (NNNNN-frame.jpg, NNNNN-key.jpg,
    /// NNNNN-patch-X-Y.jpg, or .webp, .png, by frame number), with the texture mode's frames as stream.fap in it.
    #[arg(long, value_name = "FILE|DIR")]
    out: Option<PathBuf>,
    /// The view token of a private room.
    #[arg(long)]
    token: Option<String>,
    /// Give up after this many seconds without the stream's first frame.
    #[arg(long, value_name = "SECONDS")]
    wait: Option<u64>,
}

/// Viewer modes on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// The FAP stream's packets, decoded here.
    Fap,
    /// The packets and the PERI-composed texture's changed rectangles.
    Texture,
    /// Whole frames rendered by the server.
    Frame,
}

/// Image formats on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// JPEG.
    Jpeg,
    /// Lossless WebP.
    Webp,
    /// PNG.
    Png,
}

/// The hello fields for a mode given on the command line.
pub fn view_mode(mode: ModeArg, size: Option<u32>, fps: Option<u32>, format: Option<FormatArg>) -> ViewSettings {
    let mode = match mode {
        ModeArg::Fap => ViewMode::Fap,
        ModeArg::Texture => ViewMode::Texture,
        ModeArg::Frame => ViewMode::Frame,
    };
    let format = format.map(|f| match f {
        FormatArg::Jpeg => ImageFormat::Jpeg,
        FormatArg::Webp => ImageFormat::Webp,
        FormatArg::Png => ImageFormat::Png,
    });
    ViewSettings { mode, size, fps, format }
}

/// Watches the room and writes or lists what one stream brings.
pub fn run(args: ViewArgs) -> Result<ExitCode, String> {
    let rendered = args.mode != ModeArg::Fap;
    let format = match (&args.out, rendered) {
        (Some(path), false) => Some(Format::from_extension(path)?),
        _ => None,
    };
    let mode = view_mode(args.mode, args.size, args.fps, args.format);
    let options = ViewOptions {
        token: args.token,
        stream: args.stream,
        frames: args.frames,
        timeout: args.wait.map(Duration::from_secs),
        mode,
    };
    let runtime = super::runtime()?;
    let viewed = runtime
        .block_on(facecast_client::view(&args.url, &args.room, &options))
        .map_err(|e| format!("{}: {e}", args.url))?;
    let write_frames = |path: &std::path::Path, format: Format| -> Result<(), String> {
        let header = FapHeader::new(&viewed.name, viewed.fps, viewed.frames.len() as u64);
        let bytes = load::encode(format, &header, &viewed.frames, Dialect::Reference, Numbering::Keep, 0)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        std::fs::write(path, bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))
    };
    match (args.out, format) {
        (Some(dir), None) => {
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
            for image in &viewed.images {
                let ext = if image.format == ImageFormat::Jpeg { "jpg" } else { image.format.as_str() };
                let name = match image.kind {
                    ImageKind::Frame => format!("{:05}-frame.{ext}", image.frame),
                    ImageKind::TextureKey => format!("{:05}-key.{ext}", image.frame),
                    ImageKind::TexturePatch => {
                        format!("{:05}-patch-{}-{}.{ext}", image.frame, image.rect[0], image.rect[1])
                    }
                };
                let path = dir.join(name);
                std::fs::write(&path, &image.bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
            }
            if args.mode == ModeArg::Texture {
                write_frames(&dir.join("stream.fap"), Format::Text)?;
            }
            outln!("wrote {} images of {} to {}", viewed.images.len(), viewed.name, dir.display());
        }
        (Some(path), Some(format)) => {
            write_frames(&path, format)?;
            outln!("wrote {} frames of {} to {}", viewed.frames.len(), viewed.name, path.display());
        }
        (None, _) => {
            for f in &viewed.frames {
                outln!("{} {} µs {} FAPs", f.number, f.time_us, f.mask.len());
            }
            for i in &viewed.images {
                outln!(
                    "image {:?} frame {} {}×{} at ({}, {}) {} bytes",
                    i.kind,
                    i.frame,
                    i.rect[2],
                    i.rect[3],
                    i.rect[0],
                    i.rect[1],
                    i.bytes.len()
                );
            }
            match viewed.images.len() {
                0 => outln!("{} frames of {}", viewed.frames.len(), viewed.name),
                n => outln!("{} frames and {n} images of {}", viewed.frames.len(), viewed.name),
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
