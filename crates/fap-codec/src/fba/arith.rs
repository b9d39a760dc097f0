//! The 16-bit adaptive arithmetic coder of the FBA stream (H.263 syntax-based arithmetic coding
//! style) and its frequency models.
//!
//! A model of `n` symbols is a descending cumulative array `cum[0..=n]` with `cum[n] = 0` and
//! `cum[0]` the total. The coder needs every symbol's interval to be at least one unit wide, which
//! holds while the total stays below the smallest renormalised interval (16385); adaptive models
//! halve at 16383 to stay there. Alphabets larger than [`SPLIT_ABOVE`] (only lossless streams
//! with a wide range on a FAP with a large QP get them) are split into a high part and `k` low
//! bits, each coded with its own model — our extension, documented in `docs/formats.md §2`.

use super::bits::{BitReader, BitWriter, Stop};
use super::error::FbaErrorKind;

const Q1: u32 = 16384;
const Q2: u32 = 32768;
const Q3: u32 = 49152;
const TOP: u32 = 65535;

/// Adaptive models halve their frequencies when the total reaches this.
pub(crate) const MAX_TOTAL: u32 = 16383;

/// Alphabets above this many symbols are split (see the module documentation).
pub(crate) const SPLIT_ABOVE: u32 = 4096;

/// How far the decoder has read beyond the encoder's last bit when a segment ends: 16 bits read
/// ahead at the start, less the 2 flush bits.
pub(crate) const READ_AHEAD: usize = 14;

/// Encoder registers.
#[derive(Debug)]
pub(crate) struct ArithEncoder {
    low: u32,
    high: u32,
    opposite: u64,
}

impl ArithEncoder {
    pub(crate) fn new() -> Self {
        ArithEncoder { low: 0, high: TOP, opposite: 0 }
    }

    fn emit(&mut self, w: &mut BitWriter, bit: bool) {
        w.put(bit);
        while self.opposite > 0 {
            w.put(!bit);
            self.opposite -= 1;
        }
    }

    /// Narrows the interval to `[c_lo, c_hi)` of `total`.
    fn encode(&mut self, w: &mut BitWriter, c_hi: u32, c_lo: u32, total: u32) {
        let len = u64::from(self.high.saturating_sub(self.low)) + 1;
        let total = u64::from(total.max(1));
        self.high = (self.low + (len * u64::from(c_hi) / total) as u32).saturating_sub(1);
        self.low += (len * u64::from(c_lo) / total) as u32;
        loop {
            if self.high < Q2 {
                self.emit(w, false);
            } else if self.low >= Q2 {
                self.emit(w, true);
                self.low -= Q2;
                self.high -= Q2;
            } else if self.low >= Q1 && self.high < Q3 {
                self.opposite += 1;
                self.low -= Q1;
                self.high -= Q1;
            } else {
                break;
            }
            self.low <<= 1;
            self.high = (self.high << 1) | 1;
        }
    }

    /// Ends the segment with two bits (plus pending ones) that pin a value inside the interval.
    pub(crate) fn flush(mut self, w: &mut BitWriter) {
        self.opposite += 1;
        let bit = self.low >= Q1;
        self.emit(w, bit);
    }
}

/// Decoder registers.
#[derive(Debug)]
pub(crate) struct ArithDecoder {
    low: u32,
    high: u32,
    code: u32,
}

impl ArithDecoder {
    /// Starts a segment: reads 16 bits ahead.
    pub(crate) fn start(r: &mut BitReader<'_>) -> Result<Self, Stop> {
        r.ring_reset();
        let mut code = 0u32;
        for _ in 0..16 {
            code = (code << 1) | u32::from(r.coder_bit()?);
        }
        Ok(ArithDecoder { low: 0, high: TOP, code })
    }

    fn decode(&mut self, r: &mut BitReader<'_>, sub: Sub<'_>) -> Result<usize, Stop> {
        let total = sub.total().max(1);
        let len = u64::from(self.high.saturating_sub(self.low)) + 1;
        // low ≤ code ≤ high holds for any input bits, so `target` is below the total and every
        // symbol found has an interval that contains `code`.
        let offset = u64::from(self.code.saturating_sub(self.low)) + 1;
        let target = ((offset * u64::from(total)).saturating_sub(1) / len) as u32;
        let s = sub.find(target);
        let (c_hi, c_lo) = sub.bounds(s);
        self.high = (self.low + (len * u64::from(c_hi) / u64::from(total)) as u32).saturating_sub(1);
        self.low += (len * u64::from(c_lo) / u64::from(total)) as u32;
        loop {
            if self.high < Q2 {
            } else if self.low >= Q2 {
                self.code = self.code.saturating_sub(Q2);
                self.low -= Q2;
                self.high -= Q2;
            } else if self.low >= Q1 && self.high < Q3 {
                self.code = self.code.saturating_sub(Q1);
                self.low -= Q1;
                self.high -= Q1;
            } else {
                break;
            }
            self.low <<= 1;
            self.high = (self.high << 1) | 1;
            self.code = (self.code << 1) | u32::from(r.coder_bit()?);
        }
        Ok(s)
    }

