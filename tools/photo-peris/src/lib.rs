//! The PERI library from photographs, the way the paper builds them: a neutral and an expressive
//! frame of the same person, each with its 468 MediaPipe landmarks (`tools/assets/landmarks/*.json`,
//! frames in the asset cache), are warped into a face's texture space through the landmarks'
//! partners there (`peri_engine::peri::warp`, over MediaPipe's own triangles); then, per region, the
//! engine's five steps (`build_ratio`) make the ratio image.
//!
//! - [`specs`]: the table of regions (frames, layout, what geometry keeps, driving FAPs, Fmax,
//!   anchors).
//! - [`view`]: where the texture holds the landmarks: one view, or one per photograph of a scan's
//!   atlas; which view each region is built on, its rectangle and anchors there.
//! - [`painted`]: what no photographed pair gives (see `tools/assets/README.md`): forehead furrows
//!   painted on the face's own texture, and the smile creases' side views; `source: synthetic`.
//! - [`lighting`]: the photographed pair's broad shading matched before the ratio, so that only
//!   the skin's detail is left in it.
//! - [`pb`]: MediaPipe's canonical mesh (its triangles) from the npm package's protobuf.
#![forbid(unsafe_code)]

pub mod lighting;
pub mod painted;
pub mod pb;
pub mod specs;
pub mod view;

use std::collections::BTreeMap;
use std::path::Path;

use peri_engine::Texture;
use peri_engine::face::manifest::{DrivingEntry, PeriEntry};
use peri_engine::face::{PeriSource, decode_image, ratio_png};
use peri_engine::peri::builder::{BuildRegion, build_ratio};
use peri_engine::peri::warp::warp;

pub use specs::{SPECS, Spec};
pub use view::{Target, View};

use specs::Origin;
use view::{bbox, layout, rect_of};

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

/// `[[x, y, …], …]` as points, 468 of them, all finite.
pub(crate) fn points_of(value: &serde_json::Value) -> Result<Vec<[f32; 2]>, String> {
    let points: Vec<[f32; 2]> = value
        .as_array()
        .map(|a| {
            a.iter()
                .map(|p| [p[0].as_f64().unwrap_or(f64::NAN) as f32, p[1].as_f64().unwrap_or(f64::NAN) as f32])
                .collect()
        })
        .unwrap_or_default();
    if points.len() != LANDMARKS || points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(format!("expected {LANDMARKS} finite landmarks"));
    }
    Ok(points)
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
        let points = points_of(&doc["landmarks"]).map_err(|e| format!("{}: {e}", json.display()))?;
        Ok(Photo { image, points })
    }
}

