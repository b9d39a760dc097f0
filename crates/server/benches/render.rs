//! `cargo bench -p facecast-server --bench render`: what one image costs a `frame` or `texture`
//! renderer with the default face (james) — a 512² frame drawn and encoded as JPEG (the
//! `frame` mode's default format), WebP and PNG; the JPEG encoding alone, with `jpeg-encoder`
//! (what the server uses) against `image`'s encoder; and a texture patch (the changed rectangles
//! of a smile) as JPEG. One thread, as on the server's blocking pool. Figures: docs/benchmarks.md.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use facecast_protocol::ImageFormat;
use facecast_server::{RenderMode, RenderSettings, StreamRenderer, crop_rgb, encode_rgb};
use fap_codec::FapFrame;
use image::ImageEncoder;
use peri_engine::{DrawOptions, Face, Player, Rect};

fn james() -> Arc<Face> {
    Arc::new(Face::load_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/faces/james")).unwrap())
}

fn smile(step: i32) -> FapFrame {
    let mut f = FapFrame::default();
    for (fap, v) in [(3, 200), (41, 80), (42, 80), (53, 60), (54, 60), (59, 110), (60, 110)] {
        f.set(fap, v * step / 4);
    }
    f
}

fn bench(c: &mut Criterion) {
    let face = james();
    for format in [ImageFormat::Jpeg, ImageFormat::Webp, ImageFormat::Png] {
        let settings = RenderSettings { mode: RenderMode::Frame { size: 512, fps: None }, format };
        let mut r = StreamRenderer::new(1, face.clone(), settings, 85).unwrap();
        let mut step = 0;
        c.bench_function(&format!("frame 512² drawn + {}", format.as_str()), |b| {
            b.iter(|| {
                step = (step + 1) % 5;
                black_box(r.render(&smile(step), true).unwrap())
            })
        });
    }
    let mut player = Player::new(face.clone()).unwrap();
    c.bench_function("frame 512² drawn only", |b| {
        b.iter(|| black_box(player.draw(&smile(2), &DrawOptions::default())))
    });
    let drawn = player.draw(&smile(2), &DrawOptions::default());
    let rgb = crop_rgb(&drawn, Rect::new(0, 0, 512, 512));
    c.bench_function("jpeg 512² jpeg-encoder", |b| {
        b.iter(|| {
            let mut out = Vec::new();
            encode_rgb(&rgb, 512, 512, ImageFormat::Jpeg, 85, &mut out).unwrap();
            black_box(out)
        })
    });
    c.bench_function("jpeg 512² image's JpegEncoder", |b| {
        b.iter(|| {
            let mut out = Vec::new();
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 85)
                .write_image(&rgb, 512, 512, image::ExtendedColorType::Rgb8)
                .unwrap();
            black_box(out)
        })
    });
    let settings = RenderSettings { mode: RenderMode::Texture, format: ImageFormat::Jpeg };
    let mut t = StreamRenderer::new(1, face, settings, 85).unwrap();
    t.render(&FapFrame::default(), true).unwrap();
    let mut step = 0;
    c.bench_function("texture patches of a changing smile, jpeg", |b| {
        b.iter(|| {
            step = step % 4 + 1;
            black_box(t.render(&smile(step), false).unwrap())
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
