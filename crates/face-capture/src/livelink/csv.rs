//! Live Link Face CSV takes: what the iPhone app records beside its video.
//!
//! The header is `Timecode,BlendShapeCount,` (newer versions spell it `BlendshapeCount`), the 52
//! blendshape names and the nine rotations (`HeadYaw` … `RightEyeRoll`), in any order: columns
//! are read by name, because the app's CSV order is not its packet order. A row is
//! `HH:MM:SS:FF.mmm,61,…` (weights 0..=1, angles in radians), or `HH:MM:SS:FF.mmm,0` where no face
//! was tracked. The timecode's frame field counts at the timecode's rate (60 in the app), and a
//! take is sampled at that rate or a fraction of it (30 Hz takes step by 2): [`parse`] finds both,
//! numbers the rows' frames from the first, and [`LiveLinkTake::frames`] makes one [`FapFrame`]
//! per frame, filling lost and dropped frames by [`GapPolicy`].

use std::fmt;

use fap_codec::{FapFrame, FrameRate};

use crate::arkit::{ArkitPose, BLENDSHAPE_COUNT, Blendshape, Rotation, mapping};
use crate::gap::GapPolicy;

/// The longest line accepted, in bytes (a row of 61 values is about 800).
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// The most rows accepted: 4.6 hours at 60 Hz.
pub const MAX_ROWS: usize = 1_000_000;
/// The most frame numbers a take may span, dropped frames included: as many as [`MAX_ROWS`].
pub const MAX_FRAMES: u32 = MAX_ROWS as u32;
/// The timecode rates a take may count in; the smallest above the largest frame field is taken.
pub const TIMECODE_RATES: [u32; 7] = [24, 25, 30, 48, 50, 60, 120];
/// The timecode rate assumed when a take is too short to show it: the app's own.
pub const DEFAULT_TIMECODE_RATE: u32 = 60;

const ROTATION_NAMES: [&str; 9] = [
    "HeadYaw",
    "HeadPitch",
    "HeadRoll",
    "LeftEyeYaw",
    "LeftEyePitch",
    "LeftEyeRoll",
    "RightEyeYaw",
    "RightEyePitch",
    "RightEyeRoll",
];

/// A malformed take: where (1-based line and column) and what was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TakeError {
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
    /// What was expected, and what was found.
    pub message: String,
}

impl fmt::Display for TakeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for TakeError {}

/// A timecode, `HH:MM:SS:FF.fraction`, as read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timecode {
    /// Hours, minutes, seconds.
    pub hms: [u32; 3],
    /// The frame field.
    pub frame: u32,
    /// The sub-frame fraction, 0..1.
    pub subframe: f64,
}

impl Timecode {
    fn seconds_of_day(&self) -> u32 {
        (self.hms[0] * 60 + self.hms[1]) * 60 + self.hms[2]
    }
}

impl fmt::Display for Timecode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [h, m, s] = self.hms;
        write!(f, "{h:02}:{m:02}:{s:02}:{:02}", self.frame)?;
        if self.subframe > 0.0 {
            write!(f, ".{:03}", (self.subframe * 1000.0).round() as u32)?;
        }
        Ok(())
    }
}

/// One row of a take.
#[derive(Clone, Debug, PartialEq)]
pub struct TakeRow {
    /// Its line in the file.
    pub line: usize,
    /// Its timecode.
    pub timecode: Timecode,
    /// Its frame number, counted at the take's rate from the first row (0).
    pub number: u32,
    /// What was tracked; `None` where the face was lost.
    pub pose: Option<ArkitPose>,
}

/// A Live Link Face take, read.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveLinkTake {
    /// The count column's name as spelled (`BlendShapeCount` or `BlendshapeCount`).
    pub count_column: String,
    /// The rate the timecodes' frame field counts at.
    pub timecode_rate: u32,
    /// Whether the take was too short to show it, and [`DEFAULT_TIMECODE_RATE`] was assumed.
    pub timecode_rate_assumed: bool,
    /// The rate the take was sampled at: the timecode rate over the rows' usual step.
    pub fps: FrameRate,
    /// Whether the header has the head's rotation (and the rows say something other than 0).
    pub head_rotation: bool,
    /// Whether the header has the eyes' rotations (and the rows say something other than 0).
    pub eye_rotation: bool,
    /// The rows, in order, numbers strictly rising.
    pub rows: Vec<TakeRow>,
}

