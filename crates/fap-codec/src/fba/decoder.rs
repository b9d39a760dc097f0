//! An FBA stream to frames, fed in chunks of any size.
//!
//! The decoder buffers what it is fed and decodes whole planes. When a plane runs out of input
//! before [`FbaDecoder::finish`], everything the attempt changed is rolled back (the adaptive models
//! through an undo log, the rest is only committed on success) and the plane is tried again once the
//! unconsumed input has doubled, so the work stays linear however the input is chunked. Because an
//! attempt either completes on bytes that are already there or changes nothing, any chunking gives
//! the same frames and the same error.

use std::collections::VecDeque;

use super::arith::{ArithDecoder, Models, Shape, UndoLog, decode_uniform};
use super::bits::{BitReader, Stop};
use super::encoder::clamp_weight;
use super::error::{FbaError, FbaErrorKind};
use super::syntax::{
    END_CODE, FIELD_EXPR_INTENSITY1, FIELD_EXPR_INTENSITY2, FIELD_EXPR_SELECT1, FIELD_EXPR_SELECT2, FIELD_LOW,
    FIELD_VISEME_BLEND, FIELD_VISEME_SELECT1, FIELD_VISEME_SELECT2, MAX_FRAMES, MAX_PLANE_BYTES, OBJECT_START,
    PLANE_START, PlaneParams, RangeSet, group, high_step, low_step, rate_from_fields, weight_levels,
};
use crate::model::frame::{FapFrame, FapMask, FrameRate, MAX_FAP_VALUE};
use crate::model::high_level::{MAX_EXPRESSION, MAX_VISEME};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    ObjectStart,
    Planes,
    Ended,
}

/// What the planes so far have established.
#[derive(Debug, Default)]
struct StreamState {
    fps: Option<FrameRate>,
    last_number: Option<u32>,
    params: Option<PlaneParams>,
    prev: FapFrame,
    planes: u64,
}

/// A push decoder for FBA streams. See the module documentation.
#[derive(Debug)]
pub struct FbaDecoder {
    buf: Vec<u8>,
    /// Index in `buf` of the byte that holds the next bit.
    start: usize,
    /// The next bit within that byte (0 = most significant).
    bit: u8,
    /// Stream offset of `buf[0]`.
    base: u64,
    zrun: u8,
    phase: Phase,
    state: StreamState,
    models: Models,
    undo: UndoLog,
    ready: VecDeque<FapFrame>,
    failed: Option<FbaError>,
    finished: bool,
    /// Unconsumed bytes needed before the next attempt after one that ran out of input.
    retry_at: usize,
}

impl Default for FbaDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FbaDecoder {
    /// A decoder waiting for `fba_object_start_code`.
    pub fn new() -> Self {
        FbaDecoder {
            buf: Vec::new(),
            start: 0,
            bit: 0,
            base: 0,
            zrun: 0,
            phase: Phase::ObjectStart,
            state: StreamState::default(),
            models: Models::default(),
            undo: UndoLog::default(),
            ready: VecDeque::new(),
            failed: None,
            finished: false,
            retry_at: 0,
        }
    }

