//! `facecast loadtest`: many rooms, participants and viewers against one server, or the nodes of a
//! cluster, measuring every delivery's latency from publish to receipt on this process's clock.
//!
//! Both ends are ours, so no timestamp travels: each publisher notes the [`Instant`] at which it
//! hands frame `n` to its socket (frames are numbered 0, 1, 2, … as the file loops), and a
//! receiver that decodes frame `n` of that stream looks the instant up. Every receiver joins before
//! any frame is published, so each must receive every frame of every other stream in its room:
//! `expected` is that sum, `delivered` what came, `dropped` the difference.
//!
//! The run is bounded: connecting has [`SETUP_LIMIT`], publishing lasts `duration`, and receivers
//! wait at most [`DRAIN_LIMIT`] after the last frame was sent.
//!
//! - this file: what to run, the report, the errors, and the target check;
//! - `setup`: the rooms made (and deleted after), every socket connected within [`SETUP_LIMIT`];
//! - `spread`: which URL each socket connects to, when there are several;
//! - `run`: the publishers' and receivers' tasks, and the report made from their tallies;
//! - `delivery`: what the receivers share, and each one's accounting of what came;
//! - `lean`: the lean socket the tasks read themselves (the client's connect and refusal code);
//! - `script`: the frames every participant publishes, encoded once.

mod delivery;
mod lean;
mod run;
mod script;
mod setup;
mod spread;

use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicU64};
use std::time::Duration;

use fap_codec::{FapFrame, FrameRate};
use serde::Serialize;

use crate::{ClientError, ServerUrl};

pub use run::run;
pub use spread::{Nodes, Spread, SpreadError};

/// How long connecting every socket may take.
pub const SETUP_LIMIT: Duration = Duration::from_secs(120);
/// How long receivers wait for the last frames after publishing ends.
pub const DRAIN_LIMIT: Duration = Duration::from_secs(5);

/// What to run.
#[derive(Clone, Debug)]
pub struct LoadtestOptions {
    /// The server, or the nodes of a cluster (where a room made on one node exists on all): the
    /// rooms are made and deleted through the first; the sockets go to them by `spread`.
    pub urls: Vec<String>,
    /// Which of `urls` each participant and viewer connects to.
    pub spread: Spread,
    /// Rooms to create.
    pub rooms: usize,
    /// View-only watchers per room.
    pub viewers_per_room: usize,
    /// Participants per room; each publishes the frames and receives the others'.
    pub participants_per_room: usize,
    /// The frames each participant publishes, looping, renumbered 0, 1, 2, ….
    pub frames: Vec<FapFrame>,
    /// Their rate.
    pub fps: FrameRate,
    /// How long participants publish.
    pub duration: Duration,
    /// Allow a server that is not on this machine's loopback.
    pub allow_remote: bool,
    /// The server's admin token, if creating rooms needs one.
    pub admin_token: Option<String>,
    /// How the viewers watch (participants always receive `fap`). In `frame` mode a delivery is a
    /// rendered frame, timed from the publishing of the frame it shows.
    pub view: crate::ViewSettings,
    /// How much of each packet the receivers decode.
    pub reading: Reading,
}

/// How much of each packet a load-test receiver decodes before it counts the delivery.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reading {
    /// The packet header: its frame number and time ([`PacketHeaderReader`]). A receiver then
    /// costs the load generator a fraction of what it costs the server, which is what lets one
    /// machine load a server with thousands of them.
    #[default]
    Headers,
    /// Every FAP of every packet, as a viewer that draws the face does ([`WireDecoder`]).
    Frames,
}

/// Counters a progress display can read while the test runs.
#[derive(Debug, Default)]
pub struct LoadtestProgress {
    /// Sockets connected.
    pub connected: AtomicU64,
    /// Frames delivered so far.
    pub delivered: AtomicU64,
    /// Errors so far.
    pub errors: AtomicU64,
    /// Set when publishing has begun.
    pub publishing: AtomicBool,
}

/// The result, with the keys `--json` prints.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LoadtestReport {
    /// Median latency, ms.
    pub p50_ms: f64,
    /// 95th percentile latency, ms.
    pub p95_ms: f64,
    /// 99th percentile latency, ms.
    pub p99_ms: f64,
    /// Largest latency, ms.
    pub max_ms: f64,
    /// Frames received, all receivers together.
    pub delivered: u64,
    /// Frames that should have been received.
    pub expected: u64,
    /// `expected - delivered`.
    pub dropped: u64,
    /// Data received per viewer, kbit/s over the publishing time (0 without viewers).
    pub kbps_per_viewer: f64,
    /// What went wrong (each distinct message once, at most 100).
    pub errors: Vec<String>,
    /// With several URLs, each one's share, in their order; with one, empty and not printed (the
    /// report is then the totals above alone).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub nodes: Vec<NodeReport>,
}

