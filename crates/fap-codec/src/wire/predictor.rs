//! Per-FAP prediction: each value is predicted from its own past and from FAPs that move with it
//! (left/right pairs, inner/outer lip pairs, lip midpoints), picking per FAP whichever predictor has
//! been cheapest lately. Both ends keep the same scores from reconstructed values, so the choice
//! costs no bits.

use crate::model::table::FAP_COUNT;

/// The FAPs each FAP may be predicted from: earlier FAP numbers that real animations move together
/// with it. In Xface recordings left and right, and inner and outer lip values, are mostly equal.
pub(crate) const fn references(fap: u8) -> &'static [u8] {
    match fap {
        // Right from left.
        7 => &[6],
        9 => &[8],
        11 => &[10],
        13 => &[12],
        20 => &[19],
        22 => &[21],
        24 => &[23],
        26 => &[25],
        28 => &[27],
        30 => &[29],
        32 => &[31],
        34 => &[33],
        36 => &[35],
        38 => &[37],
        40 => &[39],
        42 => &[41],
        62 => &[61],
        66 => &[65],
        68 => &[67],
        // Inner lip midpoints from the inner lip middle.
        8 => &[4],
        10 => &[5],
        // Outer lip from inner lip, and right from left on the outer lip.
        51 => &[4],
        52 => &[5],
        53 => &[6],
        54 => &[53, 7],
        55 => &[8, 51],
        56 => &[55, 9],
        57 => &[10, 52],
        58 => &[57, 11],
        59 => &[12],
        60 => &[59, 13],
        _ => &[],
    }
}

/// Candidates: own previous value, own linear extrapolation, then per reference its change added to
/// our previous value, and its value itself.
pub(crate) const MAX_CANDIDATES: usize = 6;

/// Scores start with a preference: a reference's change first, then our own previous value.
const INITIAL_SCORES: [u32; MAX_CANDIDATES] = [2, 3, 0, 1, 0, 1];

/// The value history and predictor scores of every FAP.
#[derive(Clone, Debug)]
pub(crate) struct Predictor {
    /// The last reconstructed value of each FAP (kept while a FAP is out of the mask).
    pub last: [i32; FAP_COUNT],
    /// The value before `last`.
    pub before_last: [i32; FAP_COUNT],
    /// This frame's reconstructed values, filled in coding order.
    pub current: [i32; FAP_COUNT],
    scores: [[u32; MAX_CANDIDATES]; FAP_COUNT],
}

impl Default for Predictor {
    fn default() -> Self {
        Predictor {
            last: [0; FAP_COUNT],
            before_last: [0; FAP_COUNT],
            current: [0; FAP_COUNT],
            scores: [INITIAL_SCORES; FAP_COUNT],
        }
    }
}

/// The candidate predictions for one FAP in this frame; unavailable ones are `None`.
pub(crate) type Candidates = [Option<i64>; MAX_CANDIDATES];

impl Predictor {
    /// The candidates for FAP `fap` given which FAPs this frame has already coded (`coded` holds
    /// the mask bits of FAPs below `fap` that are in this frame).
    #[inline]
    pub fn candidates(&self, fap: u8, in_frame: impl Fn(u8) -> bool) -> Candidates {
        let i = usize::from(fap) - 1;
        let last = i64::from(self.last[i]);
        let before = i64::from(self.before_last[i]);
        let mut c: Candidates = [None; MAX_CANDIDATES];
        c[0] = Some(last);
        c[1] = Some(2 * last - before);
        for (k, &r) in references(fap).iter().enumerate() {
            if in_frame(r) {
                let j = usize::from(r) - 1;
                let cur = i64::from(self.current[j]);
                c[2 + 2 * k] = Some(last + cur - i64::from(self.last[j]));
                c[3 + 2 * k] = Some(cur);
            }
        }
        c
    }

    /// The index of the best-scoring available candidate.
    #[inline]
    pub fn choose(&self, fap: u8, candidates: &Candidates) -> usize {
        let scores = &self.scores[usize::from(fap) - 1];
        let mut best = 0;
        for k in 1..MAX_CANDIDATES {
            if candidates[k].is_some() && scores[k] < scores[best] {
                best = k;
            }
        }
        best
    }

    /// Records FAP `fap`'s reconstructed value and charges every candidate its miss, in steps of `q`.
    #[inline]
    pub fn record(&mut self, fap: u8, candidates: &Candidates, value: i32, q: i64) {
        let i = usize::from(fap) - 1;
        self.current[i] = value;
        let scores = &mut self.scores[i];
        for (k, cand) in candidates.iter().enumerate() {
            if let Some(p) = cand {
                let miss = (i64::from(value) - p).unsigned_abs() / q as u64;
                let cost = if miss == 0 { 0 } else { 2 + 2 * (64 - miss.leading_zeros()) };
                scores[k] = scores[k] - (scores[k] >> 2) + cost * 16;
            }
        }
    }

    /// Ends a frame: FAPs in `in_frame` move their history on, the others keep theirs.
    pub fn end_frame(&mut self, in_frame: impl Fn(u8) -> bool) {
        for n in 3..=FAP_COUNT as u8 {
            if in_frame(n) {
                let i = usize::from(n) - 1;
                self.before_last[i] = self.last[i];
                self.last[i] = self.current[i];
            }
        }
    }
}