/// A built PERI: its manifest entry and its ratio PNGs (`(path in the folder, bytes)`).
#[derive(Clone, Debug)]
pub struct Built {
    /// The entry for `face.json`.
    pub entry: PeriEntry,
    /// `peris/<name>.png`, and `peris/<name>_side.png` when it has a side view.
    pub files: Vec<(String, Vec<u8>)>,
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

/// The small Gaussian both frames of a pair are softened by before the ratio
/// ([`lighting::soften`]), in eye widths.
const DETAIL_SIGMA: f32 = 0.025;

/// How far around a kept contour (eyes, brows, lips) the ratio stays 1, in eye widths.
const KEEP_MARGIN: f32 = 0.12;

/// The width of the Gaussian that separates broad shading from the skin's detail
/// ([`lighting::match_lighting`]), in eye widths.
const LIGHTING_SIGMA: f32 = 0.4;

/// The most a photo PERI may lighten the skin: creases darken, and their ridges catch a little
/// light, but anything brighter is a video frame's glint on oily skin or stubble, which would
/// sparkle on the model.
const MAX_LIGHTEN: f32 = 1.15;

fn cap_lightening(ratio: &peri_engine::peri::RatioImage) -> peri_engine::peri::RatioImage {
    let cap = (MAX_LIGHTEN.log2() * peri_engine::peri::ratio::LOG_SCALE).round() as i16;
    let logs = ratio.logs().iter().map(|&l| l.min(cap)).collect();
    peri_engine::peri::RatioImage::from_logs(ratio.width(), ratio.height(), logs).expect("a smaller log is in range")
}

/// A neutral and an expressive image in texture space, and which pixels both really cover.
struct Pair {
    neutral: Texture,
    expressive: Texture,
    covered: Vec<bool>,
}

/// Builds the whole library ([`SPECS`]) on `target`, the photo PERIs from `photos` over MediaPipe's
/// `triangles`.
pub fn build(target: &Target, photos: &BTreeMap<String, Photo>, triangles: &[[u32; 3]]) -> Result<Vec<Built>, String> {
    target.check()?;
    let size = (target.texture.width(), target.texture.height());
    // Each frame warped onto each view it is needed on, once.
    let mut warped: BTreeMap<(&str, usize), (Texture, Vec<bool>)> = BTreeMap::new();
    let mut out = Vec::new();
    for spec in SPECS {
        for (name, v) in target.placements(spec) {
            let view = &target.views[v];
            let rect =
                layout(spec.layout, view, size).ok_or_else(|| format!("{name}: its region lies outside its view"))?;
            let pair = match spec.origin {
                Origin::Photos(n, e) => {
                    for frame in [n, e] {
                        if let std::collections::btree_map::Entry::Vacant(slot) = warped.entry((frame, v)) {
                            let photo = photos.get(frame).ok_or_else(|| format!("no frame {frame}"))?;
                            let w =
                                warp(&photo.image, &photo.points, &view.points, triangles, size, Some(&target.texture))
                                    .map_err(|e| format!("{frame}: {e}"))?;
                            let mut image = w.image;
                            extend_edges(&mut image, &w.covered, EXTEND);
                            slot.insert((image, w.covered));
                        }
                    }
                    let (neutral, n_cov) = &warped[&(n, v)];
                    let (expressive, e_cov) = &warped[&(e, v)];
                    let covered: Vec<bool> = n_cov.iter().zip(e_cov).map(|(a, b)| *a && *b).collect();
                    let unit = view.eye_width(true).max(view.eye_width(false));
                    let neutral = lighting::soften(neutral, rect, DETAIL_SIGMA * unit);
                    let expressive = lighting::soften(expressive, rect, DETAIL_SIGMA * unit);
                    let expressive =
                        lighting::match_lighting(&neutral, &expressive, &covered, rect, LIGHTING_SIGMA * unit);
                    Pair { neutral, expressive, covered }
                }
                Origin::PaintedForehead => Pair {
                    neutral: target.texture.clone(),
                    expressive: painted::forehead(&target.texture, view, rect),
                    covered: vec![true; (size.0 * size.1) as usize],
                },
            };
            // Keep the contours geometry moves, and whatever a warp did not cover. Contours are
            // grown by KEEP_MARGIN eye widths on every side: lids, lashes and the lip line move with them.
            let margin = KEEP_MARGIN * view.eye_width(true).max(view.eye_width(false));
            let grown = |b: [f32; 4]| [b[0] - margin, b[1] - margin, b[2] + margin, b[3] + margin];
            let mut keep: Vec<_> = spec.keep.iter().map(|set| rect_of(grown(bbox(&view.points, set)), size)).collect();
            for y in rect.y..rect.y + rect.height {
                for x in rect.x..rect.x + rect.width {
                    if !pair.covered[(y * size.0 + x) as usize] {
                        keep.push(peri_engine::Rect::new(x, y, 1, 1));
                    }
                }
            }
            let region = BuildRegion { rect, keep, ring: 2 };
            let mut front =
                build_ratio(&pair.neutral, &pair.expressive, &region).map_err(|e| format!("{name}: {e}"))?;
            if let Origin::Photos(..) = spec.origin {
                front = cap_lightening(&front);
            }
            let anchors = target.anchors(spec, v).ok_or_else(|| {
                format!("{name}: the face has fewer than three of its anchor feature points in its view")
            })?;
            let source = match spec.origin {
                Origin::Photos(..) => PeriSource::Photo,
                Origin::PaintedForehead => PeriSource::Synthetic,
            };
            let mut files = vec![(format!("peris/{name}.png"), ratio_png::encode(&front))];
            let side = spec.side_view.map(|gain| {
                let path = format!("peris/{name}_side.png");
                files.push((path.clone(), ratio_png::encode(&painted::side_view(&front, gain))));
                path
            });
            out.push(Built {
                entry: PeriEntry {
                    name: name.clone(),
                    source,
                    rect: [rect.x, rect.y, rect.width, rect.height],
                    front: files[0].0.clone(),
                    side_source: side
                        .as_ref()
                        .and_then(|_| (source != PeriSource::Synthetic).then_some(PeriSource::Synthetic)),
                    side,
                    driving: spec.driving.iter().map(|&(fap, sign)| DrivingEntry { fap, sign }).collect(),
                    fmax: spec.fmax,
                    anchors,
                },
                files,
            });
        }
    }
    Ok(out)
}

/// Reads every frame the specs name from `frames` and `landmarks`.
pub fn read_photos(frames: &Path, landmarks: &Path) -> Result<BTreeMap<String, Photo>, String> {
    let mut photos = BTreeMap::new();
    for spec in SPECS {
        if let Origin::Photos(n, e) = spec.origin {
            for name in [n, e] {
                if !photos.contains_key(name) {
                    photos.insert(name.to_string(), Photo::read(frames, landmarks, name)?);
                }
            }
        }
    }
    Ok(photos)
}

/// MediaPipe's canonical triangles from the npm slice (a `GeometryPipelineMetadata` protobuf).
pub fn triangles(pb_bytes: &[u8]) -> Result<Vec<[u32; 3]>, String> {
    let mesh = pb::canonical_mesh(pb_bytes)?;
    Ok(mesh.index_buffer.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// A README section on a built library: every PERI, where its images come from, its rectangle,
/// anchors, driving FAPs and Fmax, and why.
pub fn readme_section(built: &[Built]) -> String {
    let spec_of = |name: &str| {
        SPECS.iter().find(|s| name == s.name || name.strip_prefix(s.name).is_some_and(|r| r == "_l" || r == "_r"))
    };
    let mut s = String::new();
    s += "| PERI | source | from | rectangle (texture px) | anchors | driving FAPs | Fmax |\n|---|---|---|---|---|---|---|\n";
    for b in built {
        let e = &b.entry;
        let Some(spec) = spec_of(&e.name) else { continue };
        let from = match spec.origin {
            Origin::Photos(n, x) => format!("{n} → {x}"),
            Origin::PaintedForehead => "furrows painted on this texture".into(),
        };
        let source = match (e.source, e.side_source) {
            (PeriSource::Photo, Some(PeriSource::Synthetic)) => "photo, side view synthetic".to_string(),
            (src, _) if e.side.is_some() => format!("{}, with a side view", src.as_str()),
            (src, _) => src.as_str().to_string(),
        };
        let driving: Vec<String> =
            e.driving.iter().map(|d| format!("{}{}", if d.sign < 0.0 { "−" } else { "+" }, d.fap)).collect();
        let anchors: Vec<&str> = e.anchors.keys().map(String::as_str).collect();
        let [x, y, w, h] = e.rect;
        s += &format!(
            "| `{}` | {source} | {from} | {w}×{h} at ({x}, {y}) | {} | {} | {} |\n",
            e.name,
            anchors.join(", "),
            driving.join(", "),
            e.fmax
        );
    }
    s += "\n";
    for spec in SPECS {
        s += &format!("- **{}**: {}\n", spec.name, spec.why);
    }
    s
}
