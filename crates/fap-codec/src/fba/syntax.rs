//! What the encoder and the decoder share: start codes, limits, the quantiser, coding ranges and
//! alphabets, the frame-rate fields and the model numbering.

use crate::model::frame::{FapMask, FrameRate};
use crate::model::high_level::{MAX_EXPRESSION, MAX_INTENSITY, MAX_VISEME};
use crate::model::table::{FAP_GROUPS, FAP_TABLE};

/// `fba_object_start_code` 0x000001BA.
pub(crate) const OBJECT_START: u8 = 0xBA;
/// `fba_object_plane_start_code` 0x000001BB.
pub(crate) const PLANE_START: u8 = 0xBB;
/// `visual_object_sequence_end_code` 0x000001B1.
pub(crate) const END_CODE: u8 = 0xB1;

/// The most planes (frames) a stream may hold.
pub(crate) const MAX_FRAMES: u64 = 10_000_000;
/// The most bytes one plane may span, from the first bit after the previous plane (its start code
/// and stuffing included) to the last bit the arithmetic decoder reads ahead.
pub(crate) const MAX_PLANE_BYTES: u64 = 1 << 20;

/// New ranges are sent as 5-bit multiples of this (quantised units).
pub(crate) const RANGE_DELTA: i64 = 60;
/// The largest 5-bit range multiplier.
pub(crate) const MAX_V: u8 = 31;

/// Low-level FAPs: FAP3..=68.
pub(crate) const LOW_COUNT: usize = 66;

/// Model numbers of the high-level fields; low-level FAP `n` uses `FIELD_LOW + n - 3`.
pub(crate) const FIELD_VISEME_SELECT1: usize = 0;
pub(crate) const FIELD_VISEME_SELECT2: usize = 1;
pub(crate) const FIELD_VISEME_BLEND: usize = 2;
pub(crate) const FIELD_EXPR_SELECT1: usize = 3;
pub(crate) const FIELD_EXPR_INTENSITY1: usize = 4;
pub(crate) const FIELD_EXPR_SELECT2: usize = 5;
pub(crate) const FIELD_EXPR_INTENSITY2: usize = 6;
pub(crate) const FIELD_LOW: usize = 7;

/// `level = 0` if `|x| ≤ q/2`, else `(|x| + q/2) / q` with the sign restored (`q` ≥ 1).
pub(crate) fn quantize(x: i64, q: i64) -> i64 {
    let q = q.max(1);
    let half = q / 2;
    let a = x.unsigned_abs().min(i64::MAX as u64 / 2) as i64;
    let level = if a <= half { 0 } else { (a + half) / q };
    if x < 0 { -level } else { level }
}

/// The step of low-level FAP `fap` (3..=68): `QP·fap_quant`, or 1 (raw values) when `fap_quant` is 0.
pub(crate) fn low_step(fap: u8, fap_quant: u8) -> i64 {
    if fap_quant == 0 { 1 } else { i64::from(qp(fap)) * i64::from(fap_quant) }
}

/// The step of viseme_blend and the expression intensities: `fap_quant`, or 1 when it is 0.
pub(crate) fn high_step(fap_quant: u8) -> i64 {
    i64::from(fap_quant.max(1))
}

/// The largest level of a 0..=63 weight: `ceil(63 / step)`.
pub(crate) fn weight_levels(fap_quant: u8) -> i64 {
    ceil_div(i64::from(MAX_INTENSITY), high_step(fap_quant))
}

/// `ceil(a / b)` for `a` ≥ 0 and `b` ≥ 1.
fn ceil_div(a: i64, b: i64) -> i64 {
    let b = b.max(1);
    (a + b - 1) / b
}

pub(crate) fn qp(fap: u8) -> u16 {
    FAP_TABLE.get(usize::from(fap).wrapping_sub(1)).map_or(1, |i| i.quant_step)
}

/// The bound in levels of a range of `v·60` quantised units: `ceil(60v / fap_quant)`, or
/// `60v·QP` raw values when `fap_quant` is 0.
pub(crate) fn range_levels(v: u8, fap: u8, fap_quant: u8) -> i64 {
    let units = i64::from(v) * RANGE_DELTA;
    if fap_quant == 0 { units * i64::from(qp(fap)) } else { ceil_div(units, i64::from(fap_quant)) }
}