    /// Feeds the next chunk. After an error every call returns that error again.
    pub fn feed(&mut self, chunk: &[u8]) -> Result<(), FbaError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        if chunk.is_empty() {
            return Ok(());
        }
        if self.finished {
            let e = FbaError::new(self.base + self.buf.len() as u64, FbaErrorKind::FedAfterFinish);
            self.failed = Some(e.clone());
            return Err(e);
        }
        self.buf.extend_from_slice(chunk);
        self.pump()
    }

    /// Ends the input: decodes what is left and checks that the stream ended with the end code.
    pub fn finish(&mut self) -> Result<(), FbaError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        self.finished = true;
        self.pump()
    }

    /// The next decoded frame, if one is ready.
    pub fn next_frame(&mut self) -> Option<FapFrame> {
        self.ready.pop_front()
    }

    /// The frame rate of the last I plane, once one has been decoded.
    pub fn fps(&self) -> Option<FrameRate> {
        self.state.fps
    }

    /// The `fap_quant` of the last I plane, once one has been decoded.
    pub fn fap_quant(&self) -> Option<u8> {
        self.state.params.as_ref().map(|p| p.fap_quant)
    }

    fn pump(&mut self) -> Result<(), FbaError> {
        loop {
            let avail = self.buf.len() - self.start;
            if !self.finished && avail < self.retry_at {
                return Ok(());
            }
            match self.step() {
                Ok(true) => {
                    self.retry_at = 0;
                    self.compact();
                }
                Ok(false) => return Ok(()),
                Err(Stop::More) if !self.finished => {
                    self.retry_at = avail.saturating_mul(2).max(avail + 1);
                    return Ok(());
                }
                Err(Stop::More) => {
                    // Finished readers never ask for more; this is only a safety net.
                    let e = FbaError::new(
                        self.base + self.buf.len() as u64,
                        FbaErrorKind::UnexpectedEnd { expected: "more data" },
                    );
                    self.failed = Some(e.clone());
                    return Err(e);
                }
                Err(Stop::Fail(e)) => {
                    self.failed = Some(e.clone());
                    return Err(e);
                }
            }
        }
    }

    fn compact(&mut self) {
        if self.start > 4096 && self.start * 2 > self.buf.len() {
            self.buf.drain(..self.start);
            self.base += self.start as u64;
            self.start = 0;
        }
    }

    /// One step: the object start code, one plane, or the end. `Ok(false)`: nothing to do.
    fn step(&mut self) -> Result<bool, Stop> {
        let data = self.buf.get(self.start..).unwrap_or(&[]);
        let offset = self.base + self.start as u64;
        match self.phase {
            Phase::ObjectStart => {
                let code = [0, 0, 1, OBJECT_START];
                if data.len() < 4 && !self.finished {
                    return Err(Stop::More);
                }
                let head = &data[..data.len().min(4)];
                if head != code {
                    return Err(Stop::Fail(FbaError::new(
                        offset,
                        FbaErrorKind::NotAnFbaObject { found: head.to_vec() },
                    )));
                }
                self.start += 4;
                self.phase = Phase::Planes;
                Ok(true)
            }
            Phase::Ended => match data.first() {
                None => Ok(false),
                Some(&byte) => Err(Stop::Fail(FbaError::new(offset, FbaErrorKind::TrailingData { byte }))),
            },
            Phase::Planes => {
                let mut r = BitReader::new(data, offset, u64::from(self.bit), self.zrun, self.finished);
                r.set_limit(u64::from(self.bit) + MAX_PLANE_BYTES * 8, MAX_PLANE_BYTES);
                match peek_start_code(&r)? {
                    Peek::StartCode { code: END_CODE, bits } => {
                        r.skip_start_code(bits);
                        let pos = r.pos();
                        self.start += (pos / 8) as usize;
                        self.bit = (pos % 8) as u8;
                        self.zrun = 0;
                        self.phase = Phase::Ended;
                        return Ok(true);
                    }
                    Peek::StartCode { code: PLANE_START, bits } => r.skip_start_code(bits),
                    Peek::StartCode { code, bits } => {
                        let at = offset + (u64::from(self.bit) + bits - 32) / 8;
                        return Err(Stop::Fail(FbaError::new(at, FbaErrorKind::UnsupportedStartCode { code })));
                    }
                    Peek::Truncated => {
                        return Err(r.error(FbaErrorKind::UnexpectedEnd { expected: "end code 0x000001B1" }));
                    }
                    Peek::Data => {}
                }
                if self.state.planes >= MAX_FRAMES {
                    return Err(r.error(FbaErrorKind::TooManyFrames { limit: MAX_FRAMES }));
                }
                self.undo.clear();
                match decode_plane(&mut r, &self.state, &mut self.models, &mut self.undo) {
                    Ok(plane) => {
                        self.undo.clear();
                        let (pos, zrun) = (r.pos(), r.zrun());
                        self.start += (pos / 8) as usize;
                        self.bit = (pos % 8) as u8;
                        self.zrun = zrun;
                        self.commit(plane);
                        Ok(true)
                    }
                    Err(stop) => {
                        self.models.undo(&mut self.undo);
                        Err(stop)
                    }
                }
            }
        }
    }

    fn commit(&mut self, plane: Plane) {
        let mut frame = plane.frame;
        if let Some((params, fps)) = plane.intra {
            self.models = Models::new(params.p_alphabets());
            self.state.params = Some(params);
            self.state.fps = Some(fps);
        }
        let fps = self.state.fps.unwrap_or(FrameRate::per_second(25));
        frame.time_us = fps.frame_time_us(u64::from(frame.number));
        self.state.last_number = Some(frame.number);
        self.state.prev = frame;
        self.state.planes += 1;
        self.ready.push_back(frame);
    }
}

