//! Recording publish sessions as `.fcs` stream files (`docs/wire-format.md` §4).
//!
//! The room hands a [`RecordSink`] each packet of the stream exactly as the server encoded it for
//! its receivers (so the file replays what viewers saw); the sink queues it, without waiting, for
//! a writer task that appends it to the file. The file therefore begins with a key packet: the
//! sink ignores everything before the first key packet, and after a queue overflow it asks the
//! room for a key packet and waits for it, as a slow receiver does.
//!
//! **Durability.** The writer collects whole packets (each behind its length) and writes them with
//! one `write` call at least every 500 ms ([`FLUSH_INTERVAL`]), at the session's end and when the
//! server shuts down; the writes run on tokio's blocking pool, never on the async threads. What
//! has been written is in the kernel's page cache, so a server killed with SIGKILL leaves a file
//! that decodes up to the last flush. A write is never started with part of a packet; the one
//! case in which a kill could still cut a packet is the kernel stopping a write at a page boundary
//! when the kill arrives inside that very call, and the reader's rule for that case is explicit:
//! a truncated last packet is the end of the recording ([`read_recording`]). The file is
//! `fsync`ed when the session ends; a power cut may lose the last few seconds before that.
//!
//! **Files.** A file is made when the stream's first packet comes, not before: a session that
//! publishes nothing leaves nothing. At most `limits.max_recordings` recordings are written at
//! once (all rooms); a stream that starts beyond that goes unrecorded (`recordings_refused_total`).
//! File names are made here from the room and stream names (already restricted to letters,
//! digits, `-`, `_` and `.`, and sanitised again), the start time in UTC and 64 random bits, never
//! from a path a client gave: `ROOM--NAME--20261213T155434Z--0123456789abcdef.fcs`, so that
//! nobody can guess another session's file name.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use bytes::Bytes;
use fap_codec::wire::{MAGIC, StreamFileDecoder, WireError, WireErrorKind, put_varint};
use fap_codec::{FapFrame, FrameRate};
use tokio::sync::mpsc;

use crate::config::Limits;
use crate::metrics::{self, Metrics};
use crate::shutdown::Shutdown;
use std::sync::Arc;
use std::sync::atomic::Ordering;

/// The writer writes what it has at least this often.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(500);
/// Packets queued for the writer before the sink skips to the next key packet.
const QUEUE_PACKETS: usize = 1024;
/// The writer writes at once when this much is waiting.
const BATCH_BYTES: usize = 64 * 1024;

/// Why a recording could not be started or read.
#[derive(Debug)]
pub enum RecordError {
    /// The record folder or file could not be created or written.
    Io {
        /// The path.
        path: PathBuf,
        /// What was being done.
        doing: &'static str,
        /// Why.
        error: std::io::Error,
    },
    /// A recording does not decode.
    Decode {
        /// The path.
        path: PathBuf,
        /// The codec's error.
        error: WireError,
    },
    /// A recording is larger than the server reads.
    TooLarge {
        /// The path.
        path: PathBuf,
        /// Its size in bytes.
        size: u64,
        /// The limit.
        limit: u64,
    },
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordError::Io { path, .. } | RecordError::Decode { path, .. } | RecordError::TooLarge { path, .. } => {
                write!(f, "{}: {}", path.display(), self.cause())
            }
        }
    }
}

impl RecordError {
    /// What went wrong, without the path (for answers to clients, who named only a file).
    pub fn cause(&self) -> String {
        match self {
            RecordError::Io { doing, error, .. } => format!("cannot {doing}: {error}"),
            RecordError::Decode { error, .. } => error.to_string(),
            RecordError::TooLarge { size, limit, .. } => {
                format!("{size} bytes; recordings above {limit} bytes are not replayed")
            }
        }
    }
}

impl std::error::Error for RecordError {}

/// Keeps `name` to ASCII letters, digits, `-` and `_`; anything else (`.` included, so that no
/// name can be `..`) becomes `_`. Never empty.
pub fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .take(64)
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect();
    if s.is_empty() { "_".to_owned() } else { s }
}

