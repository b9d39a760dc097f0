//! Bits in and out, with MPEG-4 start-code emulation stuffing.
//!
//! Every data bit after the object start code passes through the stuffer: after 22 zero bits in a
//! row a 1 is inserted (writer) or expected and dropped (reader), so 0x000001 (23 zeros and a one)
//! can only ever be a start code. Start codes and the `next_start_code` stuffing before them bypass
//! the stuffer and reset its zero run.
//!
//! The reader serves two kinds of reads. Plain reads (header fields, flags) must find their bits in
//! the data. Arithmetic-coder reads may run past the end once the input is finished (they read 0),
//! because the coder reads 14 bits ahead and then rewinds them; the reader therefore remembers its
//! state before each of the last [`RING`] coder reads so that the rewind is exact, stuffing included.

use super::error::{FbaError, FbaErrorKind};

/// After this many zero data bits the stuffer inserts a 1.
pub(crate) const MAX_ZERO_RUN: u8 = 22;

/// How many coder reads the reader can rewind.
pub(crate) const RING: usize = 16;

/// Collects bits into bytes, most significant bit first.
#[derive(Debug, Default)]
pub(crate) struct BitWriter {
    bytes: Vec<u8>,
    acc: u8,
    nacc: u8,
    zrun: u8,
}

impl BitWriter {
    pub(crate) fn new() -> Self {
        Self::default()
    }

    /// Bits written so far, stuffing included.
    pub(crate) fn bit_len(&self) -> u64 {
        self.bytes.len() as u64 * 8 + u64::from(self.nacc)
    }

    fn put_raw(&mut self, bit: bool) {
        self.acc = (self.acc << 1) | u8::from(bit);
        self.nacc += 1;
        if self.nacc == 8 {
            self.bytes.push(self.acc);
            self.acc = 0;
            self.nacc = 0;
        }
    }

    /// One data bit, through the stuffer. The stuffing 1 follows the 22nd zero at once, so that a
    /// plane ends after its stuffing and the next plane boundary is where the reader expects it.
    pub(crate) fn put(&mut self, bit: bool) {
        self.put_raw(bit);
        if bit {
            self.zrun = 0;
        } else {
            self.zrun += 1;
            if self.zrun == MAX_ZERO_RUN {
                self.put_raw(true);
                self.zrun = 0;
            }
        }
    }

    /// The low `n` bits of `value`, most significant first, through the stuffer.
    pub(crate) fn put_bits(&mut self, value: u32, n: u8) {
        for i in (0..n).rev() {
            self.put((value >> i) & 1 == 1);
        }
    }

    /// `0x000001` and `code`, byte-aligned; not stuffed.
    fn raw_start_code(&mut self, code: u8) {
        for byte in [0, 0, 1, code] {
            for i in (0..8).rev() {
                self.put_raw((byte >> i) & 1 == 1);
            }
        }
        self.zrun = 0;
    }

    /// The object start code that opens the stream (the writer must be empty and aligned).
    pub(crate) fn object_start_code(&mut self, code: u8) {
        self.raw_start_code(code);
    }

    /// MPEG-4 `next_start_code()` (a 0, then 1s up to the byte boundary: a whole 0x7F when already
    /// aligned) and the start code.
    pub(crate) fn start_code(&mut self, code: u8) {
        self.put_raw(false);
        while self.nacc != 0 {
            self.put_raw(true);
        }
        self.raw_start_code(code);
    }

    /// The bytes; call after the end code, which leaves the writer aligned.
    pub(crate) fn into_bytes(mut self) -> Vec<u8> {
        while self.nacc != 0 {
            self.put_raw(false);
        }
        self.bytes
    }
}

/// Why a read did not produce a value.
#[derive(Debug)]
pub(crate) enum Stop {
    /// The bits are not there yet; try again with more input.
    More,
    /// The stream is wrong.
    Fail(FbaError),
}

