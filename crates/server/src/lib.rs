//! # facecast-server
//!
//! The meeting server: rooms in which participants publish their face as a FAP stream and receive
//! everyone else's, watched by any number of view-only viewers, over WebSocket (axum on tokio).
//! The protocol is `docs/protocol.md`; the stream packets are those of `docs/wire-format.md`.
//!
//! ```no_run
//! # async fn serve() -> Result<(), Box<dyn std::error::Error>> {
//! let server = facecast_server::Server::bind(facecast_server::Config::default()).await?;
//! println!("http://{}/", server.local_addr());
//! server.run(async { let _ = tokio::signal::ctrl_c().await; }).await?;
//! # Ok(()) }
//! ```
//!
//! # Layout
//! The modules are private; what other crates use (the CLI, the tests, the benches) is the
//! `pub use` list below: [`Server`] and its [`Config`], the demo clips, the recording reader, the
//! renderer for benches, and the room registry the tests look into. One module is public beside
//! it, [`fuzz_checks`]: the property the `cluster_message` fuzz target checks.
//! - `config`: [`Config`] and [`Limits`], everything an operator sets, read from JSON.
//! - `server`: [`Server`]: bind, the accept loop with its total and per-IP connection caps, run
//!   until a signal, and wait for the sockets at shutdown.
//! - `shutdown`: the shutdown signal every task listens to, and the count of tasks still alive.
//! - `http`: the routes: `/healthz`, `/metrics`, `/api/rooms`, `/api/models`, and the WebSocket upgrades.
//! - `web`: the browser viewer (`clients/web/`) embedded: `/`, `/rooms/{room}`, `/web/...`.
//! - `ws`: socket sessions: the shared session loop, and one file each for `participant` and `viewer`.
//! - the protocol itself (messages, error codes, close codes, data frames) is the
//!   `facecast-protocol` crate, shared with the clients.
//! - `ingest`: a publisher's input checked: packets decoded, `.fap` text parsed, FAP ranges, the
//!   frame-rate cap, the bad-message count; no I/O.
//! - `rooms`: the registry of rooms and their names; `room`: one room's streams and receivers,
//!   the shared encoded bytes, late joiners' key packets.
//! - `receiver`: one receiver's bounded queue, which skips to the next key packet on overflow.
//! - `record`: `--record-dir`: each publish session written as a `.fcs` file by a writer task
//!   (whole packets, at least once a second, on the blocking pool), and reading one back.
//! - `replay`: a recording published into a room by a built-in participant at the file's rate,
//!   once or looping; file names are confined to the record folder.
//! - `auth`: tokens compared in constant time, the Origin allow-list; `hex`: the hex spelling
//!   of tokens, hashes, record names, node ids and room subjects.
//! - `render`: the `texture` and `frame` viewer modes: one renderer per stream and setting,
//!   shared by its viewers and running only while watched, drawing on the blocking pool
//!   (`render/hub.rs`), the engine's player (`draw.rs`) and image encoding (`encode.rs`); the
//!   image data frame is `facecast-protocol`'s. `faces`: the face models it draws with.
//! - `model_assets`: the face models' assets for viewers (`GET /api/models/...`): basis, mesh,
//!   texture, and a JSON summary.
//! - `metrics`: the counters and their Prometheus text.
//! - `cluster`: `--nats`: rooms, rosters and streams shared with the other nodes of a cluster
//!   over NATS (`docs/cluster.md`); absent, the node runs alone.
//! - `fap_table` and `arkit_table`: `GET /api/faps` (the FAP table for pages that build
//!   controls) and `GET /api/arkit` (face-capture's ARKit → FAP mapping for pages that map).
//! - `demo`: the `demo` room and its three built-in participants.
//!
//! **Invariant:** only this crate knows sockets; the codec and the protocol below it know no tokio.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod arkit_table;
mod auth;
mod cluster;
mod config;
mod demo;
mod faces;
mod fap_table;
pub mod fuzz_checks;
mod hex;
mod http;
mod ingest;
mod metrics;
mod model_assets;
mod receiver;
mod record;
mod render;
mod replay;
mod room;
mod rooms;
mod server;
mod shutdown;
mod web;
mod ws;

pub use arkit_table::json as arkit_table_json;
pub use auth::Token;
pub use cluster::{Cluster, ClusterError};
pub use config::{ClusterConfig, Config, ConfigError, Limits};
pub use demo::{CLIP_FRAMES, Clip, DEMO_PARTICIPANTS};
pub use faces::Faces;
pub use ingest::fap_limit;
pub use metrics::Metrics;
pub use record::{FLUSH_INTERVAL as RECORD_FLUSH_INTERVAL, Recording, read_recording};
pub use render::{RenderMode, RenderSettings, StreamRenderer, crop_rgb, encode_rgb};
pub use room::{Room, RoomSummary};
pub use rooms::Rooms;
pub use server::{Server, StartError};
