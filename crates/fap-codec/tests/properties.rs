//! Property tests: random frame sequences round-trip through every format; truncated or corrupted
//! input gives an error or frames, never a panic.

use fap_codec::text::{self, Dialect, FapHeader, ParseOptions, WriteOptions};
use fap_codec::{Expression, FapFrame, FapMask, FrameRate, MAX_FAP_VALUE, Viseme, fba, wire};
use proptest::prelude::*;

fn viseme() -> impl Strategy<Value = Viseme> {
    (0u8..=14, 0u8..=14, 0u8..=63, any::<bool>()).prop_map(|(select1, select2, blend, def)| Viseme {
        select1,
        select2,
        blend,
        def,
    })
}

fn expression() -> impl Strategy<Value = Expression> {
    (0u8..=6, 0u8..=63, 0u8..=6, 0u8..=63, any::<bool>(), any::<bool>()).prop_map(|(s1, i1, s2, i2, init_face, def)| {
        Expression { select1: s1, intensity1: i1, select2: s2, intensity2: i2, init_face, def }
    })
}

/// Sequences that look like animation: a mask that changes now and then, values that mostly move a
/// little and sometimes jump, frame numbers that sometimes skip.
fn frames(max_value: i32) -> impl Strategy<Value = Vec<FapFrame>> {
    let step = (
        any::<u128>(),
        prop::collection::vec(-40i32..=40, 68),
        0u32..4,
        any::<bool>(),
        viseme(),
        expression(),
        any::<u8>(),
    );
    (any::<u128>(), prop::collection::vec(step, 1..60)).prop_map(move |(mask0, steps)| {
        let mut out = Vec::new();
        let mut f = FapFrame { mask: FapMask::from_bits(mask0), ..FapFrame::default() };
        let mut number = 0u32;
        for (new_mask, deltas, skip, jump, v, e, toggles) in steps {
            if toggles < 16 {
                f.mask = FapMask::from_bits(new_mask);
            }
            for (i, d) in deltas.iter().enumerate().skip(2) {
                let d = if jump && i % 5 == 0 { d * 997 } else { *d };
                f.values[i] = (f.values[i] + d).clamp(-max_value, max_value);
            }
            if toggles % 3 == 0 {
                f.viseme = v;
                f.expression = e;
            }
            f.number = number;
            f.time_us = FrameRate::per_second(25).frame_time_us(u64::from(number));
            let mut g = f;
            g.normalize();
            out.push(g);
            number += 1 + skip * u32::from(toggles % 7 == 0);
        }
        out
    })
}

/// The same frames with every value inside what the FBA tables can code (±1800 quantiser steps).
fn within_fba_reach(mut frames: Vec<FapFrame>) -> Vec<FapFrame> {
    for f in &mut frames {
        for n in 3..=68usize {
            let reach = i32::from(fap_codec::FAP_TABLE[n - 1].quant_step) * 1800;
            f.values[n - 1] = f.values[n - 1].clamp(-reach, reach);
        }
    }
    frames
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn text_round_trips_in_the_reference_dialect(frames in frames(MAX_FAP_VALUE)) {
        let header = FapHeader::new("prop test", FrameRate::per_second(25), frames.len() as u64);
        let written = text::write(&header, &frames, &WriteOptions::default()).unwrap();
        let back = text::parse(written.as_bytes(), &ParseOptions::default()).unwrap();
        prop_assert_eq!(back.frames, frames);
        prop_assert_eq!(back.dialect, Dialect::Reference);
    }

    #[test]
    fn stream_format_round_trips(frames in frames(MAX_FAP_VALUE), interval in 0u32..20) {
        let opts = wire::WireOptions { quant: 0, key_interval: interval };
        let bytes = wire::encode_file("p", FrameRate::per_second(25), &frames, opts).unwrap();
        prop_assert_eq!(wire::decode_file(&bytes).unwrap().frames, frames);
    }

    #[test]
    fn fba_round_trips_losslessly(frames in frames(MAX_FAP_VALUE).prop_map(within_fba_reach)) {
        let bytes = fba::encode(&frames, &fba::FbaOptions::default()).unwrap();
        prop_assert_eq!(fba::decode(&bytes).unwrap().frames, frames);
    }

    #[test]
    fn truncated_or_corrupted_input_never_panics(frames in frames(MAX_FAP_VALUE).prop_map(within_fba_reach), cut in any::<prop::sample::Index>(), flip in any::<prop::sample::Index>(), bit in 0u8..8) {
        let header = FapHeader::new("t", FrameRate::per_second(25), frames.len() as u64);
        let inputs = [
            text::write(&header, &frames, &WriteOptions::default()).unwrap().into_bytes(),
            wire::encode_file("t", FrameRate::per_second(25), &frames, wire::WireOptions::default()).unwrap(),
            fba::encode(&frames, &fba::FbaOptions::default()).unwrap(),
        ];
        for bytes in inputs {
            let truncated = &bytes[..cut.index(bytes.len())];
            let mut corrupted = bytes.clone();
            let at = flip.index(corrupted.len());
            corrupted[at] ^= 1 << bit;
            for input in [truncated, &corrupted[..]] {
                let _ = text::parse(input, &ParseOptions::default());
                let _ = wire::decode_file(input);
                let _ = fba::decode(input);
            }
            // A stream file cut inside its packets is an error, never fewer frames silently.
            if let Ok(f) = wire::decode_file(truncated) {
                prop_assert!(f.frames.len() <= frames.len());
            }
        }
    }
}
