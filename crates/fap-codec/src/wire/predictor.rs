//! Per-FAP prediction: each value is predicted from its own past and from FAPs that move with it
//! (left/right pairs, inner/outer lip pairs, lip midpoints), picking per FAP whichever predictor has
//! been cheapest lately. Both ends keep the same scores from reconstructed values, so the choice
//! costs no bits.

use crate::model::table::FAP_COUNT;

/// The FAPs each FAP may be predicted from: earlier FAP numbers that real animations move together
/// with it (0 = none). In Xface recordings left and right, and inner and outer lip values, are mostly
/// equal. Indexed by FAP number.
static REFERENCES: [[u8; 2]; FAP_COUNT + 1] = {
    let mut t = [[0u8; 2]; FAP_COUNT + 1];
    // Right from left.
    let pairs: [u8; 19] = [7, 9, 11, 13, 20, 22, 24, 26, 28, 30, 32, 34, 36, 38, 40, 42, 62, 66, 68];
    let mut k = 0;
    while k < pairs.len() {
        t[pairs[k] as usize] = [pairs[k] - 1, 0];
        k += 1;
    }
    // Inner lip midpoints from the inner lip middle.
    t[8] = [4, 0];
    t[10] = [5, 0];
    // Outer lip from inner lip, and from its outer neighbour.
    t[51] = [4, 0];
    t[52] = [5, 0];
    t[53] = [6, 0];
    t[54] = [53, 7];
    t[55] = [8, 51];
    t[56] = [55, 9];
    t[57] = [10, 52];
    t[58] = [57, 11];
    t[59] = [12, 0];
    t[60] = [59, 13];
    t
};

/// The references of `fap` (up to two, 0 = none).
#[inline]
pub(crate) fn references(fap: u8) -> [u8; 2] {
    REFERENCES[usize::from(fap)]
}

/// Candidates: own previous value, own linear extrapolation, then per reference its change added to
/// our previous value. (Copying a reference's value outright was tried: on the Xface samples it saved
/// 0.1 bit per frame and cost a third of the predictor's time.)
pub(crate) const MAX_CANDIDATES: usize = 4;

/// A candidate's miss counts up to this many steps: beyond it, a candidate is simply wrong. (Tried on
/// the Xface samples: 2 + 2·log2 of the miss gave 85.3 bits/frame, the miss capped at 16, 64 and 1024
/// gave 86.1, 84.6 and 84.8.)
const MISS_CAP: i32 = 64;

/// Scores start with a preference: a reference's change first, then our own previous value.
const INITIAL_SCORES: [i32; MAX_CANDIDATES] = [2, 3, 0, 0];

/// The value history and predictor scores of every FAP.
#[derive(Clone, Debug)]
pub(crate) struct Predictor {
    /// The last reconstructed value of each FAP (kept while a FAP is out of the mask).
    pub last: [i32; FAP_COUNT],
    /// The value before `last`.
    pub before_last: [i32; FAP_COUNT],
    /// How much each FAP changed when it was last coded (this frame's change once it is coded),
    /// indexed by FAP number; slot 0 stays 0.
    pub change: [i32; FAP_COUNT + 1],
    scores: [[i32; MAX_CANDIDATES]; FAP_COUNT],
}

impl Default for Predictor {
    fn default() -> Self {
        Predictor {
            last: [0; FAP_COUNT],
            before_last: [0; FAP_COUNT],
            change: [0; FAP_COUNT + 1],
            scores: [INITIAL_SCORES; FAP_COUNT],
        }
    }
}

/// The candidate predictions for one FAP in this frame. Values stay within ±2^22, since every
/// reconstructed value is within ±2^20.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Candidates {
    values: [i32; MAX_CANDIDATES],
    /// Bit k set: candidate k is available.
    available: u8,
    /// The first reference that is in this frame, or 0.
    pub first_reference: u8,
}

impl Candidates {
    /// Candidate `k`'s prediction (0 for an unavailable one).
    #[inline]
    pub fn get(&self, k: usize) -> i64 {
        i64::from(self.values[k])
    }
}

impl Predictor {
    /// Back to the state after a key packet, in place.
    #[inline]
    pub fn reset(&mut self) {
        *self = Predictor::default();
    }

    /// Fills `c` with the candidates for FAP `fap`; `coded[r]` says whether FAP `r` is already coded
    /// in this frame (`coded[0]`, "no reference", is always false). A byte table, because shifting a
    /// 128-bit mask by a variable amount costs a branchy instruction sequence on the hot path. (Filled in place: building the struct and copying it out defeats
    /// store forwarding on the hot path.)
    #[inline]
    pub fn candidates(&self, fap: u8, coded: &[bool; FAP_COUNT + 1], c: &mut Candidates) {
        let i = usize::from(fap) - 1;
        let last = self.last[i];
        c.values = [last, 2 * last - self.before_last[i], 0, 0];
        c.available = 0b11;
        c.first_reference = 0;
        // Branch-free: whether a reference is in the frame follows the mask, which a branch
        // predictor cannot learn across 66 FAPs. Slot 0 of `change` stands for "no reference".
        let [r0, r1] = references(fap);
        let (in0, in1) = (coded[usize::from(r0)], coded[usize::from(r1)]);
        c.values[2] = last + self.change[usize::from(r0)];
        c.values[3] = last + self.change[usize::from(r1)];
        c.available |= u8::from(in0) << 2 | u8::from(in1) << 3;
        c.first_reference = if in0 {
            r0
        } else if in1 {
            r1
        } else {
            0
        };
    }

    /// The index of the best-scoring available candidate (the first on ties).
    #[inline]
    pub fn choose(&self, fap: u8, candidates: &Candidates) -> usize {
        let scores = &self.scores[usize::from(fap) - 1];
        let mut best = 0;
        let mut best_score = scores[0];
        for (k, &score) in scores.iter().enumerate().skip(1) {
            // `&` rather than `&&`, and selects rather than a branch: which candidate wins is as
            // good as random to a branch predictor.
            let better = ((candidates.available >> k) & 1 == 1) & (score < best_score);
            best = if better { k } else { best };
            best_score = if better { score } else { best_score };
        }
        best
    }

    /// Records FAP `fap`'s reconstructed value and charges every candidate its miss, in steps of `q`.
    #[inline(always)]
    pub fn record(&mut self, fap: u8, candidates: &Candidates, value: i32, q: u32) {
        let i = usize::from(fap) - 1;
        self.change[usize::from(fap)] = value - self.last[i];
        self.before_last[i] = self.last[i];
        self.last[i] = value;
        // Four lanes of plain i32 arithmetic with no branches, which the compiler turns into SIMD:
        // misses stay below 2^24 and scores below 2^13, so nothing overflows.
        let mut miss = [0i32; MAX_CANDIDATES];
        for (m, &c) in miss.iter_mut().zip(&candidates.values) {
            let d = value.wrapping_sub(c);
            let sign = d >> 31;
            *m = (d ^ sign) - sign;
        }
        if q != 1 {
            for m in &mut miss {
                *m /= q as i32;
            }
        }
        let scores = &mut self.scores[i];
        for k in 0..MAX_CANDIDATES {
            let s = scores[k];
            let charged = s - (s >> 2) + miss[k].min(MISS_CAP) * 16;
            let on = -i32::from((candidates.available >> k) & 1);
            scores[k] = (charged & on) | (s & !on);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_are_lower_numbered_low_level_faps() {
        for fap in 1..=FAP_COUNT as u8 {
            for r in references(fap) {
                assert!(r == 0 || (3..fap).contains(&r), "FAP{fap} references FAP{r}");
            }
        }
    }
}
