//! One frame of face animation: which FAPs are set, their values, FAP1/FAP2, and when it plays.

use std::fmt;

use super::high_level::{Expression, Viseme};
use super::table::FAP_COUNT;

/// The largest magnitude a low-level FAP value may have in any facecast format (2^20 units).
///
/// The FBA tables allow at most 1860 × 512 ≈ 952 000 (FAP47), so real values sit well inside it;
/// parsers reject anything beyond so that untrusted input cannot overflow the predictors.
pub const MAX_FAP_VALUE: i32 = 1 << 20;

/// The set of FAPs a frame transmits: bit `n - 1` stands for FAP `n`.
#[derive(Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct FapMask(u128);

impl FapMask {
    /// No FAP.
    pub const EMPTY: FapMask = FapMask(0);
    /// All 68 FAPs.
    pub const ALL: FapMask = FapMask((1u128 << FAP_COUNT) - 1);

    /// The mask with the given bits (bit `n - 1` = FAP `n`); bits above FAP68 are dropped.
    pub const fn from_bits(bits: u128) -> Self {
        FapMask(bits & Self::ALL.0)
    }

    /// The raw bits.
    pub const fn bits(self) -> u128 {
        self.0
    }

    /// Whether FAP `number` (1..=68) is set.
    pub fn contains(self, number: u8) -> bool {
        (1..=FAP_COUNT as u8).contains(&number) && self.0 & (1u128 << (number - 1)) != 0
    }

    /// Sets or clears FAP `number` (1..=68); other numbers are ignored.
    pub fn set(&mut self, number: u8, on: bool) {
        if (1..=FAP_COUNT as u8).contains(&number) {
            let bit = 1u128 << (number - 1);
            if on {
                self.0 |= bit;
            } else {
                self.0 &= !bit;
            }
        }
    }

    /// How many FAPs are set.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether no FAP is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The FAP numbers that are set, ascending.
    pub fn iter(self) -> impl Iterator<Item = u8> {
        // Two 64-bit halves: cheaper to scan than one u128.
        let mut low = self.0 as u64;
        let mut high = (self.0 >> 64) as u64;
        std::iter::from_fn(move || {
            if low != 0 {
                let n = low.trailing_zeros() as u8;
                low &= low - 1;
                Some(n + 1)
            } else if high != 0 {
                let n = high.trailing_zeros() as u8;
                high &= high - 1;
                Some(n + 65)
            } else {
                None
            }
        })
    }

    /// Both masks' FAPs.
    pub fn union(self, other: FapMask) -> FapMask {
        FapMask(self.0 | other.0)
    }
}

impl fmt::Debug for FapMask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_set().entries(self.iter()).finish()
    }
}

/// A frame rate as a fraction, so that 25, 12.5 and 30000/1001 are all exact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FrameRate {
    /// Frames …
    pub numerator: u32,
    /// … per this many seconds (never 0).
    pub denominator: u32,
}

impl FrameRate {
    /// `n` frames per second.
    pub const fn per_second(n: u32) -> Self {
        FrameRate { numerator: n, denominator: 1 }
    }

    /// Frames per second as a float.
    pub fn as_f64(self) -> f64 {
        f64::from(self.numerator) / f64::from(self.denominator)
    }

    /// The start time of frame `number` in microseconds, rounded down.
    pub fn frame_time_us(self, number: u64) -> u64 {
        if self.numerator == 0 {
            return 0;
        }
        let t = u128::from(number) * u128::from(self.denominator) * 1_000_000 / u128::from(self.numerator);
        u64::try_from(t).unwrap_or(u64::MAX)
    }

    /// Parses `25`, `12.5` or `29.97` (at most 6 decimals); `None` for zero, negative or malformed rates.
    pub fn parse(text: &str) -> Option<Self> {
        let (int, frac) = match text.split_once('.') {
            Some((i, f)) => (i, f),
            None => (text, ""),
        };
        if int.is_empty() && frac.is_empty() || frac.len() > 6 {
            return None;
        }
        if !int.bytes().all(|b| b.is_ascii_digit()) || !frac.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let den = 10u32.pow(frac.len() as u32);
        let int_v: u32 = if int.is_empty() { 0 } else { int.parse().ok()? };
        let frac_v: u32 = if frac.is_empty() { 0 } else { frac.parse().ok()? };
        let num = int_v.checked_mul(den)?.checked_add(frac_v)?;
        if num == 0 {
            return None;
        }
        let g = gcd(num, den);
        Some(FrameRate { numerator: num / g, denominator: den / g })
    }
}

