//! Frames to an FBA stream.
//!
//! The frames are cut into groups that each start with an I plane: a new group starts when the mask
//! changes, when `intra_interval` frames have passed, and when a frame-to-frame
//! change does not fit the widest P range. For each group the encoder picks, per range flag,
//! the table default or the tightest 5-bit range that holds the group's levels, whichever codes
//! the group in fewer bits (it tries the four I choices on the I plane and the four P choices on
//! the whole group).

use super::FbaOptions;
use super::arith::{ArithEncoder, Models, Shape, encode_uniform};
use super::bits::BitWriter;
use super::error::FbaEncodeError;
use super::syntax::{
    END_CODE, FIELD_EXPR_INTENSITY1, FIELD_EXPR_INTENSITY2, FIELD_EXPR_SELECT1, FIELD_EXPR_SELECT2, FIELD_LOW,
    FIELD_VISEME_BLEND, FIELD_VISEME_SELECT1, FIELD_VISEME_SELECT2, LOW_COUNT, MAX_FRAMES, MAX_PLANE_BYTES, MAX_V,
    OBJECT_START, PLANE_START, PlaneParams, RangeSet, group, high_step, low_step, qp, quantize, range_levels,
    rate_fields, tight_v, weight_levels,
};
use crate::model::frame::FapFrame;
use crate::model::high_level::{Expression, MAX_EXPRESSION, MAX_INTENSITY, MAX_VISEME, Viseme};

/// The `(frame_rate, seconds, frequency_offset)` header fields.
type RateFields = (u8, u8, bool);

/// Encodes `frames` as one FBA object. See the [module documentation](super) for the syntax and
/// [`FbaEncodeError`] for what cannot be encoded.
pub fn encode(frames: &[FapFrame], options: &FbaOptions) -> Result<Vec<u8>, FbaEncodeError> {
    let fq = options.fap_quant;
    if fq > MAX_V {
        return Err(FbaEncodeError::FapQuant { fap_quant: fq });
    }
    if options.intra_interval == 0 {
        return Err(FbaEncodeError::IntraInterval);
    }
    let rate = rate_fields(options.fps).ok_or(FbaEncodeError::FrameRate { fps: options.fps })?;
    if frames.len() as u64 > MAX_FRAMES {
        return Err(FbaEncodeError::TooManyFrames { limit: MAX_FRAMES });
    }
    let frames = validate(frames, fq)?;

    let mut w = BitWriter::new();
    w.object_start_code(OBJECT_START);
    let mut prev_number = None;
    let mut i = 0;
    while i < frames.len() {
        let end = group_end(&frames, i, fq, options.intra_interval);
        let gop = &frames[i..end];
        let params = choose_params(gop, fq, rate, prev_number, i)?;
        write_group(&mut w, gop, &params, rate, prev_number, i)?;
        prev_number = gop.last().map(|f| f.number);
        i = end;
    }
    w.start_code(END_CODE);
    Ok(w.into_bytes())
}

/// Normalised copies, or the first frame the stream cannot carry.
fn validate(frames: &[FapFrame], fq: u8) -> Result<Vec<FapFrame>, FbaEncodeError> {
    let mut out = Vec::with_capacity(frames.len());
    let mut prev: Option<u32> = None;
    for (index, frame) in frames.iter().enumerate() {
        let mut f = *frame;
        f.normalize();
        if prev.is_some_and(|p| f.number <= p) {
            return Err(FbaEncodeError::FrameOrder { frame: index, number: f.number });
        }
        prev = Some(f.number);
        if f.mask.contains(1) && !f.viseme.is_valid() {
            return Err(FbaEncodeError::HighLevel { frame: index, fap: 1 });
        }
        if f.mask.contains(2) && !f.expression.is_valid() {
            return Err(FbaEncodeError::HighLevel { frame: index, fap: 2 });
        }
        for fap in f.mask.iter().filter(|&n| n >= 3) {
            let value = value(&f, fap);
            let q = low_step(fap, fq);
            let most = range_levels(MAX_V, fap, fq);
            if quantize(value, q).abs() > most {
                // The largest magnitude that still quantises to `most`.
                let limit = most * q + q - 1 - q / 2;
                return Err(FbaEncodeError::ValueOutOfRange { frame: index, fap, value: value as i32, limit });
            }
        }
        out.push(f);
    }
    Ok(out)
}

fn value(f: &FapFrame, fap: u8) -> i64 {
    i64::from(f.values.get(usize::from(fap) - 1).copied().unwrap_or(0))
}

fn low_faps(params: &PlaneParams) -> impl Iterator<Item = u8> + '_ {
    params.mask.iter().filter(|&n| n >= 3)
}

