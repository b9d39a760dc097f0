//! The command line: clap definitions and dispatch.

pub mod fap;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// facecast plays and serves MPEG-4 face animation.
#[derive(Debug, Parser)]
#[command(name = "facecast", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Read, convert and compare FAP files (.fap text, .fba MPEG-4 bitstream, .fcs stream file).
    #[command(subcommand)]
    Fap(fap::FapCommand),
}

/// Runs the parsed command; `Err` is a one-line message for stderr (exit code 2).
pub fn run(cli: Cli) -> Result<ExitCode, String> {
    match cli.command {
        Command::Fap(cmd) => fap::run(cmd),
    }
}