/// `time` as `YYYYMMDDTHHMMSSZ` (UTC).
pub fn utc_stamp(time: SystemTime) -> String {
    let secs = time.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days);
    format!("{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

/// The proleptic Gregorian date `days` after 1970-01-01 (the era arithmetic of H. Hinnant's
/// "chrono-compatible low-level date algorithms", restated for unsigned days).
fn civil_from_days(days: u64) -> (u64, u64, u64) {
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + u64::from(m <= 2);
    (y, m, d)
}

/// The room's side of a recording: queues packets for the writer, never waits.
#[derive(Debug)]
pub struct RecordSink {
    tx: mpsc::Sender<Bytes>,
    /// Nothing is queued until a key packet comes (at the start, and after an overflow).
    awaiting_key: bool,
    metrics: Arc<Metrics>,
}

/// What [`RecordSink::push`] wants from the room.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SinkState {
    /// Carry on.
    Recording,
    /// The queue overflowed: make the stream's next packet a key packet.
    NeedKey,
    /// The recording has ended (a limit, or a write error); drop the sink.
    Ended,
}

impl RecordSink {
    /// Queues one packet (`key`: whether it is a key packet).
    pub fn push(&mut self, packet: &[u8], key: bool) -> SinkState {
        if self.awaiting_key && !key {
            return SinkState::NeedKey;
        }
        match self.tx.try_send(Bytes::copy_from_slice(packet)) {
            Ok(()) => {
                self.awaiting_key = false;
                SinkState::Recording
            }
            Err(mpsc::error::TrySendError::Full(_)) => {
                metrics::inc(&self.metrics.recording_packets_dropped);
                self.awaiting_key = true;
                SinkState::NeedKey
            }
            Err(mpsc::error::TrySendError::Closed(_)) => SinkState::Ended,
        }
    }
}

/// Starts recording the stream `name` of room `room` into a new file in `dir` (made if absent),
/// made when the first packet comes. Returns the sink for the room; the writer task runs until the
/// sink is dropped (the session's end) or a limit of `limits` is reached, holding `shutdown` so
/// that the server's graceful shutdown waits for its last write.
pub fn start(
    dir: &Path,
    room: &str,
    name: &str,
    limits: &Limits,
    metrics: Arc<Metrics>,
    shutdown: Shutdown,
) -> RecordSink {
    let (tx, rx) = mpsc::channel(QUEUE_PACKETS);
    let writer = Writer {
        dir: dir.to_owned(),
        room: room.to_owned(),
        name: name.to_owned(),
        file: None,
        path: PathBuf::new(),
        written: 0,
        max_bytes: limits.max_recording_bytes,
        max_duration: Duration::from_secs(limits.max_recording_secs),
        max_recordings: limits.max_recordings,
        metrics: metrics.clone(),
    };
    tokio::spawn(writer.run(rx, shutdown));
    RecordSink { tx, awaiting_key: true, metrics }
}

/// 64 random bits as 16 lowercase hex digits.
fn random_hex() -> Result<String, std::io::Error> {
    crate::hex::random::<8>().map_err(|e| std::io::Error::other(e.to_string()))
}

/// The name of a new recording of stream `name` in room `room`, started at `time`.
pub fn file_name(room: &str, name: &str, time: SystemTime) -> Result<String, std::io::Error> {
    Ok(format!("{}--{}--{}--{}.fcs", sanitize(room), sanitize(name), utc_stamp(time), random_hex()?))
}

/// Creates a new recording of `room/name` in `dir` without overwriting anything, with its header.
fn create_file(dir: &Path, room: &str, name: &str) -> Result<(std::fs::File, PathBuf, u64), RecordError> {
    std::fs::create_dir_all(dir).map_err(|error| RecordError::Io {
        path: dir.to_owned(),
        doing: "create the record folder",
        error,
    })?;
    let header_name = format!("{room}/{name}");
    let mut header = MAGIC.to_vec();
    put_varint(&mut header, header_name.len() as u64);
    header.extend_from_slice(header_name.as_bytes());
    let mut last = None;
    // 64 random bits: a clash is next to impossible, but never overwrite.
    for _ in 0..4 {
        let file_name = file_name(room, name, SystemTime::now()).map_err(|error| RecordError::Io {
            path: dir.to_owned(),
            doing: "name a recording",
            error,
        })?;
        let path = dir.join(file_name);
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(mut file) => {
                file.write_all(&header).map_err(|error| RecordError::Io {
                    path: path.clone(),
                    doing: "write the file header",
                    error,
                })?;
                return Ok((file, path, header.len() as u64));
            }
            Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => last = Some((path, error)),
            Err(error) => return Err(RecordError::Io { path, doing: "create a recording", error }),
        }
    }
    let (path, error) = last.expect("tried");
    Err(RecordError::Io { path, doing: "create a recording", error })
}

