//! Replaying a recording into a room: the file's frames are published by a built-in participant
//! through the same [`Publisher`] as sockets use, paced at the file's frame rate, once or looping
//! (numbers and times rising from pass to pass) until the server stops.
//!
//! The file is named relative to the record folder and must stay inside it: one plain file name
//! ending in `.fcs` (no `/`, no `..`, no leading `.`), which after following links must still be a
//! regular file in the record folder ([`resolve`]).
//!
//! A replay plays only the recordings of the room it is asked in (their names begin with the
//! room's sanitised name and `--`, and their header names the room) unless the admin token asks;
//! and recordings at a rate outside [`rate_in_bounds`] are refused before the answer.

use std::fmt;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::Ordering;

use fap_codec::{FapFrame, FrameRate};

use crate::ingest::{rate_error, rate_in_bounds};
use crate::metrics::{self, Metrics};
use crate::record::{RecordError, read_recording, sanitize};
use crate::room::{JoinError, Publisher, Room, frame_interval};
use crate::server::AppState;
use crate::shutdown::Shutdown;
use facecast_protocol::is_valid_name;
use facecast_protocol::{ErrorCode, ReplayRequest, ReplayStarted};

/// Why a replay did not start.
#[derive(Debug)]
pub enum ReplayError {
    /// The server has no record folder.
    Off,
    /// The file name is not a plain `.fcs` name inside the record folder.
    BadFile {
        /// The name given.
        file: String,
        /// Which rule it breaks.
        why: &'static str,
    },
    /// No such recording.
    NotFound {
        /// The name given.
        file: String,
    },
    /// The participant name is not valid.
    BadName(String),
    /// `max_replays` replays are playing.
    TooMany(usize),
    /// The file is another room's recording (or not one of this room's), and the request did not
    /// carry the admin token.
    OtherRoom {
        /// The name given.
        file: String,
    },
    /// The recording could not be read.
    Read {
        /// The name given.
        file: String,
        /// Why (shown without the server's path).
        error: RecordError,
    },
    /// The recording's rate is outside [`rate_in_bounds`].
    BadRate {
        /// The name given.
        file: String,
        /// Its rate.
        fps: FrameRate,
        /// The server's `limits.max_fps`.
        max_fps: u32,
    },
    /// The recording has no frames.
    Empty {
        /// The name given.
        file: String,
    },
    /// The room refused the replay's participant.
    Join(JoinError),
}

