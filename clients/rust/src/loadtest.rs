//! `facecast loadtest`: many rooms, participants and viewers against one server, measuring every
//! delivery's latency from publish to receipt on this process's clock.
//!
//! Both ends are ours, so no timestamp travels: each publisher notes the [`Instant`] at which it
//! hands frame `n` to its socket (frames are numbered 0, 1, 2, … as the file loops), and a
//! receiver that decodes frame `n` of that stream looks the instant up. Every receiver joins before
//! any frame is published, so each must receive every frame of every other stream in its room:
//! `expected` is that sum, `delivered` what came, `dropped` the difference.
//!
//! The run is bounded: connecting has [`SETUP_LIMIT`], publishing lasts `duration`, and receivers
//! wait at most [`DRAIN_LIMIT`] after the last frame was sent.

use std::collections::HashMap;
use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::Duration;

use bytes::Bytes;
use fap_codec::{FapFrame, FrameRate};
use hdrhistogram::Histogram;
use serde::Serialize;
use tokio::sync::Semaphore;
use tokio::time::{Instant, sleep_until, timeout};

use fap_codec::wire::{PacketHeaderReader, WireDecoder, WireEncoder, WireOptions};
use futures_util::{SinkExt, StreamExt};
use tokio_tungstenite::tungstenite::Message;

use crate::http::request_with_token;
use crate::session::{Socket, control_event, data_event, open_socket, split_tag};
use crate::{ClientError, Event, ServerUrl};

/// How long connecting every socket may take.
pub const SETUP_LIMIT: Duration = Duration::from_secs(120);
/// How long receivers wait for the last frames after publishing ends.
pub const DRAIN_LIMIT: Duration = Duration::from_secs(5);
/// Sockets connecting at once.
const CONNECT_CONCURRENCY: usize = 64;
/// Deliveries a receiver counts before it adds them to the shared progress counter.
const PROGRESS_STEP: u64 = 32;
/// Distinct error messages kept in the report.
const MAX_ERRORS: usize = 100;

/// What to run.
#[derive(Clone, Debug)]
pub struct LoadtestOptions {
    /// The server.
    pub url: String,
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
    pub view: crate::ViewMode,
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

/// When each frame of one publisher was sent, by frame number.
type SendLog = RwLock<Vec<Instant>>;

#[derive(Debug, Default)]
struct Errors {
    seen: Mutex<Vec<String>>,
    progress: Arc<LoadtestProgress>,
}

impl Errors {
    fn push(&self, message: String) {
        self.progress.errors.fetch_add(1, Ordering::Relaxed);
        let mut seen = self.seen.lock().unwrap_or_else(|e| e.into_inner());
        if seen.len() < MAX_ERRORS && !seen.contains(&message) {
            seen.push(message);
        }
    }
}

/// What the receivers share.
#[derive(Debug)]
struct Shared {
    /// Per room, per participant index.
    logs: Vec<Vec<Arc<SendLog>>>,
    /// Publishers that have finished.
    finished: AtomicUsize,
    publishers: usize,
    /// How long receivers wait for stragglers: set when the first of them sees every publisher done.
    drain_until: Mutex<Option<Instant>>,
    errors: Errors,
    /// The share of published frames a viewer should get: 1, or in `frame` mode the asked-for rate
    /// over the stream's (a renderer draws at most that many; it skips the rest by design).
    viewer_share: f64,
}

impl Shared {
    fn all_finished(&self) -> bool {
        self.finished.load(Ordering::Acquire) >= self.publishers
    }

    /// What receiver `own` (a participant index; `None`: a viewer) of `room` should get.
    fn expected_for(&self, room: usize, own: Option<usize>) -> u64 {
        let all = self.published_by_others(room, own);
        match own {
            Some(_) => all,
            None => (all as f64 * self.viewer_share).floor() as u64,
        }
    }

    fn published_by_others(&self, room: usize, own: Option<usize>) -> u64 {
        self.logs[room]
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != own)
            .map(|(_, log)| log.read().unwrap_or_else(|e| e.into_inner()).len() as u64)
            .sum()
    }
}

