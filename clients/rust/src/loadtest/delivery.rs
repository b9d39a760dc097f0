//! Delivery accounting: what the receivers share (when each frame was sent, who has finished,
//! the errors), and each receiver's tally of what came, with its latency on this process's clock.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, RwLock};

use hdrhistogram::Histogram;
use tokio::time::Instant;

use super::lean::Arrival;
use super::{DRAIN_LIMIT, LoadtestProgress};
use crate::Event;

/// Deliveries a receiver counts before it adds them to the shared progress counter.
const PROGRESS_STEP: u64 = 32;
/// Distinct error messages kept in the report.
const MAX_ERRORS: usize = 100;

/// Send times a publisher's log keeps: its latest frames only, so that a long run (a soak) holds
/// the generator's memory flat. 4 096 frames are 136 s at 30 frames/s; a frame that arrives later
/// than that is an error, not a latency.
const SEND_WINDOW: usize = 4096;

/// When each of one publisher's latest frames was sent, and how many it has sent in all.
#[derive(Debug, Default)]
pub(super) struct SendLog {
    /// Frames sent in all.
    sent: u64,
    /// The send times of frames `sent - recent.len()` to `sent - 1`.
    recent: VecDeque<Instant>,
}

/// When frame `number` was sent, as far as its log knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SentAt {
    At(Instant),
    /// Not (yet) sent.
    Never,
    /// Sent, but so long ago that its time is no longer kept.
    Forgotten,
}

impl SendLog {
    pub(super) fn push(&mut self, at: Instant) {
        if self.recent.len() == SEND_WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(at);
        self.sent += 1;
    }

    /// Takes back the latest frame (its send failed).
    pub(super) fn pop(&mut self) {
        if self.recent.pop_back().is_some() {
            self.sent -= 1;
        }
    }

    pub(super) fn sent(&self) -> u64 {
        self.sent
    }

    pub(super) fn get(&self, number: u32) -> SentAt {
        let number = u64::from(number);
        let first = self.sent - self.recent.len() as u64;
        if number >= self.sent {
            SentAt::Never
        } else if number < first {
            SentAt::Forgotten
        } else {
            SentAt::At(self.recent[(number - first) as usize])
        }
    }
}

#[derive(Debug, Default)]
pub(super) struct Errors {
    pub(super) seen: Mutex<Vec<String>>,
    pub(super) progress: Arc<LoadtestProgress>,
}

impl Errors {
    pub(super) fn push(&self, message: String) {
        self.progress.errors.fetch_add(1, Ordering::Relaxed);
        let mut seen = self.seen.lock().unwrap_or_else(|e| e.into_inner());
        if seen.len() < MAX_ERRORS && !seen.contains(&message) {
            seen.push(message);
        }
    }
}

/// What the receivers share.
#[derive(Debug)]
pub(super) struct Shared {
    /// Per room, per participant index.
    pub(super) logs: Vec<Vec<Arc<RwLock<SendLog>>>>,
    /// Publishers that have finished.
    pub(super) finished: AtomicUsize,
    pub(super) publishers: usize,
    /// How long receivers wait for stragglers: set when the first of them sees every publisher done.
    pub(super) drain_until: Mutex<Option<Instant>>,
    pub(super) errors: Errors,
    /// The share of published frames a viewer should get: 1, or in `frame` mode the asked-for rate
    /// over the stream's (a renderer draws at most that many; it skips the rest by design).
    pub(super) viewer_share: f64,
}

impl Shared {
    pub(super) fn all_finished(&self) -> bool {
        self.finished.load(Ordering::Acquire) >= self.publishers
    }

    /// What receiver `own` (a participant index; `None`: a viewer) of `room` should get.
    pub(super) fn expected_for(&self, room: usize, own: Option<usize>) -> u64 {
        let all = self.published_by_others(room, own);
        match own {
            Some(_) => all,
            None => (all as f64 * self.viewer_share).floor() as u64,
        }
    }

    pub(super) fn published_by_others(&self, room: usize, own: Option<usize>) -> u64 {
        self.logs[room]
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != own)
            .map(|(_, log)| log.read().unwrap_or_else(|e| e.into_inner()).sent())
            .sum()
    }
}

