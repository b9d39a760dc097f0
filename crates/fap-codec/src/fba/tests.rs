//! Round trips, the error bound, chunking and a hand-built stream.

use super::*;
use crate::model::frame::FapMask;
use crate::model::high_level::{Expression, Viseme};

/// The xorshift generator every FBA test draws from (the coder's tests too).
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    pub(crate) fn range(&mut self, lo: i64, hi: i64) -> i64 {
        lo + (self.next() % (hi - lo + 1) as u64) as i64
    }

    pub(crate) fn below(&mut self, n: u32) -> u32 {
        (self.next() % u64::from(n)) as u32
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
            def: rng.next().is_multiple_of(2),
        };
        cur.expression = Expression {
            select1: rng.range(0, 6) as u8,
            intensity1: rng.range(0, 63) as u8,
            select2: rng.range(0, 6) as u8,
            intensity2: rng.range(0, 63) as u8,
            init_face: rng.next().is_multiple_of(2),
            def: rng.next().is_multiple_of(3),
        };
        cur.number = number;
        number += 1 + rng.next().is_multiple_of(4) as u32 * rng.range(0, 40) as u32;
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

fn lossy_ok(input: &[FapFrame], output: &[FapFrame], fap_quant: u8) {
    assert_eq!(input.len(), output.len());
    for (a, b) in input.iter().zip(output) {
        assert_eq!((a.number, a.mask), (b.number, b.mask));
        for fap in a.mask.iter().filter(|&n| n >= 3) {
            let qp = i32::from(crate::FAP_TABLE[usize::from(fap) - 1].quant_step);
            let bound = qp * i32::from(fap_quant) / 2;
            let e = (a.get(fap).unwrap() - b.get(fap).unwrap()).abs();
            assert!(e <= bound, "frame {} FAP{fap}: error {e} above {bound}", a.number);
        }
        let half = i32::from(fap_quant) / 2;
        if a.mask.contains(1) {
            assert_eq!(
                (a.viseme.select1, a.viseme.select2, a.viseme.def),
                (b.viseme.select1, b.viseme.select2, b.viseme.def)
            );
            assert!((i32::from(a.viseme.blend) - i32::from(b.viseme.blend)).abs() <= half);
        }
        if a.mask.contains(2) {
            let (x, y) = (a.expression, b.expression);
            assert_eq!((x.select1, x.select2, x.init_face, x.def), (y.select1, y.select2, y.init_face, y.def));
            assert!((i32::from(x.intensity1) - i32::from(y.intensity1)).abs() <= half);
            assert!((i32::from(x.intensity2) - i32::from(y.intensity2)).abs() <= half);
        }
    }
}

#[test]
fn quantised_round_trips_stay_within_half_a_step_without_drift() {
    let mut rng = Rng(9);
    for fap_quant in [1u8, 2, 3, 7, 16, 31] {
        for mask in [FapMask::ALL, FapMask::from_bits(0xFFFF_0000_0003)] {
            let frames = walk(&mut rng, mask, 120, 0, 20);
            let options = FbaOptions { fap_quant, intra_interval: 1000, ..FbaOptions::default() };
            let bytes = encode(&frames, &options).unwrap();
            let s = decode(&bytes).unwrap();
            assert_eq!(s.fap_quant, fap_quant);
            lossy_ok(&frames, &s.frames, fap_quant);
        }
    }
}

fn count_plane_start_codes(bytes: &[u8]) -> usize {
    bytes.windows(4).filter(|w| *w == [0, 0, 1, 0xBB]).count()
}

#[test]
fn i_planes_come_with_mask_changes_and_the_intra_interval() {
    let mut rng = Rng(3);
    let mask = FapMask::from_bits(0b111 << 2);
    let mut frames = walk(&mut rng, mask, 10, 0, 5);
    let options = FbaOptions { intra_interval: 3, ..FbaOptions::default() };
    assert_eq!(count_plane_start_codes(&encode(&frames, &options).unwrap()), 4, "0, 3, 6, 9");
    frames[5].mask.set(40, true);
    frames[5].values[39] = 8;
    let bytes = encode(&frames, &options).unwrap();
    assert_eq!(count_plane_start_codes(&bytes), 5, "0, 3, 5 (new mask), 6 (old mask), 9");
    assert_eq!(decode(&bytes).unwrap().frames, expected(&frames, FrameRate::per_second(25)));
    let every = FbaOptions { intra_interval: 1, ..FbaOptions::default() };
    assert_eq!(count_plane_start_codes(&encode(&frames, &every).unwrap()), 10);
}