impl From<FbaError> for Stop {
    fn from(e: FbaError) -> Self {
        Stop::Fail(e)
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct Saved {
    pos: u64,
    zrun: u8,
    violation: Option<u64>,
}

/// Reads bits from a buffer that may still grow.
#[derive(Debug)]
pub(crate) struct BitReader<'a> {
    data: &'a [u8],
    base: u64,
    pos: u64,
    end: u64,
    limit: u64,
    limit_bytes: u64,
    finished: bool,
    zrun: u8,
    ring: [Saved; RING],
    ring_head: usize,
    ring_len: usize,
    violation: Option<u64>,
}

impl<'a> BitReader<'a> {
    /// A reader over `data` (whose first byte has stream offset `base`) starting at bit `pos` with
    /// the stuffer's zero run `zrun`. Reads at or beyond bit `limit` fail with
    /// [`FbaErrorKind::PlaneTooLarge`] (`limit_bytes` is what the error reports). When `finished`,
    /// no more data will come.
    pub(crate) fn new(data: &'a [u8], base: u64, pos: u64, zrun: u8, finished: bool) -> Self {
        BitReader {
            data,
            base,
            pos,
            end: data.len() as u64 * 8,
            limit: u64::MAX,
            limit_bytes: 0,
            finished,
            zrun,
            ring: [Saved::default(); RING],
            ring_head: 0,
            ring_len: 0,
            violation: None,
        }
    }

    /// Sets the plane limit: no read at or beyond bit `limit`.
    pub(crate) fn set_limit(&mut self, limit: u64, limit_bytes: u64) {
        self.limit = limit;
        self.limit_bytes = limit_bytes;
    }

    pub(crate) fn pos(&self) -> u64 {
        self.pos
    }

    pub(crate) fn zrun(&self) -> u8 {
        self.zrun
    }

    /// Bits left before the end of the data seen so far.
    #[cfg(test)]
    pub(crate) fn remaining(&self) -> u64 {
        self.end.saturating_sub(self.pos)
    }

    /// The stream offset of the byte holding the next bit (or the end).
    pub(crate) fn offset(&self) -> u64 {
        self.base + self.pos.min(self.end) / 8
    }

    pub(crate) fn error(&self, kind: FbaErrorKind) -> Stop {
        Stop::Fail(FbaError::new(self.offset(), kind))
    }

    pub(crate) fn finished(&self) -> bool {
        self.finished
    }

    /// The raw bit `i` bits ahead, if the data holds it.
    pub(crate) fn peek_raw(&self, i: u64) -> Option<bool> {
        let p = self.pos.checked_add(i)?;
        (p < self.end).then(|| self.data_bit(p))
    }

    /// Steps over `bits` of start-code stuffing and start code (which [`Self::peek_raw`] checked);
    /// the zero run starts again after a start code.
    pub(crate) fn skip_start_code(&mut self, bits: u64) {
        self.pos = (self.pos + bits).min(self.end);
        self.zrun = 0;
    }

    /// "Expected `what`, found end of data" at the end of the data.
    pub(crate) fn end_error(&self, what: &'static str) -> Stop {
        Stop::Fail(FbaError::new(self.base + self.end / 8, FbaErrorKind::UnexpectedEnd { expected: what }))
    }

    /// Whether the coder has read past the end of the data (and not rewound those reads).
    pub(crate) fn past_end(&self) -> bool {
        self.pos > self.end
    }

    fn check_limit(&self) -> Result<(), Stop> {
        if self.pos >= self.limit {
            return Err(Stop::Fail(FbaError::new(
                self.base + self.limit / 8,
                FbaErrorKind::PlaneTooLarge { limit: self.limit_bytes },
            )));
        }
        Ok(())
    }

    fn data_bit(&self, pos: u64) -> bool {
        let byte = self.data.get((pos / 8) as usize).copied().unwrap_or(0);
        (byte >> (7 - (pos % 8))) & 1 == 1
    }

