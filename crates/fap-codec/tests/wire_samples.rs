//! The stream format on the real sample files: exact round trips and the bit rate it promises.

mod common;

use fap_codec::text::{self, ParseOptions};
use fap_codec::wire::{self, WireOptions};

fn bits_per_frame(file: &text::FapFile, options: WireOptions) -> f64 {
    let bytes = wire::encode_file(&file.header.name, file.header.fps, &file.frames, options).unwrap();
    let decoded = wire::decode_file(&bytes).unwrap();
    let payload: usize = decoded.packet_sizes.iter().sum();
    payload as f64 * 8.0 / file.frames.len() as f64
}

#[test]
fn every_sample_round_trips_losslessly() {
    let Some(files) = common::sample_files() else { return };
    for path in files {
        let file = text::parse(&std::fs::read(&path).unwrap(), &ParseOptions::default()).unwrap();
        let bytes =
            wire::encode_file(&file.header.name, file.header.fps, &file.frames, WireOptions::default()).unwrap();
        let back = wire::decode_file(&bytes).unwrap();
        assert_eq!(back.frames, file.frames, "{}", path.display());
        assert_eq!(back.name, file.header.name);
        assert_eq!(back.fps, file.header.fps);
    }
}

#[test]
fn xface_samples_average_at_most_140_bits_per_frame() {
    let Some(files) = common::samples_of("xface") else { return };
    let mut total = 0.0;
    for path in &files {
        let file = text::parse(&std::fs::read(path).unwrap(), &ParseOptions::default()).unwrap();
        let b = bits_per_frame(&file, WireOptions::default());
        eprintln!("{}: {b:.1} bits/frame", path.display());
        total += b;
    }
    let mean = total / files.len() as f64;
    eprintln!("mean {mean:.1} bits/frame");
    assert!(mean <= 140.0, "mean {mean:.1} bits/frame");
}