/// A take's frames, and what was made up for lost or dropped frames.
#[derive(Clone, Debug, PartialEq)]
pub struct TakeFrames {
    /// The frames, numbers rising.
    pub frames: Vec<FapFrame>,
    /// Rows that said the face was lost.
    pub lost: usize,
    /// Frame numbers no row had (the app dropped them, or the face was away).
    pub dropped: usize,
    /// Lost or dropped frames not written because the gap had already reached neutral.
    pub skipped: usize,
}

impl LiveLinkTake {
    /// Rows where the face was lost.
    pub fn lost_rows(&self) -> usize {
        self.rows.iter().filter(|r| r.pose.is_none()).count()
    }

    /// The take as FAP frames by [`mapping::frame`]: one per row, and one per frame no row has
    /// (dropped), numbered as the rows are. A lost or dropped frame shows the last tracked face by
    /// `gap`; once the gap has reached neutral (or before the first tracked face) one neutral
    /// frame is written and then none until the face is back, as the bridges send nothing then:
    /// a player holds the neutral frame, and a long look away costs no frames.
    pub fn frames(&self, gap: &GapPolicy) -> TakeFrames {
        let mut out = TakeFrames { frames: Vec::with_capacity(self.rows.len()), lost: 0, dropped: 0, skipped: 0 };
        let mut last: Option<(ArkitPose, u64)> = None;
        let mut settled = false;
        let mut next = 0u32;
        for row in &self.rows {
            out.dropped += (row.number - next) as usize;
            out.lost += usize::from(row.pose.is_none());
            for number in (next..row.number).map(Some).chain([None]) {
                let (number, tracked) = match number {
                    Some(n) => (n, None),
                    None => (row.number, row.pose.as_ref()),
                };
                let time_us = self.fps.frame_time_us(u64::from(number));
                let pose = match (tracked, &last) {
                    (Some(pose), _) => {
                        last = Some((*pose, time_us));
                        settled = false;
                        *pose
                    }
                    (None, _) if settled => {
                        out.skipped += 1;
                        continue;
                    }
                    (None, Some((pose, at))) => {
                        let since = time_us.saturating_sub(*at);
                        settled = gap.is_settled(since);
                        gap.pose(pose, since)
                    }
                    (None, None) => {
                        settled = true;
                        ArkitPose::NEUTRAL
                    }
                };
                out.frames.push(mapping::frame(&pose, number, time_us));
            }
            next = row.number + 1;
        }
        out
    }
}

enum Column {
    Shape(Blendshape),
    Rotation(usize),
}