/// One receiver's tally.
#[derive(Debug)]
struct Tally {
    latency_us: Histogram<u64>,
    delivered: u64,
    expected: u64,
    bytes: u64,
    viewer: bool,
}

fn participant_name(index: usize) -> String {
    format!("lt-p{index}")
}

fn participant_index(name: &str) -> Option<usize> {
    name.strip_prefix("lt-p")?.parse().ok()
}

/// Runs a load test (see the module). `progress` is updated as it goes.
pub async fn run(options: &LoadtestOptions, progress: Arc<LoadtestProgress>) -> Result<LoadtestReport, LoadtestError> {
    check_target(&options.url, options.allow_remote).await?;
    if options.rooms == 0 || options.participants_per_room == 0 {
        return Err(LoadtestError::Nothing("expected at least one room with at least one participant"));
    }
    if options.frames.is_empty() {
        return Err(LoadtestError::Nothing("the file to publish has no frames"));
    }
    let run_id = std::process::id();
    let mut rooms = Vec::with_capacity(options.rooms);
    for r in 0..options.rooms {
        let name = format!("lt{run_id}-{r}");
        let body = serde_json::json!({"room": name}).to_string();
        let created = request_with_token(&options.url, "POST", "/api/rooms", &body, options.admin_token.as_deref())
            .await
            .and_then(|(status, answer)| {
                if status != 201 {
                    return Err(ClientError::Http { url: options.url.clone(), error: format!("{status}: {answer}") });
                }
                serde_json::from_str::<crate::http::CreatedRoom>(&answer)
                    .map_err(|e| ClientError::Http { url: options.url.clone(), error: e.to_string() })
            })
            .map_err(|error| LoadtestError::CreateRoom { room: name.clone(), error })?;
        rooms.push(created);
    }
    let shared = Arc::new(Shared {
        logs: (0..options.rooms)
            .map(|_| (0..options.participants_per_room).map(|_| Arc::new(SendLog::default())).collect())
            .collect(),
        finished: AtomicUsize::new(0),
        publishers: options.rooms * options.participants_per_room,
        drain_until: Mutex::new(None),
        errors: Errors { progress: progress.clone(), ..Errors::default() },
        viewer_share: match (options.view.mode.as_deref(), options.view.fps) {
            (Some("frame"), Some(asked)) => (f64::from(asked) / options.fps.as_f64()).min(1.0),
            _ => 1.0,
        },
    });

    // Connect everyone (participants first, so that viewers see every stream in their room message).
    let wanted = (options.rooms * (options.participants_per_room + options.viewers_per_room)) as u64;
    let gate = Arc::new(Semaphore::new(CONNECT_CONCURRENCY));
    let reading = options.reading;
    let connect = async {
        let mut participants = Vec::new();
        let mut tasks = tokio::task::JoinSet::new();
        for (r, room) in rooms.iter().enumerate() {
            for p in 0..options.participants_per_room {
                let (url, room, token, gate, progress) =
                    (options.url.clone(), room.room.clone(), room.token.clone(), gate.clone(), progress.clone());
                let fps = options.fps;
                tasks.spawn(async move {
                    let _permit = gate.acquire_owned().await;
                    let hello = serde_json::json!({"type": "hello", "name": participant_name(p), "token": token});
                    let c = LeanSocket::connect(&url, &room, "participant", hello, fps, reading).await;
                    progress.connected.fetch_add(1, Ordering::Relaxed);
                    (r, p, c)
                });
            }
        }
        while let Some(joined) = tasks.join_next().await {
            if let Ok((r, p, c)) = joined {
                participants.push((r, p, c));
            }
        }
        let mut viewers = Vec::new();
        let mut tasks = tokio::task::JoinSet::new();
        for (r, room) in rooms.iter().enumerate() {
            for _ in 0..options.viewers_per_room {
                let (url, room, gate, progress) =
                    (options.url.clone(), room.room.clone(), gate.clone(), progress.clone());
                let hello = viewer_hello(&options.view);
                tasks.spawn(async move {
                    let _permit = gate.acquire_owned().await;
                    let c = LeanSocket::connect(&url, &room, "view", hello, FrameRate::per_second(25), reading).await;
                    progress.connected.fetch_add(1, Ordering::Relaxed);
                    (r, c)
                });
            }
        }
        while let Some(joined) = tasks.join_next().await {
            if let Ok((r, c)) = joined {
                viewers.push((r, c));
            }
        }
        (participants, viewers)
    };
    let Ok((participants, viewers)) = timeout(SETUP_LIMIT, connect).await else {
        return Err(LoadtestError::SetupTimedOut { connected: progress.connected.load(Ordering::Relaxed), wanted });
    };

    let start = Instant::now() + Duration::from_millis(200);
    let end = start + options.duration;
    progress.publishing.store(true, Ordering::Relaxed);
    let script = Arc::new(Script::new(&options.frames, options.fps, options.duration)?);
    let mut tasks = tokio::task::JoinSet::new();
    let mut publishers_running = 0;
    // Receivers that never connected: what they should have received counts as dropped.
    let mut missing = Vec::new();
    for (r, p, client) in participants {
        match client {
            Ok(client) => {
                publishers_running += 1;
                let (shared, script) = (shared.clone(), script.clone());
                tasks.spawn(participant(client, r, p, shared, script, start, end, progress.clone()));
            }
            Err(e) => {
                shared.errors.push(format!("participant {} of room {r}: {e}", participant_name(p)));
                missing.push((r, Some(p)));
            }
        }
    }
    // Publishers that never connected count as finished at once.
    shared.finished.fetch_add(shared.publishers - publishers_running, Ordering::AcqRel);
    for (r, client) in viewers {
        match client {
            Ok(client) => {
                tasks.spawn(viewer(client, r, shared.clone(), end, progress.clone()));
            }
            Err(e) => {
                shared.errors.push(format!("a viewer of room {r}: {e}"));
                missing.push((r, None));
            }
        }
    }
    let mut tallies = Vec::new();
    while let Some(done) = tasks.join_next().await {
        match done {
            Ok(t) => tallies.push(t),
            Err(e) => shared.errors.push(format!("a client task failed: {e}")),
        }
    }
    let unreceived: u64 = missing.iter().map(|&(r, own)| shared.expected_for(r, own)).sum();
    // The rooms go with the test (a server keeps at most `max_rooms`); a room that cannot be
    // deleted expires by itself once empty.
    for room in &rooms {
        let path = format!("/api/rooms/{}", room.room);
        match request_with_token(&options.url, "DELETE", &path, "", Some(&room.token)).await {
            Ok((204 | 404, _)) => {}
            Ok((status, answer)) => shared.errors.push(format!("deleting room {}: {status}: {answer}", room.room)),
            Err(e) => shared.errors.push(format!("deleting room {}: {e}", room.room)),
        }
    }
    Ok(report(&tallies, unreceived, options, &shared))
}

