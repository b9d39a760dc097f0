//! `cargo bench -p fap-codec`: text parsing throughput, stream-format and FBA encode/decode speed on
//! the Xface samples, preceded by a size report (bits per frame, lossless and quantised, with the
//! largest error) that `docs/benchmarks.md` quotes.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fap_codec::text::{self, ParseOptions};
use fap_codec::wire::{WireDecoder, WireEncoder, WireOptions};
use fap_codec::{FAP_TABLE, FapFrame, FrameRate, fba};

struct Sample {
    name: String,
    bytes: Vec<u8>,
    frames: Vec<FapFrame>,
    fps: FrameRate,
}

fn samples() -> Vec<Sample> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/samples/fap/xface"));
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|e| e == "fap")).collect()
        })
        .unwrap_or_default();
    paths.sort();
    if paths.is_empty() {
        // A folder that is there but yields nothing is a mistake; an absent one is a plain clone.
        assert!(!dir.exists(), "{}: the folder exists but holds no .fap file", dir.display());
        eprintln!("note: {} is absent; the benchmarks need the Xface samples", dir.display());
    }
    paths
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            let file = text::parse(&bytes, &ParseOptions::default()).unwrap();
            Sample {
                name: p.file_name().unwrap().to_string_lossy().into_owned(),
                bytes,
                fps: file.header.fps,
                frames: file.frames,
            }
        })
        .collect()
}

fn wire_packets(s: &Sample, quant: u8) -> Vec<Vec<u8>> {
    let mut e = WireEncoder::new(s.fps, WireOptions { quant, ..WireOptions::default() }).unwrap();
    s.frames.iter().map(|f| e.encode(f).unwrap()).collect()
}

fn max_error(a: &[FapFrame], b: &[FapFrame]) -> i64 {
    let mut worst = 0;
    for (x, y) in a.iter().zip(b) {
        for n in x.mask.iter().filter(|&n| n >= 3) {
            let i = usize::from(n) - 1;
            worst = worst.max((i64::from(x.values[i]) - i64::from(y.values[i])).abs());
        }
    }
    worst
}

/// The bits per frame of each format on each sample, and the largest error of the lossy ones.
fn size_report(samples: &[Sample]) {
    const FBA_QUANTS: [u8; 3] = [0, 1, 4];
    const WIRE_QUANTS: [u8; 4] = [0, 1, 2, 4];
    eprintln!("size report (bits/frame; Xface samples)");
    eprintln!(
        "{:<14} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "file", "text", "fba q0", "fba q1", "fba q4", "wire q0", "wire q1", "wire q2", "wire q4"
    );
    let mut sums = [0.0f64; 8];
    let mut fba_errors = [0i64; 3];
    let mut wire_errors = [0i64; 4];
    for s in samples {
        let n = s.frames.len() as f64;
        let mut row = vec![s.bytes.len() as f64 * 8.0 / n];
        for (k, q) in FBA_QUANTS.into_iter().enumerate() {
            let opts = fba::FbaOptions { fps: s.fps, fap_quant: q, ..fba::FbaOptions::default() };
            let bytes = fba::encode(&s.frames, &opts).unwrap();
            row.push(bytes.len() as f64 * 8.0 / n);
            let back = fba::decode(&bytes).unwrap().frames;
            fba_errors[k] = fba_errors[k].max(max_error(&s.frames, &back));
        }
        for (k, q) in WIRE_QUANTS.into_iter().enumerate() {
            let packets = wire_packets(s, q);
            let total: usize = packets.iter().map(Vec::len).sum();
            row.push(total as f64 * 8.0 / n);
            let mut d = WireDecoder::new();
            let back: Vec<FapFrame> = packets.iter().map(|p| d.decode(p).unwrap()).collect();
            wire_errors[k] = wire_errors[k].max(max_error(&s.frames, &back));
        }
        for (sum, v) in sums.iter_mut().zip(&row) {
            *sum += v;
        }
        print_row(&s.name, &row);
    }
    let k = samples.len().max(1) as f64;
    print_row("mean", &sums.map(|v| v / k));
    let mean_kbit = |bits: f64| bits * samples[0].fps.as_f64() / 1000.0;
    eprintln!(
        "mean kbit/s at {} fps: fba q0/q1/q4 {:.2} / {:.2} / {:.2}, wire q0 {:.2}",
        samples[0].fps,
        mean_kbit(sums[1] / k),
        mean_kbit(sums[2] / k),
        mean_kbit(sums[3] / k),
        mean_kbit(sums[4] / k)
    );
    eprintln!(
        "largest error, fba q0/q1/q4: {} / {} / {}; wire q0/q1/q2/q4: {} / {} / {} / {} FAP units \
         (QP steps: open_jaw {}, head rotation {})",
        fba_errors[0],
        fba_errors[1],
        fba_errors[2],
        wire_errors[0],
        wire_errors[1],
        wire_errors[2],
        wire_errors[3],
        FAP_TABLE[2].quant_step,
        FAP_TABLE[47].quant_step
    );
}

