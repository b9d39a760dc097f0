//! `cargo bench -p peri-engine`: deforming a 6 000-position model with every FAP set (target 100 µs
//! on one core), composing a 1024×1024 texture with six active PERIs (target 1 ms), rendering a
//! 512×512 frame on one thread (target 6 ms, for a kept `Renderer` drawing a steady-state frame;
//! the one-shot `render` also decodes the texture), and building one PERI.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use fap_codec::FapFrame;
use peri_engine::deform::{DeformationBasis, RegionMap};
use peri_engine::model::synthetic::flat_face;
use peri_engine::peri::builder::{BuildRegion, build_ratio};
use peri_engine::render::{Camera, Lighting, Renderer, render};
use peri_engine::{Blend, Composer, DrawOptions, DrivingFap, Face, Peri, Player, RatioImage, Rect, Texture};

fn skin(w: u32, h: u32) -> Texture {
    let mut t = Texture::filled(w, h, [0, 0, 0]);
    for y in 0..h {
        for x in 0..w {
            t.set(x, y, [(150 + x % 90) as u8, (100 + y % 80) as u8, (80 + (x + y) % 60) as u8]);
        }
    }
    t
}

/// Six regions the size a 1024² face texture gives them: forehead, glabella, two canthi, two dimples.
fn six_peris() -> Vec<Peri> {
    let regions = [
        ("forehead", Rect::new(262, 150, 500, 160), &[31u8, 32, 33, 34, 35, 36][..]),
        ("glabella", Rect::new(452, 300, 120, 100), &[37, 38]),
        ("canthus_l", Rect::new(700, 380, 110, 110), &[41, 59]),
        ("canthus_r", Rect::new(214, 380, 110, 110), &[42, 60]),
        ("dimple_l", Rect::new(640, 640, 90, 120), &[53]),
        ("dimple_r", Rect::new(294, 640, 90, 120), &[54]),
    ];
    regions
        .iter()
        .map(|(name, rect, faps)| {
            let ratios: Vec<f32> = (0..rect.area()).map(|k| 0.6 + (k % 13) as f32 * 0.05).collect();
            let ratio = RatioImage::from_ratios(rect.width, rect.height, &ratios).unwrap();
            let side = name.starts_with("dimple").then(|| ratio.clone());
            let driving = faps.iter().map(|&fap| DrivingFap { fap, sign: 1.0 }).collect();
            Peri::new(name, *rect, ratio, side, driving, 300.0).unwrap()
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    // 77 × 77 cells: 6 084 grid positions plus the feature points.
    let (model, rig) = flat_face(77);
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let mut every = FapFrame::default();
    for n in 3..=68u8 {
        every.set(n, if matches!(n, 48..=50) { 20_000 } else { 150 });
    }
    let mut moved = Vec::new();
    c.bench_function(&format!("deform {} positions, every FAP set", model.mesh.positions.len()), |b| {
        b.iter(|| basis.deform(black_box(&model.mesh.positions), black_box(&every), &mut moved))
    });

    let base = skin(1024, 1024);
    let peris = six_peris();
    let mut frame = FapFrame::default();
    for fap in [31, 32, 33, 34, 35, 36, 37, 38, 41, 42, 53, 54, 59, 60] {
        frame.set(fap, 150);
    }
    frame.set(49, 30_000); // a slight head turn, so both views of the dimples act
    let mut out = base.clone();
    let mut composer = Composer::new();
    c.bench_function("compose 1024x1024, six active PERIs", |b| {
        b.iter(|| composer.compose(black_box(&base), &mut out, &peris, black_box(&frame), Blend::Exponent))
    });
    // The deformed synthetic face, 512 × 512, filling most of the frame.
    let face_texture = skin(512, 512);
    let camera = Camera::facing(glam::Vec3::new(0.0, 4.0, 0.0), 24.0, 0.9);
    basis.deform(&model.mesh.positions, &every, &mut moved);
    // A player renders many frames with one texture: a kept `Renderer` (texture decoded to linear
    // light once, buffers reused, one thread) drawing a steady-state frame. The one-shot `render`
    // function also decodes the 512×512 texture every call.
    let mut renderer = Renderer::new(&face_texture);
    c.bench_function("render 512x512 (Renderer, steady state)", |b| {
        b.iter(|| renderer.render(&model.mesh, black_box(&moved), &camera, &Lighting::default(), (512, 512)))
    });
    c.bench_function("render 512x512 (render(), texture decoded per call)", |b| {
        b.iter(|| render(&model.mesh, black_box(&moved), &face_texture, &camera, &Lighting::default(), (512, 512)))
    });
    let neutral = skin(256, 256);
    let expressive =
        Texture::from_pixels(256, 256, neutral.pixels().iter().map(|p| p.map(|c| c / 2 + 40)).collect()).unwrap();
    let region = BuildRegion { rect: Rect::new(20, 20, 200, 120), keep: vec![Rect::new(80, 60, 80, 30)], ring: 2 };
    c.bench_function("build a 200x120 PERI", |b| {
        b.iter(|| build_ratio(black_box(&neutral), &expressive, &region).unwrap())
    });

    // A whole frame of the default face folder: deform, compose its PERIs, render 512 × 512.
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/faces/james");
    let face = std::sync::Arc::new(Face::load_dir(dir).expect("the default face folder loads"));
    let mut player = Player::new(face).unwrap();
    let mut smile = FapFrame::default();
    for (fap, value) in [(3, 200), (31, 100), (32, 100), (41, 80), (42, 80), (53, 60), (54, 60), (59, 110), (60, 110)] {
        smile.set(fap, value);
    }
    smile.set(49, 15_000);
    let options = DrawOptions::default();
    c.bench_function("play a frame of assets/faces/james with PERIs, 512x512", |b| {
        b.iter(|| player.draw(black_box(&smile), &options))
    });
}

criterion_group!(engine, benches);
criterion_main!(engine);
