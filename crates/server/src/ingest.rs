//! What a publisher sends, checked before it reaches the room: stream packets decoded with the
//! publisher's own decoder state, `.fap` text fed to a push parser, FAP values checked against
//! the FAP table's ranges, the per-stream frame-rate cap and the count of bad messages.
//! No I/O: the socket code feeds messages in and acts on what comes out.

use facecast_protocol::ErrorCode;
use std::collections::VecDeque;
use std::fmt;
use std::time::{Duration, Instant};

use fap_codec::text::{ParseOptions, TextDecoder, TextError};
use fap_codec::wire::{WireDecoder, WireError, WireErrorKind};
use fap_codec::{FapFrame, FrameRate, fap_info};

/// A publisher's message that was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InputError {
    /// A binary message that is not a valid packet here.
    Packet {
        /// Where: room, participant.
        at: String,
        /// The decoding error (packet = the message's index among the publisher's binary messages).
        error: WireError,
    },
    /// `.fap` text that does not parse (after this the text input is closed).
    Text {
        /// Where: room, participant.
        at: String,
        /// The parser's error, at line:column of the concatenated chunks.
        error: TextError,
    },
    /// A key packet or `.fap` header declaring a frame rate outside [`rate_in_bounds`].
    BadRate {
        /// Where: room, participant.
        at: String,
        /// The rate declared.
        fps: FrameRate,
        /// The server's `limits.max_fps`.
        max_fps: u32,
    },
    /// A FAP value outside the range the FAP table gives it.
    OutOfRange {
        /// Where: room, participant.
        at: String,
        /// The frame number.
        frame: u32,
        /// The FAP number.
        fap: u8,
        /// Its name.
        name: &'static str,
        /// The value.
        value: i32,
        /// The largest magnitude allowed.
        limit: i32,
    },
}

impl InputError {
    /// The protocol's error code.
    pub fn code(&self) -> ErrorCode {
        match self {
            InputError::Packet { .. } => ErrorCode::BadFrame,
            InputError::Text { .. } => ErrorCode::BadText,
            InputError::BadRate { .. } => ErrorCode::BadRate,
            InputError::OutOfRange { .. } => ErrorCode::OutOfRange,
        }
    }

    /// Whether the publisher must send a key packet next.
    pub fn needs_key(&self) -> bool {
        matches!(self, InputError::Packet { .. } | InputError::BadRate { .. })
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::Packet { at, error } => write!(f, "{at}: message {}: {error}", error.packet),
            InputError::Text { at, error } => write!(f, "{at}: .fap text line {error}"),
            InputError::BadRate { at, fps, max_fps } => write!(f, "{at}: {}", rate_error(*fps, *max_fps)),
            InputError::OutOfRange { at, frame, fap, name, value, limit } => {
                write!(f, "{at}: frame {frame}: FAP{fap} ({name}) = {value} is outside -{limit}..={limit}")
            }
        }
    }
}

impl std::error::Error for InputError {}

/// The slowest rate a stream (or a recording replayed) may declare: one frame an hour.
pub const MIN_FPS: FrameRate = FrameRate { numerator: 1, denominator: 3600 };

/// Whether `fps` lies within [`MIN_FPS`] and `max_fps` frames a second (both included). A
/// publisher's key packet or `.fap` header declaring a rate outside is refused (`bad_rate`), and
/// a recording at such a rate is not replayed: a rate far above the cap would pace a replay at
/// no interval at all, one far below would hold a replay's slot for ever.
pub fn rate_in_bounds(fps: FrameRate, max_fps: u32) -> bool {
    let (n, d) = (u64::from(fps.numerator), u64::from(fps.denominator));
    n > 0 && d > 0 && n <= u64::from(max_fps) * d && n * u64::from(MIN_FPS.denominator) >= d
}

/// Why `fps` is refused, for messages.
pub fn rate_error(fps: FrameRate, max_fps: u32) -> String {
    format!(
        "frame rate {}/{} is outside {}/{} to {max_fps}/1 frames per second",
        fps.numerator, fps.denominator, MIN_FPS.numerator, MIN_FPS.denominator
    )
}

/// The range limits are the codec's: what a standard FBA stream can carry.
pub use fap_codec::fap_limit;

