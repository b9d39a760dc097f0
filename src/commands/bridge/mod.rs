//! `facecast bridge livelink` and `facecast bridge vmc`: a face tracker's UDP stream published to a
//! room as one participant (`docs/bridges.md`).
//!
//! Each bridge only reads datagrams into faces, with `face-capture` (sans-I/O); this file owns
//! what they share: the UDP socket, the participant, the rate cap (latest wins), the gap policy,
//! the counts with their rate-limited log lines, and the summary at exit.

pub mod livelink;
pub mod vmc;

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Subcommand};
use face_capture::vmc::VmcFace;
use face_capture::{ArkitPose, GapPolicy};
use facecast_client::{ClientError, Event, ParticipantClient};
use fap_codec::{FapFrame, FrameRate};
use hdrhistogram::Histogram;
use tokio::net::UdpSocket;
use tokio::time::Instant;

use crate::out::outln;

/// The receive buffer: the largest UDP payload fits.
const DATAGRAM_BYTES: usize = 64 * 1024;
/// The most often one kind of dropped datagram is logged.
const LOG_INTERVAL: Duration = Duration::from_secs(5);
/// The interval between easing frames during a gap (25 Hz), unless the cap is slower.
const EASE_STEP: Duration = Duration::from_millis(40);
/// The frames a publisher may send back to back before the cap spaces them; the server's own
/// token bucket allows at least this many (half a second of `limits.max_fps`, at least 2).
const BURST: f64 = 2.0;

/// `facecast bridge …`.
#[derive(Debug, Subcommand)]
pub enum BridgeCommand {
    /// Publish the faces Live Link Face (iPhone, ARKit) sends over UDP to a room.
    #[command(long_about = livelink::LONG_ABOUT)]
    Livelink(livelink::LiveLinkArgs),
    /// Publish the faces a VMC protocol sender (VSeeFace, Warudo, …) sends over UDP to a room.
    #[command(long_about = vmc::LONG_ABOUT)]
    Vmc(vmc::VmcArgs),
}

/// Runs a bridge until Ctrl-C or SIGTERM (exit 0) or until the server connection is lost (1).
pub fn run(cmd: BridgeCommand) -> Result<ExitCode, String> {
    match cmd {
        BridgeCommand::Livelink(args) => livelink::run(args),
        BridgeCommand::Vmc(args) => vmc::run(args),
    }
}

/// The room the bridges publish to, and how.
#[derive(Debug, Args)]
pub struct RoomArgs {
    /// The server, as http://HOST:PORT.
    #[arg(long)]
    url: String,
    /// The room to join.
    #[arg(long)]
    room: String,
    /// The room's join token.
    #[arg(long)]
    token: String,
    /// The participant name to publish under (default: livelink, or vmc).
    #[arg(long)]
    name: Option<String>,
    /// The face model to publish with (default: the server's default model).
    #[arg(long, value_name = "M")]
    model: Option<String>,
    /// The most frames a second to publish; faces that come faster are replaced by the latest.
    /// Keep it at or below the server's limits.max_fps (100 by default), which a room does not
    /// announce: the server refuses a stream declared faster (bad_rate).
    #[arg(long, value_name = "N", default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..=1000))]
    max_fps: u32,
    /// At exit, also write the summary as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    stats_json: Option<PathBuf>,
}

/// A kind of datagram the bridge counts and logs (at most once per [`LOG_INTERVAL`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Kind {
    /// Its key in the summary.
    pub key: &'static str,
    /// What its log line calls it.
    pub what: &'static str,
}

/// The server's error messages (`rate_limited`, `out_of_range`, …): frames it refused.
const REFUSED: Kind = Kind { key: "refused", what: "frame refused by the server" };
/// A failed `recv_from`.
const RECV_ERROR: Kind = Kind { key: "recv_error", what: "UDP receive failed" };

/// A face as a source gives it.
#[derive(Clone, Debug)]
pub(crate) enum Face {
    /// ARKit's blendshapes and rotations (Live Link Face).
    Arkit(ArkitPose),
    /// A VMC face: ARKit shapes and VRM presets.
    Vmc(VmcFace),
}

impl Face {
    fn frame(&self, number: u32, time_us: u64) -> FapFrame {
        match self {
            Face::Arkit(pose) => face_capture::arkit::mapping::frame(pose, number, time_us),
            Face::Vmc(face) => face.frame(number, time_us),
        }
    }

