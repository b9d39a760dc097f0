//! The properties the fuzz targets check, kept in the library so that `fuzz/` and the corpus replay
//! test (`tests/fuzz_corpus.rs`) run exactly the same code. Each function takes arbitrary bytes and
//! panics only when a property is broken — which is a bug in this crate.

use crate::text::{self, ParseOptions, TextDecoder, WriteOptions};
use crate::wire::{self, StreamFileDecoder, WireOptions};
use crate::{FapFrame, FapMask, FrameDecoder, FrameRate, MAX_FAP_VALUE};

/// Splits `data` into chunks whose sizes come from `sizes` (cycled), for chunking checks.
fn chunks<'a>(data: &'a [u8], sizes: &[u8]) -> Vec<&'a [u8]> {
    let mut out = Vec::new();
    let mut rest = data;
    let mut i = 0;
    while !rest.is_empty() {
        let n = if sizes.is_empty() { 1 } else { usize::from(sizes[i % sizes.len()]) % 17 + 1 }.min(rest.len());
        out.push(&rest[..n]);
        rest = &rest[n..];
        i += 1;
    }
    out
}

/// The first (up to) four bytes choose the chunk sizes; the rest is fed whole and in those chunks,
/// and both feedings must give the same frames and end the same way.
fn chunking_agrees<D: FrameDecoder>(data: &[u8], new: impl Fn() -> D)
where
    D::Error: PartialEq + std::fmt::Debug,
{
    let (sizes, data) = data.split_at(data.len().min(4));
    let whole = new().decode_chunks([data]);
    let chunked = new().decode_chunks(chunks(data, sizes));
    assert_eq!(whole, chunked);
}

/// Text: whatever parses writes back (reference dialect) to text that parses to the same frames.
pub fn text_round_trip(data: &[u8]) {
    let Ok(file) = text::parse(data, &ParseOptions::default()) else { return };
    let written = text::write(&file.header, &file.frames, &WriteOptions::default()).expect("parsed frames write");
    let again = text::parse(written.as_bytes(), &ParseOptions::default()).expect("written text parses");
    assert_eq!(again.frames, file.frames);
}

/// Text: feeding in chunks gives the same frames and the same error as feeding whole.
pub fn text_chunking(data: &[u8]) {
    chunking_agrees(data, || TextDecoder::new(ParseOptions::default()));
}

/// Frames built from arbitrary bytes: increasing numbers, any mask, values within range.
pub fn frames_from_bytes(data: &[u8]) -> Vec<FapFrame> {
    let mut frames = Vec::new();
    let mut number = 0u32;
    let mut prev = FapFrame::default();
    for chunk in data.chunks(12) {
        let mut f = prev;
        let b = |i: usize| chunk.get(i).copied().unwrap_or(0);
        number = number.saturating_add(1 + u32::from(b(0) >> 6));
        f.number = number;
        f.time_us = u64::from(number) * 40_000 + u64::from(b(1) & 3);
        if b(1) & 0x80 != 0 {
            f.mask = FapMask::from_bits(
                u128::from(u32::from_le_bytes([b(2), b(3), b(4), b(5)])) << 36
                    | u128::from(b(6)) << 2
                    | u128::from(b(7) & 3),
            );
        }
        for (k, n) in f.mask.iter().filter(|&n| n >= 3).enumerate() {
            let i = usize::from(n) - 1;
            let delta = i32::from(b(8 + k % 4) as i8) * if b(1) & 0x40 != 0 { 4096 } else { 1 };
            f.values[i] = f.values[i].saturating_add(delta).clamp(-MAX_FAP_VALUE, MAX_FAP_VALUE);
        }
        f.viseme = crate::Viseme { select1: b(9) % 15, select2: b(10) % 15, blend: b(11) % 64, def: b(9) & 0x80 != 0 };
        f.expression = crate::Expression {
            select1: b(10) % 7,
            intensity1: b(8) % 64,
            select2: b(11) % 7,
            intensity2: b(9) % 64,
            init_face: b(8) & 0x80 != 0,
            def: b(11) & 0x80 != 0,
        };
        f.normalize();
        frames.push(f);
        prev = f;
    }
    frames
}

/// Stream format: frames made from the bytes survive encode/decode (lossless exactly; quantised
/// within half a step); and any stream file that decodes re-encodes to the same frames.
pub fn wire_round_trip(data: &[u8]) {
    if let Ok(file) = wire::decode_file(data) {
        let again = wire::encode_file(&file.name, file.fps, &file.frames, WireOptions::default())
            .expect("decoded frames encode");
        assert_eq!(wire::decode_file(&again).expect("re-encoded file decodes").frames, file.frames);
    }
    let frames = frames_from_bytes(data);
    let quant = data.first().map_or(0, |b| if b & 1 == 1 { b % 8 } else { 0 });
    let opts = WireOptions { quant, key_interval: data.get(1).map_or(0, |&b| u32::from(b % 40)) };
    let bytes = wire::encode_file("fuzz", FrameRate::per_second(25), &frames, opts).expect("valid frames encode");
    let back = wire::decode_file(&bytes).expect("encoded file decodes");
    assert_eq!(back.frames.len(), frames.len());
    for (a, b) in frames.iter().zip(&back.frames) {
        if quant == 0 {
            assert_eq!(a, b);
        } else {
            assert_eq!(
                (a.number, a.time_us, a.mask, a.viseme, a.expression),
                (b.number, b.time_us, b.mask, b.viseme, b.expression)
            );
            for n in a.mask.iter().filter(|&n| n >= 3) {
                let i = usize::from(n) - 1;
                let half = i64::from(crate::FAP_TABLE[i].quant_step) * i64::from(quant) / 2;
                assert!((i64::from(a.values[i]) - i64::from(b.values[i])).abs() <= half);
            }
        }
    }
}