/// One URL's share of a run with several: its sockets, and what its receivers got.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct NodeReport {
    /// The URL.
    pub url: String,
    /// Participants sent to it.
    pub participants: u64,
    /// Viewers sent to it.
    pub viewers: u64,
    /// Of those, the sockets that did not join (their errors are in the report's).
    pub failed: u64,
    /// Frames its receivers got.
    pub delivered: u64,
    /// Frames its receivers should have got.
    pub expected: u64,
    /// `expected - delivered`.
    pub dropped: u64,
    /// Median latency of its receivers' deliveries, ms.
    pub p50_ms: f64,
    /// Their 95th percentile, ms.
    pub p95_ms: f64,
    /// Their 99th percentile, ms.
    pub p99_ms: f64,
    /// Their largest, ms.
    pub max_ms: f64,
}

/// Why a load test could not run.
#[derive(Debug)]
pub enum LoadtestError {
    /// The URL does not parse.
    Url(ClientError),
    /// The server's name did not resolve.
    Resolve {
        /// `host:port`.
        authority: String,
        /// Why.
        error: String,
    },
    /// The server is not on loopback and `allow_remote` is off.
    Remote {
        /// `host:port`.
        authority: String,
    },
    /// Nothing to do, or nothing to publish.
    Nothing(&'static str),
    /// The spread names a URL index that was not given.
    Spread(SpreadError),
    /// The file to publish does not encode.
    Encode(String),
    /// A room could not be created.
    CreateRoom {
        /// The room.
        room: String,
        /// Why.
        error: ClientError,
    },
    /// Connecting every socket took longer than [`SETUP_LIMIT`].
    SetupTimedOut {
        /// Sockets connected by then.
        connected: u64,
        /// Sockets wanted.
        wanted: u64,
    },
}

impl fmt::Display for LoadtestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LoadtestError::Url(e) => write!(f, "{e}"),
            LoadtestError::Resolve { authority, error } => write!(f, "{authority}: cannot resolve: {error}"),
            LoadtestError::Remote { authority } => {
                write!(f, "{authority} is not a loopback address; load-testing another machine needs --allow-remote")
            }
            LoadtestError::Nothing(what) => write!(f, "nothing to test: {what}"),
            LoadtestError::Spread(e) => write!(f, "--spread {e}"),
            LoadtestError::Encode(why) => write!(f, "the file to publish does not encode: {why}"),
            LoadtestError::CreateRoom { room, error } => write!(f, "cannot create room {room}: {error}"),
            LoadtestError::SetupTimedOut { connected, wanted } => write!(
                f,
                "only {connected} of {wanted} sockets connected within {} s (connection caps? see docs/benchmarks.md)",
                SETUP_LIMIT.as_secs()
            ),
        }
    }
}

impl std::error::Error for LoadtestError {}

/// Raises this process's soft open-file limit to its hard limit (each socket is a file; the
/// default soft limit of 1024 stops a test of a few hundred viewers). Returns the new limit.
pub fn raise_open_file_limit() -> std::io::Result<u64> {
    rlimit::increase_nofile_limit(u64::MAX)
}

/// Refuses any of `urls` that is not on loopback unless `allow_remote` (and any that does not
/// parse).
pub async fn check_targets(urls: &[String], allow_remote: bool) -> Result<(), LoadtestError> {
    for url in urls {
        check_target(url, allow_remote).await?;
    }
    Ok(())
}

/// Refuses a server that is not on loopback unless `allow_remote`.
pub async fn check_target(url: &str, allow_remote: bool) -> Result<(), LoadtestError> {
    let server = ServerUrl::parse(url).map_err(LoadtestError::Url)?;
    if allow_remote {
        return Ok(());
    }
    let resolve = |error: String| LoadtestError::Resolve { authority: server.authority.clone(), error };
    let addrs: Vec<_> = tokio::net::lookup_host(&server.authority).await.map_err(|e| resolve(e.to_string()))?.collect();
    if addrs.is_empty() {
        return Err(resolve("no address".into()));
    }
    if addrs.iter().all(|a| a.ip().is_loopback()) {
        Ok(())
    } else {
        Err(LoadtestError::Remote { authority: server.authority })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn remote_targets_are_refused_unless_allowed() {
        assert!(check_target("http://127.0.0.1:9", false).await.is_ok());
        let e = check_target("http://192.0.2.1:80", false).await.unwrap_err();
        assert_eq!(
            e.to_string(),
            "192.0.2.1:80 is not a loopback address; load-testing another machine needs --allow-remote"
        );
        assert!(check_target("http://192.0.2.1:80", true).await.is_ok());
    }

    #[tokio::test]
    async fn every_url_is_checked() {
        let urls = |list: &[&str]| list.iter().map(|u| u.to_string()).collect::<Vec<_>>();
        assert!(check_targets(&urls(&["http://127.0.0.1:9", "http://[::1]:9"]), false).await.is_ok());
        let e = check_targets(&urls(&["http://127.0.0.1:9", "http://192.0.2.1:80"]), false).await.unwrap_err();
        assert_eq!(
            e.to_string(),
            "192.0.2.1:80 is not a loopback address; load-testing another machine needs --allow-remote"
        );
        assert!(check_targets(&urls(&["http://127.0.0.1:9", "http://192.0.2.1:80"]), true).await.is_ok());
        let e = check_targets(&urls(&["http://127.0.0.1:9", "https://127.0.0.1:9"]), true).await.unwrap_err();
        assert!(matches!(e, LoadtestError::Url(_)), "{e}");
    }
}
