//! Round trips, the worked example of `docs/wire-format.md`, late joiners and hostile packets.

use super::*;
use crate::{FapFrame, FrameRate};

fn example_frames() -> [FapFrame; 2] {
    let mut a = FapFrame::default();
    a.set(3, 120);
    a.set(6, -40);
    a.set(7, -40);
    let mut b = a;
    b.number = 1;
    b.time_us = 40_000;
    b.set(3, 124);
    b.set(6, -44);
    b.set(7, -44);
    [a, b]
}

const EXAMPLE_KEY: [u8; 15] =
    [0xfc, 0x07, 0x99, 0xd4, 0xfa, 0x00, 0x00, 0x1b, 0x63, 0x76, 0xa8, 0x47, 0x7d, 0xba, 0xb5];
const EXAMPLE_DELTA: [u8; 3] = [0x10, 0x8c, 0x72];

#[test]
fn the_documented_example_decodes_to_its_frames() {
    let mut d = WireDecoder::new();
    let [a, b] = example_frames();
    assert!(is_key_packet(&EXAMPLE_KEY) && !is_key_packet(&EXAMPLE_DELTA));
    assert_eq!(d.decode(&EXAMPLE_KEY).unwrap(), a);
    assert_eq!(d.decode(&EXAMPLE_DELTA).unwrap(), b);
    assert_eq!(d.fps(), Some(FrameRate::per_second(25)));
}

#[test]
fn the_encoder_writes_the_documented_example() {
    let mut e = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap();
    let [a, b] = example_frames();
    assert_eq!(e.encode(&a).unwrap(), EXAMPLE_KEY);
    assert_eq!(e.encode(&b).unwrap(), EXAMPLE_DELTA);
    // The same through one reused buffer.
    let mut e = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap();
    let mut packet = vec![0xAA; 40];
    e.encode_into(&a, &mut packet).unwrap();
    assert_eq!(packet, EXAMPLE_KEY);
    e.encode_into(&b, &mut packet).unwrap();
    assert_eq!(packet, EXAMPLE_DELTA);
    assert!(e.encode_into(&b, &mut packet).is_err() && packet.is_empty());
}

/// The generator the stream-format tests draw from (the range coder's too).
pub(crate) fn lcg(seed: &mut u64) -> u32 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 33) as u32
}

/// A smooth random animation with occasional mask changes, visemes and expressions.
fn random_stream(seed: u64, n: usize) -> Vec<FapFrame> {
    let mut s = seed;
    let mut frames = Vec::new();
    let mask = crate::FapMask::from_bits(u128::from(lcg(&mut s)) << 32 | u128::from(lcg(&mut s)) | 0b100);
    let mut f = FapFrame { mask, ..FapFrame::default() };
    let mut number = 0u32;
    for _ in 0..n {
        number += 1 + u32::from(lcg(&mut s).is_multiple_of(10)) * (lcg(&mut s) % 5);
        f.number = number;
        f.time_us = u64::from(number) * 40_000 + u64::from(lcg(&mut s) % 3);
        if lcg(&mut s).is_multiple_of(20) {
            f.mask.set((lcg(&mut s) % 68 + 1) as u8, lcg(&mut s).is_multiple_of(2));
        }
        for n in 3..=68u8 {
            let i = usize::from(n) - 1;
            let step = (lcg(&mut s) % 41) as i32 - 20;
            f.values[i] = (f.values[i] + step).clamp(-crate::MAX_FAP_VALUE, crate::MAX_FAP_VALUE);
        }
        if lcg(&mut s).is_multiple_of(4) {
            f.viseme = crate::Viseme {
                select1: (lcg(&mut s) % 15) as u8,
                select2: (lcg(&mut s) % 15) as u8,
                blend: (lcg(&mut s) % 64) as u8,
                def: lcg(&mut s).is_multiple_of(2),
            };
            f.expression.intensity1 = (lcg(&mut s) % 64) as u8;
            f.expression.select1 = (lcg(&mut s) % 7) as u8;
        }
        let mut out = f;
        out.normalize();
        frames.push(out);
    }
    frames
}

#[test]
fn random_streams_round_trip_with_and_without_key_intervals() {
    for seed in 0..20 {
        let frames = random_stream(seed, 300);
        for interval in [0, 1, 7, 250] {
            let opts = WireOptions { quant: 0, key_interval: interval };
            let bytes = encode_file("t", FrameRate::per_second(25), &frames, opts).unwrap();
            let back = decode_file(&bytes).unwrap();
            assert_eq!(back.frames, frames, "seed {seed} interval {interval}");
        }
    }
}