impl fmt::Display for FrameRate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.denominator == 1 {
            write!(f, "{}", self.numerator)
        } else {
            // Shortest decimal that parses back to the same fraction, else the fraction itself.
            for decimals in 1..=6u32 {
                let scale = 10u64.pow(decimals);
                let scaled = u64::from(self.numerator) * scale;
                if scaled % u64::from(self.denominator) == 0 {
                    let v = scaled / u64::from(self.denominator);
                    return write!(f, "{}.{:0width$}", v / scale, v % scale, width = decimals as usize);
                }
            }
            write!(f, "{}/{}", self.numerator, self.denominator)
        }
    }
}

fn gcd(mut a: u32, mut b: u32) -> u32 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

/// One frame of FAPs.
///
/// Only the FAPs in `mask` carry meaning; `values` of the others are kept at 0 by every decoder so that
/// frames compare equal exactly when they say the same thing. FAP1 and FAP2 live in `viseme` and
/// `expression` (their `values` slots stay 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FapFrame {
    /// The frame number (in a file) or sequence number (in a stream).
    pub number: u32,
    /// When the frame plays, in microseconds from the start of the stream.
    pub time_us: u64,
    /// Which FAPs are set.
    pub mask: FapMask,
    /// Low-level values in FAPU, indexed by FAP number − 1.
    pub values: [i32; FAP_COUNT],
    /// FAP1, meaningful when the mask holds FAP1.
    pub viseme: Viseme,
    /// FAP2, meaningful when the mask holds FAP2.
    pub expression: Expression,
}

impl Default for FapFrame {
    fn default() -> Self {
        FapFrame {
            number: 0,
            time_us: 0,
            mask: FapMask::EMPTY,
            values: [0; FAP_COUNT],
            viseme: Viseme::default(),
            expression: Expression::default(),
        }
    }
}

impl FapFrame {
    /// The value of low-level FAP `number` (3..=68) if the frame sets it.
    pub fn get(&self, number: u8) -> Option<i32> {
        (number >= 3 && self.mask.contains(number)).then(|| self.values[usize::from(number) - 1])
    }

    /// Sets low-level FAP `number` (3..=68) and its mask bit.
    pub fn set(&mut self, number: u8, value: i32) {
        if (3..=FAP_COUNT as u8).contains(&number) {
            self.mask.set(number, true);
            self.values[usize::from(number) - 1] = value;
        }
    }

    /// Zeroes whatever the mask does not cover, so that equal content compares equal.
    pub fn normalize(&mut self) {
        for n in 1..=FAP_COUNT as u8 {
            if !self.mask.contains(n) {
                self.values[usize::from(n) - 1] = 0;
            }
        }
        self.values[0] = 0;
        self.values[1] = 0;
        if !self.mask.contains(1) {
            self.viseme = Viseme::default();
        }
        if !self.mask.contains(2) {
            self.expression = Expression::default();
        }
    }

    /// Whether the two frames set the same FAPs to the same values (frame number and time aside).
    pub fn same_content(&self, other: &FapFrame) -> bool {
        let mut a = *self;
        let mut b = *other;
        a.normalize();
        b.normalize();
        a.mask == b.mask && a.values == b.values && a.viseme == b.viseme && a.expression == b.expression
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_iterates_in_fap_order() {
        let mut m = FapMask::EMPTY;
        for n in [68, 3, 1, 40] {
            m.set(n, true);
        }
        m.set(0, true);
        m.set(69, true);
        assert_eq!(m.iter().collect::<Vec<_>>(), vec![1, 3, 40, 68]);
        assert_eq!(m.len(), 4);
        assert!(m.contains(68) && !m.contains(69) && !m.contains(0));
        assert_eq!(FapMask::ALL.len(), 68);
    }

    #[test]
    fn frame_rates_parse_and_print_exactly() {
        assert_eq!(FrameRate::parse("25"), Some(FrameRate::per_second(25)));
        let r = FrameRate::parse("12.5").unwrap();
        assert_eq!((r.numerator, r.denominator), (25, 2));
        assert_eq!(r.to_string(), "12.5");
        assert_eq!(FrameRate::parse("29.97").unwrap().to_string(), "29.97");
        assert_eq!(FrameRate { numerator: 30000, denominator: 1001 }.to_string(), "30000/1001");
        for bad in ["0", "", ".", "-1", "1e3", "2.1234567", "99999999999"] {
            assert_eq!(FrameRate::parse(bad), None, "{bad}");
        }
        assert_eq!(FrameRate::per_second(25).frame_time_us(3), 120_000);
    }
}