    /// What `gap` shows `since_us` after this face was last tracked.
    fn gap(&self, gap: &GapPolicy, since_us: u64) -> Face {
        match self {
            Face::Arkit(pose) => Face::Arkit(gap.pose(pose, since_us)),
            Face::Vmc(face) => {
                // The VRM weights fade as the pose does (`GapPolicy::pose`'s factor).
                let keep = if since_us <= gap.hold_us {
                    1.0
                } else if gap.ease_us > 0 && since_us < gap.hold_us + gap.ease_us {
                    (1.0 - (since_us - gap.hold_us) as f32 / gap.ease_us as f32).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                Face::Vmc(VmcFace {
                    pose: gap.pose(&face.pose, since_us),
                    vowels: face.vowels.map(|w| w * keep),
                    emotions: face.emotions.map(|w| w * keep),
                    high_level: face.high_level,
                })
            }
        }
    }
}

/// What one datagram gave.
// One a datagram, moved and never stored: boxing the face buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum Outcome {
    /// A tracked face.
    Face(Face),
    /// The source says it tracks no face.
    NoFace,
    /// Nothing to publish (VMC values without an `Apply`).
    Nothing,
    /// Not usable: counted under `kind` and dropped.
    Dropped(Kind, String),
}

/// One datagram read.
#[derive(Debug)]
pub(crate) struct Reading {
    pub outcome: Outcome,
    /// Something to count and log that does not drop the datagram.
    pub notice: Option<(Kind, String)>,
    /// Faces in the datagram that a later one in it replaced.
    pub superseded: u64,
    /// A one-time line for stderr (the subject locked in).
    pub announce: Option<String>,
}

impl Reading {
    pub fn of(outcome: Outcome) -> Reading {
        Reading { outcome, notice: None, superseded: 0, announce: None }
    }
}

/// A bridge's reader of datagrams.
pub(crate) trait Source {
    /// What the first line calls the sender.
    const SENDER: &'static str;
    /// The default participant name.
    const NAME: &'static str;
    /// The kinds of dropped datagram, in summary order.
    const DROPS: &'static [Kind];
    /// The kinds of notice, in summary order.
    const NOTICES: &'static [Kind];

    /// Reads one datagram.
    fn read(&mut self, datagram: &[u8]) -> Reading;

    /// Facts for the summary, as (key, value).
    fn facts(&self) -> Vec<(&'static str, serde_json::Value)>;
}

/// Binds, joins, publishes until stopped; prints the summary.
pub(crate) fn run_bridge<S: Source>(source: S, listen: &str, args: RoomArgs) -> Result<ExitCode, String> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    runtime.block_on(bridge(source, listen, args))
}

enum End {
    Stopped,
    Lost(String),
}

async fn bridge<S: Source>(mut source: S, listen: &str, args: RoomArgs) -> Result<ExitCode, String> {
    let socket = UdpSocket::bind(listen).await.map_err(|e| format!("--listen {listen}: cannot bind UDP: {e}"))?;
    let addr = socket.local_addr().map_err(|e| format!("--listen {listen}: {e}"))?;
    let name = args.name.clone().unwrap_or_else(|| S::NAME.to_owned());
    let fps = FrameRate::per_second(args.max_fps);
    let mut client = ParticipantClient::connect(&args.url, &args.room, &name, &args.token, args.model.as_deref(), fps)
        .await
        .map_err(|e| e.to_string())?;
    outln!("bridge listening on udp://{addr} ({}); publishing to room {} as {name}", S::SENDER, args.room);

    let mut state = State::new(fps);
    let mut buf = vec![0u8; DATAGRAM_BYTES];
    let mut stop = std::pin::pin!(stop_signal());
    let end = loop {
        let wake = state.next_wake();
        // Unbiased: a flood of datagrams must not starve the server's events (its pings are
        // answered by the client's reader, which stops when its events are not taken).
        tokio::select! {
            () = &mut stop => break End::Stopped,
            received = socket.recv_from(&mut buf) => {
                let now = Instant::now();
                match received {
                    Ok((len, from)) => state.datagram(&mut source, &buf[..len], from, now),
                    Err(e) => state.log.record(RECV_ERROR, e.to_string(), None, now),
                }
            }
            event = client.next_event() => match event {
                None => break End::Lost("the connection ended".into()),
                Some(Event::Closed { code, reason }) => break End::Lost(closed(code, &reason)),
                Some(Event::Error { code, message, .. }) => {
                    state.log.record(REFUSED, format!("{code}: {message}"), None, Instant::now());
                }
                Some(_) => {}
            },
            () = tokio::time::sleep_until(wake.unwrap_or_else(Instant::now)), if wake.is_some() => {}
        }
        state.log.flush_due(Instant::now());
        if let Err(e) = state.publish(&mut client).await {
            break End::Lost(lost(e));
        }
    };
    let code = match end {
        End::Stopped => {
            for message in client.close().await {
                state.log.record(REFUSED, message, None, Instant::now());
            }
            ExitCode::SUCCESS
        }
        End::Lost(reason) => {
            eprintln!("bridge: lost the connection to {} (room {}): {reason}", args.url, args.room);
            ExitCode::from(1)
        }
    };
    let (line, json) = state.summary(&source);
    eprintln!("{line}");
    if let Some(path) = &args.stats_json {
        let text = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";
        std::fs::write(path, text).map_err(|e| format!("--stats-json {}: {e}", path.display()))?;
    }
    Ok(code)
}