    /// One bit that bypasses the stuffer (start codes); `what` names it in an end-of-data error.
    pub(crate) fn raw(&mut self, what: &'static str) -> Result<bool, Stop> {
        self.check_limit()?;
        if self.pos >= self.end {
            return Err(if self.finished {
                self.error(FbaErrorKind::UnexpectedEnd { expected: what })
            } else {
                Stop::More
            });
        }
        let b = self.data_bit(self.pos);
        self.pos += 1;
        Ok(b)
    }

    /// One data bit of a plain (non-arithmetic) field, stuffing removed.
    pub(crate) fn bit(&mut self, what: &'static str) -> Result<bool, Stop> {
        let b = self.raw(what)?;
        if b {
            self.zrun = 0;
        } else {
            self.zrun += 1;
            if self.zrun == MAX_ZERO_RUN {
                let at = self.offset();
                if !self.raw(what)? {
                    return Err(Stop::Fail(FbaError::new(at, FbaErrorKind::Stuffing)));
                }
                self.zrun = 0;
            }
        }
        Ok(b)
    }

    /// `n` (≤ 32) data bits, most significant first.
    pub(crate) fn bits(&mut self, n: u8, what: &'static str) -> Result<u32, Stop> {
        let mut v = 0u32;
        for _ in 0..n {
            v = (v << 1) | u32::from(self.bit(what)?);
        }
        Ok(v)
    }

    /// Forgets the coder reads remembered so far (at the start of a segment).
    pub(crate) fn ring_reset(&mut self) {
        self.ring_len = 0;
    }

    /// One data bit for the arithmetic decoder. Past the end of finished data it reads 0. A
    /// broken stuffing bit is remembered, not reported, because the read may be rewound: it is
    /// reported by [`Self::rewind`] if it survives.
    pub(crate) fn coder_bit(&mut self) -> Result<bool, Stop> {
        self.ring[self.ring_head] = Saved { pos: self.pos, zrun: self.zrun, violation: self.violation };
        self.ring_head = (self.ring_head + 1) % RING;
        self.ring_len = (self.ring_len + 1).min(RING);
        self.check_limit()?;
        if self.pos >= self.end {
            if !self.finished {
                return Err(Stop::More);
            }
            self.pos += 1;
            return Ok(false);
        }
        let b = self.data_bit(self.pos);
        self.pos += 1;
        if b {
            self.zrun = 0;
        } else {
            self.zrun += 1;
            if self.zrun == MAX_ZERO_RUN {
                self.zrun = 0;
                self.check_limit()?;
                if self.pos >= self.end {
                    if !self.finished {
                        return Err(Stop::More);
                    }
                    self.pos += 1;
                } else {
                    let s = self.data_bit(self.pos);
                    if !s && self.violation.is_none() {
                        self.violation = Some(self.pos);
                    }
                    self.pos += 1;
                }
            }
        }
        Ok(b)
    }

