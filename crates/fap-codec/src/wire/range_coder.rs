//! A binary range coder with adaptive probabilities, byte-oriented and carry-propagating.
//!
//! Chosen because its decoder needs nothing but 32-bit unsigned arithmetic (`>>> 0` in JavaScript),
//! and because binary decisions with per-context probabilities let the stream format spend well under
//! one bit on the many FAPs whose prediction is exact.
//!
//! Each packet is coded on its own: the encoder starts fresh, and [`RangeEncoder::finish`] emits the
//! fewest bytes that pin the final interval, trusting the decoder to read zeros past the end.

/// Probability precision: a probability is `p / 4096` that the next bit is 0.
pub const PROB_BITS: u32 = 12;
const PROB_ONE: u16 = 1 << PROB_BITS;
const TOP: u32 = 1 << 24;
/// Adaptation: the first updates move fast, later ones settle to a shift of `MAX_SHIFT`.
const MAX_SHIFT: u8 = 5;

/// An adaptive probability for one binary context: `p0 / 4096` is the probability of a 0, and a
/// learning shift that grows 2, 3, 4, 5 with the first updates. Both live in one `u16` (p0 in the low
/// 12 bits, the shift above), so an update is one load and one store on the hot path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Prob(u16);

impl Default for Prob {
    fn default() -> Self {
        Prob::new()
    }
}

impl Prob {
    /// Even odds, fast learning.
    pub const fn new() -> Self {
        Prob::with_p0(PROB_ONE / 2)
    }

    /// A starting point `p0 / 4096` for the probability of 0 (below 4096).
    pub const fn with_p0(p0: u16) -> Self {
        Prob(p0 | 1 << 12)
    }

    /// The probability of a 0, of 4096.
    #[inline]
    pub fn p0(self) -> u16 {
        self.0 & 0xFFF
    }

    #[inline]
    fn update(&mut self, bit: bool) {
        // A count-based learning rate, so short streams adapt quickly.
        let shift = ((self.0 >> 12) + 1).min(u16::from(MAX_SHIFT));
        let p0 = self.p0();
        // p0 stays within 31..=4065 by construction (see `probabilities_stay_codable`), so both
        // outcomes always keep a non-empty share of the range. Both branches are computed and one is
        // picked, which compiles to a select rather than an unpredictable jump.
        let down = p0 - (p0 >> shift);
        let up = p0 + ((PROB_ONE - p0) >> shift);
        let m = 0u16.wrapping_sub(u16::from(bit));
        self.0 = (down & m) | (up & !m) | shift << 12;
    }
}

/// Encodes bits into a byte vector.
#[derive(Debug)]
pub struct RangeEncoder {
    low: u64,
    range: u32,
    cache: u8,
    pending: u64,
    first: bool,
    out: Vec<u8>,
}

impl Default for RangeEncoder {
    fn default() -> Self {
        RangeEncoder::new()
    }
}

impl RangeEncoder {
    /// A fresh encoder.
    pub fn new() -> Self {
        RangeEncoder::with_buffer(Vec::with_capacity(48))
    }

    /// A fresh encoder that writes into `out` (cleared first), so a caller can reuse one buffer.
    pub fn with_buffer(mut out: Vec<u8>) -> Self {
        out.clear();
        RangeEncoder { low: 0, range: u32::MAX, cache: 0, pending: 0, first: true, out }
    }

    /// Codes `bit` with an adaptive context.
    #[inline]
    pub fn encode(&mut self, prob: &mut Prob, bit: bool) {
        let bound = (self.range >> PROB_BITS) * u32::from(prob.p0());
        // Masks rather than branches: the bits are as good as random to a branch predictor.
        let m = 0u32.wrapping_sub(u32::from(bit));
        self.low += u64::from(bound & m);
        self.range = ((self.range - bound) & m) | (bound & !m);
        prob.update(bit);
        while self.range < TOP {
            self.range <<= 8;
            self.shift_low();
        }
    }

    /// Codes `count` bits of `value` (most significant first) at even odds.
    #[inline]
    pub fn encode_direct(&mut self, value: u32, count: u32) {
        for i in (0..count).rev() {
            self.range >>= 1;
            if (value >> i) & 1 == 1 {
                self.low += u64::from(self.range);
            }
            while self.range < TOP {
                self.range <<= 8;
                self.shift_low();
            }
        }
    }

    fn shift_low(&mut self) {
        if self.low < 0xFF00_0000 || self.low >= 1 << 32 {
            let carry = (self.low >> 32) as u8;
            // The very first byte stands for the integer part of a number in [0, 1): always 0, never sent.
            if !self.first {
                self.out.push(self.cache.wrapping_add(carry));
            }
            self.first = false;
            for _ in 0..self.pending {
                self.out.push(0xFFu8.wrapping_add(carry));
            }
            self.pending = 0;
            self.cache = (self.low >> 24) as u8;
        } else {
            self.pending += 1;
        }
        self.low = (self.low << 8) & 0xFFFF_FFFF;
    }