fn new_histogram() -> Histogram<u64> {
    // 1 µs to 10 min at 3 significant digits; the bounds are constants, so this cannot fail.
    Histogram::new_with_bounds(1, 600_000_000, 3).unwrap_or_else(|_| Histogram::new(3).expect("3 digits is valid"))
}

/// What a load-test socket got: an event, or (reading headers only) a packet's frame number.
// An arrival is made and used once, on the stack; boxing the event would add an allocation to
// every decoded frame.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
enum Arrival {
    Event(Event),
    Packet { stream: u32, number: u32, bytes: usize },
}

impl Arrival {
    fn is_closed(&self) -> bool {
        matches!(self, Arrival::Event(Event::Closed { .. }))
    }
}

/// A receiver's bookkeeping while it runs: whose stream each stream id is, and its tally.
struct Receipts<'a> {
    who: String,
    room: usize,
    shared: &'a Shared,
    progress: &'a LoadtestProgress,
    /// Stream id → the publishing participant's index.
    names: HashMap<u32, usize>,
    tally: Tally,
}

impl<'a> Receipts<'a> {
    fn new(who: String, room: usize, shared: &'a Shared, progress: &'a LoadtestProgress, viewer: bool) -> Self {
        let tally = Tally { latency_us: new_histogram(), delivered: 0, expected: 0, bytes: 0, viewer };
        Receipts { who, room, shared, progress, names: HashMap::new(), tally }
    }