    /// Ends the segment: gives back the bits read beyond the encoder's flush.
    pub(crate) fn end(self, r: &mut BitReader<'_>, what: &'static str) -> Result<(), Stop> {
        r.rewind(READ_AHEAD, what)
    }
}

/// A descending cumulative frequency array.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Freqs {
    cum: Vec<u16>,
}

impl Freqs {
    /// Every frequency 1 (`n` ≤ [`MAX_TOTAL`]).
    fn uniform(n: u32) -> Self {
        Freqs { cum: (0..=n.min(MAX_TOTAL)).rev().map(|c| c as u16).collect() }
    }

    fn total(&self) -> u32 {
        self.cum.first().map_or(1, |&c| u32::from(c))
    }

    fn find(&self, target: u32) -> usize {
        let rest = self.cum.get(1..).unwrap_or(&[]);
        rest.partition_point(|&c| u32::from(c) > target)
    }

    fn bounds(&self, s: usize) -> (u32, u32) {
        let hi = self.cum.get(s).map_or(0, |&c| u32::from(c));
        let lo = self.cum.get(s + 1).map_or(0, |&c| u32::from(c));
        (hi, lo)
    }

    /// Counts symbol `s`; returns the array as it was before a halving, if one happened.
    fn adapt(&mut self, s: usize) -> Option<Vec<u16>> {
        let old = if self.total() == MAX_TOTAL {
            let old = self.cum.clone();
            let mut acc = 0u16;
            for j in (0..self.cum.len().saturating_sub(1)).rev() {
                let f = self.cum[j] - self.cum[j + 1];
                self.cum[j + 1] = acc;
                acc += f.div_ceil(2);
            }
            if let Some(first) = self.cum.first_mut() {
                *first = acc;
            }
            Some(old)
        } else {
            None
        };
        for c in self.cum.iter_mut().take(s + 1) {
            *c += 1;
        }
        old
    }

    fn unadapt(&mut self, s: usize) {
        for c in self.cum.iter_mut().take(s + 1) {
            *c -= 1;
        }
    }
}

/// A model as the coder sees it: implicit uniform, or a table.
#[derive(Clone, Copy, Debug)]
enum Sub<'a> {
    Uniform(u32),
    Table(&'a Freqs),
}

impl Sub<'_> {
    fn total(self) -> u32 {
        match self {
            Sub::Uniform(n) => n,
            Sub::Table(f) => f.total(),
        }
    }

    fn find(self, target: u32) -> usize {
        match self {
            Sub::Uniform(n) => n.saturating_sub(1).saturating_sub(target) as usize,
            Sub::Table(f) => f.find(target),
        }
    }

    fn bounds(self, s: usize) -> (u32, u32) {
        match self {
            Sub::Uniform(n) => {
                let s = s as u32;
                (n.saturating_sub(s), n.saturating_sub(s + 1))
            }
            Sub::Table(f) => f.bounds(s),
        }
    }
}

/// How an alphabet of `n` symbols is coded: directly, or as `hi_n` high parts and `k` low bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Shape {
    n: u32,
    k: u8,
    hi_n: u32,
}

impl Shape {
    /// `n` ≥ 1 symbols (0 is taken as 1).
    pub(crate) fn new(n: u32) -> Self {
        let n = n.max(1);
        let mut k = 0u8;
        while n.div_ceil(1 << k) > SPLIT_ABOVE {
            k += 1;
        }
        Shape { n, k, hi_n: n.div_ceil(1 << k) }
    }

    fn lo_n(self) -> u32 {
        1 << self.k
    }
}

