//! `facecast peri …`: build PERIs into a face folder.

mod build;

use std::process::ExitCode;

use clap::Subcommand;

pub use build::BuildArgs;

/// The `peri` subcommands.
#[derive(Debug, Subcommand)]
pub enum PeriCommand {
    /// Build a PERI from a neutral and an expressive image (both already aligned to the face's
    /// texture, same size) with the paper's five steps, and add it to a face folder: writes
    /// peris/NAME.png (and NAME_side.png) and the entry in face.json.
    Build(Box<BuildArgs>),
}

/// Runs one `peri` subcommand.
pub fn run(cmd: PeriCommand) -> Result<ExitCode, String> {
    match cmd {
        PeriCommand::Build(args) => build::run(*args),
    }
}