enum Peek {
    /// `next_start_code` stuffing and a start code, `bits` long in all.
    StartCode { code: u8, bits: u64 },
    /// Finished data that ends inside (or right at the start of) a start code.
    Truncated,
    /// Plane data continues without a start code.
    Data,
}

/// Looks for `next_start_code` stuffing (a 0, then 1s to the byte boundary) and a start code. Data
/// bits can never look like that, since stuffing keeps them from holding 23 zeros in a row.
fn peek_start_code(r: &BitReader<'_>) -> Result<Peek, Stop> {
    let stuffing = 8 - r.pos() % 8;
    let total = stuffing + 32;
    let mut code = 0u8;
    for i in 0..total {
        let Some(bit) = r.peek_raw(i) else {
            return if r.finished() { Ok(Peek::Truncated) } else { Err(Stop::More) };
        };
        let expect = if i == 0 {
            Some(false)
        } else if i < stuffing {
            Some(true)
        } else if i < stuffing + 24 {
            Some(i == stuffing + 23)
        } else {
            None
        };
        match expect {
            Some(e) if e != bit => return Ok(Peek::Data),
            Some(_) => {}
            None => code = (code << 1) | u8::from(bit),
        }
    }
    Ok(Peek::StartCode { code, bits: total })
}

/// A decoded plane, not yet committed.
struct Plane {
    frame: FapFrame,
    intra: Option<(PlaneParams, FrameRate)>,
}

fn decode_plane(
    r: &mut BitReader<'_>,
    st: &StreamState,
    models: &mut Models,
    undo: &mut UndoLog,
) -> Result<Plane, Stop> {
    let plane_offset = r.offset();
    let intra = r.bit("is_intra")?;
    let at = r.offset();
    let paramset = r.bits(2, "fba_paramset_mask")? as u8;
    if paramset != 1 {
        return Err(Stop::Fail(FbaError::new(at, FbaErrorKind::ParamSet { value: paramset })));
    }
    let mut fps = st.fps;
    if intra {
        if r.bit("is_frame_rate")? {
            let at = r.offset();
            let frame_rate = r.bits(8, "frame_rate")? as u8;
            let seconds = r.bits(4, "seconds")? as u8;
            let offset = r.bit("frequency_offset")?;
            let rate = rate_from_fields(frame_rate, seconds, offset)
                .ok_or(Stop::Fail(FbaError::new(at, FbaErrorKind::ZeroFrameRate)))?;
            fps = Some(rate);
        } else if fps.is_none() {
            return Err(r.error(FbaErrorKind::NoFrameRate));
        }
        if r.bit("is_time_code")? {
            // Parsed for syntax only: timing follows the frame numbers.
            r.bits(5, "time_code_hours")?;
            r.bits(6, "time_code_minutes")?;
            if !r.bit("time_code marker_bit")? {
                return Err(r.error(FbaErrorKind::Marker { what: "the time code's marker_bit" }));
            }
            r.bits(6, "time_code_seconds")?;
        }
    }
    let mut skip = 0u32;
    if r.bit("skip_frames")? {
        loop {
            let chunk = r.bits(4, "number_of_frames_to_skip")?;
            skip = skip.checked_add(chunk).ok_or_else(|| r.error(FbaErrorKind::FrameNumberOverflow))?;
            if chunk != 15 {
                break;
            }
        }
    }
    let number = match st.last_number {
        None => Some(skip),
        Some(p) => p.checked_add(1).and_then(|n| n.checked_add(skip)),
    }
    .ok_or_else(|| r.error(FbaErrorKind::FrameNumberOverflow))?;

    let (frame, new_params) = if intra {
        let params = decode_intra_params(r)?;
        let frame = decode_data(r, &params, None, &st.prev)?;
        (frame, Some(params))
    } else {
        let Some(params) = st.params.as_ref() else {
            return Err(Stop::Fail(FbaError::new(plane_offset, FbaErrorKind::NoIntraPlane)));
        };
        (decode_data(r, params, Some((models, undo)), &st.prev)?, None)
    };
    let mut frame = frame;
    frame.number = number;
    let intra = match (new_params, fps) {
        (Some(p), Some(f)) => Some((p, f)),
        _ => None,
    };
    Ok(Plane { frame, intra })
}