#[test]
fn lossless_jumps_beyond_the_widest_p_range_start_an_i_plane() {
    let mut a = FapFrame::default();
    a.set(3, -1800 * 4);
    let mut b = a;
    b.number = 1;
    b.set(3, 1800 * 4);
    let bytes = encode(&[a, b], &FbaOptions::default()).unwrap();
    assert_eq!(count_plane_start_codes(&bytes), 2);
    assert_eq!(decode(&bytes).unwrap().frames, expected(&[a, b], FrameRate::per_second(25)));
}

#[test]
fn lossy_jumps_beyond_the_widest_p_range_start_an_intra_plane() {
    let mut frames = Vec::new();
    for n in 0..6u32 {
        let mut f = FapFrame { number: n, ..FapFrame::default() };
        f.set(3, if n == 0 { -1800 * 4 } else { 1800 * 4 });
        frames.push(f);
    }
    let bytes = encode(&frames, &FbaOptions { fap_quant: 1, ..FbaOptions::default() }).unwrap();
    // 3600 levels do not fit ±1860 in a P plane: frame 1 is coded intra, and no frame is clamped.
    assert_eq!(count_plane_start_codes(&bytes), 2);
    let s = decode(&bytes).unwrap();
    for (a, b) in frames.iter().zip(&s.frames) {
        assert!((a.get(3).unwrap() - b.get(3).unwrap()).abs() <= 2, "{:?} vs {:?}", a.get(3), b.get(3));
    }
}

#[test]
fn frame_numbers_and_rates_survive_exactly() {
    let mut rng = Rng(5);
    let mut frames = walk(&mut rng, FapMask::from_bits(0b11 << 40), 5, 100, 3);
    frames[1].number = frames[0].number + 16; // skip 15: chunks 15, 0
    frames[2].number = frames[1].number + 15; // skip 14
    frames[3].number = frames[2].number + 1000;
    frames[4].number = frames[3].number + 31;
    for fps in [
        FrameRate::per_second(25),
        FrameRate { numerator: 30000, denominator: 1001 },
        FrameRate { numerator: 25, denominator: 2 },
        FrameRate::per_second(255),
    ] {
        let options = FbaOptions { fps, ..FbaOptions::default() };
        let s = decode(&encode(&frames, &options).unwrap()).unwrap();
        assert_eq!(s.fps, fps);
        assert_eq!(s.frames, expected(&frames, fps));
    }
}

#[test]
fn long_zero_runs_are_stuffed_and_decode() {
    // Every FAP at the top of its default I range codes as the last symbol, which is the bottom
    // of the coder's interval: a long run of zero bits.
    let mut frames = Vec::new();
    for n in 0..4u32 {
        let mut f = FapFrame { number: n * 3, ..FapFrame::default() };
        for fap in 3..=68u8 {
            let info = &crate::FAP_TABLE[usize::from(fap) - 1];
            let top = i32::from(syntax::default_v(info.i_range)) * 60;
            f.set(fap, top * i32::from(info.quant_step));
        }
        frames.push(f);
    }
    for fap_quant in [0, 1, 5] {
        let options = FbaOptions { fap_quant, intra_interval: 1, ..FbaOptions::default() };
        let bytes = encode(&frames, &options).unwrap();
        let bits: String = bytes.iter().map(|b| format!("{b:08b}")).collect();
        assert!(bits.contains(&format!("1{}1", "0".repeat(22))), "stuffing happened at fap_quant {fap_quant}");
        assert!(only_start_codes_hold_23_zeros(&bytes));
        let s = decode(&bytes).unwrap();
        lossy_ok(&frames, &s.frames, fap_quant);
        assert_eq!(chunked(&bytes, 1), chunked(&bytes, 0));
    }
}