/// One past the last frame of the group that starts at `start`.
fn group_end(frames: &[FapFrame], start: usize, fq: u8, intra_interval: u32) -> usize {
    let mask = frames[start].mask;
    let mut end = start + 1;
    while end < frames.len() && ((end - start) as u64) < u64::from(intra_interval) {
        let (prev, cur) = (&frames[end - 1], &frames[end]);
        if cur.mask != mask {
            break;
        }
        // P planes must carry the change: one beyond the widest P range starts a new group. Lossless
        // planes need the exact change; lossy ones its level, measured from the reconstruction,
        // which is off by at most half a step (hence the extra step of margin). Clamping instead
        // would break the error bound for as long as the closed loop takes to catch up.
        let fits = mask.iter().filter(|&n| n >= 3).all(|fap| {
            let change = (value(cur, fap) - value(prev, fap)).abs();
            let widest = range_levels(MAX_V, fap, fq);
            if fq == 0 {
                change <= widest
            } else {
                let q = i64::from(qp(fap)) * i64::from(fq);
                change + q <= widest * q
            }
        });
        if !fits {
            break;
        }
        end += 1;
    }
    end
}

/// What the group's levels need: for each low-level FAP, the largest positive and negative level
/// of the I plane and of the P differences (closed loop, unclamped).
struct Needs {
    i_max: [i64; LOW_COUNT],
    i_min: [i64; LOW_COUNT],
    p_max: [i64; LOW_COUNT],
    p_min: [i64; LOW_COUNT],
}

fn needs(gop: &[FapFrame], params: &PlaneParams) -> Needs {
    let mut n = Needs { i_max: [0; LOW_COUNT], i_min: [0; LOW_COUNT], p_max: [0; LOW_COUNT], p_min: [0; LOW_COUNT] };
    let Some(first) = gop.first() else { return n };
    for fap in low_faps(params) {
        let i = usize::from(fap) - 3;
        let q = low_step(fap, params.fap_quant);
        let level = quantize(value(first, fap), q);
        n.i_max[i] = level.max(0);
        n.i_min[i] = (-level).max(0);
        let mut recon = level * q;
        for f in &gop[1..] {
            let d = quantize(value(f, fap) - recon, q);
            n.p_max[i] = n.p_max[i].max(d);
            n.p_min[i] = n.p_min[i].max(-d);
            recon += d * q;
        }
    }
    n
}

/// The parameters for the group: defaults or tight ranges, per flag, whichever is cheaper.
fn choose_params(
    gop: &[FapFrame],
    fq: u8,
    rate: RateFields,
    prev_number: Option<u32>,
    index: usize,
) -> Result<PlaneParams, FbaEncodeError> {
    let Some(first) = gop.first() else {
        return Ok(PlaneParams::new(fq, Default::default()));
    };
    let base = PlaneParams::new(fq, first.mask);
    let need = needs(gop, &base);
    let sets = [
        (RangeSet::IMax, &need.i_max),
        (RangeSet::IMin, &need.i_min),
        (RangeSet::PMax, &need.p_max),
        (RangeSet::PMin, &need.p_min),
    ];
    // For each set: the tight multipliers, and whether the defaults hold every level.
    let mut tight = base.clone();
    let mut default_ok = [true; 4];
    for (set, levels) in sets {
        for fap in low_faps(&base) {
            let l = levels[usize::from(fap) - 3];
            tight.set(set, fap, tight_v(l, fap, fq).unwrap_or(MAX_V));
            if range_levels(base.get(set, fap), fap, fq) < l {
                default_ok[set as usize] = false;
            }
        }
    }
    // The I pair is tried on the I plane alone, then the P pair on the whole group.
    let trial_frames = |frames: &[FapFrame], p: &PlaneParams| trial(frames, p, rate, prev_number, index);
    let Some(chosen_i) =
        cheapest_pair(&base, &tight, [RangeSet::IMax, RangeSet::IMin], &default_ok, |p| trial_frames(&gop[..1], p))?
    else {
        return Ok(tight);
    };
    if gop.len() == 1 {
        return Ok(chosen_i);
    }
    let chosen =
        cheapest_pair(&chosen_i, &tight, [RangeSet::PMax, RangeSet::PMin], &default_ok, |p| trial_frames(gop, p))?;
    Ok(chosen.unwrap_or(chosen_i))
}