/// Reads a take. `bytes` is the whole file (UTF-8, LF or CRLF line ends, an optional BOM).
pub fn parse(bytes: &[u8]) -> Result<LiveLinkTake, TakeError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut lines = Lines { rest: bytes, number: 0 };
    let (line_no, header) = loop {
        match lines.next()? {
            Some((_, "")) => continue,
            Some(found) => break found,
            None => return Err(err(1, 1, "expected a header line 'Timecode,BlendShapeCount,…', found an empty file")),
        }
    };
    let names: Vec<&str> = header.split(',').collect();
    let names = match names.last() {
        Some(&"") => &names[..names.len() - 1],
        _ => &names[..],
    };
    if names.first().map(|n| n.trim()) != Some("Timecode") {
        return Err(err(line_no, 1, format!("expected the header to begin 'Timecode,', found '{}'", clip(header))));
    }
    let count_column = names.get(1).map(|n| n.trim()).unwrap_or("");
    if !count_column.eq_ignore_ascii_case("BlendShapeCount") {
        let col = names[0].len() + 2;
        return Err(err(
            line_no,
            col,
            format!("expected 'BlendShapeCount' as the second column, found '{}'", clip(count_column)),
        ));
    }
    let mut columns = Vec::with_capacity(names.len() - 2);
    let mut seen_shapes = [false; BLENDSHAPE_COUNT];
    let mut seen_rotations = [false; 9];
    let mut col = names[0].len() + names[1].len() + 3;
    for name in &names[2..] {
        let trimmed = name.trim();
        let column = if let Some(shape) = Blendshape::from_name(trimmed) {
            if std::mem::replace(&mut seen_shapes[shape.index()], true) {
                return Err(err(line_no, col, format!("column '{trimmed}' appears twice")));
            }
            Column::Shape(shape)
        } else if let Some(i) = ROTATION_NAMES.iter().position(|r| r.eq_ignore_ascii_case(trimmed)) {
            if std::mem::replace(&mut seen_rotations[i], true) {
                return Err(err(line_no, col, format!("column '{trimmed}' appears twice")));
            }
            Column::Rotation(i)
        } else {
            return Err(err(
                line_no,
                col,
                format!(
                    "expected an ARKit blendshape or a rotation (HeadYaw … RightEyeRoll) as a column name, found '{}'",
                    clip(trimmed)
                ),
            ));
        };
        columns.push(column);
        col += name.chars().count() + 1;
    }
    if let Some(missing) = Blendshape::ALL.iter().find(|b| !seen_shapes[b.index()]) {
        return Err(err(
            line_no,
            1,
            format!("expected a column for each of ARKit's 52 blendshapes; '{}' is missing", missing.unreal_name()),
        ));
    }
    let head_columns = seen_rotations[..3].iter().all(|&s| s);
    let eye_columns = seen_rotations[3..].iter().all(|&s| s);

    // Rows (line, timecode, whole seconds since the first day's midnight, pose), numbered once
    // the rate is known.
    let mut raw: Vec<(usize, Timecode, f64, Option<ArkitPose>)> = Vec::new();
    let mut head_moves = false;
    let mut eyes_move = false;
    let mut day_offset = 0.0f64;
    let mut previous_day_seconds: Option<u32> = None;
    while let Some((line_no, line)) = lines.next()? {
        if line.is_empty() {
            continue;
        }
        if raw.len() == MAX_ROWS {
            return Err(err(line_no, 1, format!("a take may have at most {MAX_ROWS} rows")));
        }
        let mut fields = line.split(',');
        let tc_text = fields.next().unwrap_or("");
        let timecode = parse_timecode(tc_text).map_err(|m| err(line_no, 1, m))?;
        // A take that runs past midnight: the clock wraps to 00:00:00.
        let day_seconds = timecode.seconds_of_day();
        if let Some(prev) = previous_day_seconds
            && day_seconds + 12 * 3600 < prev
        {
            day_offset += 86_400.0;
        }
        previous_day_seconds = Some(day_seconds);
        let mut col = tc_text.chars().count() + 2;
        let count_text = fields.next().unwrap_or("");
        let count: usize = count_text.trim().parse().map_err(|_| {
            err(line_no, col, format!("expected the blendshape count (a whole number), found '{}'", clip(count_text)))
        })?;
        col += count_text.chars().count() + 1;
        let pose = if count == 0 && fields.clone().all(|f| f.trim().is_empty()) {
            None
        } else {
            let values: Vec<&str> = fields.collect();
            let values = match values.last() {
                Some(&"") if values.len() == columns.len() + 1 => &values[..columns.len()],
                _ => &values[..],
            };
            if values.len() != columns.len() {
                return Err(err(
                    line_no,
                    col,
                    format!(
                        "expected {} values after the count (one per header column), found {}",
                        columns.len(),
                        values.len()
                    ),
                ));
            }
            if count != columns.len() {
                return Err(err(
                    line_no,
                    col - count_text.chars().count() - 1,
                    format!(
                        "expected the count {} (the header's value columns) or 0 (no face), found {count}",
                        columns.len()
                    ),
                ));
            }
            let mut pose = ArkitPose::NEUTRAL;
            let mut rotations = [0.0f32; 9];
            for (text, column) in values.iter().zip(&columns) {
                let value: f32 = text.trim().parse().ok().filter(|v: &f32| v.is_finite()).ok_or_else(|| {
                    let name = match column {
                        Column::Shape(s) => s.unreal_name(),
                        Column::Rotation(i) => ROTATION_NAMES[*i],
                    };
                    err(line_no, col, format!("expected a number for '{name}', found '{}'", clip(text)))
                })?;
                match column {
                    Column::Shape(shape) => pose.set(*shape, value),
                    Column::Rotation(i) => rotations[*i] = value,
                }
                col += text.chars().count() + 1;
            }
            let rotation = |r: &[f32]| Rotation { yaw: r[0], pitch: r[1], roll: r[2] };
            if head_columns {
                pose.head = Some(rotation(&rotations[0..3]));
                head_moves |= rotations[0..3].iter().any(|&v| v != 0.0);
            }
            if eye_columns {
                pose.left_eye = Some(rotation(&rotations[3..6]));
                pose.right_eye = Some(rotation(&rotations[6..9]));
                eyes_move |= rotations[3..9].iter().any(|&v| v != 0.0);
            }
            Some(pose)
        };
        raw.push((line_no, timecode, day_offset + f64::from(day_seconds), pose));
    }
    if raw.is_empty() {
        return Err(err(lines.number.max(1), 1, "expected at least one row after the header, found none"));
    }

    let max_frame = raw.iter().map(|r| r.1.frame).max().unwrap_or(0);
    let Some((timecode_rate, timecode_rate_assumed)) = timecode_rate(&raw, max_frame) else {
        let line = raw.iter().find(|r| r.1.frame == max_frame).map(|r| r.0).unwrap_or(1);
        return Err(err(line, 10, format!("expected a timecode frame field below 120, found {max_frame}")));
    };
    // Time in timecode frames.
    let rate = f64::from(timecode_rate);
    let times: Vec<f64> = raw.iter().map(|r| r.2 * rate + f64::from(r.1.frame) + r.1.subframe).collect();
    for (i, pair) in times.windows(2).enumerate() {
        if pair[1] <= pair[0] {
            let (line, tc) = (raw[i + 1].0, raw[i + 1].1);
            return Err(err(line, 1, format!("expected a timecode after {}, found {tc}", raw[i].1)));
        }
    }
    let step = median_step(&times);
    let fps = FrameRate::per_second(timecode_rate);
    let fps = if step > 1 {
        let g = gcd(timecode_rate, step);
        FrameRate { numerator: timecode_rate / g, denominator: step / g }
    } else {
        fps
    };
    let mut rows = Vec::with_capacity(raw.len());
    let mut number = 0u32;
    for (i, (line, timecode, _, pose)) in raw.into_iter().enumerate() {
        if i > 0 {
            let slots = ((times[i] - times[i - 1]) / f64::from(step)).round().max(1.0);
            if slots > f64::from(MAX_FRAMES - 1 - number) {
                return Err(err(line, 1, format!("a take spans at most {MAX_FRAMES} frames, not to {timecode}")));
            }
            number += slots as u32;
        }
        rows.push(TakeRow { line, timecode, number, pose });
    }
    Ok(LiveLinkTake {
        count_column: count_column.to_string(),
        timecode_rate,
        timecode_rate_assumed,
        fps,
        head_rotation: head_columns && head_moves,
        eye_rotation: eye_columns && eyes_move,
        rows,
    })
}