/// Every run of 23 or more zero bits ends in the `0x01` of a byte-aligned start code.
fn only_start_codes_hold_23_zeros(bytes: &[u8]) -> bool {
    let bit = |i: usize| (bytes[i / 8] >> (7 - i % 8)) & 1;
    let mut run = 0;
    for i in 0..bytes.len() * 8 {
        if bit(i) == 0 {
            run += 1;
            continue;
        }
        if run >= 23 && !(i % 8 == 7 && bytes[i / 8] == 1 && matches!(bytes.get(i / 8 + 1), Some(0xBA | 0xBB | 0xB1))) {
            return false;
        }
        run = 0;
    }
    true
}

/// Feeds `bytes` in chunks (0: whole), collecting frames and the first error.
fn chunked(bytes: &[u8], chunk: usize) -> (Vec<FapFrame>, Result<(), FbaError>) {
    let size = if chunk == 0 { bytes.len().max(1) } else { chunk };
    crate::FrameDecoder::decode_chunks(&mut FbaDecoder::new(), bytes.chunks(size))
}

#[test]
fn chunking_never_changes_the_result() {
    let mut rng = Rng(11);
    let frames = walk(&mut rng, FapMask::ALL, 12, 2, 10);
    for fap_quant in [0, 3] {
        let bytes = encode(&frames, &FbaOptions { fap_quant, intra_interval: 5, ..FbaOptions::default() }).unwrap();
        let whole = chunked(&bytes, 0);
        assert!(whole.1.is_ok());
        for chunk in [1, 2, 3, 5, 64] {
            assert_eq!(chunked(&bytes, chunk), whole);
        }
        for len in (0..bytes.len()).step_by(bytes.len() / 40 + 1) {
            let cut = chunked(&bytes[..len], 0);
            assert!(cut.1.is_err());
            assert_eq!(chunked(&bytes[..len], 1), cut, "cut at {len}");
        }
    }
}

/// `0`/`1` characters (others, and `#` comments, ignored) packed into bytes, most significant bit first; the last
/// byte is padded with zeros. No stuffing is applied.
fn pack(bits: &str) -> Vec<u8> {
    let bits: Vec<u8> = bits
        .lines()
        .flat_map(|line| line.split('#').next().unwrap_or("").bytes())
        .filter(|b| *b == b'0' || *b == b'1')
        .map(|b| b - b'0')
        .collect();
    bits.chunks(8).map(|c| c.iter().enumerate().fold(0u8, |acc, (i, b)| acc | (b << (7 - i)))).collect()
}

fn pack_len(bits: &str) -> usize {
    bits.lines()
        .flat_map(|line| line.split('#').next().unwrap_or("").bytes())
        .filter(|b| *b == b'0' || *b == b'1')
        .count()
}

/// The worked example of `docs/formats.md §2`: one I frame, frame 0 at 25 fps, fap_quant 30,
/// FAP61 (stretch_l_nose, QP 1) = 60.
const TINY_PLANE: &str = "
    1 01                             # is_intra, fba_paramset_mask = 1 (FAPs)
    1 00011001 0000 0 0              # is_frame_rate, frame_rate 25, seconds 0, offset 0, no time code
    0                                # skip_frames: none (frame 0)
    11110                            # fap_quant 30
    100 100 100 100 100 100 100 100  # groups 1..8: marker, mask type 0
    1 01 1000                        # group 9 (FAP61..64): marker, type 1, FAP61 only
    100                              # group 10: none
    0 0                              # fba_suggested_gender, coding_type predictive
    0000                             # no new I/P max/min: FAP61 I range ±540/30 = ±18, n = 37
    011100                           # segment: symbol 2 - (-18) = 20 of 37, then the flush
";

