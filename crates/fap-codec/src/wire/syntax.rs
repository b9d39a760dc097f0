//! The packet syntax, written once for both directions (see [`super::coder`]).

use super::coder::{BitCoder, EgContexts, SignedContexts, TooLong, code_nonzero, code_signed, code_unsigned};
use super::error::{WireError, WireErrorKind};
use super::predictor::{Candidates, Predictor};
use super::range_coder::Prob;
use crate::model::frame::{FapFrame, FapMask, FrameRate, MAX_FAP_VALUE};
use crate::model::high_level::{Expression, MAX_EXPRESSION, MAX_INTENSITY, MAX_VISEME, Viseme};
use crate::model::table::{FAP_COUNT, FAP_GROUPS, FAP_TABLE};

/// The probability (of 4096) that a packet is a delta packet; the key flag is coded with this fixed
/// probability so that anyone can tell a key packet without decoder state.
pub(crate) const KEY_FLAG_P0: u16 = 4032;
/// Syntax version carried by key packets.
pub(crate) const VERSION: u32 = 0;

/// Adaptive contexts; reset by every key packet.
#[derive(Clone, Debug)]
pub(crate) struct Contexts {
    mask_changed: Prob,
    group_toggled: [Prob; 10],
    toggle: [Prob; 10],
    high_level_same: [Prob; 2],
    high_level_field: [EgContexts; 7],
    def: [Prob; 3],
    /// Zero flag per FAP, by (own last residual was zero) × (reference absent / zero / non-zero).
    value_zero: [[Prob; 6]; FAP_COUNT],
    value_sign: [Prob; FAP_COUNT],
    value_magnitude: [EgContexts; FAP_COUNT],
}

impl Contexts {
    /// Back to fresh contexts, in place (an inlined constant assignment: no 15 KB temporary).
    #[inline]
    fn reset(&mut self) {
        *self = Contexts::default();
    }
}

impl Default for Contexts {
    #[inline]
    fn default() -> Self {
        Contexts {
            mask_changed: Prob::new(),
            group_toggled: [Prob::new(); 10],
            toggle: [Prob::new(); 10],
            high_level_same: [Prob::new(); 2],
            high_level_field: [EgContexts::default(); 7],
            def: [Prob::new(); 3],
            value_zero: [[Prob::new(); 6]; FAP_COUNT],
            value_sign: [Prob::new(); FAP_COUNT],
            value_magnitude: [EgContexts::default(); FAP_COUNT],
        }
    }
}

/// What a key packet sets for the frames that follow it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct KeyParams {
    pub quant: u8,
    pub fps: FrameRate,
}

/// What the packet header (key flag, key fields, sequence number, time) needs between packets: a
/// small part of [`StreamState`], enough on its own to read every packet's frame number and time.
#[derive(Clone, Debug)]
pub(crate) struct HeaderState {
    pub have_key: bool,
    pub key: KeyParams,
    key_seq: u32,
    key_time: u64,
    prev_seq: u32,
    seq: SignedContexts,
    time: SignedContexts,
}

impl Default for HeaderState {
    fn default() -> Self {
        HeaderState {
            have_key: false,
            key: KeyParams { quant: 0, fps: FrameRate::per_second(25) },
            key_seq: 0,
            key_time: 0,
            prev_seq: 0,
            seq: SignedContexts::default(),
            time: SignedContexts::default(),
        }
    }
}

impl HeaderState {
    fn reset(&mut self, key: KeyParams, seq: u32, time: u64) {
        *self =
            HeaderState { have_key: true, key, key_seq: seq, key_time: time, prev_seq: seq, ..HeaderState::default() };
    }

    /// The time a frame `seq` would have if it kept to the key packet's frame rate.
    fn predicted_time(&self, seq: u32) -> u64 {
        let elapsed = self.key.fps.frame_time_us(u64::from(seq.wrapping_sub(self.key_seq)));
        self.key_time.saturating_add(elapsed)
    }
}

/// Everything both ends must agree on between packets.
#[derive(Clone, Debug)]
pub(crate) struct StreamState {
    pub header: HeaderState,
    mask: FapMask,
    viseme: Viseme,
    expression: Expression,
    last_residual_zero: [bool; FAP_COUNT],
    predictor: Predictor,
    ctx: Box<Contexts>,
}

impl Default for StreamState {
    fn default() -> Self {
        StreamState {
            header: HeaderState::default(),
            mask: FapMask::EMPTY,
            viseme: Viseme::default(),
            expression: Expression::default(),
            last_residual_zero: [true; FAP_COUNT],
            predictor: Predictor::default(),
            ctx: Box::default(),
        }
    }
}

