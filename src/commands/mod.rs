//! The command line: clap definitions and dispatch.

pub mod bridge;
mod face_arg;
pub mod fap;
pub mod model;
pub mod peri;
pub mod render;
pub mod server;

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
    /// Read, convert and compare FAP files (.fap text, .fba MPEG-4 bitstream, .fcs stream file, Live
    /// Link Face CSV takes).
    #[command(subcommand)]
    Fap(fap::FapCommand),
    /// Draw a FAP file on a face: a PNG, an animated GIF or WebP, or a folder of PNGs.
    Render(render::RenderArgs),
    /// Look at a face model (the embedded default, or a face folder with --model).
    #[command(subcommand)]
    Model(model::ModelCommand),
    /// Build partial expression ratio images (PERIs) into a face folder.
    #[command(subcommand)]
    Peri(peri::PeriCommand),
    /// Run the meeting server: rooms of FAP streams over WebSocket (docs/protocol.md).
    Serve(server::serve::ServeArgs),
    /// Join a room as a participant and publish a FAP file at its frame rate.
    Send(server::send::SendArgs),
    /// Watch a room and collect one participant's stream (as a .fap, .fba or .fcs file).
    View(server::view::ViewArgs),
    /// Load-test a server, or a cluster's nodes: rooms of participants publishing a file and
    /// viewers, measuring latency, delivered vs expected frames and bytes per viewer (loopback
    /// only by default).
    Loadtest(server::loadtest::LoadtestArgs),
    /// Publish a face tracker's UDP stream to a room: Live Link Face (iPhone) or a VMC sender.
    #[command(subcommand)]
    Bridge(bridge::BridgeCommand),
}

/// Runs the parsed command; `Err` is a one-line message for stderr (exit code 2).
pub fn run(cli: Cli) -> Result<ExitCode, String> {
    match cli.command {
        Command::Fap(cmd) => fap::run(cmd),
        Command::Render(args) => render::run(args),
        Command::Model(cmd) => model::run(cmd),
        Command::Peri(cmd) => peri::run(cmd),
        Command::Serve(args) => server::serve::run(args),
        Command::Send(args) => server::send::run(args),
        Command::View(args) => server::view::run(args),
        Command::Loadtest(args) => server::loadtest::run(args),
        Command::Bridge(cmd) => bridge::run(cmd),
    }
}
