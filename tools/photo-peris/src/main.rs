//! `photo-peris`: the steps of the photo PERI pipeline that need a face model (the landmarking
//! itself runs in Python, `tools/assets/landmarks.py --image`).
//!
//! ```text
//! photo-peris render FACE_DIR OUT.png SIZE          # the neutral face, front on, to landmark
//! photo-peris uv FACE_DIR LANDMARKS.json SIZE OUT.json
//!                                                   # where those landmarks lie in the texture
//! photo-peris build FACE_DIR CACHE VIEW.json...     # build the library into FACE_DIR
//! ```
//! `render` and `uv` must use the same SIZE: `uv` picks each landmark's pixel on the same render.
//! A VIEW is where the texture holds the landmarks: `uv`'s output, or for a texture that is an atlas
//! of photographs, `tools/assets/landmarks.py --image TEXTURE --crop X,Y,W,H` run on each of them.
//! The frame pairs' landmarks are read from `tools/assets/landmarks/`.
#![forbid(unsafe_code)]

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use fap_codec::FapFrame;
use peri_engine::face::{MANIFEST, Manifest};
use peri_engine::render::pick::pick_uv;
use peri_engine::{DrawOptions, Face, Player};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["render", face, out, size] => render(Path::new(face), Path::new(out), size),
        ["uv", face, landmarks, size, out] => uv(Path::new(face), Path::new(landmarks), size, Path::new(out)),
        ["build", face, cache, views @ ..] if !views.is_empty() => {
            build(Path::new(face), Path::new(cache), views, &default_landmarks())
        }
        _ => Err("usage: photo-peris render FACE_DIR OUT.png SIZE | uv FACE_DIR LANDMARKS.json SIZE OUT.json | \
                  build FACE_DIR CACHE VIEW.json..."
            .into()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("photo-peris: {e}");
            ExitCode::from(2)
        }
    }
}

/// How far (render pixels) a landmark may lie off the mesh.
const PICK_REACH: usize = 8;

fn default_landmarks() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/landmarks")
}

fn size_of(text: &str) -> Result<u32, String> {
    text.parse()
        .ok()
        .filter(|s| (64..=4096).contains(s))
        .ok_or_else(|| format!("expected a size in 64..=4096, found '{text}'"))
}

fn player(face: &Path) -> Result<Player, String> {
    let face = Face::load_dir(face).map_err(|e| e.to_string())?;
    Player::new(Arc::new(face)).map_err(|e| e.to_string())
}

fn render(face: &Path, out: &Path, size: &str) -> Result<(), String> {
    let size = size_of(size)?;
    let mut p = player(face)?;
    let options = DrawOptions { size: (size, size), peris: false, ..DrawOptions::default() };
    let image = p.draw(&FapFrame::default(), &options);
    std::fs::write(out, peri_engine::face::texture_png(&image)).map_err(|e| format!("{}: {e}", out.display()))
}

fn uv(face: &Path, landmarks: &Path, size: &str, out: &Path) -> Result<(), String> {
    let size = size_of(size)?;
    let p = player(face)?;
    let text = std::fs::read_to_string(landmarks).map_err(|e| format!("{}: {e}", landmarks.display()))?;
    let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", landmarks.display()))?;
    let marks = doc["landmarks"].as_array().ok_or_else(|| format!("{}: no landmarks", landmarks.display()))?;
    let f = p.face();
    let (tw, th) = (f.texture.width() as f32, f.texture.height() as f32);
    let mut points = Vec::with_capacity(marks.len());
    for (i, m) in marks.iter().enumerate() {
        let at = [m[0].as_f64().unwrap_or(f64::NAN) as f32, m[1].as_f64().unwrap_or(f64::NAN) as f32];
        // A landmark on the face's outline may land a pixel or two off the mesh: take the nearest
        // point of it within PICK_REACH pixels (rings of growing radius, in a fixed order).
        let pick = |q: [f32; 2]| pick_uv(&f.model.mesh, &f.model.mesh.positions, &p.camera(), (size, size), q);
        let uv = (0..=PICK_REACH)
            .find_map(|r| {
                let r = r as f32;
                let ring: Vec<[f32; 2]> = if r == 0.0 {
                    vec![at]
                } else {
                    (0..16)
                        .map(|k| {
                            let a = k as f32 * std::f32::consts::TAU / 16.0;
                            [at[0] + r * a.cos(), at[1] + r * a.sin()]
                        })
                        .collect()
                };
                ring.into_iter().find_map(pick)
            })
            .ok_or_else(|| format!("landmark {i} at ({}, {}) falls on no part of the face", at[0], at[1]))?;
        // Texture pixels, rounded to 1/100 so that the file is stable.
        let round = |v: f32| (f64::from(v) * 100.0).round() / 100.0;
        points.push([round(uv.x * tw), round((1.0 - uv.y) * th)]);
    }
    let json = serde_json::json!({
        "face": f.manifest.name,
        "render_size": size,
        "from": landmarks.file_name().map(|n| n.to_string_lossy().into_owned()),
        "landmarks": points,
    });
    std::fs::write(out, serde_json::to_string(&json).map_err(|e| e.to_string())? + "\n")
        .map_err(|e| format!("{}: {e}", out.display()))
}

fn build(face_dir: &Path, cache: &Path, views: &[&str], landmarks: &Path) -> Result<(), String> {
    let face = Face::load_dir(face_dir).map_err(|e| e.to_string())?;
    let size = (face.texture.width(), face.texture.height());
    let views = views.iter().map(|v| photo_peris::View::read(Path::new(v), size)).collect::<Result<Vec<_>, _>>()?;
    let feature_points = face.model.feature_points.keys().filter_map(|&p| Some((p, face.texture_point(p)?))).collect();
    let target = photo_peris::Target { texture: face.texture.clone(), views, feature_points };
    let photos = photo_peris::read_photos(&cache.join("frames"), landmarks)?;
    let pb = cache.join("geometry_pipeline_metadata_landmarks.binarypb");
    let mesh = std::fs::read(&pb).map_err(|e| format!("{}: {e}", pb.display()))?;
    let built = photo_peris::build(&target, &photos, &photo_peris::triangles(&mesh)?)?;
    let manifest_path = face_dir.join(MANIFEST);
    let text = std::fs::read_to_string(&manifest_path).map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    let mut manifest: Manifest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    std::fs::create_dir_all(face_dir.join("peris")).map_err(|e| e.to_string())?;
    for b in built {
        for (path, bytes) in &b.files {
            std::fs::write(face_dir.join(path), bytes).map_err(|e| e.to_string())?;
        }
        manifest.peris.retain(|p| p.name != b.entry.name);
        println!("built {} ({})", b.entry.name, b.entry.front);
        manifest.peris.push(b.entry);
    }
    std::fs::write(&manifest_path, manifest.to_json()).map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    Face::load_dir(face_dir).map_err(|e| format!("the face no longer loads: {e}"))?;
    Ok(())
}