/// The smallest multiplier whose range holds `need` levels, if one ≤ 31 does.
pub(crate) fn tight_v(need: i64, fap: u8, fap_quant: u8) -> Option<u8> {
    (0..=MAX_V).find(|&v| range_levels(v, fap, fap_quant) >= need)
}

/// Which of the four range sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RangeSet {
    IMax = 0,
    IMin = 1,
    PMax = 2,
    PMin = 3,
}

impl RangeSet {
    pub(crate) const ALL: [RangeSet; 4] = [RangeSet::IMax, RangeSet::IMin, RangeSet::PMax, RangeSet::PMin];
}

/// The parameters an I plane sets and the P planes after it keep: quantiser, mask and ranges.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct PlaneParams {
    pub(crate) fap_quant: u8,
    pub(crate) mask: FapMask,
    /// Range multipliers `v` per [`RangeSet`], indexed by FAP − 3.
    pub(crate) v: [[u8; LOW_COUNT]; 4],
}

impl PlaneParams {
    /// The defaults: each table range rounded up to a multiple of 60.
    pub(crate) fn new(fap_quant: u8, mask: FapMask) -> Self {
        let mut v = [[0u8; LOW_COUNT]; 4];
        for (i, info) in FAP_TABLE.iter().skip(2).enumerate() {
            let vi = default_v(info.i_range);
            let vp = default_v(info.p_range);
            v[0][i] = vi;
            v[1][i] = vi;
            v[2][i] = vp;
            v[3][i] = vp;
        }
        PlaneParams { fap_quant, mask, v }
    }

    pub(crate) fn get(&self, set: RangeSet, fap: u8) -> u8 {
        self.v[set as usize].get(usize::from(fap).wrapping_sub(3)).copied().unwrap_or(0)
    }

    pub(crate) fn set(&mut self, set: RangeSet, fap: u8, v: u8) {
        if let Some(slot) = self.v[set as usize].get_mut(usize::from(fap).wrapping_sub(3)) {
            *slot = v;
        }
    }

    /// `(min, max)` levels of FAP `fap` in I planes (`intra`) or P planes.
    pub(crate) fn bounds(&self, fap: u8, intra: bool) -> (i64, i64) {
        let (max, min) = if intra { (RangeSet::IMax, RangeSet::IMin) } else { (RangeSet::PMax, RangeSet::PMin) };
        let q = self.fap_quant;
        (-range_levels(self.get(min, fap), fap, q), range_levels(self.get(max, fap), fap, q))
    }

    /// The alphabet size of FAP `fap`.
    pub(crate) fn alphabet(&self, fap: u8, intra: bool) -> u32 {
        let (min, max) = self.bounds(fap, intra);
        u32::try_from(max - min + 1).unwrap_or(u32::MAX)
    }

    /// The P alphabet of every model (see the `FIELD_*` numbering).
    pub(crate) fn p_alphabets(&self) -> Vec<u32> {
        let w = weight_levels(self.fap_quant) as u32;
        let mut sizes = vec![
            2 * u32::from(MAX_VISEME) + 1,
            2 * u32::from(MAX_VISEME) + 1,
            2 * w + 1,
            2 * u32::from(MAX_EXPRESSION) + 1,
            2 * w + 1,
            2 * u32::from(MAX_EXPRESSION) + 1,
            2 * w + 1,
        ];
        sizes.extend((3..=68u8).map(|fap| if self.mask.contains(fap) { self.alphabet(fap, false) } else { 1 }));
        sizes
    }
}

/// `ceil(range / 60)`.
pub(crate) fn default_v(range: u16) -> u8 {
    u8::try_from(ceil_div(i64::from(range), RANGE_DELTA)).unwrap_or(MAX_V).min(MAX_V)
}

/// The FAP numbers of group `g` (0..10; empty beyond).
pub(crate) fn group(g: usize) -> std::ops::RangeInclusive<u8> {
    let (first, last) = FAP_GROUPS.get(g).copied().unwrap_or((1, 0));
    first..=last
}