fn check_ranges(at: &str, frame: &FapFrame) -> Result<(), InputError> {
    for n in frame.mask.iter().filter(|&n| n >= 3) {
        let value = frame.values[usize::from(n) - 1];
        let limit = fap_limit(n).unwrap_or(0);
        if value.unsigned_abs() > limit.unsigned_abs() {
            let name = fap_info(n).map_or("?", |i| i.name);
            return Err(InputError::OutOfRange { at: at.to_owned(), frame: frame.number, fap: n, name, value, limit });
        }
    }
    Ok(())
}

/// A publisher's decoders and counters.
#[derive(Debug)]
pub struct Ingest {
    at: String,
    wire: WireDecoder,
    packets: u64,
    text: Option<TextDecoder>,
    max_fps: u32,
    rate: RateCap,
    bad: BadMessageWindow,
}

impl Ingest {
    /// For the participant `name` of room `room`.
    pub fn new(room: &str, name: &str, max_fps: u32, max_bad: u32, bad_window: Duration) -> Self {
        Ingest {
            at: format!("room {room}, stream {name}"),
            wire: WireDecoder::new(),
            packets: 0,
            text: None,
            max_fps,
            rate: RateCap::new(max_fps),
            bad: BadMessageWindow::new(max_bad, bad_window),
        }
    }

    /// Decodes a binary message into its frame (and the rate its key packet gave).
    pub fn packet(&mut self, packet: &[u8]) -> Result<(FapFrame, FrameRate), InputError> {
        let index = self.packets;
        self.packets += 1;
        let decoded = self.wire.decode(packet);
        let error = |kind: WireErrorKind| InputError::Packet {
            at: self.at.clone(),
            error: WireError { packet: index, offset: 0, kind },
        };
        let frame = decoded.map_err(error)?;
        let fps = self.wire.fps().unwrap_or(FrameRate::per_second(25));
        if !rate_in_bounds(fps, self.max_fps) {
            return Err(InputError::BadRate { at: self.at.clone(), fps, max_fps: self.max_fps });
        }
        check_ranges(&self.at, &frame)?;
        Ok((frame, fps))
    }