#[test]
fn hand_built_stream_decodes_to_the_expected_frame() {
    let mut bytes = vec![0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xBB];
    // 70 plane bits, then next_start_code stuffing "01" and the end code.
    bytes.extend(pack(&format!("{TINY_PLANE} 01")));
    bytes.extend([0, 0, 1, 0xB1]);
    assert_eq!(
        bytes,
        [0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xBB, 0xB1, 0x90, 0x1E, 0x92, 0x49, 0x24, 0xB1, 0x00, 0x71, 0, 0, 1, 0xB1]
    );
    let s = decode(&bytes).unwrap();
    let mut want = FapFrame::default();
    want.set(61, 60);
    assert_eq!(s.frames, vec![want]);
    assert_eq!((s.fps, s.fap_quant), (FrameRate::per_second(25), 30));
    // The encoder keeps the default range here (new ranges would cost 23 bits each).
    assert_eq!(encode(&[want], &FbaOptions { fap_quant: 30, ..FbaOptions::default() }).unwrap(), bytes);
}

fn plane_error(plane_bits: &str) -> FbaError {
    let mut bytes = vec![0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xBB];
    bytes.extend(pack(&format!("{plane_bits} 01")));
    bytes.extend([0, 0, 1, 0xB1]);
    let e = decode(&bytes).unwrap_err();
    assert_eq!(chunked(&bytes, 1).1, Err(e.clone()));
    e
}

#[test]
fn unsupported_and_broken_planes_are_reported_with_their_offset() {
    let e = plane_error("1 10 1");
    assert_eq!((e.offset, &e.kind), (9, &FbaErrorKind::ParamSet { value: 2 }));
    assert!(e.to_string().starts_with("byte 9: expected fba_paramset_mask 1 (FAPs), found 2"), "{e}");
    assert_eq!(plane_error("1 00 1").kind, FbaErrorKind::ParamSet { value: 0 });
    let dct = TINY_PLANE.replace("0 0                              # fba", "0 1 # fba");
    let e = plane_error(&dct);
    assert_eq!(e.kind, FbaErrorKind::DctNotSupported);
    assert!(e.to_string().contains("DCT segment mode not supported"));
    assert_eq!(plane_error("0 01 0 1111").kind, FbaErrorKind::NoIntraPlane);
    let no_rate = TINY_PLANE.replace("1 00011001 0000 0 0", "0 0");
    assert_eq!(plane_error(&no_rate).kind, FbaErrorKind::NoFrameRate);
    let zero_rate = TINY_PLANE.replace("00011001", "00000000");
    assert_eq!(plane_error(&zero_rate).kind, FbaErrorKind::ZeroFrameRate);
    let marker = TINY_PLANE.replace("1 01 1000", "0 01 1000");
    assert_eq!(plane_error(&marker).kind, FbaErrorKind::Marker { what: "marker_bit" });
    let e = FbaDecoder::new().feed(b"2.1 anger 25 108\r\n").unwrap_err();
    assert_eq!(e.kind, FbaErrorKind::NotAnFbaObject { found: b"2.1 ".to_vec() });
    assert_eq!(
        decode(&[]).unwrap_err().to_string(),
        "byte 0: expected fba_object_start_code 0x000001BA, found end of data"
    );
    let e = decode(&[0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xBC]).unwrap_err();
    assert_eq!((e.offset, e.kind), (5, FbaErrorKind::UnsupportedStartCode { code: 0xBC }));
    let e = decode(&[0, 0, 1, 0xBA, 0x7F, 0, 0]).unwrap_err();
    assert_eq!(e.kind, FbaErrorKind::UnexpectedEnd { expected: "end code 0x000001B1" });
}