#[test]
fn quantised_error_is_at_most_half_a_step_and_does_not_drift() {
    for quant in [1u8, 2, 5, 31] {
        let frames = random_stream(quant.into(), 500);
        let opts = WireOptions { quant, key_interval: 0 };
        let back = decode_file(&encode_file("q", FrameRate::per_second(25), &frames, opts).unwrap()).unwrap();
        for (a, b) in frames.iter().zip(&back.frames) {
            assert_eq!(a.mask, b.mask);
            assert_eq!(a.viseme, b.viseme);
            for n in a.mask.iter().filter(|&n| n >= 3) {
                let i = usize::from(n) - 1;
                let half = i64::from(crate::FAP_TABLE[i].quant_step) * i64::from(quant) / 2;
                let err = (i64::from(a.values[i]) - i64::from(b.values[i])).abs();
                assert!(err <= half, "quant {quant} FAP{n}: error {err} > {half}");
            }
        }
    }
}

#[test]
fn a_late_joiner_waits_for_a_key_packet_then_matches() {
    let frames = random_stream(7, 100);
    let mut e = WireEncoder::new(FrameRate::per_second(25), WireOptions { quant: 0, key_interval: 30 }).unwrap();
    let packets: Vec<Vec<u8>> = frames.iter().map(|f| e.encode(f).unwrap()).collect();
    let mut late = WireDecoder::new();
    let mut got = 0;
    for (i, p) in packets.iter().enumerate().skip(10) {
        match late.decode(p) {
            Ok(f) => {
                assert_eq!(f, frames[i]);
                got += 1;
            }
            Err(WireErrorKind::NoKeyFrame) => assert!(i < 30, "packet {i} should have decoded"),
            Err(e) => panic!("{e:?}"),
        }
    }
    assert_eq!(got, 70);
    assert_eq!(packets.iter().filter(|p| is_key_packet(p)).count(), 4);
}

#[test]
fn requested_key_packets_appear_where_asked() {
    let frames = random_stream(3, 10);
    let mut e = WireEncoder::new(FrameRate::per_second(25), WireOptions { quant: 0, key_interval: 0 }).unwrap();
    let mut keys = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        if i == 6 {
            e.request_key();
        }
        keys.push(is_key_packet(&e.encode(f).unwrap()));
    }
    assert_eq!(keys, [true, false, false, false, false, false, true, false, false, false]);
}

#[test]
fn the_encoder_refuses_what_the_format_cannot_hold() {
    let mut e = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap();
    let mut f = FapFrame::default();
    f.set(3, crate::MAX_FAP_VALUE + 1);
    assert!(matches!(e.encode(&f), Err(WireEncodeError::ValueOutOfRange { fap: 3, .. })));
    f.set(3, 0);
    e.encode(&f).unwrap();
    assert!(matches!(e.encode(&f), Err(WireEncodeError::SequenceOrder { .. })));
    assert!(WireEncoder::new(FrameRate::per_second(25), WireOptions { quant: 32, key_interval: 0 }).is_err());
}

/// Numbers and times a delta packet cannot carry exactly (a time more than 2^61 µs from the one
/// predicted, a jump whose predicted time is past 2^62 µs) go in key packets: they round-trip.
#[test]
fn what_a_delta_cannot_carry_goes_in_a_key_packet() {
    let hourly = FrameRate { numerator: 1, denominator: 3600 };
    let mut e = WireEncoder::new(hourly, WireOptions::default()).unwrap();
    let mut d = WireDecoder::new();
    let last = (1u64 << 62) - 1;
    let sent =
        [(0, 0), (1, 7), (2, last), (3, 5), (4_000_000_000, 0), (4_000_000_001, 3_600_000_000), (4_000_000_002, 9)];
    let mut keys = Vec::new();
    for (number, time_us) in sent {
        let packet = e.encode(&FapFrame { number, time_us, ..FapFrame::default() }).unwrap();
        keys.push(is_key_packet(&packet));
        let got = d.decode(&packet).unwrap();
        assert_eq!((got.number, got.time_us), (number, time_us));
    }
    assert_eq!(keys, [true, false, true, true, true, false, false]);
}

#[test]
fn garbage_packets_give_errors_or_frames_never_panics() {
    let mut s = 99u64;
    for _ in 0..3000 {
        let len = (lcg(&mut s) % 64) as usize;
        let mut p: Vec<u8> = (0..len).map(|_| lcg(&mut s) as u8).collect();
        if !p.is_empty() {
            p[0] |= 0xFC; // mostly key packets, so that the body is reached
        }
        let mut d = WireDecoder::new();
        if d.decode(&p).is_ok() {
            let _ = d.decode(&p[p.len() / 2..]);
        }
    }
}

#[test]
fn stream_files_decode_the_same_in_any_chunking_and_report_offsets() {
    let frames = random_stream(11, 50);
    let bytes = encode_file("chunks", FrameRate::per_second(25), &frames, WireOptions::default()).unwrap();
    let whole = decode_file(&bytes).unwrap();
    let mut d = StreamFileDecoder::new();
    let (got, end) = crate::FrameDecoder::decode_chunks(&mut d, bytes.chunks(1));
    end.unwrap();
    assert_eq!(got, whole.frames);
    assert_eq!(d.name(), Some("chunks"));
    // Cut inside the last packet.
    let cut = decode_file(&bytes[..bytes.len() - 1]).unwrap_err();
    assert_eq!(cut.kind, WireErrorKind::UnexpectedEnd);
    assert_eq!(cut.packet, 49);
    let bad = decode_file(b"FCX1").unwrap_err();
    assert_eq!((bad.offset, bad.kind), (0, WireErrorKind::BadMagic));
}

