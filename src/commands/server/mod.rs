//! `facecast serve`, `facecast send`, `facecast view` and `facecast loadtest`: the meeting server
//! and its clients.
//! Thin: arguments, files and printing; the work is in `facecast-server` and `facecast-client`.

pub mod loadtest;
pub mod send;
pub mod serve;
pub mod view;

/// A multi-threaded tokio runtime for one command.
fn runtime() -> Result<tokio::runtime::Runtime, String> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))
}