#[test]
fn time_codes_mask_type_2_and_optional_start_codes_are_accepted() {
    // The tiny plane without its start code, with a time code (01:02, marker, 03) and FAP61
    // sent with mask type 2, then a P plane (FAP61 unchanged) that has a start code.
    let i_plane = TINY_PLANE
        .replace("1 00011001 0000 0 0", "1 00011001 0000 0 1 00001 000010 1 000011")
        .replace("1 01 1000", "1 10 1000");
    let mut w = bits::BitWriter::new();
    w.object_start_code(syntax::OBJECT_START);
    let n_bits = pack_len(&i_plane);
    for b in pack(&i_plane).iter().flat_map(|b| (0..8).rev().map(move |i| (b >> i) & 1 == 1)).take(n_bits) {
        w.put(b);
    }
    w.start_code(syntax::PLANE_START);
    w.put_bits(0b0010, 4); // P plane, FAPs, no skip
    // P segment: FAP61's P range is ±120/30 = ±4 levels, n = 9; a change of 0 is symbol 4.
    let mut enc = arith::ArithEncoder::new();
    let mut models = arith::Models::new([9]);
    models.encode(&mut enc, &mut w, 0, 4);
    enc.flush(&mut w);
    w.start_code(syntax::END_CODE);
    let bytes = w.into_bytes();
    let s = decode(&bytes).unwrap();
    let mut want = FapFrame::default();
    want.set(61, 60);
    let mut second = want;
    second.number = 1;
    second.time_us = 40_000;
    assert_eq!(s.frames, vec![want, second]);
    assert_eq!(chunked(&bytes, 1), chunked(&bytes, 0));
    let broken = i_plane.replace("000010 1 000011", "000010 0 000011");
    assert_eq!(plane_error(&broken).kind, FbaErrorKind::Marker { what: "the time code's marker_bit" });
}

#[test]
fn a_plane_over_one_mebibyte_is_an_error() {
    // A valid I plane, then a P plane whose skip count never ends: 70 + 4 bits, 1s up to the
    // byte boundary, then 1 MiB of 0xFF.
    let mut bytes = vec![0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xBB];
    bytes.extend(pack(&format!("{TINY_PLANE} 0 01 1 111111")));
    bytes.extend(std::iter::repeat_n(0xFF, 1 << 20));
    let e = decode(&bytes).unwrap_err();
    assert!(matches!(e.kind, FbaErrorKind::PlaneTooLarge { limit: 1_048_576 }), "{e}");
    assert_eq!(chunked(&bytes, 4096).1, Err(e));
}

#[test]
fn trailing_data_and_feeding_after_finish_are_errors() {
    let mut f = FapFrame::default();
    f.set(3, 5);
    let mut bytes = encode(&[f], &FbaOptions::default()).unwrap();
    let n = bytes.len() as u64;
    bytes.extend([0, 0, 1, 0xBA]);
    let e = decode(&bytes).unwrap_err();
    assert_eq!((e.offset, e.kind), (n, FbaErrorKind::TrailingData { byte: 0 }));
    let mut d = FbaDecoder::new();
    d.feed(&bytes[..n as usize]).unwrap();
    d.finish().unwrap();
    assert_eq!(d.feed(&[1]).unwrap_err().kind, FbaErrorKind::FedAfterFinish);
    assert!(d.finish().is_err(), "errors stick");
}

#[test]
fn an_empty_stream_has_no_frames() {
    let bytes = encode(&[], &FbaOptions::default()).unwrap();
    assert_eq!(bytes, [0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xB1]);
    let s = decode(&bytes).unwrap();
    assert!(s.frames.is_empty());
}

#[test]
fn frames_the_stream_cannot_carry_are_refused() {
    let ok = FbaOptions::default();
    let mut f = FapFrame::default();
    f.set(3, 10);
    let e = |frames: &[FapFrame], o: &FbaOptions| encode(frames, o).unwrap_err();
    assert_eq!(e(&[f], &FbaOptions { fap_quant: 32, ..ok }), FbaEncodeError::FapQuant { fap_quant: 32 });
    assert_eq!(e(&[f], &FbaOptions { intra_interval: 0, ..ok }), FbaEncodeError::IntraInterval);
    let third = FrameRate { numerator: 1, denominator: 3 };
    assert_eq!(e(&[f], &FbaOptions { fps: third, ..ok }), FbaEncodeError::FrameRate { fps: third });
    assert_eq!(e(&[f, f], &ok), FbaEncodeError::FrameOrder { frame: 1, number: 0 });
    let mut big = f;
    big.set(3, 1860 * 4 + 1);
    assert_eq!(e(&[big], &ok), FbaEncodeError::ValueOutOfRange { frame: 0, fap: 3, value: 7441, limit: 7440 });
    // At fap_quant 1 (step 4), 7441 still quantises to level 1860, 7442 to 1861.
    assert!(encode(&[big], &FbaOptions { fap_quant: 1, ..ok }).is_ok());
    big.set(3, 1860 * 4 + 2);
    assert!(matches!(
        e(&[big], &FbaOptions { fap_quant: 1, ..ok }),
        FbaEncodeError::ValueOutOfRange { limit: 7441, .. }
    ));
    let mut v = f;
    v.mask.set(1, true);
    v.viseme.select1 = 15;
    assert_eq!(e(&[v], &ok), FbaEncodeError::HighLevel { frame: 0, fap: 1 });
    let mut far = f;
    far.number = 40_000_000;
    assert_eq!(e(&[f, far], &ok), FbaEncodeError::PlaneTooLarge { frame: 1 });
    far.number = u32::MAX;
    assert_eq!(e(&[far], &ok), FbaEncodeError::PlaneTooLarge { frame: 0 });
    // The largest gap that fits is about 31 million frame numbers.
    far.number = 31_000_000;
    let s = decode(&encode(&[f, far], &ok).unwrap()).unwrap();
    assert_eq!(s.frames[1].number, 31_000_000);
    // Unmasked values are ignored, not refused.
    let mut hidden = f;
    hidden.values[10] = i32::MAX;
    assert!(encode(&[hidden], &ok).is_ok());
}

