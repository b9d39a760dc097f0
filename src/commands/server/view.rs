//! `facecast view`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, ValueEnum};
use facecast_client::ViewOptions;
use fap_codec::text::{Dialect, FapHeader};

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
    /// How the faces come: fap (the stream itself). The server also serves texture and frame
    /// viewers (docs/protocol.md); this command collects fap only so far.
    #[arg(long, value_enum, default_value_t = ModeArg::Fap)]
    mode: ModeArg,
    /// Stop after this many frames (default: when the participant leaves).
    #[arg(long, value_name = "N")]
    frames: Option<usize>,
    /// Write the frames here (.fap, .fba or .fcs, by extension) instead of listing them.
    #[arg(long, value_name = "FILE")]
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
}

/// Watches the room and writes or lists what one stream brings.
pub fn run(args: ViewArgs) -> Result<ExitCode, String> {
    let ModeArg::Fap = args.mode;
    let format = args.out.as_deref().map(Format::from_extension).transpose()?;
    let options = ViewOptions {
        token: args.token,
        stream: args.stream,
        frames: args.frames,
        timeout: args.wait.map(Duration::from_secs),
    };
    let runtime = super::runtime()?;
    let viewed = runtime
        .block_on(facecast_client::view(&args.url, &args.room, &options))
        .map_err(|e| format!("{}: {e}", args.url))?;
    match (args.out, format) {
        (Some(path), Some(format)) => {
            let header = FapHeader::new(&viewed.name, viewed.fps, viewed.frames.len() as u64);
            let bytes = load::encode(format, &header, &viewed.frames, Dialect::Reference, 0)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            std::fs::write(&path, bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
            outln!("wrote {} frames of {} to {}", viewed.frames.len(), viewed.name, path.display());
        }
        _ => {
            for f in &viewed.frames {
                outln!("{} {} µs {} FAPs", f.number, f.time_us, f.mask.len());
            }
            outln!("{} frames of {}", viewed.frames.len(), viewed.name);
        }
    }
    Ok(ExitCode::SUCCESS)
}