/// One receiver's tally.
#[derive(Debug)]
pub(super) struct Tally {
    pub(super) latency_us: Histogram<u64>,
    pub(super) delivered: u64,
    pub(super) expected: u64,
    pub(super) bytes: u64,
    pub(super) viewer: bool,
    /// The URL index it connected to.
    pub(super) node: usize,
}

pub(super) fn participant_name(index: usize) -> String {
    format!("lt-p{index}")
}

pub(super) fn participant_index(name: &str) -> Option<usize> {
    name.strip_prefix("lt-p")?.parse().ok()
}

pub(super) fn new_histogram() -> Histogram<u64> {
    // 1 µs to 10 min at 3 significant digits; the bounds are constants, so this cannot fail.
    Histogram::new_with_bounds(1, 600_000_000, 3).unwrap_or_else(|_| Histogram::new(3).expect("3 digits is valid"))
}

/// A receiver's bookkeeping while it runs: whose stream each stream id is, and its tally.
pub(super) struct Receipts<'a> {
    pub(super) who: String,
    pub(super) room: usize,
    pub(super) shared: &'a Shared,
    pub(super) progress: &'a LoadtestProgress,
    /// Stream id → the publishing participant's index.
    pub(super) names: HashMap<u32, usize>,
    pub(super) tally: Tally,
}

impl<'a> Receipts<'a> {
    pub(super) fn new(
        who: String,
        room: usize,
        shared: &'a Shared,
        progress: &'a LoadtestProgress,
        viewer: bool,
        node: usize,
    ) -> Self {
        let tally = Tally { latency_us: new_histogram(), delivered: 0, expected: 0, bytes: 0, viewer, node };
        Receipts { who, room, shared, progress, names: HashMap::new(), tally }
    }

    /// Counts one arrival: a packet read as far as its header, or an event.
    pub(super) fn arrival(&mut self, arrival: &Arrival) {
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
    pub(super) fn event(&mut self, event: &Event) {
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
    pub(super) fn deliver(&mut self, stream: u32, number: u32, now: Instant) -> bool {
        let Some(&p) = self.names.get(&stream) else { return false };
        let Some(log) = self.shared.logs[self.room].get(p) else { return false };
        let sent = log.read().unwrap_or_else(|e| e.into_inner()).get(number);
        let sent = match sent {
            SentAt::At(sent) => sent,
            SentAt::Never => {
                self.shared.errors.push(format!("{}: frame {number} of {p} was never sent", self.who));
                return false;
            }
            SentAt::Forgotten => {
                let late = format!("more than {SEND_WINDOW} frames after it was sent");
                self.shared.errors.push(format!("{}: frame {number} of {p} came {late}", self.who));
                return false;
            }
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

/// Whether a receiver may stop: publishing is over and it has everything, or the drain time is up.
pub(super) fn may_stop(shared: &Shared, tally: &mut Tally, room: usize, own: Option<usize>) -> bool {
    if !shared.all_finished() {
        return false;
    }
    let mut until = shared.drain_until.lock().unwrap_or_else(|e| e.into_inner());
    let deadline = *until.get_or_insert_with(|| Instant::now() + DRAIN_LIMIT);
    drop(until);
    tally.expected = shared.expected_for(room, own);
    tally.delivered >= tally.expected || Instant::now() >= deadline
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    pub(super) fn names_round_trip() {
        assert_eq!(participant_index(&participant_name(17)), Some(17));
        assert_eq!(participant_index("ada"), None);
    }

    #[test]
    fn send_log_keeps_the_latest_window_and_the_count() {
        let start = Instant::now();
        let at = |i: u64| start + std::time::Duration::from_millis(i);
        let mut log = SendLog::default();
        for i in 0..(SEND_WINDOW as u64 + 10) {
            log.push(at(i));
        }
        assert_eq!(log.sent(), SEND_WINDOW as u64 + 10);
        assert_eq!(log.recent.len(), SEND_WINDOW);
        assert_eq!(log.get(9), SentAt::Forgotten);
        assert_eq!(log.get(10), SentAt::At(at(10)));
        assert_eq!(log.get(SEND_WINDOW as u32 + 9), SentAt::At(at(SEND_WINDOW as u64 + 9)));
        assert_eq!(log.get(SEND_WINDOW as u32 + 10), SentAt::Never);
        log.pop();
        assert_eq!(log.sent(), SEND_WINDOW as u64 + 9);
        assert_eq!(log.get(SEND_WINDOW as u32 + 9), SentAt::Never);
    }
}
