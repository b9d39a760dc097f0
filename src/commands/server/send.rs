//! `facecast send`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use facecast_client::PublishOptions;
use fap_codec::FrameRate;

use crate::commands::fap::load;
use crate::out::outln;

/// `facecast send` arguments.
#[derive(Debug, Args)]
pub struct SendArgs {
    /// The FAP file to publish (.fap, .fba, .fcs or a Live Link Face CSV take).
    file: PathBuf,
    /// The server, as http://HOST:PORT.
    #[arg(long)]
    url: String,
    /// The room to join.
    #[arg(long)]
    room: String,
    /// The room's join token.
    #[arg(long)]
    token: String,
    /// The name to publish under (default: the file's name without its extension).
    #[arg(long)]
    name: Option<String>,
    /// Start again after the last frame, until interrupted.
    #[arg(long = "loop")]
    looping: bool,
    /// Send at this many frames per second instead of the file's rate (the frames keep their times).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    fps: Option<u32>,
}

/// Publishes the file; exit 0 when every frame went out and none was refused.
pub fn run(args: SendArgs) -> Result<ExitCode, String> {
    let loaded = load::load(&args.file)?;
    let name = match args.name {
        Some(n) => n,
        None => args.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
    };
    let options = PublishOptions {
        name: name.clone(),
        token: args.token,
        model: None,
        fps: args.fps.map(FrameRate::per_second),
        looping: args.looping,
        max_loops: None,
    };
    let runtime = super::runtime()?;
    let report = runtime
        .block_on(facecast_client::publish(&args.url, &args.room, &loaded.frames, loaded.header.fps, &options))
        .map_err(|e| format!("{}: {e}", args.file.display()))?;
    outln!("sent {} frames to room {} as {name}", report.frames_sent, args.room);
    match report.errors.as_slice() {
        [] => Ok(ExitCode::SUCCESS),
        [only] => Err(format!("{}: the server refused: {only}", args.file.display())),
        [first, rest @ ..] => {
            Err(format!("{}: the server refused: {first} (and {} more)", args.file.display(), rest.len()))
        }
    }
}
