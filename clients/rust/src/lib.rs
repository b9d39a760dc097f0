//! # facecast-client
//!
//! Rust clients of the facecast server (`docs/protocol.md`), used by `facecast send`,
//! `facecast view` and the end-to-end tests.
//!
//! - [`ParticipantClient`]: join a room under a name with its token, send frames (encoded here
//!   with the codec's stream encoder), raw packets or `.fap` text, and read what the room sends.
//! - [`ViewerClient`]: watch a room; every stream's packets are decoded into frames, and in the
//!   `texture` and `frame` modes ([`ViewSettings`], [`ViewMode`]) the server's images arrive as
//!   [`Image`]s.
//! - [`publish`] and [`view`]: the two jobs the CLI does with them: publish a file's frames paced
//!   at their rate (optionally looping), and collect one stream's frames.
//! - [`loadtest`]: rooms × participants × viewers against one server; latency percentiles,
//!   delivered vs expected frames, drops, bytes per viewer (`facecast loadtest`).
//! - [`http`]: the HTTP calls a client needs (create a room, start a replay, read a page).
//!
//! The messages, codes and frames are `facecast-protocol`'s, shared with the server; the
//! protocol types a caller meets are re-exported here.
//!
//! ```no_run
//! # async fn demo() -> Result<(), facecast_client::ClientError> {
//! let mut viewer = facecast_client::ViewerClient::connect("http://127.0.0.1:8080", "demo", None).await?;
//! while let Some(event) = viewer.next_event().await {
//!     println!("{event:?}");
//! }
//! # Ok(()) }
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod error;
pub mod http;
mod jobs;
pub mod loadtest;
mod session;
mod url;

pub use error::ClientError;
pub use facecast_protocol::{ErrorCode, ImageFormat, ImageKind, StreamInfo, ViewMode};
pub use jobs::{PublishOptions, PublishReport, ViewOptions, Viewed, publish, view};
pub use session::{Event, Image, ParticipantClient, ViewSettings, ViewerClient};
pub use url::ServerUrl;