fn marker(r: &mut BitReader<'_>, what: &'static str) -> Result<(), Stop> {
    let at = r.offset();
    if !r.bit(what)? {
        return Err(Stop::Fail(FbaError::new(at, FbaErrorKind::Marker { what })));
    }
    Ok(())
}

fn decode_intra_params(r: &mut BitReader<'_>) -> Result<PlaneParams, Stop> {
    let fap_quant = r.bits(5, "fap_quant")? as u8;
    let mut mask = FapMask::EMPTY;
    for g in 0..10 {
        marker(r, "marker_bit")?;
        match r.bits(2, "fap_mask_type")? {
            0 => {}
            3 => {
                for n in group(g) {
                    mask.set(n, true);
                }
            }
            // 1 and 2 differ only in what a player does with the FAPs left out.
            _ => {
                for n in group(g) {
                    mask.set(n, r.bit("fap_mask")?);
                }
            }
        }
    }
    r.bit("fba_suggested_gender")?;
    let at = r.offset();
    if r.bit("coding_type")? {
        return Err(Stop::Fail(FbaError::new(at, FbaErrorKind::DctNotSupported)));
    }
    let mut flags = [false; 4];
    for flag in &mut flags {
        *flag = r.bit("is_new_max/min")?;
    }
    let mut params = PlaneParams::new(fap_quant, mask);
    for (set, flag) in RangeSet::ALL.into_iter().zip(flags) {
        if !flag {
            continue;
        }
        for g in 1..10 {
            for (j, fap) in group(g).enumerate() {
                if j & 3 == 0 {
                    marker(r, "marker_bit")?;
                }
                if mask.contains(fap) {
                    let v = r.bits(5, "new max/min")? as u8;
                    params.set(set, fap, v);
                }
            }
        }
    }
    Ok(params)
}

/// An error found mid-segment; once the coder has read past the end of finished data, the
/// truncation is the better explanation.
fn value_error(r: &BitReader<'_>, kind: FbaErrorKind, what: &'static str) -> Stop {
    if r.past_end() { r.end_error(what) } else { r.error(kind) }
}

type PModels<'m> = Option<(&'m mut Models, &'m mut UndoLog)>;

fn code_selector(
    dec: &mut ArithDecoder,
    r: &mut BitReader<'_>,
    models: &mut PModels<'_>,
    field: usize,
    prev: u8,
    max: u8,
    fap: u8,
) -> Result<u8, Stop> {
    let value = match models {
        None => i64::from(decode_uniform(dec, r, Shape::new(u32::from(max) + 1), fap)?),
        Some((m, undo)) => {
            let d = i64::from(m.decode(dec, r, field, fap, undo)?) - i64::from(max);
            i64::from(prev) + d
        }
    };
    if !(0..=i64::from(max)).contains(&value) {
        return Err(value_error(r, FbaErrorKind::ValueOutOfRange { fap, value }, "a segment"));
    }
    Ok(value as u8)
}