/// Whether `bytes` look like a Live Link Face take (its header's first column).
pub fn sniff(bytes: &[u8]) -> bool {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    bytes.starts_with(b"Timecode,")
}

/// The rate the timecodes count at, and whether it was assumed; `None` when a frame field is
/// beyond every rate. Rows within one second step by the take's usual step whatever the rate;
/// rows across a second's boundary step by it only at the right rate, so the rate that makes the
/// most boundary steps whole multiples of the usual step wins (ties go to the app's 60). A take
/// that never crosses a second says nothing: 60 is assumed where its frame fields allow.
fn timecode_rate(raw: &[(usize, Timecode, f64, Option<ArkitPose>)], max_frame: u32) -> Option<(u32, bool)> {
    let candidates: Vec<u32> = TIMECODE_RATES.iter().copied().filter(|&r| r > max_frame).collect();
    let first = *candidates.first()?;
    let frames = |r: &(usize, Timecode, f64, Option<ArkitPose>)| f64::from(r.1.frame) + r.1.subframe;
    let mut within: Vec<f64> = Vec::new();
    let mut across: Vec<(f64, f64)> = Vec::new();
    for pair in raw.windows(2) {
        let seconds = pair[1].2 - pair[0].2;
        let frames = frames(&pair[1]) - frames(&pair[0]);
        if seconds == 0.0 {
            within.push(frames);
        } else if seconds <= 2.0 {
            across.push((seconds, frames));
        }
    }
    within.sort_by(f64::total_cmp);
    let step = within.get(within.len() / 2).copied().filter(|&s| s > 0.0);
    let (Some(step), false) = (step, across.is_empty()) else {
        let rate = if candidates.contains(&DEFAULT_TIMECODE_RATE) { DEFAULT_TIMECODE_RATE } else { first };
        return Some((rate, true));
    };
    let score = |rate: u32| {
        across
            .iter()
            .filter(|(seconds, frames)| {
                let k = (seconds * f64::from(rate) + frames) / step;
                (0.5..=4.5).contains(&k) && (k - k.round()).abs() * step < 0.5
            })
            .count()
    };
    let best = candidates.iter().map(|&r| (score(r), r == DEFAULT_TIMECODE_RATE, std::cmp::Reverse(r), r)).max()?;
    Some((best.3, false))
}