#[test]
fn random_bytes_never_panic_and_chunking_agrees() {
    let mut rng = Rng(0xDEAD_BEEF);
    let mut seeds =
        vec![encode(&walk(&mut Rng(1), FapMask::from_bits(0b1111 << 2 | 3), 4, 0, 3), &FbaOptions::default()).unwrap()];
    seeds.push(vec![0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xBB]);
    for i in 0..1500 {
        let mut bytes = seeds[i % seeds.len()].clone();
        let keep = rng.range(4, bytes.len() as i64) as usize;
        bytes.truncate(keep);
        for _ in 0..rng.range(0, 60) {
            bytes.push(match rng.range(0, 5) {
                0 => 0,
                1 => 0xFF,
                2 => [0x01, 0xBB, 0xB1, 0xBC][rng.range(0, 3) as usize],
                _ => rng.range(0, 255) as u8,
            });
        }
        let whole = chunked(&bytes, 0);
        assert_eq!(chunked(&bytes, 1), whole, "{bytes:02X?}");
        assert_eq!(chunked(&bytes, 3), whole, "{bytes:02X?}");
    }
}

#[test]
fn random_frames_encode_or_are_refused_never_panic() {
    let mut rng = Rng(77);
    let mut encoded = 0;
    for _ in 0..300 {
        let mut frames = Vec::new();
        let mut number = 0u32;
        for _ in 0..rng.range(0, 6) {
            let mut f = FapFrame {
                number,
                mask: FapMask::from_bits(u128::from(rng.next()) << 4 | u128::from(rng.next() & 15)),
                ..FapFrame::default()
            };
            for v in f.values.iter_mut() {
                *v = match rng.range(0, 3) {
                    0 => rng.range(-100, 100) as i32,
                    1 => rng.range(-2_000_000, 2_000_000) as i32,
                    _ => rng.next() as i32,
                };
            }
            f.viseme.select1 = rng.range(0, 15) as u8;
            f.expression.intensity2 = rng.range(0, 64) as u8;
            frames.push(f);
            number = number.saturating_add(rng.range(0, 3) as u32);
        }
        let fap_quant = rng.range(0, 31) as u8;
        let options = FbaOptions { fap_quant, intra_interval: rng.range(1, 4) as u32, ..FbaOptions::default() };
        if let Ok(bytes) = encode(&frames, &options) {
            encoded += 1;
            let s = decode(&bytes).unwrap();
            lossy_ok(
                &frames
                    .iter()
                    .map(|f| {
                        let mut f = *f;
                        f.normalize();
                        f
                    })
                    .collect::<Vec<_>>(),
                &s.frames,
                fap_quant,
            );
            if fap_quant == 0 {
                assert_eq!(s.frames, expected(&frames, FrameRate::per_second(25)));
            }
        }
    }
    assert!(encoded > 30, "only {encoded} inputs were encodable");
}