    /// Counts one arrival: a packet read as far as its header, or an event.
    fn arrival(&mut self, arrival: &Arrival) {
        match arrival {
            Arrival::Event(event) => self.event(event),
            &Arrival::Packet { stream, number, bytes } => {
                if self.deliver(stream, number, Instant::now()) {
                    self.tally.bytes += bytes as u64;
                }
            }
        }
    }

    /// Counts one event.
    fn event(&mut self, event: &Event) {
        let who = &self.who;
        match event {
            Event::Room { streams, .. } => {
                for s in streams {
                    if let Some(i) = participant_index(&s.name) {
                        self.names.insert(s.stream, i);
                    }
                }
            }
            Event::Joined(s) => {
                if let Some(i) = participant_index(&s.name) {
                    self.names.insert(s.stream, i);
                }
            }
            Event::Frame { stream, frame, bytes, .. } => {
                if self.deliver(*stream, frame.number, Instant::now()) {
                    self.tally.bytes += *bytes as u64;
                }
            }
            Event::Error { code, message, .. } => self.shared.errors.push(format!("{who}: {code}: {message}")),
            Event::Undecodable { stream, error } => {
                self.shared.errors.push(format!("{who}: stream {stream}: undecodable packet: {error}"))
            }
            Event::Closed { code, reason } => {
                self.shared.errors.push(format!("{who}: closed by the server ({code:?}: {reason})"));
            }
            // A rendered frame is a delivery of the frame it shows; texture images only add bytes
            // (texture viewers are timed by their packets).
            Event::Image(image) => {
                self.tally.bytes += image.bytes.len() as u64;
                if image.kind == crate::ImageKind::Frame {
                    self.deliver(image.stream, image.frame, Instant::now());
                }
            }
            Event::Left { .. } => {}
        }
    }

    /// Counts the arrival at `now` of frame `number` of `stream` (a packet, or an image showing
    /// it): its latency from the publishing of that frame, on the same clock. Whether it counted.
    fn deliver(&mut self, stream: u32, number: u32, now: Instant) -> bool {
        let Some(&p) = self.names.get(&stream) else { return false };
        let Some(log) = self.shared.logs[self.room].get(p) else { return false };
        let sent = log.read().unwrap_or_else(|e| e.into_inner()).get(number as usize).copied();
        let Some(sent) = sent else {
            self.shared.errors.push(format!("{}: frame {number} of {p} was never sent", self.who));
            return false;
        };
        let us = now.saturating_duration_since(sent).as_micros().max(1);
        let tally = &mut self.tally;
        let _ = tally.latency_us.record(u64::try_from(us).unwrap_or(u64::MAX));
        tally.delivered += 1;
        // The progress counter is shared by every receiver: added to in steps.
        if tally.delivered.is_multiple_of(PROGRESS_STEP) {
            self.progress.delivered.fetch_add(PROGRESS_STEP, Ordering::Relaxed);
        }
        true
    }
}

/// A viewer's hello for `view`.
fn viewer_hello(view: &crate::ViewMode) -> serde_json::Value {
    let mut hello = serde_json::json!({"type": "hello", "mode": view.mode.as_deref().unwrap_or("fap")});
    if let Some(size) = view.size {
        hello["size"] = size.into();
    }
    if let Some(fps) = view.fps {
        hello["fps"] = fps.into();
    }
    if let Some(format) = &view.format {
        hello["format"] = format.as_str().into();
    }
    hello
}

/// Whether a receiver may stop: publishing is over and it has everything, or the drain time is up.
fn may_stop(shared: &Shared, tally: &mut Tally, room: usize, own: Option<usize>) -> bool {
    if !shared.all_finished() {
        return false;
    }
    let mut until = shared.drain_until.lock().unwrap_or_else(|e| e.into_inner());
    let deadline = *until.get_or_insert_with(|| Instant::now() + DRAIN_LIMIT);
    drop(until);
    tally.expected = shared.expected_for(room, own);
    tally.delivered >= tally.expected || Instant::now() >= deadline
}