fn closed(code: Option<u16>, reason: &str) -> String {
    match (code, reason) {
        (Some(code), "") => format!("the server closed it ({code})"),
        (Some(code), reason) => format!("the server closed it ({code} {reason})"),
        (None, reason) => reason.to_owned(),
    }
}

fn lost(e: ClientError) -> String {
    match e {
        ClientError::Closed { code, reason, .. } => closed(code, &reason),
        other => other.to_string(),
    }
}

/// A token bucket at the cap's rate with a burst of [`BURST`] frames.
#[derive(Debug)]
struct Bucket {
    rate: f64,
    tokens: f64,
    last: Instant,
}

impl Bucket {
    fn new(rate: f64, now: Instant) -> Bucket {
        Bucket { rate, tokens: BURST, last: now }
    }

    fn refill(&mut self, now: Instant) {
        let elapsed = now.saturating_duration_since(self.last).as_secs_f64();
        self.tokens = (self.tokens + elapsed * self.rate).min(BURST);
        self.last = now;
    }

    fn take(&mut self, now: Instant) -> bool {
        self.refill(now);
        // A hair below 1 counts: the wake-up time was computed in floating point.
        if self.tokens >= 1.0 - 1e-6 {
            self.tokens = (self.tokens - 1.0).max(0.0);
            true
        } else {
            false
        }
    }

    fn ready_at(&self) -> Instant {
        if self.tokens >= 1.0 {
            self.last
        } else {
            self.last + Duration::from_secs_f64((1.0 - self.tokens) / self.rate)
        }
    }
}

/// One kind's count and when it was last logged.
#[derive(Debug, Default)]
struct Tally {
    total: u64,
    unlogged: u64,
    logged_at: Option<Instant>,
    latest: String,
}

/// Counts by kind, each logged on stderr at most once per [`LOG_INTERVAL`].
#[derive(Debug, Default)]
struct Log {
    tallies: BTreeMap<&'static str, (Kind, Tally)>,
}

impl Log {
    fn record(&mut self, kind: Kind, detail: String, from: Option<SocketAddr>, now: Instant) {
        let (_, tally) = self.tallies.entry(kind.key).or_insert_with(|| (kind, Tally::default()));
        tally.total += 1;
        tally.unlogged += 1;
        tally.latest = match from {
            Some(from) => format!("the latest from {from}: {detail}"),
            None => format!("the latest: {detail}"),
        };
        if tally.logged_at.is_none_or(|at| now.saturating_duration_since(at) >= LOG_INTERVAL) {
            Log::line(kind, tally, now);
        }
    }

    fn line(kind: Kind, tally: &mut Tally, now: Instant) {
        let since = if tally.logged_at.is_some() { " since the last such line" } else { "" };
        eprintln!("bridge: {}: {}{since} ({} in all); {}", kind.what, tally.unlogged, tally.total, tally.latest);
        tally.unlogged = 0;
        tally.logged_at = Some(now);
    }

    /// Logs the counts that waited for their interval to pass.
    fn flush_due(&mut self, now: Instant) {
        for (kind, tally) in self.tallies.values_mut() {
            if tally.unlogged > 0 && tally.logged_at.is_none_or(|at| now.saturating_duration_since(at) >= LOG_INTERVAL)
            {
                Log::line(*kind, tally, now);
            }
        }
    }

    fn next_due(&self) -> Option<Instant> {
        self.tallies
            .values()
            .filter(|(_, t)| t.unlogged > 0)
            .filter_map(|(_, t)| t.logged_at)
            .map(|at| at + LOG_INTERVAL)
            .min()
    }

    fn total(&self, kind: Kind) -> u64 {
        self.tallies.get(kind.key).map_or(0, |(_, t)| t.total)
    }
}

/// The counts for the summary.
#[derive(Debug)]
struct Stats {
    datagrams: u64,
    faces: u64,
    no_face: u64,
    published: u64,
    easing: u64,
    superseded: u64,
    /// Datagram received → its frame written to the socket, µs.
    latency: Histogram<u64>,
}

