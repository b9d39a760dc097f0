//! `facecast fap …`: inspect, convert and diff FAP files in any supported format.

mod convert;
mod diff;
mod inspect;
pub(crate) mod load;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Subcommand, ValueEnum};

/// The `fap` subcommands.
#[derive(Debug, Subcommand)]
pub enum FapCommand {
    /// Show a file's dialect, header, FAPs, value ranges and its size in every format.
    Inspect {
        /// A .fap, .fba or .fcs file, or a Live Link Face CSV take.
        file: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Convert between .fap, .fba and .fcs (and from Live Link Face CSV takes), chosen by the output's
    /// extension; lossless unless --quant.
    Convert {
        /// The input file (.fap, .fba, .fcs or a Live Link Face .csv take; recognised from its content).
        input: PathBuf,
        /// The output file: .fap, .fba or .fcs.
        output: PathBuf,
        /// Text dialect for .fap output.
        #[arg(long, value_enum, default_value_t = DialectArg::Reference)]
        dialect: DialectArg,
        /// Quantise (1..=31; step = the FAP's QP × N) for .fba or .fcs output.
        #[arg(long, value_parser = clap::value_parser!(u8).range(1..=31))]
        quant: Option<u8>,
        /// For .fap output: number the frames from 0 (each number less the first's; gaps kept)
        /// instead of keeping their numbers. Either way the header's frame count is the last
        /// number written + 1, so every frame number is below it (Xface stores frame n at index n).
        #[arg(long)]
        renumber: bool,
    },
    /// Compare two FAP files frame by frame; exit 0 only when every value is within the tolerance.
    Diff {
        /// The first file.
        a: PathBuf,
        /// The second file.
        b: PathBuf,
        /// The largest difference allowed per value, in FAP units.
        #[arg(long, default_value_t = 0.0)]
        tolerance: f64,
    },
}

/// `.fap` dialects on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DialectArg {
    /// 68-entry masks, FAP1 as 4 integers, FAP2 as 6 (reference codec, Xface, VREng).
    Reference,
    /// 69-entry masks, FAP1 and FAP2 as one integer (Greta).
    Greta,
}

/// Runs one `fap` subcommand.
pub fn run(cmd: FapCommand) -> Result<ExitCode, String> {
    match cmd {
        FapCommand::Inspect { file, json } => inspect::run(&file, json),
        FapCommand::Convert { input, output, dialect, quant, renumber } => {
            convert::run(&input, &output, dialect, quant, renumber)
        }
        FapCommand::Diff { a, b, tolerance } => diff::run(&a, &b, tolerance),
    }
}
