//! One description of the stream syntax for both directions: frame logic is written once against
//! [`BitCoder`], which the range encoder implements by writing the bit it is given and the decoder
//! by returning the bit it reads. Encoder and decoder therefore cannot drift apart.

use super::range_coder::{Prob, RangeDecoder, RangeEncoder};

/// A range coder seen from the syntax: every call codes one decision and returns its value.
pub(crate) trait BitCoder {
    /// True for the encoder (the values passed in are real), false for the decoder (they are ignored).
    const ENCODING: bool;
    /// Codes one bit with an adaptive context.
    fn bit(&mut self, prob: &mut Prob, bit: bool) -> bool;
    /// Codes `count` (≤ 32) bits at even odds.
    fn direct(&mut self, value: u32, count: u32) -> u32;
}

impl BitCoder for RangeEncoder {
    const ENCODING: bool = true;
    #[inline]
    fn bit(&mut self, prob: &mut Prob, bit: bool) -> bool {
        self.encode(prob, bit);
        bit
    }
    #[inline]
    fn direct(&mut self, value: u32, count: u32) -> u32 {
        self.encode_direct(value, count);
        value
    }
}

impl BitCoder for RangeDecoder<'_> {
    const ENCODING: bool = false;
    #[inline]
    fn bit(&mut self, prob: &mut Prob, _bit: bool) -> bool {
        self.decode(prob)
    }
    #[inline]
    fn direct(&mut self, _value: u32, count: u32) -> u32 {
        self.decode_direct(count)
    }
}

/// A number's length prefix ran past what the syntax allows: the packet is corrupt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TooLong;

/// Contexts for an adaptive Exp-Golomb code of unsigned numbers: the bit length in unary with one
/// context per position, then the first mantissa bit with a context per length, the rest at even odds.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct EgContexts {
    len: [Prob; 24],
    mantissa: [Prob; 24],
}

/// Codes `v` ≥ 0 below 2^63 (`max_len` ≤ 64 bounds the bit length of `v + 1` on decoding).
#[inline]
pub(crate) fn code_unsigned<C: BitCoder>(
    c: &mut C,
    ctx: &mut EgContexts,
    v: u64,
    max_len: u32,
) -> Result<u64, TooLong> {
    let x = v.wrapping_add(1);
    let len = if C::ENCODING { 64 - x.leading_zeros() } else { 0 };
    // Unary bit length: len - 1 ones then a zero (no terminator at max_len).
    let mut n = 1u32;
    while n < max_len {
        let slot = (n as usize - 1).min(23);
        if !c.bit(&mut ctx.len[slot], n < len) {
            break;
        }
        n += 1;
    }
    if n > 64 {
        return Err(TooLong);
    }
    if n == 1 {
        return Ok(0);
    }
    // The first bit below the leading one is context-coded, the rest go at even odds.
    let rest = n - 2;
    let top = c.bit(&mut ctx.mantissa[(n as usize).min(23)], (x >> rest) & 1 == 1);
    let mut m: u64 = 2 | u64::from(top);
    if rest <= 32 {
        let low = if C::ENCODING { (x & ((1u64 << rest) - 1)) as u32 } else { 0 };
        m = (m << rest) | u64::from(c.direct(low, rest));
    } else {
        let hi_bits = rest - 32;
        let hi = if C::ENCODING { ((x >> 32) & ((1u64 << hi_bits) - 1)) as u32 } else { 0 };
        m = (m << hi_bits) | u64::from(c.direct(hi, hi_bits));
        m = (m << 32) | u64::from(c.direct(x as u32, 32));
    }
    Ok(m - 1)
}

/// Contexts for a signed number: zero flag, sign, magnitude.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct SignedContexts {
    pub zero: Prob,
    pub sign: Prob,
    pub magnitude: EgContexts,
}

/// Codes a signed number whose magnitude is below 2^62.
#[inline]
pub(crate) fn code_signed<C: BitCoder>(c: &mut C, ctx: &mut SignedContexts, v: i64) -> Result<i64, TooLong> {
    if !c.bit(&mut ctx.zero, v != 0) {
        return Ok(0);
    }
    code_nonzero(c, &mut ctx.sign, &mut ctx.magnitude, v)
}

/// Codes a number known to be non-zero: its sign, then `|v| - 1`.
#[inline]
pub(crate) fn code_nonzero<C: BitCoder>(
    c: &mut C,
    sign: &mut Prob,
    magnitude: &mut EgContexts,
    v: i64,
) -> Result<i64, TooLong> {
    let negative = c.bit(sign, v < 0);
    let m = code_unsigned(c, magnitude, v.unsigned_abs().saturating_sub(1), 63)? + 1;
    let m = i64::try_from(m).map_err(|_| TooLong)?;
    Ok(if negative { -m } else { m })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip() {
        let values: Vec<i64> = (-300..300).chain([i64::MAX / 4, -(1 << 40), 1 << 33, 123_456_789]).collect();
        let mut enc = RangeEncoder::new();
        let mut ctx = SignedContexts::default();
        let mut uctx = EgContexts::default();
        for &v in &values {
            code_signed(&mut enc, &mut ctx, v).unwrap();
            code_unsigned(&mut enc, &mut uctx, v.unsigned_abs(), 64).unwrap();
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes);
        let mut ctx = SignedContexts::default();
        let mut uctx = EgContexts::default();
        for &v in &values {
            assert_eq!(code_signed(&mut dec, &mut ctx, 0).unwrap(), v);
            assert_eq!(code_unsigned(&mut dec, &mut uctx, 0, 64).unwrap(), v.unsigned_abs());
        }
    }

    #[test]
    fn a_short_length_limit_stops_a_runaway_prefix() {
        let bytes = [0xFFu8; 16];
        let mut dec = RangeDecoder::new(&bytes);
        let mut uctx = EgContexts::default();
        let v = code_unsigned(&mut dec, &mut uctx, 0, 8).unwrap();
        assert!(v < 256);
    }
}