/// One place under `max_recordings`, given back on drop.
#[derive(Debug)]
struct RecordingSlot(Arc<Metrics>);

impl RecordingSlot {
    fn take(metrics: &Arc<Metrics>, max: usize) -> Option<RecordingSlot> {
        let max = max as u64;
        metrics
            .recordings_open
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| (n < max).then_some(n + 1))
            .ok()?;
        Some(RecordingSlot(metrics.clone()))
    }
}

impl Drop for RecordingSlot {
    fn drop(&mut self) {
        metrics::dec(&self.0.recordings_open);
    }
}

#[derive(Debug)]
struct Writer {
    dir: PathBuf,
    room: String,
    name: String,
    /// `None` until the first packet (and after a write error).
    file: Option<std::fs::File>,
    path: PathBuf,
    written: u64,
    max_bytes: u64,
    max_duration: Duration,
    max_recordings: usize,
    metrics: Arc<Metrics>,
}

impl Writer {
    async fn run(mut self, mut rx: mpsc::Receiver<Bytes>, _alive: Shutdown) {
        // Nothing is made before the stream's first packet.
        let Some(first) = rx.recv().await else { return };
        let Some(slot) = RecordingSlot::take(&self.metrics, self.max_recordings) else {
            metrics::inc(&self.metrics.recordings_refused);
            let (room, name, max) = (&self.room, &self.name, self.max_recordings);
            tracing::warn!(room, name, "not recorded: {max} recordings (limits.max_recordings) are being written");
            return;
        };
        let (dir, room, name) = (self.dir.clone(), self.room.clone(), self.name.clone());
        match tokio::task::spawn_blocking(move || create_file(&dir, &room, &name)).await {
            Ok(Ok((file, path, header_len))) => {
                tracing::info!(room = self.room, name = self.name, path = %path.display(), "recording");
                self.file = Some(file);
                self.path = path;
                // The limit is on the whole file, header included.
                self.written = header_len;
            }
            Ok(Err(e)) => {
                tracing::warn!(room = self.room, name = self.name, "not recorded: {e}");
                return;
            }
            Err(e) => {
                tracing::warn!(room = self.room, name = self.name, "not recorded: {e}");
                return;
            }
        }
        let started = Instant::now();
        let mut batch = Vec::with_capacity(4096);
        let mut ticks = tokio::time::interval(FLUSH_INTERVAL);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut limit_hit = None;
        let mut first = Some(first);
        loop {
            let packet = match first.take() {
                Some(packet) => Some(Some(packet)),
                None => tokio::select! {
                    packet = rx.recv() => Some(packet),
                    _ = ticks.tick() => None,
                },
            };
            match packet {
                Some(packet) => match packet {
                    Some(packet) => {
                        let mut framed = Vec::with_capacity(packet.len() + 3);
                        put_varint(&mut framed, packet.len() as u64);
                        framed.extend_from_slice(&packet);
                        if self.written + (batch.len() + framed.len()) as u64 > self.max_bytes {
                            limit_hit = Some(format!("{} bytes", self.max_bytes));
                            break;
                        }
                        batch.extend_from_slice(&framed);
                        if batch.len() >= BATCH_BYTES && !self.write(&mut batch).await {
                            break;
                        }
                    }
                    None => break,
                },
                None => {
                    if !batch.is_empty() && !self.write(&mut batch).await {
                        break;
                    }
                    if started.elapsed() >= self.max_duration {
                        limit_hit = Some(format!("{} s", self.max_duration.as_secs()));
                        break;
                    }
                }
            }
        }
        // The sink sees `Closed` from now on and the room drops it.
        rx.close();
        if !batch.is_empty() {
            self.write(&mut batch).await;
        }
        if let Some(limit) = limit_hit {
            tracing::warn!(path = %self.path.display(), "recording stopped at its limit of {limit}");
        }
        if let Some(file) = self.file.take() {
            let path = self.path.clone();
            let synced = tokio::task::spawn_blocking(move || file.sync_data()).await;
            if let Ok(Err(e)) = synced {
                tracing::warn!("{}: cannot sync the recording: {e}", path.display());
            }
        }
        drop(slot);
        tracing::debug!(path = %self.path.display(), bytes = self.written, "recording closed");
    }