impl StreamState {
    fn reset(&mut self, key: KeyParams, seq: u32, time: u64) {
        // Field by field and in place: the contexts are 15 KB, too big to rebuild and copy per key.
        self.header.reset(key, seq, time);
        self.mask = FapMask::EMPTY;
        self.viseme = Viseme::default();
        self.expression = Expression::default();
        self.last_residual_zero = [true; FAP_COUNT];
        self.predictor.reset();
        self.ctx.reset();
    }
}

fn too_long(_: TooLong) -> WireErrorKind {
    WireError::invalid("a number of sensible length", "a runaway length prefix")
}

/// Largest time in microseconds the syntax carries.
pub(crate) const MAX_TIME_US: u64 = 1 << 62;

/// Codes one packet. Encoding: `input` is the frame and `key` is `Some` for a key packet. Decoding:
/// both are ignored and the decoded frame is returned. On a decoding error the state is left
/// needing a key packet.
pub(crate) fn code_packet<C: BitCoder>(
    c: &mut C,
    st: &mut StreamState,
    input: &FapFrame,
    key: Option<KeyParams>,
) -> Result<FapFrame, WireErrorKind> {
    let result = code_packet_inner(c, st, input, key);
    if result.is_err() {
        st.header.have_key = false;
    }
    result
}

/// What a packet's header says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Header {
    pub key: Option<KeyParams>,
    pub seq: u32,
    pub time: u64,
}

/// Codes a packet's header: the key flag, a key packet's fields, the sequence number and the time
/// (encoding: `input`'s number and time, `key` as in [`code_packet`]). A key packet resets `h`;
/// the caller resets the rest of its state. On a decoding error `h` is left needing a key packet.
pub(crate) fn code_header<C: BitCoder>(
    c: &mut C,
    h: &mut HeaderState,
    input: &FapFrame,
    key: Option<KeyParams>,
) -> Result<Header, WireErrorKind> {
    let result = code_header_inner(c, h, input, key);
    if result.is_err() {
        h.have_key = false;
    }
    result
}

fn code_header_inner<C: BitCoder>(
    c: &mut C,
    h: &mut HeaderState,
    input: &FapFrame,
    key: Option<KeyParams>,
) -> Result<Header, WireErrorKind> {
    let mut key_flag = Prob::with_p0(KEY_FLAG_P0);
    let is_key = c.bit(&mut key_flag, key.is_some());
    let (seq, time);
    let mut header_key = None;
    if is_key {
        let version = c.direct(VERSION, 2);
        if version != VERSION {
            return Err(WireError::invalid("syntax version 0", version));
        }
        let params = key.unwrap_or(KeyParams { quant: 0, fps: FrameRate::per_second(25) });
        let quant = c.direct(u32::from(params.quant), 5) as u8;
        let mut fresh = EgContexts::default();
        let num = code_unsigned(c, &mut fresh, u64::from(params.fps.numerator), 33).map_err(too_long)?;
        let den = code_unsigned(c, &mut fresh, u64::from(params.fps.denominator), 33).map_err(too_long)?;
        let (Ok(num), Ok(den)) = (u32::try_from(num), u32::try_from(den)) else {
            return Err(WireError::invalid("a frame rate fraction of 32-bit numbers", format!("{num}/{den}")));
        };
        if num == 0 || den == 0 {
            return Err(WireError::invalid("a frame rate above 0", format!("{num}/{den}")));
        }
        seq = c.direct(input.number, 32);
        let t = code_unsigned(c, &mut fresh, input.time_us, 63).map_err(too_long)?;
        if t >= MAX_TIME_US {
            return Err(WireError::invalid("a time below 2^62 µs", t));
        }
        time = t;
        let params = KeyParams { quant, fps: FrameRate { numerator: num, denominator: den } };
        h.reset(params, seq, time);
        header_key = Some(params);
    } else {
        if !h.have_key {
            return Err(WireErrorKind::NoKeyFrame);
        }
        let expected = i64::from(h.prev_seq) + 1;
        let d = code_signed(c, &mut h.seq, i64::from(input.number) - expected).map_err(too_long)?;
        let s = expected + d;
        if s <= i64::from(h.prev_seq) || s > i64::from(u32::MAX) {
            return Err(WireError::invalid("a sequence number above the previous one", s));
        }
        seq = s as u32;
        let predicted = h.predicted_time(seq);
        let dt = code_signed(c, &mut h.time, i128_to_i64(i128::from(input.time_us) - i128::from(predicted)))
            .map_err(too_long)?;
        let t = i128::from(predicted) + i128::from(dt);
        if !(0..i128::from(MAX_TIME_US)).contains(&t) {
            return Err(WireError::invalid("a time in 0..2^62 µs", t));
        }
        time = t as u64;
    }
    h.prev_seq = seq;

    Ok(Header { key: header_key, seq, time })
}