#[test]
fn a_key_packet_may_not_take_the_sequence_backwards() {
    let [a, mut b] = example_frames();
    let mut e = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap();
    let first = e.encode(&b).unwrap();
    let mut e = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap();
    let second = e.encode(&a).unwrap();
    let mut d = WireDecoder::new();
    d.decode(&first).unwrap();
    assert!(matches!(d.decode(&second), Err(WireErrorKind::Invalid { .. })));
    b.number = 2;
    let third = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap().encode(&b).unwrap();
    assert_eq!(d.decode(&third).unwrap().number, 2);
}

#[test]
fn the_header_reader_gives_every_decoded_frames_number_and_time() {
    for seed in 0..10 {
        let frames = random_stream(seed, 300);
        for interval in [0, 1, 7, 250] {
            let mut encoder = WireEncoder::new(
                FrameRate { numerator: 30_000, denominator: 1001 },
                WireOptions { quant: 0, key_interval: interval },
            )
            .unwrap();
            let (mut decoder, mut reader) = (WireDecoder::new(), PacketHeaderReader::new());
            for frame in &frames {
                let packet = encoder.encode(frame).unwrap();
                let decoded = decoder.decode(&packet).unwrap();
                let header = reader.read(&packet).unwrap();
                assert_eq!((header.number, header.time_us), (decoded.number, decoded.time_us), "seed {seed}");
                assert_eq!(header.key, is_key_packet(&packet));
                assert_eq!(Some(header.fps), decoder.fps());
            }
        }
    }
}

#[test]
fn the_header_reader_refuses_what_the_decoder_refuses_in_the_header() {
    let [a, b] = example_frames();
    let mut reader = PacketHeaderReader::new();
    assert_eq!(reader.read(&EXAMPLE_DELTA), Err(WireErrorKind::NoKeyFrame));
    assert_eq!(reader.read(&EXAMPLE_KEY).unwrap().number, a.number);
    assert_eq!(reader.read(&EXAMPLE_DELTA).unwrap().time_us, b.time_us);
    // The same key packet again would take the sequence back to 0.
    assert!(reader.read(&EXAMPLE_KEY).is_err());
    assert!(!reader.is_synced());
    let huge = vec![0u8; MAX_PACKET_LEN + 1];
    assert!(matches!(reader.read(&huge), Err(WireErrorKind::PacketTooLarge { .. })));
    // Garbage never panics, and a packet the decoder takes has the decoder's number.
    let mut s = 7u64;
    for _ in 0..3000 {
        let len = (lcg(&mut s) % 48) as usize;
        let p: Vec<u8> = (0..len).map(|_| lcg(&mut s) as u8).collect();
        let (mut d, mut r) = (WireDecoder::new(), PacketHeaderReader::new());
        if let Ok(frame) = d.decode(&p) {
            assert_eq!(r.read(&p).map(|h| h.number), Ok(frame.number));
        }
    }
}

/// `docs/protocol.md` and `wire-format.md` tell a key packet by its first four bytes (big-endian,
/// zeros past the end) being at least `fb ff f0 40`: that rule is `is_key_packet`, for any bytes.
#[test]
fn a_key_packet_is_told_by_its_first_four_bytes() {
    let rule = |p: &[u8]| {
        let mut b = [0u8; 4];
        let n = p.len().min(4);
        b[..n].copy_from_slice(&p[..n]);
        u32::from_be_bytes(b) >= 0xFBFF_F040
    };
    let mut s = 11u64;
    let mut cases: Vec<Vec<u8>> = vec![
        vec![],
        vec![0xfb, 0xff, 0xf0, 0x40],
        vec![0xfb, 0xff, 0xf0, 0x3f],
        vec![0xfc],
        EXAMPLE_KEY.to_vec(),
        EXAMPLE_DELTA.to_vec(),
    ];
    for _ in 0..20_000 {
        let len = (lcg(&mut s) % 9) as usize;
        let mut p: Vec<u8> = (0..len).map(|_| lcg(&mut s) as u8).collect();
        if !p.is_empty() && lcg(&mut s).is_multiple_of(4) {
            p[0] = 0xfb; // the byte where the next three decide
        }
        cases.push(p);
    }
    for p in &cases {
        assert_eq!(is_key_packet(p), rule(p), "{p:02x?}");
    }
    assert!(is_key_packet(&EXAMPLE_KEY) && !is_key_packet(&EXAMPLE_DELTA));
}
