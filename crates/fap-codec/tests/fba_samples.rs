//! The FBA codec on real `.fap` files: lossless and quantised round trips, chunked feeding, and
//! damaged streams.

mod common;

use fap_codec::FrameDecoder;

use std::path::Path;

use fap_codec::fba::{self, FbaDecoder, FbaError, FbaOptions};
use fap_codec::text::{self, ParseOptions};
use fap_codec::{FAP_TABLE, FapFrame, FrameRate};

fn load(path: &Path) -> (Vec<FapFrame>, FrameRate) {
    let file = text::parse(&std::fs::read(path).unwrap(), &ParseOptions::default())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (file.frames, file.header.fps)
}

fn options(fap_quant: u8, fps: FrameRate) -> FbaOptions {
    FbaOptions { fap_quant, fps, ..FbaOptions::default() }
}

/// What the decoder must give back for lossless coding.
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

/// Feeds `bytes` in chunks of `chunk` bytes (0 = all at once), collecting frames as they come.
fn feed(bytes: &[u8], chunk: usize) -> (Vec<FapFrame>, Result<(), FbaError>) {
    let size = if chunk == 0 { bytes.len().max(1) } else { chunk };
    FbaDecoder::new().decode_chunks(bytes.chunks(size))
}

/// The largest error per FAP kind: `(low-level error / (QP·fap_quant/2) bound violations, largest
/// absolute low-level error, largest weight error)`.
fn errors(input: &[FapFrame], output: &[FapFrame], fap_quant: u8) -> (usize, i64, i64) {
    let mut violations = 0;
    let mut worst = 0i64;
    let mut worst_weight = 0i64;
    let half = i64::from(fap_quant) / 2;
    for (a, b) in input.iter().zip(output) {
        assert_eq!(a.number, b.number);
        assert_eq!(a.mask, b.mask);
        for fap in a.mask.iter().filter(|&n| n >= 3) {
            let qp = i64::from(FAP_TABLE[usize::from(fap) - 1].quant_step);
            let e = (i64::from(a.get(fap).unwrap()) - i64::from(b.get(fap).unwrap())).abs();
            worst = worst.max(e);
            if e > qp * i64::from(fap_quant) / 2 {
                violations += 1;
            }
        }
        if a.mask.contains(1) {
            assert_eq!(
                (a.viseme.select1, a.viseme.select2, a.viseme.def),
                (b.viseme.select1, b.viseme.select2, b.viseme.def)
            );
            worst_weight = worst_weight.max((i64::from(a.viseme.blend) - i64::from(b.viseme.blend)).abs());
        }
        if a.mask.contains(2) {
            let (x, y) = (a.expression, b.expression);
            assert_eq!((x.select1, x.select2, x.init_face, x.def), (y.select1, y.select2, y.init_face, y.def));
            worst_weight = worst_weight.max((i64::from(x.intensity1) - i64::from(y.intensity1)).abs());
            worst_weight = worst_weight.max((i64::from(x.intensity2) - i64::from(y.intensity2)).abs());
        }
    }
    assert!(worst_weight <= half, "weight error {worst_weight} above {half}");
    (violations, worst, worst_weight)
}

