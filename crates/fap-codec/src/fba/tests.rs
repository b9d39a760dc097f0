//! Round trips, the error bound, chunking and a hand-built stream.

use super::*;
use crate::model::frame::FapMask;
use crate::model::high_level::{Expression, Viseme};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn range(&mut self, lo: i64, hi: i64) -> i64 {
        lo + (self.next() % (hi - lo + 1) as u64) as i64
    }
}

/// A smooth random walk over `mask`, with FAP1/FAP2 when the mask has them.
fn walk(rng: &mut Rng, mask: FapMask, len: usize, first: u32, amplitude: i64) -> Vec<FapFrame> {
    let mut frames = Vec::new();
    let mut cur = FapFrame { mask, ..FapFrame::default() };
    let mut number = first;
    for _ in 0..len {
        for fap in mask.iter().filter(|&n| n >= 3) {
            let qp = i64::from(crate::FAP_TABLE[usize::from(fap) - 1].quant_step);
            let i = usize::from(fap) - 1;
            let step = rng.range(-amplitude, amplitude) * qp.min(8);
            let lim = 300 * qp;
            cur.values[i] = (i64::from(cur.values[i]) + step).clamp(-lim, lim) as i32;
        }
        cur.viseme = Viseme {
            select1: rng.range(0, 14) as u8,
            select2: rng.range(0, 14) as u8,
            blend: rng.range(0, 63) as u8,
            def: rng.next() % 2 == 0,
        };
        cur.expression = Expression {
            select1: rng.range(0, 6) as u8,
            intensity1: rng.range(0, 63) as u8,
            select2: rng.range(0, 6) as u8,
            intensity2: rng.range(0, 63) as u8,
            init_face: rng.next() % 2 == 0,
            def: rng.next() % 3 == 0,
        };
        cur.number = number;
        number += 1 + (rng.next() % 4 == 0) as u32 * rng.range(0, 40) as u32;
        let mut f = cur;
        f.normalize();
        frames.push(f);
    }
    frames
}

fn expected(frames: &[FapFrame], fps: FrameRate) -> Vec<FapFrame> {
    frames
        .iter()
        .map(|f| {
            let mut f = *f;
            f.normalize();
            f.time_us = fps.frame_time_us(u64::from(f.number));
            f
        })
        .collect()
}

#[test]
fn lossless_round_trip_of_random_walks() {
    let mut rng = Rng(42);
    for (mask, amp) in [
        (FapMask::ALL, 3),
        (FapMask::from_bits(0b1100 << 2), 50),
        (FapMask::from_bits(1), 0),
        (FapMask::from_bits(2), 0),
        (FapMask::EMPTY, 0),
        (FapMask::from_bits(1 << 46 | 1 << 47 | 1 << 22), 200),
    ] {
        let frames = walk(&mut rng, mask, 60, 7, amp);
        let bytes = encode(&frames, &FbaOptions::default()).unwrap();
        let s = decode(&bytes).unwrap();
        assert_eq!(s.frames, expected(&frames, FrameRate::per_second(25)), "{mask:?}");
    }
}
