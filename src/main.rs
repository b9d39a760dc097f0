//! `facecast`: one binary for MPEG-4 face animation. Subcommands live in `commands/`, one folder per
//! subcommand family; this file only parses the command line and maps errors to exit codes.
#![forbid(unsafe_code)]

mod commands;
mod out;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = commands::Cli::parse();
    match commands::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(2)
        }
    }
}