impl ReplayError {
    /// The protocol's error code.
    pub fn code(&self) -> ErrorCode {
        match self {
            ReplayError::Off => ErrorCode::ReplayOff,
            ReplayError::BadFile { .. } => ErrorCode::BadFile,
            ReplayError::NotFound { .. } => ErrorCode::NoFile,
            ReplayError::BadName(_) => ErrorCode::BadName,
            ReplayError::TooMany(_) => ErrorCode::TooManyReplays,
            ReplayError::OtherRoom { .. } => ErrorCode::OtherRoom,
            ReplayError::Read { .. } | ReplayError::Empty { .. } | ReplayError::BadRate { .. } => {
                ErrorCode::BadRecording
            }
            ReplayError::Join(e) => e.code(),
        }
    }
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReplayError::Off => write!(f, "replay is off: the server was started without --record-dir"),
            ReplayError::BadFile { file, why } => write!(f, "file '{file}': {why}"),
            ReplayError::NotFound { file } => write!(f, "file '{file}': no such recording in the record folder"),
            ReplayError::BadName(n) => {
                write!(f, "name '{n}': expected 1 to 64 ASCII letters, digits, '-', '_' or '.'")
            }
            ReplayError::TooMany(n) => write!(f, "the server is playing its most replays ({n})"),
            ReplayError::OtherRoom { file } => {
                write!(f, "file '{file}': not a recording of this room (only the admin token replays another room's)")
            }
            ReplayError::Read { file, error } => write!(f, "file '{file}': {}", error.cause()),
            ReplayError::BadRate { file, fps, max_fps } => {
                write!(f, "file '{file}': the recording's {}", rate_error(*fps, *max_fps))
            }
            ReplayError::Empty { file } => write!(f, "file '{file}': the recording has no frames"),
            ReplayError::Join(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ReplayError {}

/// The path of recording `file` in `dir`, if `file` is a plain `.fcs` file name that, links
/// followed, names a regular file inside `dir`.
pub fn resolve(dir: &Path, file: &str) -> Result<PathBuf, ReplayError> {
    check_plain_name(file)?;
    let bad = |why| Err(ReplayError::BadFile { file: file.to_owned(), why });
    let not_found = || ReplayError::NotFound { file: file.to_owned() };
    let root = dir.canonicalize().map_err(|_| not_found())?;
    let real = root.join(file).canonicalize().map_err(|_| not_found())?;
    if real.parent() != Some(root.as_path()) {
        return bad("it links to a file outside the record folder");
    }
    if !real.is_file() {
        return Err(not_found());
    }
    Ok(real)
}

/// Whether `file` is one plain `.fcs` file name (no path, not hidden).
fn check_plain_name(file: &str) -> Result<(), ReplayError> {
    let bad = |why| Err(ReplayError::BadFile { file: file.to_owned(), why });
    if file.is_empty() || file.len() > 255 {
        return bad("expected a file name of 1 to 255 bytes");
    }
    if file.contains(['/', '\\', '\0']) || Path::new(file).is_absolute() {
        return bad("expected a file name in the record folder, not a path");
    }
    if file.starts_with('.') {
        return bad("expected a file name not starting with '.'");
    }
    let mut components = Path::new(file).components();
    if !matches!((components.next(), components.next()), (Some(Component::Normal(_)), None)) {
        return bad("expected a file name in the record folder, not a path");
    }
    if !file.ends_with(".fcs") {
        return bad("expected a name ending in .fcs");
    }
    Ok(())
}

/// Whether `file` (a plain name) is named as a recording of room `room`: `ROOM--…`, the room's
/// name sanitised as [`crate::record`] does.
fn named_for_room(file: &str, room: &str) -> bool {
    file.strip_prefix(&sanitize(room)).is_some_and(|rest| rest.starts_with("--"))
}

/// Starts replaying `request.file` into `room`. `admin`: the request carried the admin token, so
/// any room's recording may play; otherwise only `room`'s own. Returns at once, once the file has
/// been read and checked; the replay plays on a task.
pub async fn start(
    app: &Arc<AppState>,
    room: &Arc<Room>,
    request: ReplayRequest,
    admin: bool,
) -> Result<ReplayStarted, ReplayError> {
    let dir = app.config.record_dir.clone().ok_or(ReplayError::Off)?;
    let other_room = || ReplayError::OtherRoom { file: request.file.clone() };
    check_plain_name(&request.file)?;
    // Before looking the file up: whether another room's file exists is not told.
    if !admin && !named_for_room(&request.file, room.name()) {
        return Err(other_room());
    }
    let path = resolve(&dir, &request.file)?;
    let name = match request.name {
        Some(n) => n,
        None => {
            let stem = request.file.strip_suffix(".fcs").unwrap_or(&request.file);
            let mut n = format!("replay-{}", sanitize(stem));
            n.truncate(64);
            n
        }
    };
    if !is_valid_name(&name) {
        return Err(ReplayError::BadName(name));
    }
    let limit = app.limits.max_replay_file_bytes;
    let read_error = |error| ReplayError::Read { file: request.file.clone(), error };
    let recording = tokio::task::spawn_blocking(move || read_recording(&path, limit))
        .await
        .map_err(|e| read_error(RecordError::Io { path: dir, doing: "read the recording", error: e.into() }))?
        .map_err(read_error)?;
    // The header names `ROOM/NAME`: a copy renamed as this room's is still the other room's.
    if !admin && recording.name.split_once('/').map(|(r, _)| r) != Some(room.name()) {
        return Err(other_room());
    }
    if recording.frames.is_empty() {
        return Err(ReplayError::Empty { file: request.file });
    }
    if !rate_in_bounds(recording.fps, app.limits.max_fps) {
        return Err(ReplayError::BadRate { file: request.file, fps: recording.fps, max_fps: app.limits.max_fps });
    }
    let slot = ReplaySlot::take(&app.metrics, app.limits.max_replays)?;
    let model = app.config.models.first().cloned().unwrap_or_else(|| "default".to_owned());
    let participant =
        crate::cluster::join_participant(app.cluster.as_ref(), room, &name, &model).await.map_err(ReplayError::Join)?;
    // The replay publishes only; its receiver half is not needed.
    drop(participant.receiver);
    let publisher = participant.publisher;
    let started = ReplayStarted {
        room: room.name().to_owned(),
        name: name.clone(),
        stream: publisher.stream(),
        frames: recording.frames.len(),
        fps: format!("{}/{}", recording.fps.numerator, recording.fps.denominator),
        looping: request.looping,
    };
    tracing::info!(room = room.name(), name, file = request.file, looping = request.looping, "replay started");
    tokio::spawn(play(publisher, recording.frames, recording.fps, request.looping, app.shutdown.clone(), slot));
    Ok(started)
}

/// One place under `max_replays`, given back on drop.
#[derive(Debug)]
struct ReplaySlot(Arc<Metrics>);

impl ReplaySlot {
    fn take(metrics: &Arc<Metrics>, max: usize) -> Result<ReplaySlot, ReplayError> {
        let max = max as u64;
        metrics
            .replays_running
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| (n < max).then_some(n + 1))
            .map_err(|_| ReplayError::TooMany(max as usize))?;
        Ok(ReplaySlot(metrics.clone()))
    }
}

impl Drop for ReplaySlot {
    fn drop(&mut self) {
        metrics::dec(&self.0.replays_running);
    }
}

/// Frame `index` of pass `pass` of a looping replay: numbers and times go on rising. `None` when
/// the numbers would pass `u32::MAX`.
pub fn looped_frame(frames: &[FapFrame], fps: FrameRate, pass: u64, index: usize) -> Option<FapFrame> {
    let first = frames.first()?;
    let last = frames.last()?;
    let span = u64::from(last.number - first.number.min(last.number)) + 1;
    let mut f = *frames.get(index)?;
    f.number = u32::try_from(u64::from(f.number) + pass * span).ok()?;
    f.time_us += pass * fps.frame_time_us(span);
    Some(f)
}

async fn play(
    publisher: Publisher,
    frames: Vec<FapFrame>,
    fps: FrameRate,
    looping: bool,
    mut shutdown: Shutdown,
    _slot: ReplaySlot,
) {
    let mut removed = publisher.removed();
    let mut ticks = tokio::time::interval(frame_interval(fps));
    ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut pass = 0u64;
    loop {
        for index in 0..frames.len() {
            tokio::select! {
                _ = shutdown.recv() => return,
                _ = removed.wait_for(|gone| *gone) => {
                    tracing::info!(room = publisher.room().name(), name = publisher.name(), "replay stopped");
                    return;
                }
                _ = ticks.tick() => {}
            }
            let Some(frame) = looped_frame(&frames, fps, pass, index) else { return };
            if let Err(e) = publisher.publish(&frame, fps) {
                tracing::warn!("replay stops: {e}");
                return;
            }
        }
        pass += 1;
        if !looping {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_cannot_leave_the_record_folder() {
        let base = std::env::temp_dir().join(format!("facecast-replay-resolve-{}", std::process::id()));
        let dir = base.join("rec");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("ok.fcs"), b"FCS1\0").unwrap();
        std::fs::write(base.join("secret.fcs"), b"FCS1\0").unwrap();
        assert_eq!(resolve(&dir, "ok.fcs").unwrap(), dir.canonicalize().unwrap().join("ok.fcs"));
        for bad in ["../secret.fcs", "/etc/passwd", "sub/ok.fcs", "..", ".hidden.fcs", "ok.fap", ""] {
            let e = resolve(&dir, bad).unwrap_err();
            assert_eq!(e.code(), ErrorCode::BadFile, "{bad}: {e}");
        }
        assert_eq!(resolve(&dir, "absent.fcs").unwrap_err().code(), ErrorCode::NoFile);
        #[cfg(unix)]
        {
            let _ = std::fs::remove_file(dir.join("out.fcs"));
            std::os::unix::fs::symlink(base.join("secret.fcs"), dir.join("out.fcs")).unwrap();
            let e = resolve(&dir, "out.fcs").unwrap_err();
            assert_eq!(e.to_string(), "file 'out.fcs': it links to a file outside the record folder");
        }
        let _ = std::fs::remove_dir_all(&base);
    }

    #[test]
    fn a_rooms_recordings_are_named_for_it() {
        assert!(named_for_room("a_b--ada--20260101T000000Z--0123456789abcdef.fcs", "a.b"));
        assert!(!named_for_room("a_bc--ada.fcs", "a_b"));
        assert!(!named_for_room("stand--ada.fcs", "a"));
    }

    #[test]
    fn looping_keeps_numbers_and_times_rising() {
        let fps = FrameRate::per_second(25);
        let frames: Vec<FapFrame> =
            (0..3).map(|n| FapFrame { number: n, time_us: u64::from(n) * 40_000, ..FapFrame::default() }).collect();
        let f = looped_frame(&frames, fps, 2, 1).unwrap();
        assert_eq!((f.number, f.time_us), (7, 280_000));
    }
}