/// Codes `s` (< n) with fresh, uniform models: how I frames code every symbol.
pub(crate) fn encode_uniform(enc: &mut ArithEncoder, w: &mut BitWriter, shape: Shape, s: u32) {
    let (hi, lo) = (s >> shape.k, s & (shape.lo_n() - 1));
    let (a, b) = Sub::Uniform(shape.hi_n).bounds(hi as usize);
    enc.encode(w, a, b, shape.hi_n);
    if shape.k > 0 {
        let (a, b) = Sub::Uniform(shape.lo_n()).bounds(lo as usize);
        enc.encode(w, a, b, shape.lo_n());
    }
}

/// Decodes a symbol coded by [`encode_uniform`]; `fap` names it in errors.
pub(crate) fn decode_uniform(
    dec: &mut ArithDecoder,
    r: &mut BitReader<'_>,
    shape: Shape,
    fap: u8,
) -> Result<u32, Stop> {
    let hi = dec.decode(r, Sub::Uniform(shape.hi_n))? as u32;
    let lo = if shape.k > 0 { dec.decode(r, Sub::Uniform(shape.lo_n()))? as u32 } else { 0 };
    join(r, shape, hi, lo, fap)
}

fn join(r: &BitReader<'_>, shape: Shape, hi: u32, lo: u32, fap: u8) -> Result<u32, Stop> {
    let s = (hi << shape.k) | lo;
    if s >= shape.n {
        return Err(r.error(FbaErrorKind::SymbolOutOfRange { fap }));
    }
    Ok(s)
}

/// An adaptive table that stays implicit (uniform) until its first symbol.
#[derive(Clone, Debug)]
struct Adaptive {
    n: u32,
    freqs: Option<Freqs>,
}

impl Adaptive {
    fn sub(&self) -> Sub<'_> {
        match &self.freqs {
            Some(f) => Sub::Table(f),
            None => Sub::Uniform(self.n),
        }
    }
}

/// One field's adaptive model (the high part and, for split alphabets, the low bits).
#[derive(Clone, Debug)]
pub(crate) struct FieldModel {
    shape: Shape,
    parts: [Adaptive; 2],
}

impl FieldModel {
    pub(crate) fn new(n: u32) -> Self {
        let shape = Shape::new(n);
        FieldModel {
            shape,
            parts: [Adaptive { n: shape.hi_n, freqs: None }, Adaptive { n: shape.lo_n(), freqs: None }],
        }
    }
}

#[derive(Debug)]
enum UndoOp {
    Materialized,
    Halved(Vec<u16>),
    Counted(usize),
}

#[derive(Debug)]
struct UndoEntry {
    field: usize,
    part: usize,
    op: UndoOp,
}

/// What a P plane changed in the adaptive models, so that a plane cut short by missing input can
/// be undone and decoded again later.
#[derive(Debug, Default)]
pub(crate) struct UndoLog {
    entries: Vec<UndoEntry>,
}

impl UndoLog {
    pub(crate) fn clear(&mut self) {
        self.entries.clear();
    }
}

/// The adaptive P models of one stream, one per field, reset at every I plane.
#[derive(Clone, Debug, Default)]
pub(crate) struct Models {
    fields: Vec<FieldModel>,
}

impl Models {
    /// A model per field with the given alphabet sizes.
    pub(crate) fn new(sizes: impl IntoIterator<Item = u32>) -> Self {
        Models { fields: sizes.into_iter().map(FieldModel::new).collect() }
    }

    fn count(&mut self, field: usize, part: usize, s: usize, undo: Option<&mut UndoLog>) {
        let Some(m) = self.fields.get_mut(field).and_then(|f| f.parts.get_mut(part)) else {
            return;
        };
        let materialized = m.freqs.is_none();
        let f = m.freqs.get_or_insert_with(|| Freqs::uniform(m.n));
        let halved = f.adapt(s);
        if let Some(u) = undo {
            if materialized {
                u.entries.push(UndoEntry { field, part, op: UndoOp::Materialized });
            }
            if let Some(old) = halved {
                u.entries.push(UndoEntry { field, part, op: UndoOp::Halved(old) });
            }
            u.entries.push(UndoEntry { field, part, op: UndoOp::Counted(s) });
        }
    }

    /// Reverts everything the log recorded, newest first, and empties it.
    pub(crate) fn undo(&mut self, log: &mut UndoLog) {
        while let Some(e) = log.entries.pop() {
            let Some(m) = self.fields.get_mut(e.field).and_then(|f| f.parts.get_mut(e.part)) else {
                continue;
            };
            match e.op {
                UndoOp::Materialized => m.freqs = None,
                UndoOp::Halved(old) => m.freqs = Some(Freqs { cum: old }),
                UndoOp::Counted(s) => {
                    if let Some(f) = m.freqs.as_mut() {
                        f.unadapt(s);
                    }
                }
            }
        }
    }

