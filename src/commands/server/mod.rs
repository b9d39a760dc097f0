//! `facecast serve`, `facecast send`, `facecast view` and `facecast loadtest`: the meeting server
//! and its clients.
//! Thin: arguments, files and printing; the work is in `facecast-server` and `facecast-client`.

pub mod loadtest;
pub mod send;
pub mod serve;
pub mod view;

/// A multi-threaded tokio runtime for one command.
fn runtime() -> Result<tokio::runtime::Runtime, String> {
    runtime_with(None)
}

/// The same with `threads` worker threads (`None`: tokio's default, one per core, or
/// `TOKIO_WORKER_THREADS`).
fn runtime_with(threads: Option<std::num::NonZeroUsize>) -> Result<tokio::runtime::Runtime, String> {
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    if let Some(threads) = threads {
        builder.worker_threads(threads.get());
    }
    builder.enable_all().build().map_err(|e| format!("cannot start the async runtime: {e}"))
}