/// The publishing loop's state.
#[derive(Debug)]
struct State {
    start: Instant,
    fps: FrameRate,
    gap: GapPolicy,
    ease_step: Duration,
    bucket: Bucket,
    /// The newest face not yet published, and when its datagram came.
    pending: Option<(Face, Instant)>,
    /// The last tracked face, and when its datagram came.
    last: Option<(Face, Instant)>,
    /// The gap after `last`: when the last easing frame was made, and whether it reached neutral.
    eased_at: Option<Instant>,
    settled: bool,
    last_number: Option<u64>,
    last_frame: Option<FapFrame>,
    stats: Stats,
    log: Log,
}

impl State {
    fn new(fps: FrameRate) -> State {
        let now = Instant::now();
        let rate = fps.as_f64();
        State {
            start: now,
            fps,
            gap: GapPolicy::STANDARD,
            ease_step: EASE_STEP.max(Duration::from_secs_f64(1.0 / rate)),
            bucket: Bucket::new(rate, now),
            pending: None,
            last: None,
            eased_at: None,
            settled: true,
            last_number: None,
            last_frame: None,
            stats: Stats {
                datagrams: 0,
                faces: 0,
                no_face: 0,
                published: 0,
                easing: 0,
                superseded: 0,
                latency: Histogram::new_with_bounds(1, 60_000_000, 3).expect("valid histogram bounds"),
            },
            log: Log::default(),
        }
    }

    fn datagram<S: Source>(&mut self, source: &mut S, bytes: &[u8], from: SocketAddr, now: Instant) {
        self.stats.datagrams += 1;
        let reading = source.read(bytes);
        self.stats.superseded += reading.superseded;
        if let Some(line) = reading.announce {
            eprintln!("bridge: {line} (from {from})");
        }
        if let Some((kind, detail)) = reading.notice {
            self.log.record(kind, detail, Some(from), now);
        }
        match reading.outcome {
            Outcome::Face(face) => {
                self.stats.faces += 1;
                if self.pending.replace((face.clone(), now)).is_some() {
                    self.stats.superseded += 1;
                }
                self.last = Some((face, now));
                self.eased_at = None;
                self.settled = false;
            }
            Outcome::NoFace => self.stats.no_face += 1,
            Outcome::Nothing => {}
            Outcome::Dropped(kind, detail) => self.log.record(kind, detail, Some(from), now),
        }
    }

    /// When the next easing frame is due.
    fn easing_due(&self, tracked_at: Instant) -> Instant {
        let hold_end = tracked_at + Duration::from_micros(self.gap.hold_us);
        let end = hold_end + Duration::from_micros(self.gap.ease_us);
        (self.eased_at.unwrap_or(hold_end) + self.ease_step).min(end)
    }

    /// When the loop must wake without a datagram.
    fn next_wake(&self) -> Option<Instant> {
        let publish = if self.pending.is_some() {
            Some(self.bucket.ready_at())
        } else {
            match &self.last {
                Some((_, at)) if !self.settled => Some(self.easing_due(*at).max(self.bucket.ready_at())),
                _ => None,
            }
        };
        [publish, self.log.next_due()].into_iter().flatten().min()
    }

    /// Sends the pending face, or the gap's next easing frame, when due and the cap allows.
    async fn publish(&mut self, client: &mut ParticipantClient) -> Result<(), ClientError> {
        let now = Instant::now();
        if self.pending.is_some() {
            if !self.bucket.take(now) {
                return Ok(());
            }
            let Some((face, at)) = self.pending.take() else { return Ok(()) };
            let frame = self.frame(&face, now);
            client.send_frame(&frame).await?;
            let latency = Instant::now().saturating_duration_since(at);
            self.stats.latency.saturating_record(u64::try_from(latency.as_micros()).unwrap_or(u64::MAX).max(1));
            self.stats.published += 1;
            self.last_frame = Some(frame);
            return Ok(());
        }
        let Some((face, at)) = &self.last else { return Ok(()) };
        if self.settled || now < self.easing_due(*at) || !self.bucket.take(now) {
            return Ok(());
        }
        let since_us = u64::try_from(now.saturating_duration_since(*at).as_micros()).unwrap_or(u64::MAX);
        let eased = face.gap(&self.gap, since_us);
        self.eased_at = Some(now);
        self.settled = self.gap.is_settled(since_us);
        let frame = self.frame(&eased, now);
        let same = self.last_frame.as_ref().is_some_and(|f| {
            (f.mask, f.values, f.viseme, f.expression) == (frame.mask, frame.values, frame.viseme, frame.expression)
        });
        if !same {
            client.send_frame(&frame).await?;
            self.stats.easing += 1;
            self.last_frame = Some(frame);
        }
        Ok(())
    }

