//! PERIs from photographs, the way the paper builds them: a neutral and an expressive frame of the
//! same person, each with its 468 MediaPipe landmarks (`tools/assets/landmarks/*.json`, frames in
//! the asset cache), are warped into a face's texture space through the landmarks' partners there
//! (`peri_engine::peri::warp`, over MediaPipe's own triangles); then, per region, the engine's
//! five steps (`build_ratio`) make the ratio image. The regions, their frame pairs, what geometry
//! keeps (lips, eyes), driving FAPs and Fmax are the table [`SPECS`].
//!
//! Only regions with a real photographed pair are built (see `tools/assets/README.md`): the
//! glabella, the crow's feet and the smile creases. The surprise forehead and the side-view
//! dimple have no real pair and are not made here.
#![forbid(unsafe_code)]

pub mod pb;

use std::collections::BTreeMap;
use std::path::Path;

use fap_codec::FeaturePoint;
use peri_engine::face::manifest::{DrivingEntry, PeriEntry};
use peri_engine::face::{PeriSource, decode_image, ratio_png};
use peri_engine::peri::builder::{BuildRegion, build_ratio};
use peri_engine::peri::warp::warp;
use peri_engine::{Rect, Texture};

/// MediaPipe's landmark count.
pub const LANDMARKS: usize = 468;

/// A photographed frame and its landmarks (pixels, top-left origin).
#[derive(Clone, Debug)]
pub struct Photo {
    /// The frame.
    pub image: Texture,
    /// Its 468 landmarks.
    pub points: Vec<[f32; 2]>,
}

impl Photo {
    /// Reads `FRAMES/<name>.png` and `LANDMARKS/<name>.json`.
    pub fn read(frames: &Path, landmarks: &Path, name: &str) -> Result<Photo, String> {
        let png = frames.join(format!("{name}.png"));
        let bytes = std::fs::read(&png).map_err(|e| format!("{}: {e}", png.display()))?;
        let image = decode_image(&bytes).map_err(|e| format!("{}: {e}", png.display()))?;
        let json = landmarks.join(format!("{name}.json"));
        let text = std::fs::read_to_string(&json).map_err(|e| format!("{}: {e}", json.display()))?;
        let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", json.display()))?;
        let points: Vec<[f32; 2]> = doc["landmarks"]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|p| [p[0].as_f64().unwrap_or(f64::NAN) as f32, p[1].as_f64().unwrap_or(f64::NAN) as f32])
                    .collect()
            })
            .unwrap_or_default();
        if points.len() != LANDMARKS || points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(format!("{}: expected {LANDMARKS} finite landmarks", json.display()));
        }
        Ok(Photo { image, points })
    }
}

/// Landmark sets the specs use (MediaPipe indices).
mod marks {
    /// The outer lip contour.
    pub const LIPS: &[usize] =
        &[61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146];
    /// The face's left eye contour (image right), and its right one.
    pub const EYE_L: &[usize] = &[263, 249, 390, 373, 374, 380, 381, 382, 362, 398, 384, 385, 386, 387, 388, 466];
    /// The face's right eye contour.
    pub const EYE_R: &[usize] = &[33, 7, 163, 144, 145, 153, 154, 155, 133, 173, 157, 158, 159, 160, 161, 246];
    /// The face's left brow, and its right one.
    pub const BROW_L: &[usize] = &[276, 283, 282, 295, 285, 300, 293, 334, 296, 336];
    /// The face's right brow.
    pub const BROW_R: &[usize] = &[46, 53, 52, 65, 55, 70, 63, 105, 66, 107];
    /// The inner ends of the brows and the bridge of the nose between them.
    pub const GLABELLA: &[usize] = &[55, 285, 8, 9, 168];
}

/// Corner landmarks on the face's left (its left eye's outer corner, its left lip corner).
const LEFT_CORNERS: [usize; 2] = [263, 291];

/// How a region's rectangle is laid out around its landmarks.
#[derive(Clone, Copy, Debug)]
enum Layout {
    /// The landmarks' box, grown by this share of its size on every side.
    Around(&'static [usize], f32),
    /// Beside a corner landmark, away from the face's middle: `(corner, width, height, shift)` in
    /// units of the width of the eye on that side (corner to corner).
    Beside(usize, f32, f32, f32),
}

/// One photo PERI.
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    /// Its name.
    pub name: &'static str,
    /// Neutral and expressive frames (names in `tools/assets/landmarks/`).
    pub pair: (&'static str, &'static str),
    layout: Layout,
    /// Contours geometry already shows there, kept at ratio 1.
    keep: &'static [&'static [usize]],
    /// Signed driving FAPs.
    pub driving: &'static [(u8, f32)],
    /// Fmax, FAP units.
    pub fmax: f32,
    /// Anchor feature points in order of preference: the first three the target face has are used.
    pub anchors: &'static [(u8, u8)],
}

