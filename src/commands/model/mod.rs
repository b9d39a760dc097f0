//! `facecast model …`: look at a face model (the embedded default or a face folder).

mod inspect;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;

/// The `model` subcommands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Load and check a face, then show its mesh, feature points, FAPU, rig and PERIs.
    Inspect {
        /// A face folder (face.json + mesh + texture + PERIs, docs/model-format.md); default: the embedded face.
        #[arg(long, value_name = "DIR")]
        model: Option<PathBuf>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Runs one `model` subcommand.
pub fn run(cmd: ModelCommand) -> Result<ExitCode, String> {
    match cmd {
        ModelCommand::Inspect { model, json } => inspect::run(model.as_deref(), json),
    }
}
