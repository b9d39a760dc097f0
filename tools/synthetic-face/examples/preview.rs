//! Renders the committed synthetic face a few ways into PNGs, to look at:
//! `cargo run -p synthetic-face --release --example preview -- /tmp/face-preview`.
//!
//! Front, head turned ±30°, jaw open (FAP3 = 400), eyes closed, every PERI at full strength (front
//! and turned), and a close-up of the mouth and eyes.
#![forbid(unsafe_code)]

use std::path::PathBuf;

use fap_codec::FapFrame;
use glam::Vec3;
use peri_engine::render::{Camera, Lighting, render};
use peri_engine::{Blend, Composer, Face};

fn main() {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "/tmp/face-preview".into()));
    std::fs::create_dir_all(&out).expect("the output folder");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/faces/synthetic");
    let face = Face::load_dir(&dir).expect("the committed face loads");
    let basis = face.basis().expect("a basis");
    let peris = face.peri_list();
    let close = synthetic_face::close_eyelid_value();
    let mut shots: Vec<(&str, FapFrame, bool, Camera)> = Vec::new();
    let whole = Camera::facing(Vec3::new(0.0, -1.0, 0.0), 75.0, 0.36);
    let near = Camera::facing(Vec3::new(0.0, -2.5, 0.0), 45.0, 0.28);
    let frame = |set: &[(u8, i32)]| {
        let mut f = FapFrame::default();
        for &(n, v) in set {
            f.set(n, v);
        }
        f
    };
    let yaw = 52_360; // 30° in AU
    shots.push(("front", frame(&[]), false, whole));
    shots.push(("yaw_left", frame(&[(49, yaw)]), false, whole));
    shots.push(("yaw_right", frame(&[(49, -yaw)]), false, whole));
    shots.push(("jaw_open", frame(&[(3, 400)]), false, near));
    shots.push(("jaw_open_yaw", frame(&[(3, 400), (49, yaw)]), false, near));
    shots.push(("eyes_closed", frame(&[(19, close), (20, close)]), false, whole));
    shots.push(("blink_1024", frame(&[(19, 1024), (20, 1024)]), false, near));
    // Every PERI at its Fmax: the brows can't be raised and lowered at once, so two frames.
    let mut raise = Vec::new();
    let mut frown = Vec::new();
    for p in &peris {
        let glabella = p.name == "glabella";
        for d in &p.driving {
            let set = if glabella { &mut frown } else { &mut raise };
            set.push((d.fap, (d.sign * p.fmax).round() as i32));
        }
    }
    shots.push(("peris_raise", frame(&raise), true, whole));
    shots.push(("peris_raise_near", frame(&raise), true, near));
    shots.push(("peris_frown_near", frame(&frown), true, near));
    let mut yawed = raise.clone();
    yawed.push((49, yaw));
    shots.push(("peris_raise_yaw", frame(&yawed), true, whole));
    shots.push((
        "smile",
        frame(&[(59, 120), (60, 120), (53, 100), (54, 100), (41, 80), (42, 80), (12, 100), (13, 100)]),
        true,
        whole,
    ));
    shots.push((
        "surprise",
        frame(&[(31, 200), (32, 200), (33, 200), (34, 200), (35, 200), (36, 200), (3, 350), (19, -150), (20, -150)]),
        true,
        whole,
    ));
    let lighting = Lighting::default();
    let mut composer = Composer::new();
    let mut positions = Vec::new();
    let rest = face.model.mesh.positions.clone();
    for (name, f, with_peris, camera) in shots {
        basis.deform(&rest, &f, &mut positions);
        let mut texture = face.texture.clone();
        if with_peris {
            composer.compose(&face.texture, &mut texture, &peris, &f, Blend::Exponent);
        }
        let t0 = std::time::Instant::now();
        let image = render(&face.model.mesh, &positions, &texture, &camera, &lighting, (512, 512));
        let path = out.join(format!("{name}.png"));
        std::fs::write(&path, peri_engine::face::texture_png(&image)).expect("write a preview");
        println!("{} ({:.1} ms)", path.display(), t0.elapsed().as_secs_f64() * 1e3);
    }
    std::fs::write(out.join("texture.png"), peri_engine::face::texture_png(&face.texture)).expect("texture");
}