    /// Ends the packet with the fewest bytes that decode correctly when the decoder pads with zeros.
    pub fn finish(mut self) -> Vec<u8> {
        let high = self.low + u64::from(self.range); // exclusive
        // The smallest number of kept bytes k whose rounded-up value still lies inside [low, high).
        for k in 0..=4u32 {
            let unit = 1u64 << (32 - 8 * k);
            let v = self.low.div_ceil(unit) * unit;
            if v < high {
                self.low = v;
                break;
            }
        }
        for _ in 0..5 {
            self.shift_low();
        }
        while self.out.last() == Some(&0) {
            self.out.pop();
        }
        self.out
    }
}

/// Decodes bits from one packet; reads past the end as zero bytes.
#[derive(Debug)]
pub struct RangeDecoder<'a> {
    data: &'a [u8],
    pos: usize,
    code: u32,
    range: u32,
}

impl<'a> RangeDecoder<'a> {
    /// Starts decoding `data`.
    pub fn new(data: &'a [u8]) -> Self {
        let mut d = RangeDecoder { data, pos: 0, code: 0, range: u32::MAX };
        for _ in 0..4 {
            d.code = (d.code << 8) | u32::from(d.next_byte());
        }
        d
    }

    #[inline]
    fn next_byte(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    /// Decodes one bit with an adaptive context.
    #[inline]
    pub fn decode(&mut self, prob: &mut Prob) -> bool {
        let bound = (self.range >> PROB_BITS) * u32::from(prob.p0());
        let bit = self.code >= bound;
        // Masks rather than branches: the bits are as good as random to a branch predictor.
        let m = 0u32.wrapping_sub(u32::from(bit));
        self.code -= bound & m;
        self.range = ((self.range - bound) & m) | (bound & !m);
        prob.update(bit);
        while self.range < TOP {
            self.range <<= 8;
            self.code = (self.code << 8) | u32::from(self.next_byte());
        }
        bit
    }

    /// Decodes `count` bits at even odds.
    #[inline]
    pub fn decode_direct(&mut self, count: u32) -> u32 {
        let mut v = 0u32;
        for _ in 0..count {
            self.range >>= 1;
            let bit = if self.code >= self.range {
                self.code -= self.range;
                1
            } else {
                0
            };
            v = (v << 1) | bit;
            while self.range < TOP {
                self.range <<= 8;
                self.code = (self.code << 8) | u32::from(self.next_byte());
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::tests::lcg;

    #[test]
    fn round_trips_skewed_and_direct_bits() {
        for trial in 0..200u64 {
            let mut seed = trial;
            let n = (lcg(&mut seed) % 2000) as usize;
            let skew = lcg(&mut seed) % 100;
            let bits: Vec<(bool, u32)> = (0..n).map(|_| (lcg(&mut seed) % 100 < skew, lcg(&mut seed) % 1024)).collect();
            let mut enc = RangeEncoder::new();
            let mut ctx = [Prob::new(); 4];
            for (i, &(b, d)) in bits.iter().enumerate() {
                enc.encode(&mut ctx[i % 4], b);
                if i % 7 == 0 {
                    enc.encode_direct(d, 10);
                }
            }
            let bytes = enc.finish();
            let mut dec = RangeDecoder::new(&bytes);
            let mut ctx = [Prob::new(); 4];
            for (i, &(b, d)) in bits.iter().enumerate() {
                assert_eq!(dec.decode(&mut ctx[i % 4]), b, "trial {trial} bit {i}");
                if i % 7 == 0 {
                    assert_eq!(dec.decode_direct(10), d);
                }
            }
        }
    }

    #[test]
    fn probabilities_stay_codable() {
        // Every state reachable from the two starting points, by any bit sequence.
        let mut seen = std::collections::HashSet::new();
        let mut todo = vec![Prob::new(), Prob::with_p0(crate::wire::syntax::KEY_FLAG_P0)];
        while let Some(p) = todo.pop() {
            if !seen.insert(p) {
                continue;
            }
            assert!((31..=PROB_ONE - 31).contains(&p.p0()), "{p:?}");
            for bit in [false, true] {
                let mut q = p;
                q.update(bit);
                todo.push(q);
            }
        }
        assert!(seen.len() > 1000);
    }

    #[test]
    fn an_empty_packet_is_empty_and_certain_bits_cost_little() {
        assert!(RangeEncoder::new().finish().is_empty());
        let mut enc = RangeEncoder::new();
        let mut p = Prob::new();
        for _ in 0..1000 {
            enc.encode(&mut p, false);
        }
        let bytes = enc.finish();
        assert!(bytes.len() <= 4, "1000 near-certain bits took {} bytes", bytes.len());
    }
}