/// The photo PERIs, with why each FAP drives it in `assets/faces/*/README.md`.
pub const SPECS: &[Spec] = &[
    Spec {
        name: "glabella",
        pair: ("wolfgang-0", "wolfgang-20"),
        layout: Layout::Around(marks::GLABELLA, 0.3),
        keep: &[marks::EYE_L, marks::EYE_R, marks::BROW_L, marks::BROW_R],
        driving: &[(31, -1.0), (32, -1.0), (37, 1.0), (38, 1.0)],
        fmax: 80.0,
        anchors: &[(4, 1), (4, 2), (9, 15), (3, 1), (3, 2)],
    },
    Spec {
        name: "canthus_l",
        pair: ("single_face-9", "single_face-40"),
        layout: Layout::Beside(263, 0.92, 1.03, -0.11),
        keep: &[marks::EYE_L],
        driving: &[(41, 1.0), (59, 1.0)],
        fmax: 100.0,
        anchors: &[(3, 7), (3, 11), (4, 5), (3, 1), (3, 3)],
    },
    Spec {
        name: "canthus_r",
        pair: ("single_face-9", "single_face-40"),
        layout: Layout::Beside(33, 0.92, 1.03, -0.11),
        keep: &[marks::EYE_R],
        driving: &[(42, 1.0), (60, 1.0)],
        fmax: 100.0,
        anchors: &[(3, 8), (3, 12), (4, 6), (3, 2), (3, 4)],
    },
    Spec {
        name: "dimple_l",
        pair: ("single_face-9", "single_face-40"),
        layout: Layout::Beside(291, 1.03, 1.83, 0.34),
        keep: &[marks::LIPS],
        driving: &[(59, 1.0), (53, 1.0)],
        fmax: 110.0,
        anchors: &[(8, 3), (8, 1), (9, 15)],
    },
    Spec {
        name: "dimple_r",
        pair: ("single_face-9", "single_face-40"),
        layout: Layout::Beside(61, 1.03, 1.83, 0.34),
        keep: &[marks::LIPS],
        driving: &[(60, 1.0), (54, 1.0)],
        fmax: 110.0,
        anchors: &[(8, 4), (8, 1), (9, 15)],
    },
];

/// Where the face's texture holds MediaPipe's landmarks, and its feature points there.
#[derive(Clone, Debug)]
pub struct Target {
    /// The texture (its size; its pixels show where the warp leaves a gap).
    pub texture: Texture,
    /// The 468 landmarks' positions in the texture, pixels.
    pub points: Vec<[f32; 2]>,
    /// Feature point → its position in the texture, pixels.
    pub feature_points: BTreeMap<FeaturePoint, [f32; 2]>,
}

/// A built PERI: its manifest entry and its ratio PNG.
#[derive(Clone, Debug)]
pub struct Built {
    /// The entry for `face.json`.
    pub entry: PeriEntry,
    /// `peris/<name>.png`.
    pub png: Vec<u8>,
}

fn bbox(points: &[[f32; 2]], set: &[usize]) -> [f32; 4] {
    let mut b = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
    for &i in set {
        let p = points[i];
        b = [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])];
    }
    b
}

fn rect_of(b: [f32; 4], size: (u32, u32)) -> Rect {
    let x0 = b[0].floor().clamp(0.0, size.0 as f32 - 1.0) as u32;
    let y0 = b[1].floor().clamp(0.0, size.1 as f32 - 1.0) as u32;
    let x1 = (b[2].ceil().clamp(0.0, size.0 as f32) as u32).max(x0 + 1);
    let y1 = (b[3].ceil().clamp(0.0, size.1 as f32) as u32).max(y0 + 1);
    Rect::new(x0, y0, x1 - x0, y1 - y0)
}

fn layout(spec: &Spec, t: &Target) -> Rect {
    let size = (t.texture.width(), t.texture.height());
    let b = match spec.layout {
        Layout::Around(set, grow) => {
            let b = bbox(&t.points, set);
            let (gx, gy) = ((b[2] - b[0]) * grow, (b[3] - b[1]) * grow);
            [b[0] - gx, b[1] - gy, b[2] + gx, b[3] + gy]
        }
        Layout::Beside(corner, w, h, shift) => {
            // Units and "outward" come from the eye on the corner's side, inner to outer corner, so
            // that nothing is measured across the face's middle (a texture may be split there).
            let (outer, inner) = if LEFT_CORNERS.contains(&corner) { (263, 362) } else { (33, 133) };
            let (o, i) = (t.points[outer], t.points[inner]);
            let unit = ((o[0] - i[0]).powi(2) + (o[1] - i[1]).powi(2)).sqrt();
            let out = if o[0] >= i[0] { 1.0 } else { -1.0 };
            let c = t.points[corner];
            let cx = c[0] + out * (shift + w / 2.0) * unit;
            [cx - w * unit / 2.0, c[1] - h * unit / 2.0, cx + w * unit / 2.0, c[1] + h * unit / 2.0]
        }
    };
    rect_of(b, size)
}