#[allow(clippy::too_many_arguments)]
async fn participant(
    mut client: LeanSocket,
    room: usize,
    index: usize,
    shared: Arc<Shared>,
    script: Arc<Script>,
    start: Instant,
    end: Instant,
    progress: Arc<LoadtestProgress>,
) -> Tally {
    let who = format!("participant {} of room {room}", participant_name(index));
    let mut receipts = Receipts::new(who, room, &shared, &progress, false);
    if let Event::Room { .. } = &client.joined {
        receipts.event(&client.joined);
    }
    let fps = script.fps;
    let interval = Duration::from_secs_f64(f64::from(fps.denominator) / f64::from(fps.numerator.max(1)));
    let log = shared.logs[room][index].clone();
    let mut n: u32 = 0;
    let mut publishing = true;
    // One timer, moved on as it fires (not one per event: thousands of receivers share the wheel).
    let tick = sleep_until(start);
    tokio::pin!(tick);
    loop {
        let next_send = start + interval.mul_f64(f64::from(n));
        if publishing && next_send >= end {
            publishing = false;
            shared.finished.fetch_add(1, Ordering::AcqRel);
        }
        if !publishing && may_stop(&shared, &mut receipts.tally, room, Some(index)) {
            break;
        }
        tokio::select! {
            arrival = client.next_arrival() => match arrival {
                Some(arrival) => {
                    receipts.arrival(&arrival);
                    if arrival.is_closed() {
                        if publishing {
                            shared.finished.fetch_add(1, Ordering::AcqRel);
                        }
                        receipts.tally.expected = shared.expected_for(room, Some(index));
                        return receipts.tally;
                    }
                }
                None => break,
            },
            () = &mut tick => {
                if !publishing {
                    tick.as_mut().reset(Instant::now() + Duration::from_millis(50));
                } else {
                    log.write().unwrap_or_else(|e| e.into_inner()).push(Instant::now());
                    if let Err(e) = client.publish(&script, n).await {
                        shared.errors.push(format!("{}: {e}", receipts.who));
                        log.write().unwrap_or_else(|e| e.into_inner()).pop();
                        publishing = false;
                        shared.finished.fetch_add(1, Ordering::AcqRel);
                    }
                    n += 1;
                    tick.as_mut().reset(start + interval.mul_f64(f64::from(n)));
                }
            }
        }
    }
    receipts.tally.expected = shared.expected_for(room, Some(index));
    client.close().await;
    receipts.tally
}

/// What every participant publishes: the file's frames as it loops, renumbered 0, 1, 2, …, and
/// their packets, encoded once for all participants (their encoders would all write the same
/// bytes), for up to [`MAX_SCRIPTED`] frames.
struct Script {
    frames: Vec<FapFrame>,
    fps: FrameRate,
    packets: Vec<Bytes>,
}

/// The most frames encoded ahead (an hour at 25 fps); a longer run encodes on from a key packet.
const MAX_SCRIPTED: u64 = 90_000;

impl Script {
    fn new(frames: &[FapFrame], fps: FrameRate, duration: Duration) -> Result<Script, LoadtestError> {
        let count = (duration.as_secs_f64() * fps.as_f64()).ceil() as u64 + 1;
        let mut script = Script { frames: frames.to_vec(), fps, packets: Vec::new() };
        let mut encoder =
            WireEncoder::new(fps, WireOptions::default()).map_err(|e| LoadtestError::Encode(e.to_string()))?;
        for n in 0..count.min(MAX_SCRIPTED) as u32 {
            let packet =
                encoder.encode(&script.frame(n)).map_err(|e| LoadtestError::Encode(format!("frame {n}: {e}")))?;
            script.packets.push(Bytes::from(packet));
        }
        Ok(script)
    }

    /// Frame `n`: the file's frame `n` modulo its length, numbered `n`, at its time.
    fn frame(&self, n: u32) -> FapFrame {
        let source = &self.frames[n as usize % self.frames.len()];
        FapFrame { number: n, time_us: self.fps.frame_time_us(u64::from(n)), ..*source }
    }
}