    /// Writes `batch` (whole packets) with one `write_all` on the blocking pool; `false` when the
    /// recording must stop.
    async fn write(&mut self, batch: &mut Vec<u8>) -> bool {
        let Some(mut file) = self.file.take() else { return false };
        let data = std::mem::take(batch);
        let result = tokio::task::spawn_blocking(move || {
            let r = file.write_all(&data);
            (file, data, r)
        })
        .await;
        match result {
            Ok((file, mut data, Ok(()))) => {
                self.written += data.len() as u64;
                data.clear();
                *batch = data;
                self.file = Some(file);
                true
            }
            Ok((_, _, Err(e))) => {
                tracing::warn!("{}: recording stopped: cannot write: {e}", self.path.display());
                false
            }
            Err(e) => {
                tracing::warn!("{}: recording stopped: {e}", self.path.display());
                false
            }
        }
    }
}

/// A recording read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The stream name in its header (`room/name`).
    pub name: String,
    /// The rate of its first key packet.
    pub fps: FrameRate,
    /// The frames.
    pub frames: Vec<FapFrame>,
    /// Whether the file ended inside a packet (a server killed in mid-write); the frames are
    /// those before it.
    pub truncated: bool,
}

/// Reads a recording of at most `max_bytes`. A file that ends inside its last packet is read up
/// to that packet (see the module's notes on durability); any other damage is an error.
pub fn read_recording(path: &Path, max_bytes: u64) -> Result<Recording, RecordError> {
    let io = |doing, error| RecordError::Io { path: path.to_owned(), doing, error };
    let size = std::fs::metadata(path).map_err(|e| io("read the recording", e))?.len();
    if size > max_bytes {
        return Err(RecordError::TooLarge { path: path.to_owned(), size, limit: max_bytes });
    }
    let bytes = std::fs::read(path).map_err(|e| io("read the recording", e))?;
    let mut decoder = StreamFileDecoder::new();
    let decode = |error| RecordError::Decode { path: path.to_owned(), error };
    decoder.feed(&bytes).map_err(decode)?;
    let truncated = match decoder.finish() {
        Ok(()) => false,
        Err(e) if e.kind == WireErrorKind::UnexpectedEnd && decoder.name().is_some() => true,
        Err(e) => return Err(decode(e)),
    };
    let name = decoder.name().unwrap_or_default().to_owned();
    let mut frames = Vec::new();
    while let Some(f) = decoder.next_frame() {
        frames.push(f);
    }
    let fps = decoder.fps().unwrap_or(FrameRate::per_second(25));
    Ok(Recording { name, fps, frames, truncated })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_sanitised_and_stamps_are_utc() {
        assert_eq!(sanitize("../etc/passwd"), "___etc_passwd");
        assert_eq!(sanitize(".."), "__");
        assert_eq!(sanitize(""), "_");
        assert_eq!(sanitize("ada-1_x"), "ada-1_x");
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        // 2026-12-13 15:54:34 UTC.
        assert_eq!(utc_stamp(UNIX_EPOCH + Duration::from_secs(1_797_177_274)), "20261213T155434Z");
        // 2000-02-29 (a leap day in a century year).
        assert_eq!(utc_stamp(UNIX_EPOCH + Duration::from_secs(951_782_400)), "20000229T000000Z");
    }

    #[test]
    fn file_names_carry_64_random_bits() {
        let a = file_name("a.b", "ada", UNIX_EPOCH).unwrap();
        let b = file_name("a.b", "ada", UNIX_EPOCH).unwrap();
        assert_ne!(a, b);
        let random = a.strip_prefix("a_b--ada--19700101T000000Z--").unwrap().strip_suffix(".fcs").unwrap();
        assert!(random.len() == 16 && random.bytes().all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()));
    }
}