    /// Undoes the last `n` coder reads (n ≤ the reads since [`Self::ring_reset`], at most [`RING`]),
    /// then reports a broken stuffing bit or a read past the end that survived the rewind.
    pub(crate) fn rewind(&mut self, n: usize, what: &'static str) -> Result<(), Stop> {
        if n > 0 && n <= self.ring_len {
            let idx = (self.ring_head + RING - n) % RING;
            let s = self.ring[idx];
            self.pos = s.pos;
            self.zrun = s.zrun;
            self.violation = s.violation;
            self.ring_head = idx;
            self.ring_len -= n;
        }
        if self.past_end() {
            return Err(self.end_error(what));
        }
        if let Some(at) = self.violation {
            return Err(Stop::Fail(FbaError::new(self.base + at / 8, FbaErrorKind::Stuffing)));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zero_runs(bytes: &[u8]) -> usize {
        let mut best = 0;
        let mut run = 0;
        for b in bytes {
            for i in (0..8).rev() {
                if (b >> i) & 1 == 0 {
                    run += 1;
                    best = best.max(run);
                } else {
                    run = 0;
                }
            }
        }
        best
    }

    #[test]
    fn writer_never_emits_23_zeros_and_reader_drops_the_stuffing() {
        let mut w = BitWriter::new();
        let mut written = Vec::new();
        let mut x = 0x1234_5678u32;
        for i in 0..20_000u32 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            // Long zero stretches, with occasional ones, to hit the stuffer often.
            let bit = x.is_multiple_of(40) || (i / 300) % 2 == 1 && x.is_multiple_of(3);
            w.put(bit);
            written.push(bit);
        }
        let n = w.bit_len();
        assert!(n > written.len() as u64, "some stuffing happened");
        let bytes = w.into_bytes();
        assert!(zero_runs(&bytes) <= 22);
        let mut r = BitReader::new(&bytes, 0, 0, 0, true);
        for (i, &b) in written.iter().enumerate() {
            assert_eq!(r.bit("bit").unwrap(), b, "bit {i}");
        }
        assert_eq!(r.pos(), n);
    }

    #[test]
    fn start_code_stuffing_is_a_zero_then_ones() {
        let mut w = BitWriter::new();
        w.start_code(0xB1);
        assert_eq!(w.into_bytes(), vec![0x7F, 0, 0, 1, 0xB1]);
        let mut w = BitWriter::new();
        w.put_bits(0b101, 3);
        w.start_code(0xBB);
        assert_eq!(w.into_bytes(), vec![0b1010_1111, 0, 0, 1, 0xBB]);
    }

    #[test]
    fn a_zero_where_stuffing_belongs_is_an_error() {
        let bytes = [0u8; 4];
        let mut r = BitReader::new(&bytes, 10, 0, 0, true);
        let e = r.bits(23, "field").unwrap_err();
        match e {
            Stop::Fail(e) => {
                assert_eq!(e.kind, FbaErrorKind::Stuffing);
                assert_eq!(e.offset, 12);
            }
            Stop::More => panic!("data is finished"),
        }
    }

    #[test]
    fn coder_reads_rewind_exactly_across_stuffing() {
        let mut w = BitWriter::new();
        let mut written = vec![false; 22];
        written.extend([true, false, false, true, true, false, true, false, true]);
        for &b in &written {
            w.put(b);
        }
        let bytes = w.into_bytes();
        let mut r = BitReader::new(&bytes, 0, 0, 0, true);
        for _ in 0..10 {
            assert!(!r.bit("x").unwrap());
        }
        r.ring_reset();
        for (i, &b) in written.iter().enumerate().take(26).skip(10) {
            assert_eq!(r.coder_bit().unwrap(), b, "bit {i}");
        }
        assert_eq!(r.pos(), 27, "16 coder bits and the stuffing bit");
        r.rewind(14, "x").unwrap();
        assert_eq!((r.pos(), r.zrun()), (12, 12));
        for (i, b) in written.iter().enumerate().skip(12) {
            assert_eq!(r.bit("x").unwrap(), *b, "bit {i}");
        }
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn coder_reads_past_the_end_read_zero_once_finished_and_are_rewound() {
        let bytes = [0xFF];
        let mut r = BitReader::new(&bytes, 0, 0, 0, false);
        r.ring_reset();
        for _ in 0..8 {
            assert!(r.coder_bit().unwrap());
        }
        assert!(matches!(r.coder_bit(), Err(Stop::More)));
        let mut r = BitReader::new(&bytes, 0, 0, 0, true);
        r.ring_reset();
        for i in 0..16 {
            assert_eq!(r.coder_bit().unwrap(), i < 8);
        }
        assert!(r.past_end());
        r.rewind(14, "x").unwrap();
        assert_eq!(r.pos(), 2);
    }
}