fn print_row(name: &str, row: &[f64]) {
    let cells: String =
        row.iter().enumerate().map(|(i, v)| format!(" {v:>w$.1}", w = if i == 0 { 8 } else { 9 })).collect();
    eprintln!("{name:<14}{cells}");
}

fn benches(c: &mut Criterion) {
    let samples = samples();
    if samples.is_empty() {
        return;
    }
    size_report(&samples);
    let all_bytes: usize = samples.iter().map(|s| s.bytes.len()).sum();
    let all_frames: usize = samples.iter().map(|s| s.frames.len()).sum();

    let mut g = c.benchmark_group("text");
    g.throughput(Throughput::Bytes(all_bytes as u64));
    g.bench_function("parse xface samples", |b| {
        b.iter(|| {
            for s in &samples {
                black_box(text::parse(black_box(&s.bytes), &ParseOptions::default()).unwrap());
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("wire");
    g.throughput(Throughput::Elements(all_frames as u64));
    g.bench_function("encode lossless", |b| {
        b.iter(|| {
            for s in &samples {
                let mut e = WireEncoder::new(s.fps, WireOptions::default()).unwrap();
                for f in &s.frames {
                    black_box(e.encode(black_box(f)).unwrap());
                }
            }
        })
    });
    g.bench_function("encode_into lossless (one reused buffer)", |b| {
        let mut packet = Vec::with_capacity(256);
        b.iter(|| {
            for s in &samples {
                let mut e = WireEncoder::new(s.fps, WireOptions::default()).unwrap();
                for f in &s.frames {
                    e.encode_into(black_box(f), &mut packet).unwrap();
                    black_box(&packet);
                }
            }
        })
    });
    let packets: Vec<Vec<Vec<u8>>> = samples.iter().map(|s| wire_packets(s, 0)).collect();
    g.bench_function("decode lossless", |b| {
        b.iter(|| {
            for ps in &packets {
                let mut d = WireDecoder::new();
                for p in ps {
                    black_box(d.decode(black_box(p)).unwrap());
                }
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("fba");
    g.throughput(Throughput::Elements(all_frames as u64));
    let opts: Vec<fba::FbaOptions> =
        samples.iter().map(|s| fba::FbaOptions { fps: s.fps, ..fba::FbaOptions::default() }).collect();
    g.bench_function("encode lossless", |b| {
        b.iter(|| {
            for (s, o) in samples.iter().zip(&opts) {
                black_box(fba::encode(black_box(&s.frames), o).unwrap());
            }
        })
    });
    let streams: Vec<Vec<u8>> = samples.iter().zip(&opts).map(|(s, o)| fba::encode(&s.frames, o).unwrap()).collect();
    g.bench_function("decode lossless", |b| {
        b.iter(|| {
            for bytes in &streams {
                black_box(fba::decode(black_box(bytes)).unwrap());
            }
        })
    });
    g.finish();
}

criterion_group!(codec, benches);
criterion_main!(codec);