/// Of the four ways to code a (max, min) pair of range sets — each the defaults in `base` or the
/// tight values — the one whose trial encoding is shortest. A default that does not hold every
/// needed level is not tried; `None` when no combination is possible.
fn cheapest_pair(
    base: &PlaneParams,
    tight: &PlaneParams,
    [max_set, min_set]: [RangeSet; 2],
    default_ok: &[bool; 4],
    mut bits_of: impl FnMut(&PlaneParams) -> Result<u64, FbaEncodeError>,
) -> Result<Option<PlaneParams>, FbaEncodeError> {
    let mut best: Option<(u64, PlaneParams)> = None;
    for (new_max, new_min) in [(false, false), (true, false), (false, true), (true, true)] {
        if (!new_max && !default_ok[max_set as usize]) || (!new_min && !default_ok[min_set as usize]) {
            continue;
        }
        let mut p = base.clone();
        for (set, take) in [(max_set, new_max), (min_set, new_min)] {
            if take {
                for fap in 3..=68u8 {
                    p.set(set, fap, tight.get(set, fap));
                }
            }
        }
        let bits = bits_of(&p)?;
        if best.as_ref().is_none_or(|(b, _)| bits < *b) {
            best = Some((bits, p));
        }
    }
    Ok(best.map(|(_, p)| p))
}

fn trial(
    gop: &[FapFrame],
    params: &PlaneParams,
    rate: RateFields,
    prev_number: Option<u32>,
    index: usize,
) -> Result<u64, FbaEncodeError> {
    let mut w = BitWriter::new();
    write_group(&mut w, gop, params, rate, prev_number, index)?;
    Ok(w.bit_len())
}

/// The encoder's copy of what the decoder reconstructs.
struct Recon {
    low: [i64; LOW_COUNT],
    viseme: Viseme,
    expression: Expression,
}

fn write_group(
    w: &mut BitWriter,
    gop: &[FapFrame],
    params: &PlaneParams,
    rate: RateFields,
    mut prev_number: Option<u32>,
    index: usize,
) -> Result<(), FbaEncodeError> {
    let mut models = Models::new(params.p_alphabets());
    let mut recon = Recon { low: [0; LOW_COUNT], viseme: Viseme::default(), expression: Expression::default() };
    for (j, frame) in gop.iter().enumerate() {
        let start = w.bit_len();
        // validate() made numbers increase, so the skip is never negative.
        let skip = match prev_number {
            None => frame.number,
            Some(p) => frame.number.saturating_sub(p).saturating_sub(1),
        };
        // Each 4-bit chunk adds at most 15; refuse before writing a skip the decoder would refuse.
        if u64::from(skip / 15) * 4 + 64 > MAX_PLANE_BYTES * 8 {
            return Err(FbaEncodeError::PlaneTooLarge { frame: index + j });
        }
        if j == 0 {
            write_intra_header(w, frame, params, rate, skip);
            write_data(w, frame, params, None, &mut recon);
        } else {
            write_header(w, false, None, skip);
            write_data(w, frame, params, Some(&mut models), &mut recon);
        }
        // Leave room for the decoder's 14-bit read-ahead.
        if w.bit_len() - start + 64 > MAX_PLANE_BYTES * 8 {
            return Err(FbaEncodeError::PlaneTooLarge { frame: index + j });
        }
        prev_number = Some(frame.number);
    }
    Ok(())
}

fn write_header(w: &mut BitWriter, intra: bool, rate: Option<RateFields>, skip: u32) {
    w.put(intra);
    w.put_bits(1, 2); // fba_paramset_mask: FAPs only
    if let Some((frame_rate, seconds, offset)) = rate {
        w.put(true); // is_frame_rate
        w.put_bits(u32::from(frame_rate), 8);
        w.put_bits(u32::from(seconds), 4);
        w.put(offset);
        w.put(false); // is_time_code
    }
    w.put(skip > 0);
    if skip > 0 {
        let mut rest = skip;
        loop {
            let chunk = rest.min(15);
            w.put_bits(chunk, 4);
            rest -= chunk;
            if chunk != 15 {
                break;
            }
        }
    }
}

fn write_intra_header(w: &mut BitWriter, frame: &FapFrame, params: &PlaneParams, rate: RateFields, skip: u32) {
    w.start_code(PLANE_START);
    write_header(w, true, Some(rate), skip);
    w.put_bits(u32::from(params.fap_quant), 5);
    for g in 0..10 {
        w.put(true); // marker_bit
        let members = group(g);
        let size = members.clone().count();
        let set = members.clone().filter(|&n| frame.mask.contains(n)).count();
        if set == 0 {
            w.put_bits(0, 2);
        } else if set == size {
            w.put_bits(3, 2);
        } else {
            w.put_bits(1, 2);
            for n in members {
                w.put(frame.mask.contains(n));
            }
        }
    }
    w.put(false); // fba_suggested_gender
    w.put(false); // coding_type: predictive
    let defaults = PlaneParams::new(params.fap_quant, params.mask);
    let flags = RangeSet::ALL.map(|set| low_faps(params).any(|fap| params.get(set, fap) != defaults.get(set, fap)));
    for &flag in &flags {
        w.put(flag);
    }
    for (set, flag) in RangeSet::ALL.into_iter().zip(flags) {
        if !flag {
            continue;
        }
        for g in 1..10 {
            for (j, fap) in group(g).enumerate() {
                if j & 3 == 0 {
                    w.put(true); // marker_bit
                }
                if params.mask.contains(fap) {
                    w.put_bits(u32::from(params.get(set, fap)), 5);
                }
            }
        }
    }
}