/// Whether a delta packet after the packets `h` has coded carries `input`'s number and time
/// exactly (encoding): there must be a key packet before it, the number must increase, and the time
/// must lie within the time residual's reach (±2^61 µs, [`i128_to_i64`]) of the time predicted
/// for that number, which may itself be past 2^62 µs after a long jump at a slow rate. Otherwise
/// the encoder sends a key packet.
pub(crate) fn delta_carries(h: &HeaderState, input: &FapFrame) -> bool {
    if !h.have_key || input.number <= h.prev_seq {
        return false;
    }
    let dt = i128::from(input.time_us) - i128::from(h.predicted_time(input.number));
    dt == i128::from(i128_to_i64(dt)) && input.time_us < MAX_TIME_US
}

fn code_packet_inner<C: BitCoder>(
    c: &mut C,
    st: &mut StreamState,
    input: &FapFrame,
    key: Option<KeyParams>,
) -> Result<FapFrame, WireErrorKind> {
    let Header { key: new_key, seq, time } = code_header_inner(c, &mut st.header, input, key)?;
    if let Some(params) = new_key {
        st.reset(params, seq, time);
    }

    let mask = code_mask(c, st, input.mask);
    let mut out = FapFrame { number: seq, time_us: time, mask, ..FapFrame::default() };
    if mask.contains(1) {
        out.viseme = code_viseme(c, st, input.viseme)?;
        st.viseme = out.viseme;
    }
    if mask.contains(2) {
        out.expression = code_expression(c, st, input.expression)?;
        st.expression = out.expression;
    }
    code_values(c, st, input, mask, &mut out)?;
    st.mask = mask;
    Ok(out)
}

fn i128_to_i64(v: i128) -> i64 {
    v.clamp(i128::from(i64::MIN / 4), i128::from(i64::MAX / 4)) as i64
}

fn code_mask<C: BitCoder>(c: &mut C, st: &mut StreamState, new: FapMask) -> FapMask {
    let old = st.mask;
    let toggles = if C::ENCODING { old.bits() ^ new.bits() } else { 0 };
    if !c.bit(&mut st.ctx.mask_changed, toggles != 0) {
        return old;
    }
    let mut found: u128 = 0;
    for (g, &(first, last)) in FAP_GROUPS.iter().enumerate() {
        let group_bits: u128 = ((1u128 << (last - first + 1)) - 1) << (first - 1);
        if c.bit(&mut st.ctx.group_toggled[g], toggles & group_bits != 0) {
            for n in first..=last {
                let bit = 1u128 << (n - 1);
                if c.bit(&mut st.ctx.toggle[g], toggles & bit != 0) {
                    found |= bit;
                }
            }
        }
    }
    FapMask::from_bits(old.bits() ^ found)
}

fn field<C: BitCoder>(
    c: &mut C,
    ctx: &mut EgContexts,
    v: u8,
    max: u8,
    name: &'static str,
) -> Result<u8, WireErrorKind> {
    // max_len: bit length of max + 1, so a value can never exceed what the length allows by much.
    let max_len = 8 - (max + 1).leading_zeros();
    let got = code_unsigned(c, ctx, u64::from(v), max_len).map_err(too_long)?;
    if got > u64::from(max) {
        return Err(WireError::invalid(name, got));
    }
    Ok(got as u8)
}

fn code_viseme<C: BitCoder>(c: &mut C, st: &mut StreamState, v: Viseme) -> Result<Viseme, WireErrorKind> {
    let ctx = &mut *st.ctx;
    if !c.bit(&mut ctx.high_level_same[0], v != st.viseme) {
        return Ok(st.viseme);
    }
    let [f0, f1, f2, ..] = &mut ctx.high_level_field;
    let select1 = field(c, f0, v.select1, MAX_VISEME, "viseme_select1 in 0..=14")?;
    let select2 = field(c, f1, v.select2, MAX_VISEME, "viseme_select2 in 0..=14")?;
    let blend = field(c, f2, v.blend, MAX_INTENSITY, "viseme_blend in 0..=63")?;
    let def = c.bit(&mut ctx.def[0], v.def);
    Ok(Viseme { select1, select2, blend, def })
}