    /// The frame of `face` now: numbered by the time since the bridge began at the cap's rate
    /// (strictly rising: a number already used is skipped). The mapping keeps every value within
    /// what a standard FBA stream carries, which is what the server accepts.
    fn frame(&mut self, face: &Face, now: Instant) -> FapFrame {
        let elapsed = now.saturating_duration_since(self.start).as_secs_f64();
        let mut number = (elapsed * self.fps.as_f64()).round() as u64;
        if let Some(last) = self.last_number {
            number = number.max(last + 1);
        }
        self.last_number = Some(number);
        face.frame(u32::try_from(number).unwrap_or(u32::MAX), self.fps.frame_time_us(number))
    }

    fn summary<S: Source>(&self, source: &S) -> (String, serde_json::Value) {
        let s = &self.stats;
        let mut dropped = serde_json::Map::new();
        let mut dropped_text = Vec::new();
        for kind in S::DROPS {
            let n = self.log.total(*kind);
            dropped.insert(kind.key.into(), n.into());
            dropped_text.push(format!("{} {n}", kind.key));
        }
        let mut notices = serde_json::Map::new();
        for kind in S::NOTICES.iter().chain([&REFUSED, &RECV_ERROR]) {
            notices.insert(kind.key.into(), self.log.total(*kind).into());
        }
        let ms = |q: f64| s.latency.value_at_quantile(q) as f64 / 1000.0;
        let latency_text = if s.latency.is_empty() {
            "no frames".to_owned()
        } else {
            format!("p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms", ms(0.5), ms(0.99), s.latency.max() as f64 / 1000.0)
        };
        let line = format!(
            "bridge: {} datagrams, {} faces, {} no-face; {} faces published, {} superseded, {} easing frames; \
             dropped: {}; refused by the server {}; latency {latency_text}",
            s.datagrams,
            s.faces,
            s.no_face,
            s.published,
            s.superseded,
            s.easing,
            dropped_text.join(", "),
            self.log.total(REFUSED),
        );
        let mut json = serde_json::json!({
            "datagrams": s.datagrams,
            "faces": s.faces,
            "no_face": s.no_face,
            "published": s.published,
            "superseded": s.superseded,
            "easing": s.easing,
            "dropped": dropped,
            "notices": notices,
            "latency_ms": {
                "count": s.latency.len(),
                "p50": ms(0.5),
                "p90": ms(0.9),
                "p99": ms(0.99),
                "max": s.latency.max() as f64 / 1000.0,
            },
        });
        for (key, value) in source.facts() {
            json[key] = value;
        }
        (line, json)
    }
}

/// SIGINT (Ctrl-C) or, on Unix, SIGTERM.
async fn stop_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}

#[cfg(test)]
mod tests {
    use super::*;
    use face_capture::Blendshape;

    #[test]
    fn the_bucket_allows_a_burst_then_the_rate() {
        let t0 = Instant::now();
        let mut b = Bucket::new(50.0, t0);
        assert!(b.take(t0) && b.take(t0) && !b.take(t0));
        let ready = b.ready_at();
        assert!(ready > t0 && ready <= t0 + Duration::from_millis(21), "{:?}", ready - t0);
        assert!(b.take(ready));
    }

    #[test]
    fn vmc_faces_fade_their_vrm_weights_with_the_pose() {
        let mut pose = ArkitPose::NEUTRAL;
        pose.set(Blendshape::JawOpen, 0.8);
        let mut vowels = [0.0; 15];
        vowels[10] = 1.0;
        let face = Face::Vmc(VmcFace { pose, vowels, emotions: [0.0; 7], high_level: true });
        let gap = GapPolicy::STANDARD;
        let Face::Vmc(half) = face.gap(&gap, gap.hold_us + gap.ease_us / 2) else { unreachable!() };
        assert!((half.vowels[10] - 0.5).abs() < 1e-6 && (half.pose.weight(Blendshape::JawOpen) - 0.4).abs() < 1e-6);
        let Face::Vmc(end) = face.gap(&gap, gap.hold_us + gap.ease_us) else { unreachable!() };
        let f = Face::Vmc(end).frame(0, 0);
        assert_eq!((f.viseme.blend, f.expression.intensity1), (0, 0));
        assert!(f.mask.iter().filter(|&n| n >= 3).all(|n| f.get(n) == Some(0)));
    }
}