/// How far (pixels) the warped photo is continued past the landmarks' hull: the builder smooths the
/// neutral image next to the kept, uncovered pixels, and a continued photo there keeps the hull's
/// edge from showing in the ratio.
const EXTEND: usize = 8;

/// Continues `image` past its covered pixels: each uncovered pixel next to a covered (or already
/// continued) one takes the mean of those neighbours, `steps` rings deep, in a fixed order.
fn extend_edges(image: &mut Texture, covered: &[bool], steps: usize) {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let mut done = covered.to_vec();
    for _ in 0..steps {
        let mut next = done.clone();
        let mut updates = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if done[y * w + x] {
                    continue;
                }
                let mut sum = [0u32; 3];
                let mut n = 0;
                for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 || !done[ny as usize * w + nx as usize] {
                        continue;
                    }
                    let p = image.get(nx as u32, ny as u32);
                    (0..3).for_each(|k| sum[k] += u32::from(p[k]));
                    n += 1;
                }
                if n > 0 {
                    updates.push((x as u32, y as u32, sum.map(|v| ((v + n / 2) / n) as u8)));
                    next[y * w + x] = true;
                }
            }
        }
        for (x, y, c) in updates {
            image.set(x, y, c);
        }
        done = next;
    }
}

/// Builds every spec whose frames are in `photos`, on `target`, over MediaPipe's `triangles`.
pub fn build(target: &Target, photos: &BTreeMap<String, Photo>, triangles: &[[u32; 3]]) -> Result<Vec<Built>, String> {
    if target.points.len() != LANDMARKS {
        return Err(format!("the target has {} landmark points, expected {LANDMARKS}", target.points.len()));
    }
    let size = (target.texture.width(), target.texture.height());
    let mut warped: BTreeMap<&str, (Texture, Vec<bool>)> = BTreeMap::new();
    let mut out = Vec::new();
    for spec in SPECS {
        for name in [spec.pair.0, spec.pair.1] {
            if !warped.contains_key(name) {
                let photo = photos.get(name).ok_or_else(|| format!("no frame {name}"))?;
                let w = warp(&photo.image, &photo.points, &target.points, triangles, size, Some(&target.texture))
                    .map_err(|e| format!("{name}: {e}"))?;
                let mut image = w.image;
                extend_edges(&mut image, &w.covered, EXTEND);
                warped.insert(name, (image, w.covered));
            }
        }
        let rect = layout(spec, target);
        let (neutral, n_cov) = &warped[spec.pair.0];
        let (expressive, e_cov) = &warped[spec.pair.1];
        // Keep the contours geometry moves, and whatever a warp did not cover.
        // Contours are grown by a quarter of their size: lids, lashes and the lip line move with them.
        let grown = |b: [f32; 4]| {
            let (gx, gy) = ((b[2] - b[0]) * 0.25, (b[3] - b[1]) * 0.25);
            [b[0] - gx, b[1] - gy, b[2] + gx, b[3] + gy]
        };
        let mut keep: Vec<Rect> = spec.keep.iter().map(|set| rect_of(grown(bbox(&target.points, set)), size)).collect();
        for y in rect.y..rect.y + rect.height {
            for x in rect.x..rect.x + rect.width {
                let k = (y * size.0 + x) as usize;
                if !(n_cov[k] && e_cov[k]) {
                    keep.push(Rect::new(x, y, 1, 1));
                }
            }
        }
        let region = BuildRegion { rect, keep, ring: 2 };
        let ratio = build_ratio(neutral, expressive, &region).map_err(|e| format!("{}: {e}", spec.name))?;
        let anchors: BTreeMap<String, [f32; 2]> = spec
            .anchors
            .iter()
            .filter_map(|&(g, i)| {
                let p = FeaturePoint::new(g, i);
                target.feature_points.get(&p).map(|at| (p.to_string(), *at))
            })
            .take(3)
            .collect();
        if anchors.len() < 3 {
            return Err(format!("{}: the face has fewer than three of its anchor feature points", spec.name));
        }
        out.push(Built {
            entry: PeriEntry {
                name: spec.name.into(),
                source: PeriSource::Photo,
                rect: [rect.x, rect.y, rect.width, rect.height],
                front: format!("peris/{}.png", spec.name),
                side: None,
                driving: spec.driving.iter().map(|&(fap, sign)| DrivingEntry { fap, sign }).collect(),
                fmax: spec.fmax,
                anchors,
            },
            png: ratio_png::encode(&ratio),
        });
    }
    Ok(out)
}

/// Reads every frame the specs name from `frames` and `landmarks`.
pub fn read_photos(frames: &Path, landmarks: &Path) -> Result<BTreeMap<String, Photo>, String> {
    let mut photos = BTreeMap::new();
    for spec in SPECS {
        for name in [spec.pair.0, spec.pair.1] {
            if !photos.contains_key(name) {
                photos.insert(name.to_string(), Photo::read(frames, landmarks, name)?);
            }
        }
    }
    Ok(photos)
}