/// One frame's FAP data; `models` is `None` in I planes.
fn write_data(
    w: &mut BitWriter,
    frame: &FapFrame,
    params: &PlaneParams,
    mut models: Option<&mut Models>,
    recon: &mut Recon,
) {
    let fq = params.fap_quant;
    let (step, wl) = (high_step(fq), weight_levels(fq));
    if params.mask.contains(1) {
        let v = frame.viseme;
        let r = &mut recon.viseme;
        let mut enc = ArithEncoder::new();
        selector(&mut enc, w, models.as_deref_mut(), FIELD_VISEME_SELECT1, v.select1, &mut r.select1, MAX_VISEME);
        selector(&mut enc, w, models.as_deref_mut(), FIELD_VISEME_SELECT2, v.select2, &mut r.select2, MAX_VISEME);
        weight(&mut enc, w, models.as_deref_mut(), FIELD_VISEME_BLEND, v.blend, &mut r.blend, (step, wl));
        enc.flush(w);
        w.put(v.def);
        r.def = v.def;
    }
    if params.mask.contains(2) {
        let e = frame.expression;
        let r = &mut recon.expression;
        let mut enc = ArithEncoder::new();
        selector(&mut enc, w, models.as_deref_mut(), FIELD_EXPR_SELECT1, e.select1, &mut r.select1, MAX_EXPRESSION);
        weight(&mut enc, w, models.as_deref_mut(), FIELD_EXPR_INTENSITY1, e.intensity1, &mut r.intensity1, (step, wl));
        selector(&mut enc, w, models.as_deref_mut(), FIELD_EXPR_SELECT2, e.select2, &mut r.select2, MAX_EXPRESSION);
        weight(&mut enc, w, models.as_deref_mut(), FIELD_EXPR_INTENSITY2, e.intensity2, &mut r.intensity2, (step, wl));
        enc.flush(w);
        w.put(e.init_face);
        w.put(e.def);
        r.init_face = e.init_face;
        r.def = e.def;
    }
    if low_faps(params).next().is_none() {
        return;
    }
    let mut enc = ArithEncoder::new();
    let intra = models.is_none();
    for fap in low_faps(params) {
        let i = usize::from(fap) - 3;
        let q = low_step(fap, fq);
        let (min, max) = params.bounds(fap, intra);
        match models.as_deref_mut() {
            None => {
                // validate() and choose_params() made the level fit.
                let level = quantize(value(frame, fap), q).clamp(min, max);
                encode_uniform(&mut enc, w, Shape::new(params.alphabet(fap, true)), (level - min) as u32);
                recon.low[i] = level * q;
            }
            Some(m) => {
                let level = quantize(value(frame, fap) - recon.low[i], q).clamp(min, max);
                m.encode(&mut enc, w, FIELD_LOW + i, (level - min) as u32);
                recon.low[i] += level * q;
            }
        }
    }
    enc.flush(w);
}

/// A viseme or expression selector: its value in I planes, its change in P planes.
fn selector(
    enc: &mut ArithEncoder,
    w: &mut BitWriter,
    models: Option<&mut Models>,
    field: usize,
    x: u8,
    recon: &mut u8,
    max: u8,
) {
    match models {
        None => encode_uniform(enc, w, Shape::new(u32::from(max) + 1), u32::from(x)),
        Some(m) => m.encode(enc, w, field, (i64::from(x) - i64::from(*recon) + i64::from(max)) as u32),
    }
    *recon = x;
}

/// A 0..=63 weight, quantised with `step`: its level in I planes, its closed-loop change in P
/// planes. `wl` is the largest level.
fn weight(
    enc: &mut ArithEncoder,
    w: &mut BitWriter,
    models: Option<&mut Models>,
    field: usize,
    x: u8,
    recon: &mut u8,
    (step, wl): (i64, i64),
) {
    match models {
        None => {
            let level = quantize(i64::from(x), step).clamp(0, wl);
            encode_uniform(enc, w, Shape::new(wl as u32 + 1), level as u32);
            *recon = clamp_weight(level * step);
        }
        Some(m) => {
            let level = quantize(i64::from(x) - i64::from(*recon), step).clamp(-wl, wl);
            m.encode(enc, w, field, (level + wl) as u32);
            *recon = clamp_weight(i64::from(*recon) + level * step);
        }
    }
}

/// Reconstructed weights stay in 0..=63 (a top level times the step can overshoot 63).
pub(crate) fn clamp_weight(x: i64) -> u8 {
    x.clamp(0, i64::from(MAX_INTENSITY)) as u8
}