fn code_expression<C: BitCoder>(c: &mut C, st: &mut StreamState, e: Expression) -> Result<Expression, WireErrorKind> {
    let ctx = &mut *st.ctx;
    if !c.bit(&mut ctx.high_level_same[1], e != st.expression) {
        return Ok(st.expression);
    }
    let [_, _, _, f3, f4, f5, f6] = &mut ctx.high_level_field;
    let select1 = field(c, f3, e.select1, MAX_EXPRESSION, "expression_select1 in 0..=6")?;
    let intensity1 = field(c, f4, e.intensity1, MAX_INTENSITY, "expression_intensity1 in 0..=63")?;
    let select2 = field(c, f5, e.select2, MAX_EXPRESSION, "expression_select2 in 0..=6")?;
    let intensity2 = field(c, f6, e.intensity2, MAX_INTENSITY, "expression_intensity2 in 0..=63")?;
    let init_face = c.bit(&mut ctx.def[1], e.init_face);
    let def = c.bit(&mut ctx.def[2], e.def);
    Ok(Expression { select1, intensity1, select2, intensity2, init_face, def })
}

/// The quantiser step of FAP `n` under factor `quant` (1 when lossless).
#[inline]
pub(crate) fn step(n: u8, quant: u8) -> i64 {
    if quant == 0 { 1 } else { i64::from(FAP_TABLE[usize::from(n) - 1].quant_step) * i64::from(quant) }
}

/// `d / q` rounded to the nearest level, ties toward zero. Ties toward zero keep FAPs that move
/// together equal after quantisation (a tie away from zero would push a pair apart by one step);
/// the error stays within `q / 2` either way.
#[inline]
pub(crate) fn round_div(d: i64, q: i64) -> i64 {
    if q == 1 {
        d
    } else if d >= 0 {
        (d + (q - 1) / 2) / q
    } else {
        -((-d + (q - 1) / 2) / q)
    }
}

fn code_values<C: BitCoder>(
    c: &mut C,
    st: &mut StreamState,
    input: &FapFrame,
    mask: FapMask,
    out: &mut FapFrame,
) -> Result<(), WireErrorKind> {
    let quant = st.header.key.quant;
    // FAP1 and FAP2 are not low-level values.
    let low_level = FapMask::from_bits(mask.bits() & !0b11);
    let mut cands = Candidates::default();
    // Which FAPs this frame has coded so far, by number (references are lower-numbered FAPs,
    // `predictor::tests`, so a reference in the mask is always coded before it is needed).
    let mut coded = [false; FAP_COUNT + 1];
    for n in low_level.iter() {
        let i = usize::from(n) - 1;
        st.predictor.candidates(n, &coded, &mut cands);
        let k = st.predictor.choose(n, &cands);
        let pred = cands.get(k);
        let q = step(n, quant);
        let r = if C::ENCODING { round_div(i64::from(input.values[i]) - pred, q) } else { 0 };
        let ref_state = match cands.first_reference {
            0 => 0,
            // The reference is coded already, so its flag is this frame's.
            r => 1 + usize::from(!st.last_residual_zero[usize::from(r) - 1]),
        };
        let zctx = usize::from(!st.last_residual_zero[i]) * 3 + ref_state;
        let ctx = &mut *st.ctx;
        let r = if c.bit(&mut ctx.value_zero[i][zctx], r != 0) {
            code_nonzero(c, &mut ctx.value_sign[i], &mut ctx.value_magnitude[i], r).map_err(too_long)?
        } else {
            0
        };
        // Residuals of real values stay below 2^23 steps; anything larger is a corrupt packet.
        if r.unsigned_abs() > 1 << 23 {
            return Err(WireError::invalid("a FAP residual below 2^23 steps", format!("{r} for FAP{n}")));
        }
        let recon = pred + r * q;
        if recon.unsigned_abs() > MAX_FAP_VALUE as u64 + q as u64 {
            return Err(WireError::invalid("a FAP value within ±2^20", format!("{recon} for FAP{n}")));
        }
        let recon = recon.clamp(-i64::from(MAX_FAP_VALUE), i64::from(MAX_FAP_VALUE)) as i32;
        st.last_residual_zero[i] = r == 0;
        coded[usize::from(n)] = true;
        st.predictor.record(n, &cands, recon, q as u32);
        out.values[i] = recon;
    }
    Ok(())
}