#[test]
fn every_sample_round_trips_losslessly() {
    let Some(files) = common::sample_files() else { return };
    for path in files {
        let (frames, fps) = load(&path);
        let bytes = fba::encode(&frames, &options(0, fps)).unwrap();
        let stream = fba::decode(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(stream.fps, fps, "{}", path.display());
        assert_eq!(stream.fap_quant, 0);
        assert_eq!(stream.frames, expected(&frames, fps), "{}", path.display());
    }
}

#[test]
fn quantised_samples_stay_within_half_a_step() {
    let Some(files) = common::sample_files() else { return };
    for path in files {
        let (frames, fps) = load(&path);
        for fap_quant in [1, 4, 8] {
            let bytes = fba::encode(&frames, &options(fap_quant, fps)).unwrap();
            let stream = fba::decode(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(stream.fap_quant, fap_quant);
            assert_eq!(stream.frames.len(), frames.len());
            let (violations, _, _) = errors(&frames, &stream.frames, fap_quant);
            assert_eq!(violations, 0, "{} at fap_quant {fap_quant}", path.display());
        }
    }
}

#[test]
fn byte_at_a_time_equals_whole_on_every_sample() {
    let Some(files) = common::sample_files() else { return };
    for path in files {
        let (frames, fps) = load(&path);
        for fap_quant in [0, 4] {
            let bytes = fba::encode(&frames, &options(fap_quant, fps)).unwrap();
            let whole = feed(&bytes, 0);
            assert!(whole.1.is_ok(), "{}", path.display());
            assert_eq!(feed(&bytes, 1), whole, "{}", path.display());
            assert_eq!(feed(&bytes, 7), whole, "{}", path.display());
        }
    }
}

fn first_xface() -> Option<(Vec<FapFrame>, FrameRate)> {
    common::samples_of("xface").map(|files| load(&files[0]))
}

#[test]
fn every_truncation_fails_the_same_way_however_it_is_fed() {
    let Some((frames, fps)) = first_xface() else {
        return;
    };
    for fap_quant in [0, 4] {
        let bytes = fba::encode(&frames[..12], &options(fap_quant, fps)).unwrap();
        for len in 0..bytes.len() {
            let cut = &bytes[..len];
            let whole = feed(cut, 0);
            assert!(whole.1.is_err(), "a stream cut at {len} of {} must not decode", bytes.len());
            assert_eq!(feed(cut, 1), whole, "cut at {len}");
        }
    }
}

#[test]
fn bit_flips_fail_or_decode_the_same_way_however_fed() {
    let Some((frames, fps)) = first_xface() else {
        return;
    };
    let bytes = fba::encode(&frames[..30], &options(0, fps)).unwrap();
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    let mut failures = 0;
    for _ in 0..200 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let mut damaged = bytes.clone();
        for k in 0..1 + x % 3 {
            let bit = ((x >> (8 * k)) as usize) % (damaged.len() * 8);
            damaged[bit / 8] ^= 0x80 >> (bit % 8);
        }
        let whole = feed(&damaged, 0);
        failures += usize::from(whole.1.is_err());
        assert_eq!(feed(&damaged, 1), whole);
        assert_eq!(feed(&damaged, 13), whole);
    }
    assert!(failures > 0);
}

#[test]
fn garbage_after_the_end_code_is_an_error() {
    let Some((frames, fps)) = first_xface() else {
        return;
    };
    let mut bytes = fba::encode(&frames[..3], &options(0, fps)).unwrap();
    let n = bytes.len() as u64;
    bytes.push(0);
    let e = fba::decode(&bytes).unwrap_err();
    assert_eq!(e.offset, n);
    assert_eq!(feed(&bytes, 1).1, Err(e));
}

/// What quantising buys on the Xface samples (25 fps, 40–50 FAPs a frame), against a published
/// figure. Coarser steps shrink every alphabet, so each file must cost strictly fewer bits at
/// `fap_quant` 1 than lossless and fewer again at 4; and at 4 (every error within 2·QP, checked by
/// `quantised_samples_stay_within_half_a_step`) each file must stay under 5 kbit/s, the rate
/// visage quotes for face animation (`shared/reference/mpeg4-fa.md` §5, "Bit rates"). The figures
/// themselves are in the benchmark's size report (`cargo bench -p fap-codec --bench codec`).
#[test]
fn xface_quantising_pays_and_meets_the_published_rate() {
    let Some(files) = common::samples_of("xface") else { return };
    for path in &files {
        let (frames, fps) = load(path);
        let bits = [0u8, 1, 4].map(|q| fba::encode(&frames, &options(q, fps)).unwrap().len() * 8);
        assert!(bits[1] < bits[0] && bits[2] < bits[1], "{}: bits at fap_quant 0/1/4: {bits:?}", path.display());
        let kbit_per_s = bits[2] as f64 / frames.len() as f64 * fps.as_f64() / 1000.0;
        assert!(kbit_per_s < 5.0, "{}: {kbit_per_s:.2} kbit/s at fap_quant 4", path.display());
    }
}