/// A participant or viewer socket read in the task that counts: no reader task and no channel hop
/// per frame, unlike [`crate::ParticipantClient`] and [`crate::ViewerClient`], so that thousands
/// of them cost the load generator less than they cost the server. Same protocol, same decoding
/// (`session::control_event`, `session::data_event`).
struct LeanSocket {
    socket: Socket,
    reading: Reading,
    decoders: HashMap<u32, WireDecoder>,
    readers: HashMap<u32, PacketHeaderReader>,
    room: String,
    joined: Event,
    encoder: Option<WireEncoder>,
    fps: FrameRate,
    packet: Vec<u8>,
    key_wanted: bool,
}

impl LeanSocket {
    /// Opens `endpoint` (`participant` or `view`) of `room` and sends `hello`; frames sent are
    /// encoded at `fps`.
    async fn connect(
        url: &str,
        room: &str,
        endpoint: &str,
        hello: serde_json::Value,
        fps: FrameRate,
        reading: Reading,
    ) -> Result<LeanSocket, ClientError> {
        let ws_url = ServerUrl::parse(url)?.socket(room, endpoint);
        let connect = |error: String| ClientError::Connect { url: ws_url.clone(), error };
        let mut socket = open_socket(ws_url.as_str()).await.map_err(|e| connect(e.to_string()))?;
        socket.send(Message::text(hello.to_string())).await.map_err(|e| connect(e.to_string()))?;
        let closed = Event::Closed { code: None, reason: String::new() };
        let mut viewer = LeanSocket {
            socket,
            reading,
            decoders: HashMap::new(),
            readers: HashMap::new(),
            room: room.to_owned(),
            joined: closed,
            encoder: None,
            fps,
            packet: Vec::new(),
            key_wanted: false,
        };
        let mut refusal = None;
        loop {
            let event = match viewer.next_arrival().await {
                Some(Arrival::Event(event)) => Some(event),
                Some(Arrival::Packet { .. }) => continue,
                None => None,
            };
            match event {
                Some(room @ Event::Room { .. }) => {
                    viewer.joined = room;
                    return Ok(viewer);
                }
                Some(Event::Error { code, message, .. }) => refusal = Some((code, message)),
                Some(Event::Closed { code, reason }) => {
                    let room = viewer.room;
                    return Err(match refusal {
                        Some((code, message)) => ClientError::Refused { room, code, message },
                        None => ClientError::Closed { room, code, reason },
                    });
                }
                None => {
                    let reason = "the connection ended".to_owned();
                    return Err(ClientError::Closed { room: viewer.room, code: None, reason });
                }
                Some(_) => {}
            }
        }
    }

    /// The next arrival; `None` once the socket has ended.
    async fn next_arrival(&mut self) -> Option<Arrival> {
        loop {
            let message = match self.socket.next().await? {
                Ok(m) => m,
                Err(e) => return Some(Arrival::Event(Event::Closed { code: None, reason: e.to_string() })),
            };
            return Some(match message {
                Message::Text(text) => {
                    let event = control_event(&text, &mut self.decoders);
                    match &event {
                        Event::Error { need_key: true, .. } => self.key_wanted = true,
                        Event::Left { stream, .. } => drop(self.readers.remove(stream)),
                        _ => {}
                    }
                    Arrival::Event(event)
                }
                Message::Binary(data) => self.packet(&data),
                Message::Close(frame) => {
                    let (code, reason) =
                        frame.map_or((None, String::new()), |f| (Some(u16::from(f.code)), f.reason.to_string()));
                    Arrival::Event(Event::Closed { code, reason })
                }
                Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => continue,
            });
        }
    }

    /// A data message, read as far as `reading` says (images are always read whole).
    fn packet(&mut self, data: &[u8]) -> Arrival {
        match (self.reading, split_tag(data)) {
            (Reading::Headers, Some((stream, packet))) if stream != 0 => {
                match self.readers.entry(stream).or_default().read(packet) {
                    Ok(header) => Arrival::Packet { stream, number: header.number, bytes: data.len() },
                    Err(e) => Arrival::Event(Event::Undecodable { stream, error: format!("{e:?}") }),
                }
            }
            _ => Arrival::Event(data_event(data, &mut self.decoders)),
        }
    }