    /// Feeds a chunk of `.fap` text; returns the frames it completed, and the first error (after
    /// which the text input refuses everything).
    pub fn text(&mut self, chunk: &str) -> (Vec<(FapFrame, FrameRate)>, Option<InputError>) {
        let decoder = self.text.get_or_insert_with(|| TextDecoder::new(ParseOptions::default()));
        let fed = decoder.feed(chunk.as_bytes());
        let fps = decoder.header().map(|h| h.fps).unwrap_or(FrameRate::per_second(25));
        let mut frames = Vec::new();
        let mut first_error = fed.err().map(|error| InputError::Text { at: self.at.clone(), error });
        if decoder.header().is_some() && !rate_in_bounds(fps, self.max_fps) {
            // Nothing of this stream is published; every chunk is refused.
            while decoder.next_frame().is_some() {}
            let error = InputError::BadRate { at: self.at.clone(), fps, max_fps: self.max_fps };
            return (frames, first_error.or(Some(error)));
        }
        while let Some(frame) = decoder.next_frame() {
            match check_ranges(&self.at, &frame) {
                Ok(()) => frames.push((frame, fps)),
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        (frames, first_error)
    }

    /// Whether a frame may go out now under the stream's frame-rate cap.
    pub fn admit(&mut self, now: Instant) -> bool {
        self.rate.admit(now)
    }

    /// Counts a bad message; `true` when the publisher has now sent too many.
    pub fn count_bad(&mut self, now: Instant) -> bool {
        self.bad.record(now)
    }
}

/// A token bucket: `max_fps` frames a second, with a burst of half a second's worth (at least 2),
/// so that jitter in the publisher's network does not cost frames.
#[derive(Debug)]
struct RateCap {
    rate: f64,
    burst: f64,
    tokens: f64,
    last: Option<Instant>,
}

impl RateCap {
    fn new(max_fps: u32) -> Self {
        let rate = f64::from(max_fps.max(1));
        let burst = (rate / 2.0).max(2.0);
        RateCap { rate, burst, tokens: burst, last: None }
    }

    fn admit(&mut self, now: Instant) -> bool {
        if let Some(last) = self.last {
            let elapsed = now.saturating_duration_since(last).as_secs_f64();
            self.tokens = (self.tokens + elapsed * self.rate).min(self.burst);
        }
        self.last = Some(now);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// Bad messages within a sliding window: more than `max` of them within `window` is too many.
#[derive(Debug)]
pub struct BadMessageWindow {
    max: usize,
    window: Duration,
    times: VecDeque<Instant>,
}

impl BadMessageWindow {
    /// No bad messages yet.
    pub fn new(max: u32, window: Duration) -> Self {
        BadMessageWindow { max: max as usize, window, times: VecDeque::new() }
    }

    /// Counts one at `now`; `true` when there are now too many.
    pub fn record(&mut self, now: Instant) -> bool {
        while self.times.front().is_some_and(|&t| now.saturating_duration_since(t) > self.window) {
            self.times.pop_front();
        }
        self.times.push_back(now);
        self.times.len() > self.max
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fap_codec::wire::{WireEncoder, WireOptions};

    #[test]
    fn packets_decode_and_out_of_range_values_are_named() {
        let mut ingest = Ingest::new("demo", "ada", 25, 3, Duration::from_secs(10));
        let mut enc = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap();
        let mut f = FapFrame::default();
        f.set(3, 120);
        let (got, fps) = ingest.packet(&enc.encode(&f).unwrap()).unwrap();
        assert_eq!((got, fps), (f, FrameRate::per_second(25)));
        f.number = 1;
        f.set(3, 8000);
        let e = ingest.packet(&enc.encode(&f).unwrap()).unwrap_err();
        assert_eq!(e.to_string(), "room demo, stream ada: frame 1: FAP3 (open_jaw) = 8000 is outside -7440..=7440");
        let e = ingest.packet(&[0; 16 * 1024 + 1]).unwrap_err();
        assert_eq!(e.code(), ErrorCode::BadFrame);
        assert!(e.needs_key());
        assert_eq!(
            e.to_string(),
            "room demo, stream ada: message 2: byte 0 (packet 2): expected a packet of at most 16384 bytes, found 16385"
        );
        f.number = 2;
        let mut fresh = Ingest::new("demo", "ada", 25, 3, Duration::from_secs(10));
        let delta = enc.encode(&f).unwrap();
        assert_eq!(fresh.packet(&delta).unwrap_err().code(), ErrorCode::BadFrame, "a delta before any key packet");
    }

    #[test]
    fn declared_rates_are_bounded() {
        assert!(rate_in_bounds(FrameRate::per_second(100), 100));
        assert!(rate_in_bounds(MIN_FPS, 100));
        assert!(rate_in_bounds(FrameRate { numerator: 30_000, denominator: 1001 }, 30));
        for fps in [
            FrameRate::per_second(101),
            FrameRate { numerator: u32::MAX, denominator: 1 },
            FrameRate { numerator: 1, denominator: 3601 },
            FrameRate { numerator: 0, denominator: 1 },
        ] {
            assert!(!rate_in_bounds(fps, 100), "{fps:?}");
        }
        let mut ingest = Ingest::new("demo", "ada", 100, 3, Duration::from_secs(10));
        let fps = FrameRate { numerator: u32::MAX, denominator: 1 };
        let mut enc = WireEncoder::new(fps, WireOptions::default()).unwrap();
        let e = ingest.packet(&enc.encode(&FapFrame::default()).unwrap()).unwrap_err();
        assert_eq!((e.code(), e.needs_key()), (ErrorCode::BadRate, true));
        assert_eq!(
            e.to_string(),
            "room demo, stream ada: frame rate 4294967295/1 is outside 1/3600 to 100/1 frames per second"
        );
    }

    #[test]
    fn text_chunks_split_anywhere() {
        let src = "2.1 t 25 2\n0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n0 120\n0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n1 9999\n";
        let mut ingest = Ingest::new("demo", "ada", 25, 3, Duration::from_secs(10));
        let (a, e) = ingest.text(&src[..30]);
        assert!(a.is_empty() && e.is_none());
        let (b, e) = ingest.text(&src[30..]);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].0.get(3), Some(120));
        assert_eq!(e.map(|e| e.code()), Some(ErrorCode::OutOfRange));
    }

    #[test]
    fn rate_cap_and_bad_message_window() {
        let t0 = Instant::now();
        let mut cap = RateCap::new(10);
        let admitted = (0..20).filter(|_| cap.admit(t0)).count();
        assert_eq!(admitted, 5, "a burst of half a second");
        assert!(cap.admit(t0 + Duration::from_millis(100)));
        assert!(!cap.admit(t0 + Duration::from_millis(100)));
        let mut bad = BadMessageWindow::new(2, Duration::from_secs(1));
        assert!(!bad.record(t0));
        assert!(!bad.record(t0));
        assert!(bad.record(t0));
        assert!(!bad.record(t0 + Duration::from_secs(5)));
    }
}