/// The usual step between rows, in whole timecode frames (at least 1).
fn median_step(times: &[f64]) -> u32 {
    let mut steps: Vec<u32> = times.windows(2).map(|p| (p[1] - p[0]).round().clamp(1.0, 1e6) as u32).collect();
    if steps.is_empty() {
        return 1;
    }
    steps.sort_unstable();
    steps[steps.len() / 2]
}

fn gcd(mut a: u32, mut b: u32) -> u32 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

fn parse_timecode(text: &str) -> Result<Timecode, String> {
    let bad = || format!("expected a timecode HH:MM:SS:FF.mmm, found '{}'", clip(text));
    let text = text.trim();
    let (main, fraction) = match text.split_once('.') {
        Some((m, f)) => (m, Some(f)),
        None => (text, None),
    };
    // Drop-frame timecodes write ';' before the frame field.
    let parts: Vec<&str> = main.split([':', ';']).collect();
    if parts.len() != 4 || parts.iter().any(|p| p.is_empty() || p.len() > 3 || !p.bytes().all(|b| b.is_ascii_digit())) {
        return Err(bad());
    }
    let n = |i: usize| parts[i].parse::<u32>().map_err(|_| bad());
    let (h, m, s, frame) = (n(0)?, n(1)?, n(2)?, n(3)?);
    if h > 23 || m > 59 || s > 59 {
        return Err(bad());
    }
    let subframe = match fraction {
        None => 0.0,
        Some(f) if !f.is_empty() && f.len() <= 6 && f.bytes().all(|b| b.is_ascii_digit()) => {
            f.parse::<f64>().map_err(|_| bad())? / 10f64.powi(f.len() as i32)
        }
        Some(_) => return Err(bad()),
    };
    Ok(Timecode { hms: [h, m, s], frame, subframe })
}

struct Lines<'a> {
    rest: &'a [u8],
    number: usize,
}

impl<'a> Lines<'a> {
    fn next(&mut self) -> Result<Option<(usize, &'a str)>, TakeError> {
        if self.rest.is_empty() {
            return Ok(None);
        }
        self.number += 1;
        let end = self.rest.iter().position(|&b| b == b'\n').unwrap_or(self.rest.len());
        if end > MAX_LINE_BYTES {
            return Err(err(self.number, MAX_LINE_BYTES + 1, format!("a line may be at most {MAX_LINE_BYTES} bytes")));
        }
        let line = &self.rest[..end];
        self.rest = self.rest.get(end + 1..).unwrap_or(&[]);
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        match std::str::from_utf8(line) {
            Ok(text) => Ok(Some((self.number, text))),
            Err(e) => {
                let column = String::from_utf8_lossy(&line[..e.valid_up_to()]).chars().count() + 1;
                Err(err(self.number, column, "expected UTF-8 text, found a byte that is not"))
            }
        }
    }
}

fn err(line: usize, column: usize, message: impl Into<String>) -> TakeError {
    TakeError { line, column, message: message.into() }
}