    /// Sends frame `n` of `script`: its shared packet, or once the server asked for a key packet
    /// (or the script's packets ran out) this socket's own encoding, from a key packet on.
    async fn publish(&mut self, script: &Script, n: u32) -> Result<(), ClientError> {
        let key_wanted = std::mem::take(&mut self.key_wanted);
        let packet = match script.packets.get(n as usize) {
            Some(packet) if self.encoder.is_none() && !key_wanted => packet.clone(),
            _ => {
                let encoder = match &mut self.encoder {
                    Some(e) => e,
                    // A new encoder's first packet is a key packet.
                    None => self.encoder.insert(
                        WireEncoder::new(self.fps, WireOptions::default())
                            .map_err(|e| ClientError::Encode(e.to_string()))?,
                    ),
                };
                if key_wanted {
                    encoder.request_key();
                }
                encoder
                    .encode_into(&script.frame(n), &mut self.packet)
                    .map_err(|e| ClientError::Encode(e.to_string()))?;
                Bytes::from(std::mem::take(&mut self.packet))
            }
        };
        self.socket.send(Message::binary(packet)).await.map_err(|e| ClientError::Closed {
            room: self.room.clone(),
            code: None,
            reason: e.to_string(),
        })
    }

    /// Sends a close frame and waits for the server's, up to two seconds.
    async fn close(mut self) {
        let _ = timeout(Duration::from_secs(2), async {
            let _ = self.socket.close(None).await;
            while let Some(Ok(_)) = self.socket.next().await {}
        })
        .await;
    }
}

async fn viewer(
    mut client: LeanSocket,
    room: usize,
    shared: Arc<Shared>,
    end: Instant,
    progress: Arc<LoadtestProgress>,
) -> Tally {
    let mut receipts = Receipts::new(format!("a viewer of room {room}"), room, &shared, &progress, true);
    receipts.event(&client.joined);
    // One timer for the whole run: it first fires at the end of publishing, then every 50 ms.
    let check = sleep_until(end);
    tokio::pin!(check);
    loop {
        tokio::select! {
            arrival = client.next_arrival() => match arrival {
                Some(arrival) => {
                    receipts.arrival(&arrival);
                    if arrival.is_closed() {
                        break;
                    }
                }
                None => break,
            },
            () = &mut check => {
                if may_stop(&shared, &mut receipts.tally, room, None) {
                    break;
                }
                check.as_mut().reset(Instant::now() + Duration::from_millis(50));
            }
        }
    }
    receipts.tally.expected = shared.expected_for(room, None);
    client.close().await;
    receipts.tally
}

fn report(tallies: &[Tally], unreceived: u64, options: &LoadtestOptions, shared: &Shared) -> LoadtestReport {
    let mut all = new_histogram();
    let (mut delivered, mut expected, mut viewer_bytes, mut viewers) = (0u64, 0u64, 0u64, 0u64);
    for t in tallies {
        let _ = all.add(&t.latency_us);
        delivered += t.delivered;
        expected += t.expected;
        if t.viewer {
            viewer_bytes += t.bytes;
            viewers += 1;
        }
    }
    expected += unreceived;
    let ms = |q: f64| if all.is_empty() { 0.0 } else { all.value_at_quantile(q) as f64 / 1000.0 };
    let secs = options.duration.as_secs_f64().max(1e-3);
    let errors = shared.errors.seen.lock().unwrap_or_else(|e| e.into_inner()).clone();
    LoadtestReport {
        p50_ms: ms(0.50),
        p95_ms: ms(0.95),
        p99_ms: ms(0.99),
        max_ms: if all.is_empty() { 0.0 } else { all.max() as f64 / 1000.0 },
        delivered,
        expected,
        dropped: expected.saturating_sub(delivered),
        kbps_per_viewer: if viewers == 0 { 0.0 } else { viewer_bytes as f64 * 8.0 / 1000.0 / secs / viewers as f64 },
        errors,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        assert_eq!(participant_index(&participant_name(17)), Some(17));
        assert_eq!(participant_index("ada"), None);
    }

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
}