    fn shape(&self, field: usize) -> Shape {
        self.fields.get(field).map_or(Shape::new(1), |f| f.shape)
    }

    fn sub(&self, field: usize, part: usize) -> Sub<'_> {
        match self.fields.get(field).and_then(|f| f.parts.get(part)) {
            Some(a) => a.sub(),
            None => Sub::Uniform(1),
        }
    }

    /// Codes `s` with field `field`'s model and counts it.
    pub(crate) fn encode(&mut self, enc: &mut ArithEncoder, w: &mut BitWriter, field: usize, s: u32) {
        let shape = self.shape(field);
        let (hi, lo) = ((s >> shape.k) as usize, (s & (shape.lo_n() - 1)) as usize);
        let sub = self.sub(field, 0);
        let (a, b) = sub.bounds(hi);
        enc.encode(w, a, b, sub.total());
        self.count(field, 0, hi, None);
        if shape.k > 0 {
            let sub = self.sub(field, 1);
            let (a, b) = sub.bounds(lo);
            enc.encode(w, a, b, sub.total());
            self.count(field, 1, lo, None);
        }
    }

    /// Decodes a symbol of field `field` and counts it, logging the change.
    pub(crate) fn decode(
        &mut self,
        dec: &mut ArithDecoder,
        r: &mut BitReader<'_>,
        field: usize,
        fap: u8,
        undo: &mut UndoLog,
    ) -> Result<u32, Stop> {
        let shape = self.shape(field);
        let hi = dec.decode(r, self.sub(field, 0))?;
        self.count(field, 0, hi, Some(undo));
        let lo = if shape.k > 0 {
            let lo = dec.decode(r, self.sub(field, 1))?;
            self.count(field, 1, lo, Some(undo));
            lo
        } else {
            0
        };
        join(r, shape, hi as u32, lo as u32, fap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fba::tests::Rng;

    /// Encodes `symbols` in one segment per chunk, alternating uniform and adaptive coding, with a
    /// plain marker bit between segments; decodes and compares.
    fn round_trip(n: u32, symbols: &[u32], skewed: bool) {
        let mut w = BitWriter::new();
        let mut models = Models::new([n]);
        for chunk in symbols.chunks(97) {
            let mut enc = ArithEncoder::new();
            for (i, &s) in chunk.iter().enumerate() {
                if i % 5 == 4 && !skewed {
                    encode_uniform(&mut enc, &mut w, Shape::new(n), s);
                } else {
                    models.encode(&mut enc, &mut w, 0, s);
                }
            }
            enc.flush(&mut w);
            w.put(true);
        }
        w.start_code(0xB1);
        let bytes = w.into_bytes();
        let mut r = BitReader::new(&bytes, 0, 0, 0, true);
        let mut models = Models::new([n]);
        let mut undo = UndoLog::default();
        for chunk in symbols.chunks(97) {
            let mut dec = ArithDecoder::start(&mut r).unwrap();
            for (i, &s) in chunk.iter().enumerate() {
                let got = if i % 5 == 4 && !skewed {
                    decode_uniform(&mut dec, &mut r, Shape::new(n), 3).unwrap()
                } else {
                    models.decode(&mut dec, &mut r, 0, 3, &mut undo).unwrap()
                };
                assert_eq!(got, s, "n={n} symbol {i}");
            }
            dec.end(&mut r, "segment").unwrap();
            assert!(r.bit("marker").unwrap());
        }
        // What follows the last segment is exactly the end code.
        let rest = r.remaining();
        assert!((33..=40).contains(&rest), "{rest} bits left");
    }

    #[test]
    fn random_sequences_round_trip_on_many_alphabets() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        for n in [1u32, 2, 3, 5, 15, 29, 64, 127, 481, 1000, 4096, 4097, 9001, 16381, 20401, 1_904_641] {
            for skewed in [false, true] {
                let len = 1 + rng.below(5000) as usize;
                let symbols: Vec<u32> = (0..len)
                    .map(|_| {
                        if skewed {
                            // Mostly a few symbols, so adaptive totals reach the halving point.
                            let centre = n / 2;
                            let spread = rng.below(3);
                            (centre + spread).min(n - 1)
                        } else {
                            rng.below(n)
                        }
                    })
                    .collect();
                round_trip(n, &symbols, skewed);
            }
        }
    }

    #[test]
    fn long_skewed_sequences_round_trip_through_halvings() {
        let mut rng = Rng(0x51CE);
        for n in [2u32, 37, 5000] {
            let symbols: Vec<u32> = (0..40_000)
                .map(|i| if i % 9 == 0 { rng.below(n) } else { (n / 3 + rng.below(2)).min(n - 1) })
                .collect();
            let mut w = BitWriter::new();
            let mut enc = ArithEncoder::new();
            let mut models = Models::new([n]);
            let mut halvings = 0;
            for &s in &symbols {
                let before = models.fields[0].parts[0].freqs.as_ref().map_or(0, Freqs::total);
                models.encode(&mut enc, &mut w, 0, s);
                let after = models.fields[0].parts[0].freqs.as_ref().map_or(0, Freqs::total);
                halvings += usize::from(after < before);
            }
            enc.flush(&mut w);
            w.start_code(0xB1);
            assert!(halvings >= 2, "n={n}: {halvings} halvings");
            let bytes = w.into_bytes();
            let mut r = BitReader::new(&bytes, 0, 0, 0, true);
            let mut models = Models::new([n]);
            let mut undo = UndoLog::default();
            let mut dec = ArithDecoder::start(&mut r).unwrap();
            for (i, &s) in symbols.iter().enumerate() {
                assert_eq!(models.decode(&mut dec, &mut r, 0, 3, &mut undo).unwrap(), s, "n={n} symbol {i}");
            }
            dec.end(&mut r, "segment").unwrap();
            assert!((33..=40).contains(&r.remaining()));
        }
    }

    #[test]
    fn halving_keeps_the_total_below_the_limit_and_every_symbol_codable() {
        let mut f = Freqs::uniform(16381);
        let mut rng = Rng(7);
        for _ in 0..1_000 {
            let s = rng.below(16381) as usize;
            f.adapt(s);
            assert!(f.total() <= MAX_TOTAL);
        }
        for w in f.cum.windows(2) {
            assert!(w[0] > w[1], "every frequency at least 1");
        }
        let mut f = Freqs::uniform(300);
        for i in 0..200_000 {
            f.adapt(if i % 7 == 0 { i % 300 } else { 17 });
            assert!(f.total() <= MAX_TOTAL);
        }
        let mut g = Freqs::uniform(4);
        for _ in 0..16_379 {
            g.adapt(0);
        }
        assert_eq!(g.total(), MAX_TOTAL);
        let before = g.clone();
        let old = g.adapt(2).expect("halved");
        assert_eq!(old, before.cum);
        // (16380+1)/2, then 1, 1+1 (counted), 1.
        assert_eq!(g.cum, vec![8190 + 1 + 2 + 1, 4, 3, 1, 0]);
    }

    #[test]
    fn undo_restores_models_exactly() {
        let mut m = Models::new([5, 20000]);
        let mut undo = UndoLog::default();
        for _ in 0..16_378 {
            m.count(0, 0, 1, None);
        }
        let snapshot = m.clone();
        let mut w = BitWriter::new();
        let mut enc = ArithEncoder::new();
        for s in [0, 4, 4, 2] {
            m.encode(&mut enc, &mut w, 0, s);
            m.encode(&mut enc, &mut w, 1, s * 4000 + 3);
        }
        enc.flush(&mut w);
        w.start_code(0xB1);
        let bytes = w.into_bytes();
        let mut r = BitReader::new(&bytes, 0, 0, 0, true);
        let mut d = snapshot.clone();
        let mut dec = ArithDecoder::start(&mut r).unwrap();
        for s in [0, 4, 4, 2] {
            assert_eq!(d.decode(&mut dec, &mut r, 0, 3, &mut undo).unwrap(), s);
            assert_eq!(d.decode(&mut dec, &mut r, 1, 4, &mut undo).unwrap(), s * 4000 + 3);
        }
        d.undo(&mut undo);
        for (a, b) in d.fields.iter().zip(&snapshot.fields) {
            for (x, y) in a.parts.iter().zip(&b.parts) {
                assert_eq!(x.freqs, y.freqs);
            }
        }
    }

    #[test]
    fn shapes_split_only_large_alphabets() {
        assert_eq!(Shape::new(4096), Shape { n: 4096, k: 0, hi_n: 4096 });
        assert_eq!(Shape::new(4097), Shape { n: 4097, k: 1, hi_n: 2049 });
        let big = Shape::new(1_904_641);
        assert!(big.hi_n <= SPLIT_ABOVE && big.lo_n() <= SPLIT_ABOVE);
    }
}