/// At most 40 characters of what was found, for a message.
fn clip(text: &str) -> String {
    if text.chars().count() > 40 {
        format!("{}…", text.chars().take(40).collect::<String>())
    } else {
        text.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> String {
        let mut h = String::from("Timecode,BlendshapeCount");
        for b in Blendshape::ALL {
            h.push(',');
            h.push_str(b.unreal_name());
        }
        for r in ROTATION_NAMES {
            h.push(',');
            h.push_str(r);
        }
        h
    }

    fn row(tc: &str, jaw: f32) -> String {
        let mut r = format!("{tc},61");
        for b in Blendshape::ALL {
            r.push_str(if b == Blendshape::JawOpen { "," } else { ",0" });
            if b == Blendshape::JawOpen {
                r.push_str(&jaw.to_string());
            }
        }
        r.push_str(",0,0,0,0.1,0,0,0.1,0,0");
        r
    }

    #[test]
    fn a_60_hz_take_with_crlf_and_the_new_count_spelling() {
        let mut text = header() + "\r\n";
        for i in 0..40 {
            text += &row(&format!("01:02:03:{:02}.250", 10 + i), i as f32 / 40.0);
            text += "\r\n";
        }
        let t = parse(text.as_bytes()).unwrap();
        assert_eq!(t.count_column, "BlendshapeCount");
        assert_eq!((t.timecode_rate, t.timecode_rate_assumed), (60, true));
        assert_eq!(t.fps, FrameRate::per_second(60));
        assert_eq!(t.rows.len(), 40);
        assert!(t.eye_rotation && !t.head_rotation);
        let made = t.frames(&GapPolicy::STANDARD);
        assert_eq!((made.frames.len(), made.lost, made.dropped), (40, 0, 0));
        assert_eq!(made.frames[39].number, 39);
    }

    #[test]
    fn columns_go_by_name_not_by_place() {
        // The CSV's JawRight,JawLeft order, and a take without rotations.
        let names: Vec<&str> = Blendshape::ALL.iter().rev().map(|b| b.unreal_name()).collect();
        let mut text = format!("Timecode,BlendShapeCount,{}\n", names.join(","));
        let mut values: Vec<String> = vec!["0".into(); 52];
        values[52 - 1 - Blendshape::JawLeft.index()] = "0.75".into();
        text += &format!("00:00:00:00.000,52,{}\n", values.join(","));
        let t = parse(text.as_bytes()).unwrap();
        let pose = t.rows[0].pose.unwrap();
        assert_eq!(pose.weight(Blendshape::JawLeft), 0.75);
        assert_eq!(pose.weight(Blendshape::JawRight), 0.0);
        assert!(pose.head.is_none() && pose.left_eye.is_none());
        assert!(t.timecode_rate_assumed);
    }

    #[test]
    fn lost_rows_and_dropped_frames_are_filled_by_the_gap_policy() {
        let mut text = header() + "\n";
        text += &row("10:00:00:00.000", 0.5);
        text += "\n10:00:00:02.000,0\n";
        text += &row("10:00:00:04.000", 0.2);
        text += "\n";
        for i in 4..30 {
            // 6 dropped: one 30 Hz frame missing.
            text += &row(&format!("10:00:00:{:02}.000", i * 2), 0.1);
            text += "\n";
        }
        for i in 0..20 {
            text += &row(&format!("10:00:01:{:02}.000", i * 2), 0.0);
            text += "\n";
        }
        let t = parse(text.as_bytes()).unwrap();
        assert_eq!(t.fps, FrameRate::per_second(30));
        assert!(!t.timecode_rate_assumed);
        let numbers: Vec<u32> = t.rows.iter().take(5).map(|r| r.number).collect();
        assert_eq!(numbers, [0, 1, 2, 4, 5]);
        let made = t.frames(&GapPolicy::STANDARD);
        assert_eq!((made.lost, made.dropped), (1, 1));
        assert_eq!(made.frames[1].values, made.frames[0].values);
        assert_eq!(made.frames[3].values, made.frames[2].values);
    }

    #[test]
    fn a_long_look_away_eases_to_neutral_then_writes_nothing() {
        let mut text = header() + "\n";
        for i in 0..30 {
            text += &row(&format!("10:00:00:{:02}.000", i * 2), 0.5);
            text += "\n";
        }
        // Ten seconds without a face (five lost rows among them), then the face again.
        for s in 1..6 {
            text += &format!("10:00:{s:02}:00.000,0\n");
        }
        text += &row("10:00:10:00.000", 0.5);
        text += "\n";
        let t = parse(text.as_bytes()).unwrap();
        assert_eq!(t.fps, FrameRate::per_second(30));
        let made = t.frames(&GapPolicy::STANDARD);
        assert_eq!(t.rows.last().unwrap().number, 300);
        // Rows 0..=29, then 30 frames of gap (hold 0.5 s, ease 0.5 s: neutral at frame 59), then
        // the face at 300.
        assert_eq!(made.frames.len(), 30 + 30 + 1);
        let neutral = &made.frames[59];
        assert_eq!(neutral.number, 59);
        assert!(neutral.mask.iter().all(|fap| neutral.get(fap) == Some(0)));
        assert_eq!(made.frames[60].number, 300);
        assert_eq!(made.frames[60].values, made.frames[0].values);
        assert_eq!(made.lost, 5);
        assert_eq!(made.dropped, 301 - 36);
        assert_eq!(made.frames.len() + made.skipped, 36 + made.dropped);
    }

    #[test]
    fn a_take_past_midnight_keeps_counting() {
        let mut text = header() + "\n";
        text += &row("23:59:59:58.000", 0.0);
        text += "\n";
        text += &row("00:00:00:00.000", 0.0);
        text += "\n";
        let t = parse(text.as_bytes()).unwrap();
        assert_eq!(t.rows[1].number, 1);
    }

    fn error_of(text: &str) -> TakeError {
        parse(text.as_bytes()).unwrap_err()
    }

    #[test]
    fn malformed_takes_say_line_column_and_what_was_expected() {
        let h = header();
        let e = error_of("");
        assert_eq!((e.line, e.column), (1, 1));
        let e = error_of("Time,BlendShapeCount\n");
        assert!(e.message.contains("'Timecode,'"), "{e}");
        let e = error_of(&h.replace("JawOpen", "JawOpened"));
        assert!(e.message.contains("JawOpened"), "{e}");
        let e = error_of(&h.replace(",TongueOut", ""));
        assert!(e.message.contains("'TongueOut' is missing"), "{e}");
        let e = error_of(&format!("{h},JawOpen\n"));
        assert!(e.message.contains("twice"), "{e}");

        let good = row("10:00:00:00.000", 0.5);
        let e = error_of(&format!("{h}\n{good}\n10:00:0x:02.000,0\n"));
        assert_eq!((e.line, e.column), (3, 1));
        assert!(e.message.contains("HH:MM:SS:FF"), "{e}");
        let e = error_of(&format!("{h}\n{}\n", good.replacen(",0.5", ",abc", 1)));
        assert_eq!(e.line, 2);
        assert!(e.message.contains("'JawOpen'") && e.message.contains("'abc'"), "{e}");
        let col = good.find(",0.5").unwrap() + 2;
        assert_eq!(e.column, col, "{e}");
        let e = error_of(&format!("{h}\n{}\n", good.replacen(",0.5", ",inf", 1)));
        assert!(e.message.contains("expected a number"), "{e}");
        let e = error_of(&format!("{h}\n{}\n", &good[..good.len() - 2]));
        assert!(e.message.contains("expected 61 values"), "{e}");
        let e = error_of(&format!("{h}\n{}\n", good.replacen(",61,", ",60,", 1)));
        assert!(e.message.contains("expected the count 61"), "{e}");
        let e = error_of(&format!("{h}\n{good}\n{good}\n"));
        assert_eq!(e.line, 3);
        assert!(e.message.contains("expected a timecode after"), "{e}");
        let e = error_of(&format!("{h}\n"));
        assert!(e.message.contains("at least one row"), "{e}");
        let e = parse(
            format!("{h}\n10:00:00:00.000,0\n\u{0}\u{ff}")
                .as_bytes()
                .iter()
                .copied()
                .chain([0xff])
                .collect::<Vec<_>>()
                .as_slice(),
        )
        .unwrap_err();
        assert_eq!(e.line, 3);
    }
}