/// The header reader agrees with the decoder: on the packets cut from `data` (each one byte of
/// length, then that many bytes), for as long as the decoder has not failed, every frame the
/// decoder gives has the reader's number, time and key flag; and on the stream encoded from
/// frames made from `data`, every packet's.
pub fn wire_header(data: &[u8]) {
    let (mut decoder, mut reader) = (wire::WireDecoder::new(), wire::PacketHeaderReader::new());
    let mut rest = data;
    while let Some((&len, tail)) = rest.split_first() {
        let (packet, after) = tail.split_at(usize::from(len).min(tail.len()));
        rest = after;
        let header = reader.read(packet);
        match decoder.decode(packet) {
            Ok(frame) => {
                let header = header.expect("the reader reads what the decoder decodes");
                assert_eq!((header.number, header.time_us), (frame.number, frame.time_us));
                assert_eq!(header.key, wire::is_key_packet(packet));
            }
            Err(_) => break,
        }
    }
    let frames = frames_from_bytes(data);
    let opts = WireOptions { quant: 0, key_interval: data.first().map_or(0, |&b| u32::from(b % 40)) };
    let mut encoder = wire::WireEncoder::new(FrameRate::per_second(25), opts).expect("valid options");
    let mut reader = wire::PacketHeaderReader::new();
    for frame in &frames {
        let packet = encoder.encode(frame).expect("valid frames encode");
        let header = reader.read(&packet).expect("encoded packets read");
        assert_eq!((header.number, header.time_us), (frame.number, frame.time_us));
    }
}

/// Stream files: chunked feeding gives the same frames and error as whole.
pub fn wire_chunking(data: &[u8]) {
    chunking_agrees(data, StreamFileDecoder::new);
}

/// FBA: frames made from the bytes survive encode/decode (lossless exactly, quantised within half a
/// step); and any stream that decodes re-encodes losslessly to the same frames, unless a P plane
/// walked a value beyond what an I plane can hold.
pub fn fba_round_trip(data: &[u8]) {
    use crate::fba::{self, FbaOptions};
    if let Ok(stream) = fba::decode(data) {
        let opts = FbaOptions { fps: stream.fps, ..FbaOptions::default() };
        match fba::encode(&stream.frames, &opts) {
            Ok(again) => {
                assert_eq!(fba::decode(&again).expect("re-encoded stream decodes").frames, stream.frames);
            }
            // P planes may walk a value past what any I plane can hold (±31·60 quantiser steps);
            // such a stream decodes but cannot be re-encoded, and the encoder must say exactly that.
            Err(fba::FbaEncodeError::ValueOutOfRange { frame, fap, value, limit }) => {
                assert!(i64::from(value).abs() > limit);
                assert_eq!(stream.frames[frame].get(fap), Some(value));
            }
            Err(e) => panic!("decoded frames do not encode: {e:?}"),
        }
    }
    // FBA ranges are far narrower than ±2^20: keep values inside the tables' reach. FBA times follow
    // the frame numbers.
    let frames: Vec<FapFrame> = frames_from_bytes(data)
        .into_iter()
        .map(|mut f| {
            f.time_us = FrameRate::per_second(25).frame_time_us(u64::from(f.number));
            for n in 3..=68u8 {
                let i = usize::from(n) - 1;
                let reach = i32::from(crate::FAP_TABLE[i].quant_step) * 1800;
                f.values[i] = f.values[i].clamp(-reach, reach);
            }
            f
        })
        .collect();
    let quant = data.first().map_or(0, |b| if b & 1 == 1 { b % 8 } else { 0 });
    let opts = FbaOptions {
        fap_quant: quant,
        intra_interval: data.get(1).map_or(250, |&b| u32::from(b % 40) + 1),
        ..FbaOptions::default()
    };
    let bytes = fba::encode(&frames, &opts).expect("valid frames encode");
    let back = fba::decode(&bytes).expect("encoded stream decodes").frames;
    assert_eq!(back.len(), frames.len());
    for (a, b) in frames.iter().zip(&back) {
        if quant == 0 {
            assert_eq!(a, b);
        } else {
            assert_eq!((a.number, a.mask), (b.number, b.mask));
            for n in a.mask.iter().filter(|&n| n >= 3) {
                let i = usize::from(n) - 1;
                let half = i64::from(crate::FAP_TABLE[i].quant_step) * i64::from(quant) / 2;
                assert!((i64::from(a.values[i]) - i64::from(b.values[i])).abs() <= half, "FAP{n}");
            }
        }
    }
}

/// FBA: chunked feeding gives the same frames and error as whole.
pub fn fba_chunking(data: &[u8]) {
    chunking_agrees(data, crate::fba::FbaDecoder::new);
}