/// The `(frame_rate, seconds, frequency_offset)` fields for `fps`, if it has them.
pub(crate) fn rate_fields(fps: FrameRate) -> Option<(u8, u8, bool)> {
    let (n, d) = (u64::from(fps.numerator), u64::from(fps.denominator));
    if n == 0 || d == 0 {
        return None;
    }
    let split = |k: u64| Some(((k / 16) as u8, (k % 16) as u8));
    // fps = k/16 with k = 16·frame_rate + seconds.
    if (16 * n) % d == 0 {
        let k = 16 * n / d;
        if (1..=4095).contains(&k) {
            let (r, s) = split(k)?;
            return Some((r, s, false));
        }
    }
    // fps = k/16 · 1000/1001.
    if (16_016 * n) % (1000 * d) == 0 {
        let k = 16_016 * n / (1000 * d);
        if (1..=4095).contains(&k) {
            let (r, s) = split(k)?;
            return Some((r, s, true));
        }
    }
    None
}

/// The exact rate the fields give, reduced; `None` for 0.
pub(crate) fn rate_from_fields(frame_rate: u8, seconds: u8, offset: bool) -> Option<FrameRate> {
    let k = 16 * u32::from(frame_rate) + u32::from(seconds);
    if k == 0 {
        return None;
    }
    let (n, d) = if offset { (k * 1000, 16 * 1001) } else { (k, 16) };
    let g = gcd(n, d);
    Some(FrameRate { numerator: n / g, denominator: d / g })
}

fn gcd(mut a: u32, mut b: u32) -> u32 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiser_rounds_half_down_and_keeps_the_sign() {
        assert_eq!(quantize(0, 4), 0);
        assert_eq!(quantize(2, 4), 0);
        assert_eq!(quantize(3, 4), 1);
        assert_eq!(quantize(-6, 4), -2);
        assert_eq!(quantize(-5, 4), -1);
        assert_eq!(quantize(7, 1), 7);
        assert_eq!(quantize(i64::MIN, 3), -(i64::MAX / 2 + 1) / 3);
        for q in 1..40i64 {
            for x in -200..200i64 {
                assert!((x - quantize(x, q) * q).abs() <= q / 2, "x={x} q={q}");
            }
        }
    }

    #[test]
    fn default_ranges_round_up_to_60() {
        let p = PlaneParams::new(1, FapMask::ALL);
        assert_eq!(p.get(RangeSet::IMax, 63), 12, "680 → 720");
        assert_eq!(p.bounds(3, true), (-1080, 1080));
        assert_eq!(p.bounds(3, false), (-360, 360));
        let p = PlaneParams::new(4, FapMask::ALL);
        assert_eq!(p.bounds(3, true), (-270, 270));
        assert_eq!(p.bounds(63, true), (-180, 180));
        let p = PlaneParams::new(7, FapMask::ALL);
        assert_eq!(p.bounds(61, true), (-78, 78), "ceil(540/7)");
        let p = PlaneParams::new(0, FapMask::ALL);
        assert_eq!(p.bounds(3, true), (-4320, 4320), "raw: 1080·QP 4");
        assert_eq!(p.alphabet(47, true), 2 * 1080 * 512 + 1);
    }

    #[test]
    fn frame_rates_map_to_fields_exactly() {
        let f = |n, d| FrameRate { numerator: n, denominator: d };
        assert_eq!(rate_fields(f(25, 1)), Some((25, 0, false)));
        assert_eq!(rate_fields(f(25, 2)), Some((12, 8, false)));
        assert_eq!(rate_fields(f(30000, 1001)), Some((30, 0, true)));
        assert_eq!(rate_fields(f(24000, 1001)), Some((24, 0, true)));
        assert_eq!(rate_fields(f(255 * 16 + 15, 16)), Some((255, 15, false)));
        assert_eq!(rate_fields(f(256, 1)), None);
        assert_eq!(rate_fields(f(1, 3)), None);
        assert_eq!(rate_fields(f(0, 1)), None);
        assert_eq!(rate_fields(f(1, 0)), None);
        assert_eq!(rate_from_fields(30, 0, true), Some(f(30000, 1001)));
        assert_eq!(rate_from_fields(12, 8, false), Some(f(25, 2)));
        assert_eq!(rate_from_fields(0, 0, true), None);
        for r in 0..=255u8 {
            for s in 0..16u8 {
                for off in [false, true] {
                    if let Some(rate) = rate_from_fields(r, s, off) {
                        let back = rate_fields(rate).unwrap();
                        assert_eq!(rate_from_fields(back.0, back.1, back.2), Some(rate));
                    }
                }
            }
        }
    }
}