fn code_weight(
    dec: &mut ArithDecoder,
    r: &mut BitReader<'_>,
    models: &mut PModels<'_>,
    field: usize,
    prev: u8,
    fq: u8,
    fap: u8,
) -> Result<u8, Stop> {
    let (step, wl) = (high_step(fq), weight_levels(fq));
    Ok(match models {
        None => clamp_weight(i64::from(decode_uniform(dec, r, Shape::new(wl as u32 + 1), fap)?) * step),
        Some((m, undo)) => {
            let level = i64::from(m.decode(dec, r, field, fap, undo)?) - wl;
            clamp_weight(i64::from(prev) + level * step)
        }
    })
}

fn decode_data(
    r: &mut BitReader<'_>,
    params: &PlaneParams,
    mut models: PModels<'_>,
    prev: &FapFrame,
) -> Result<FapFrame, Stop> {
    let fq = params.fap_quant;
    let intra = models.is_none();
    let mut f = FapFrame { mask: params.mask, ..FapFrame::default() };
    if params.mask.contains(1) {
        let p = prev.viseme;
        let mut dec = ArithDecoder::start(r)?;
        let v = &mut f.viseme;
        v.select1 = code_selector(&mut dec, r, &mut models, FIELD_VISEME_SELECT1, p.select1, MAX_VISEME, 1)?;
        v.select2 = code_selector(&mut dec, r, &mut models, FIELD_VISEME_SELECT2, p.select2, MAX_VISEME, 1)?;
        v.blend = code_weight(&mut dec, r, &mut models, FIELD_VISEME_BLEND, p.blend, fq, 1)?;
        dec.end(r, "the viseme segment")?;
        v.def = r.bit("viseme_def")?;
    }
    if params.mask.contains(2) {
        let p = prev.expression;
        let mut dec = ArithDecoder::start(r)?;
        let e = &mut f.expression;
        e.select1 = code_selector(&mut dec, r, &mut models, FIELD_EXPR_SELECT1, p.select1, MAX_EXPRESSION, 2)?;
        e.intensity1 = code_weight(&mut dec, r, &mut models, FIELD_EXPR_INTENSITY1, p.intensity1, fq, 2)?;
        e.select2 = code_selector(&mut dec, r, &mut models, FIELD_EXPR_SELECT2, p.select2, MAX_EXPRESSION, 2)?;
        e.intensity2 = code_weight(&mut dec, r, &mut models, FIELD_EXPR_INTENSITY2, p.intensity2, fq, 2)?;
        dec.end(r, "the expression segment")?;
        e.init_face = r.bit("init_face")?;
        e.def = r.bit("expression_def")?;
    }
    let mut low = params.mask.iter().filter(|&n| n >= 3).peekable();
    if low.peek().is_none() {
        return Ok(f);
    }
    let mut dec = ArithDecoder::start(r)?;
    for fap in low {
        let i = usize::from(fap) - 1;
        let q = low_step(fap, fq);
        let (min, _) = params.bounds(fap, intra);
        let value = match &mut models {
            None => {
                let s = decode_uniform(&mut dec, r, Shape::new(params.alphabet(fap, true)), fap)?;
                (i64::from(s) + min) * q
            }
            Some((m, undo)) => {
                let s = m.decode(&mut dec, r, FIELD_LOW + i - 2, fap, undo)?;
                let base = i64::from(prev.values.get(i).copied().unwrap_or(0));
                base + (i64::from(s) + min) * q
            }
        };
        if value.abs() > i64::from(MAX_FAP_VALUE) {
            return Err(value_error(r, FbaErrorKind::ValueOutOfRange { fap, value }, "the FAP segment"));
        }
        if let Some(slot) = f.values.get_mut(i) {
            *slot = value as i32;
        }
    }
    dec.end(r, "the FAP segment")?;
    Ok(f)
}
