//! Builds `assets/faces/mediapipe`: MediaPipe's canonical face mesh (468 vertices) as a facecast
//! face folder, its texture cut from a photograph through the photograph's 468 MediaPipe landmarks
//! (landmark *i* is vertex *i*, so vertex *i*'s texture coordinate is where landmark *i* lies in the
//! photo). Everything here is a fixed function of the two inputs: the same bytes on every run.
//!
//! What is added to the 468 vertices (the mesh is one sheet whose triangles also span the eye and
//! mouth openings):
//! - the triangles inside each eye contour move onto copies of the contour vertices set 1.5 mm
//!   back, so the lids (the original contour vertices) can close over the eye the photo shows;
//! - the triangles inside the inner-lip contour are dropped and a mouth cavity (a copy of the
//!   contour 1 cm back, fanned to a centre 2 cm back, textured with a dark tile painted into the
//!   texture's corner) shows when the lips part;
//! - a position no triangle uses, the neck pivot 7.1;
//! - an eyeball behind each eye (`tools/eyeballs`: a sphere cap sized from the eye's width, centred
//!   on the eye contour's mean as far forward as the lids allow, its pole the pupil 3.5 / 3.6; the
//!   468-point mesh has no iris), textured from a tile painted into the texture's bottom-right corner
//!   with the photo's iris colour; the copies of the photo's eye are pushed behind it.
#![forbid(unsafe_code)]

pub use photo_peris::pb;

use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::path::Path;

use glam::{DVec2, DVec3};
use peri_engine::face::manifest::{HeadEntry, Manifest, PartEntry, RegionEntry, RigEntry};
use peri_engine::{Face, Texture};

/// The canonical mesh slice's file name in the cache.
pub const MESH_FILE: &str = "geometry_pipeline_metadata_landmarks.binarypb";
/// The photo's file name in the cache.
pub const PHOTO_FILE: &str = "astronaut.png";
/// The texture's side, pixels.
pub const TEXTURE_SIDE: u32 = 512;
/// How many vertices MediaPipe's mesh has.
pub const N: usize = 468;
/// How far the copies of the photo's eye (inside each eye contour) are set back, cm.
pub const EYE_SET_BACK: f64 = 0.15;
/// The eyeballs' tile: its top-left pixel, in the texture's bottom-right corner (which the face's
/// crop never reaches: checked).
pub const EYE_TILE: (u32, u32) = (TEXTURE_SIDE - eyeballs::TILE, TEXTURE_SIDE - eyeballs::TILE);
/// The brightest channel of the eyeballs' iris colour (its hue is the photo's; the photographed
/// eyes lie in the brows' shadow, and the renderer shades the eyeball itself).
pub const IRIS_BRIGHTNESS: f64 = 120.0;

// Contours of the canonical mesh, as vertex indices (facts of MediaPipe's topology; each
// consecutive pair is checked to be an edge of the mesh). "Left" is the face's own left, +x.
const LIP_INNER_UPPER: [u32; 11] = [78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308];
const LIP_INNER_LOWER: [u32; 11] = [78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308];
const LIP_OUTER_UPPER: [u32; 11] = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291];
const LIP_OUTER_LOWER: [u32; 11] = [61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291];
/// Upper and lower lid of each eye, left then right, from the outer corner to the inner.
const EYE_UPPER: [[u32; 9]; 2] =
    [[263, 466, 388, 387, 386, 385, 384, 398, 362], [33, 246, 161, 160, 159, 158, 157, 173, 133]];
const EYE_LOWER: [[u32; 9]; 2] =
    [[263, 249, 390, 373, 374, 380, 381, 382, 362], [33, 7, 163, 144, 145, 153, 154, 155, 133]];
/// The upper edge of each brow, left then right, from the outer end to the inner.
const BROW_UPPER: [[u32; 5]; 2] = [[300, 293, 334, 296, 336], [70, 63, 105, 66, 107]];
/// The nose's alar wings (outermost nostril points), left then right.
const NOSE_WINGS: [u32; 2] = [358, 129];

/// The FAPs this face animates: jaw, lips, lids (3–22), the eyeballs' turn (23–26) and pupils
/// (29, 30), brows and cheeks (31–42), head (48–50), outer lips, nose, ears (51–68). Not the
/// eyeballs' thrust (27, 28: the lids would have to follow) nor 43–47 (no tongue).
pub fn animates() -> Vec<u8> {
    (3..=26).chain(29..=42).chain(48..=50).chain(51..=68).collect()
}

/// FAPs confined to regions (the rest of `animates`, but for the rig's 3, 23–26, 29, 30 and 48–50,
/// are `skin`).
const REGION_FAPS: [(&str, &[u8]); 6] = [
    ("upper_lid_l", &[19]),
    ("lower_lid_l", &[21]),
    ("upper_lid_r", &[20]),
    ("lower_lid_r", &[22]),
    ("upper_lip", &[4, 8, 9, 17, 51, 55, 56]),
    ("lower_lip", &[5, 10, 11, 16, 52, 57, 58]),
];

/// The inputs, read from the cache and the landmark JSON.
#[derive(Debug)]
pub struct Sources {
    /// The `GeometryPipelineMetadata` protobuf cut from the npm package.
    pub mesh_pb: Vec<u8>,
    /// `tools/assets/landmarks/astronaut.json`.
    pub landmarks_json: String,
    /// `astronaut.png`.
    pub photo: Vec<u8>,
    /// The expression frames photo PERIs are built from (`CACHE/frames/`, with their landmark JSON);
    /// `None` makes a face without PERIs.
    pub photos: Option<BTreeMap<String, photo_peris::Photo>>,
}

impl Sources {
    /// Reads `CACHE/geometry_pipeline_metadata_landmarks.binarypb`, `CACHE/astronaut.png` and the
    /// landmark file.
    pub fn read(cache: &Path, landmarks: &Path) -> io::Result<Sources> {
        let named = |p: &Path, e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", p.display()));
        let read = |p: &Path| std::fs::read(p).map_err(|e| named(p, e));
        Ok(Sources {
            mesh_pb: read(&cache.join(MESH_FILE))?,
            landmarks_json: String::from_utf8(read(landmarks)?)
                .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))?,
            photo: read(&cache.join(PHOTO_FILE))?,
            photos: Some(
                photo_peris::read_photos(&cache.join("frames"), landmarks.parent().unwrap_or(Path::new(".")))
                    .map_err(|e| io::Error::new(io::ErrorKind::NotFound, e))?,
            ),
        })
    }
}

/// The folder's files, sorted by path, and what the README reports.
#[derive(Debug)]
pub struct Generated {
    /// (path in the folder, bytes).
    pub files: Vec<(String, Vec<u8>)>,
    /// Feature point → position index.
    pub feature_points: BTreeMap<String, u32>,
    /// The photo's crop: left, top, side, pixels.
    pub crop: [u32; 3],
    /// The eyeballs.
    pub eyes: eyeballs::Eyeballs,
}

type V3 = [f64; 3];

/// The photo's landmarks: 468 pixel positions, and the image size.
fn landmarks(json: &str) -> Result<(Vec<[f64; 2]>, [u32; 2]), String> {
    let doc: serde_json::Value = serde_json::from_str(json).map_err(|e| e.to_string())?;
    let size = doc["image_size"].as_array().ok_or("no image_size")?;
    let size = [0, 1].map(|i| size.get(i).and_then(|v| v.as_u64()).unwrap_or(0) as u32);
    let points = doc["landmarks"].as_array().ok_or("no landmarks")?;
    let points: Vec<[f64; 2]> =
        points.iter().map(|p| [p[0].as_f64().unwrap_or(f64::NAN), p[1].as_f64().unwrap_or(f64::NAN)]).collect();
    if points.len() != N || points.iter().flatten().any(|v| !v.is_finite()) || size.contains(&0) {
        return Err(format!("expected {N} finite landmarks and an image size, found {}", points.len()));
    }
    Ok((points, size))
}

/// Makes the folder from the sources.
pub fn generate(src: &Sources) -> Result<Generated, String> {
    let mesh = pb::canonical_mesh(&src.mesh_pb).map_err(|e| format!("{MESH_FILE}: {e}"))?;
    if mesh.vertex_type != 0 || mesh.primitive_type != 0 || mesh.vertex_buffer.len() != N * 5 {
        return Err(format!("{MESH_FILE}: expected {N} position+uv vertices as triangles"));
    }
    if mesh.index_buffer.len() % 3 != 0 || mesh.index_buffer.iter().any(|&i| i as usize >= N) {
        return Err(format!("{MESH_FILE}: a bad index buffer"));
    }
    let (marks, size) = landmarks(&src.landmarks_json).map_err(|e| format!("landmarks: {e}"))?;
    let photo = peri_engine::face::decode_image(&src.photo).map_err(|e| format!("{PHOTO_FILE}: {e}"))?;
    if [photo.width(), photo.height()] != size {
        return Err(format!("{PHOTO_FILE}: {}x{}, the landmarks say {size:?}", photo.width(), photo.height()));
    }

    // Positions: the canonical mesh is in centimetres with +x the face's left, +y up, +z forward,
    // facecast's own axes; kept as they are, to a thousandth of a centimetre.
    let mut pos: Vec<V3> =
        (0..N).map(|i| [0, 1, 2].map(|k| round(f64::from(mesh.vertex_buffer[i * 5 + k]), 3))).collect();
    let tris: Vec<[u32; 3]> = mesh.index_buffer.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    check_contours(&tris)?;

    // The crop: a square around the landmarks with an eighth of margin each side.
    let (lo, hi) = marks.iter().fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
        ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
    });
    let side = ((hi[0] - lo[0]).max(hi[1] - lo[1]) * 1.25).ceil();
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let left = (centre[0] - side / 2.0).round().clamp(0.0, f64::from(size[0]) - side);
    let top = (centre[1] - side / 2.0).round().clamp(0.0, f64::from(size[1]) - side);
    let crop = [left as u32, top as u32, side as u32];
    let mut uv: Vec<[f64; 2]> =
        marks.iter().map(|p| [round((p[0] - left) / side, 5), round(1.0 - (p[1] - top) / side, 5)]).collect();
    if uv.iter().flatten().any(|v| !(0.0..=1.0).contains(v)) {
        return Err("a texture coordinate outside 0..=1".into());
    }
    let mut texture = resample(&photo, crop, TEXTURE_SIDE);
    // The mouth cavity's tile: a dark red-brown square in the bottom-left corner, which the face
    // oval's crop never reaches (checked).
    let tile = 24u32;
    let tile_uv = [f64::from(tile) / 2.0 / f64::from(TEXTURE_SIDE), f64::from(tile) / 2.0 / f64::from(TEXTURE_SIDE)];
    if uv.iter().any(|t| t[0] < 2.0 * tile_uv[0] && t[1] < 2.0 * tile_uv[1]) {
        return Err("the face reaches the cavity tile's corner".into());
    }
    let mut pixels = texture.pixels().to_vec();
    for y in TEXTURE_SIDE - tile..TEXTURE_SIDE {
        for x in 0..tile {
            pixels[(y * TEXTURE_SIDE + x) as usize] = [46, 18, 20];
        }
    }
    texture = Texture::from_pixels(TEXTURE_SIDE, TEXTURE_SIDE, pixels).expect("the same size");

    // Feature points on the 468, by the rules in the README.
    let mut fp: BTreeMap<String, u32> = BTreeMap::new();
    let base = pos.clone();
    let p = |i: u32| base[i as usize];
    let nearest_x = |list: &[u32], x: f64| -> u32 {
        *list.iter().min_by(|&&a, &&b| (p(a)[0] - x).abs().total_cmp(&(p(b)[0] - x).abs())).expect("a list")
    };
    let midline: Vec<u32> = (0..N as u32).filter(|&i| p(i)[0].abs() < 1e-6).collect();
    // Lips.
    let (inner_l, inner_r) = (308, 78);
    let (outer_l, outer_r) = (291, 61);
    fp.insert("2.2".into(), nearest_x(&LIP_INNER_UPPER, 0.0));
    fp.insert("2.3".into(), nearest_x(&LIP_INNER_LOWER, 0.0));
    fp.insert("2.4".into(), max_by(&LIP_INNER_UPPER, |i| p(i)[0]));
    fp.insert("2.5".into(), max_by(&LIP_INNER_UPPER, |i| -p(i)[0]));
    debug_assert_eq!((fp["2.4"], fp["2.5"]), (inner_l, inner_r));
    for (name, list, corner) in [
        ("2.6", &LIP_INNER_UPPER, inner_l),
        ("2.7", &LIP_INNER_UPPER, inner_r),
        ("2.8", &LIP_INNER_LOWER, inner_l),
        ("2.9", &LIP_INNER_LOWER, inner_r),
        ("8.5", &LIP_OUTER_UPPER, outer_l),
        ("8.6", &LIP_OUTER_UPPER, outer_r),
        ("8.7", &LIP_OUTER_LOWER, outer_l),
        ("8.8", &LIP_OUTER_LOWER, outer_r),
    ] {
        fp.insert(name.into(), nearest_x(list, p(corner)[0] / 2.0));
    }
    fp.insert("8.1".into(), nearest_x(&LIP_OUTER_UPPER, 0.0));
    fp.insert("8.2".into(), nearest_x(&LIP_OUTER_LOWER, 0.0));
    fp.insert("8.3".into(), max_by(&LIP_OUTER_UPPER, |i| p(i)[0]));
    fp.insert("8.4".into(), max_by(&LIP_OUTER_UPPER, |i| -p(i)[0]));
    // Chin: 2.1 the lowest vertex; 2.10 the most forward midline vertex between it and the lower lip.
    let chin = max_by(&midline, |i| -p(i)[1]);
    fp.insert("2.1".into(), chin);
    let (chin_y, lip_y) = (p(chin)[1], p(fp["8.2"])[1]);
    let boss: Vec<u32> = midline.iter().copied().filter(|&i| p(i)[1] > chin_y && p(i)[1] < lip_y - 1.0).collect();
    fp.insert("2.10".into(), max_by(&boss, |i| p(i)[2]));
    // Eyes: lids at the middle of each eye's width.
    // Corners: the two ends of each eye's contour (3.7 / 3.11 left, 3.8 / 3.12 right; which is inner
    // is unsettled in the standard and does not matter to the engine, whose lids close between them).
    for (k, (up, low, corners)) in
        [("3.1", "3.3", ["3.7", "3.11"]), ("3.2", "3.4", ["3.8", "3.12"])].into_iter().enumerate()
    {
        let mid = (p(EYE_UPPER[k][0])[0] + p(EYE_UPPER[k][8])[0]) / 2.0;
        fp.insert(up.into(), nearest_x(&EYE_UPPER[k][1..8], mid));
        fp.insert(low.into(), nearest_x(&EYE_LOWER[k][1..8], mid));
        fp.insert(corners[0].into(), EYE_UPPER[k][0]);
        fp.insert(corners[1].into(), EYE_UPPER[k][8]);
    }
    // Brows: inner end, highest point, outer end of the upper edge.
    for (k, [inner, middle, outer]) in [["4.1", "4.3", "4.5"], ["4.2", "4.4", "4.6"]].into_iter().enumerate() {
        fp.insert(inner.into(), BROW_UPPER[k][4]);
        fp.insert(middle.into(), max_by(&BROW_UPPER[k], |i| p(i)[1]));
        fp.insert(outer.into(), BROW_UPPER[k][0]);
    }
    // Nose: 9.3 the most forward vertex; 9.15 the deepest midline vertex between it and the lip.
    let tip = max_by(&(0..N as u32).collect::<Vec<_>>(), |i| p(i)[2]);
    fp.insert("9.3".into(), tip);
    // 9.15, the nose's base (subnasale), is MediaPipe's vertex 2: on the midline between the tip and
    // 8.1 where the profile turns from the columella (receding) to the upper lip (descending).
    let subnasale = 2;
    if p(subnasale)[0] != 0.0 || p(subnasale)[1] >= p(tip)[1] || p(subnasale)[1] <= p(fp["8.1"])[1] {
        return Err("vertex 2 is not on the midline between the nose tip and the upper lip".into());
    }
    fp.insert("9.15".into(), subnasale);
    fp.insert("9.1".into(), NOSE_WINGS[0]);
    fp.insert("9.2".into(), NOSE_WINGS[1]);
    // The face's outline: the mesh's one boundary loop.
    let oval = boundary(&tris);
    // Cheeks: 5.3 / 5.4 (lift) below the eye's middle, two fifths of the way down to the nose base;
    // 5.1 / 5.2 (puff) halfway out from the lip corner to the outline, a little above the corner.
    for (k, sign) in [1.0f64, -1.0].into_iter().enumerate() {
        let lid = p(fp[["3.3", "3.4"][k]]);
        let nose_y = p(fp["9.15"])[1];
        let bone = [lid[0], lid[1] - 0.4 * (lid[1] - nose_y)];
        fp.insert(["5.3", "5.4"][k].into(), nearest_xy(&pos[..N], bone));
        let corner = p(fp[["8.3", "8.4"][k]]);
        let side: Vec<u32> = oval.iter().copied().filter(|&i| p(i)[0] * sign > 0.0).collect();
        let edge = p(*side
            .iter()
            .min_by(|&&a, &&b| (p(a)[1] - corner[1]).abs().total_cmp(&(p(b)[1] - corner[1]).abs()))
            .expect("an outline"));
        let puff = [(corner[0] + edge[0]) / 2.0, corner[1] + 0.8];
        fp.insert(["5.1", "5.2"][k].into(), nearest_xy(&pos[..N], puff));
    }
    // No ears: 10.1 / 10.2 on the outline vertex nearest eye height, 10.3 / 10.4 the next one down.
    let eye_y = p(fp["3.1"])[1];
    for (k, sign) in [1.0f64, -1.0].into_iter().enumerate() {
        let side: Vec<u32> = oval.iter().copied().filter(|&i| p(i)[0] * sign > 1.0).collect();
        let top =
            *side.iter().min_by(|&&a, &&b| (p(a)[1] - eye_y).abs().total_cmp(&(p(b)[1] - eye_y).abs())).expect("");
        let below = max_by(&side.iter().copied().filter(|&i| p(i)[1] < p(top)[1]).collect::<Vec<_>>(), |i| p(i)[1]);
        fp.insert(["10.1", "10.2"][k].into(), top);
        fp.insert(["10.3", "10.4"][k].into(), below);
    }
    // Hairline: 11.1 the top of the outline; 11.2 / 11.3 the outline vertices above the brows' middles.
    fp.insert("11.1".into(), max_by(&oval, |i| p(i)[1]));
    for (k, name) in ["11.2", "11.3"].into_iter().enumerate() {
        let x = p(fp[["4.3", "4.4"][k]])[0];
        let upper: Vec<u32> = oval.iter().copied().filter(|&i| p(i)[1] > eye_y + 3.0).collect();
        fp.insert(name.into(), nearest_x(&upper, x));
    }

    // The added positions, and the new triangle list.
    // Triangles as (position, texture coordinate) corners; mostly the same index.
    let mut out_tris: Vec<[(u32, u32); 3]> = Vec::with_capacity(tris.len() + 60);
    let mouth_loop: Vec<u32> =
        LIP_INNER_UPPER.iter().copied().chain(LIP_INNER_LOWER[1..10].iter().rev().copied()).collect();
    let eye_loops: [Vec<u32>; 2] =
        [0, 1].map(|k| EYE_UPPER[k].iter().copied().chain(EYE_LOWER[k][1..8].iter().rev().copied()).collect());
    let inside = |t: &[u32; 3], lp: &[u32]| -> bool {
        t.iter().all(|v| lp.contains(v)) && {
            let c = [0, 1].map(|a| t.iter().map(|&v| p(v)[a]).sum::<f64>() / 3.0);
            in_polygon(c, &lp.iter().map(|&v| [p(v)[0], p(v)[1]]).collect::<Vec<_>>())
        }
    };
    // Inside the mouth and each eye: the same triangles on copies of the contour vertices, set back
    // (the photo's teeth 3 mm, its eyes 1.5 mm), which no FAP moves.
    let loops: [(&[u32], f64); 3] = [(&mouth_loop, 0.3), (&eye_loops[0], EYE_SET_BACK), (&eye_loops[1], EYE_SET_BACK)];
    let mut copies: [BTreeMap<u32, u32>; 3] = Default::default();
    let mut moved = [0; 3];
    for t in &tris {
        let Some(k) = (0..3).find(|&k| inside(t, loops[k].0)) else {
            out_tris.push(t.map(|v| (v, v)));
            continue;
        };
        moved[k] += 1;
        let copy = t.map(|v| {
            *copies[k].entry(v).or_insert_with(|| {
                let q = pos[v as usize];
                pos.push([q[0], q[1], round(q[2] - loops[k].1, 3)]);
                uv.push(uv[v as usize]);
                (pos.len() - 1) as u32
            })
        });
        out_tris.push(copy.map(|v| (v, v)));
    }
    if moved.contains(&0) {
        return Err(format!("no triangles inside the mouth or an eye ({moved:?})"));
    }
    // The mouth cavity, behind the teeth: the inner-lip loop shrunk a fifth toward its centre and
    // 1 cm back, joined to the lip edge and fanned to a centre 2 cm back, textured with the dark
    // tile. It shows only where the lips part. Each triangle is wound to face the viewer.
    let n = mouth_loop.len();
    let c = [0, 1, 2].map(|a| mouth_loop.iter().map(|&v| p(v)[a]).sum::<f64>() / n as f64);
    let ring: Vec<u32> = mouth_loop
        .iter()
        .map(|&v| {
            let q = p(v);
            pos.push([
                round(c[0] + 0.8 * (q[0] - c[0]), 3),
                round(c[1] + 0.8 * (q[1] - c[1]), 3),
                round(q[2] - 1.0, 3),
            ]);
            uv.push(tile_uv);
            (pos.len() - 1) as u32
        })
        .collect();
    pos.push([round(c[0], 3), round(c[1], 3), round(c[2] - 2.0, 3)]);
    uv.push(tile_uv);
    let centre = (pos.len() - 1) as u32;
    let facing = |t: [u32; 3], pos: &[V3]| -> [u32; 3] {
        let [a, b, c] = t.map(|v| pos[v as usize]);
        let z = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if z >= 0.0 { t } else { [t[0], t[2], t[1]] }
    };
    for i in 0..n {
        let j = (i + 1) % n;
        let (a, b, ra, rb) = (mouth_loop[i], mouth_loop[j], ring[i], ring[j]);
        for t in [[a, ra, rb], [a, rb, b], [ra, centre, rb]] {
            // The lip-edge corners take the tile's texture coordinate too (a ring vertex's), so a
            // wall is dark all over rather than smeared across the texture.
            out_tris.push(facing(t, &pos).map(|v| (v, if (v as usize) < N { ring[0] } else { v })));
        }
    }
    // The neck pivot, a position no triangle uses.
    let back = oval.iter().map(|&i| p(i)[2]).fold(f64::MAX, f64::min);
    let neck = [0.0, round(p(fp["9.15"])[1] - 3.0, 3), round(back - 4.0, 3)];
    pos.push(neck);
    uv.push(uv[fp["9.15"] as usize]);
    fp.insert("7.1".into(), (pos.len() - 1) as u32);
    // Eyeballs (`tools/eyeballs`) behind the lids, centred on each eye contour's mean, their poles
    // 3.5 / 3.6; the photo's eye (the copies inside the contour) pushed behind them.
    let eyes = add_eyeballs(&mut pos, &mut uv, &mut out_tris, &mut texture, &eye_loops, &copies)?;
    for (k, name) in ["3.5", "3.6"].into_iter().enumerate() {
        fp.insert(name.into(), eyes.eyes[k].vertices[0]);
    }

    // Regions and the rig.
    let lip_line = |x: f64| -> f64 {
        // The mouth line: the mean of the inner contours between the corners, then falling at 45°
        // outside them toward the jaw's angle.
        let (cl, cr) = (p(inner_l), p(inner_r));
        if x >= cl[0] {
            return cl[1] - (x - cl[0]);
        }
        if x <= cr[0] {
            return cr[1] - (cr[0] - x);
        }
        (interp(&LIP_INNER_UPPER, &pos, x) + interp(&LIP_INNER_LOWER, &pos, x)) / 2.0
    };
    let upper_set: BTreeSet<u32> = LIP_INNER_UPPER.iter().chain(&LIP_OUTER_UPPER).copied().collect();
    let lower_set: BTreeSet<u32> = LIP_INNER_LOWER[1..10].iter().chain(&LIP_OUTER_LOWER[1..10]).copied().collect();
    let mut upper_lip = Vec::new();
    let mut lower_lip = Vec::new();
    for i in 0..N as u32 {
        let below = lower_set.contains(&i) || (!upper_set.contains(&i) && p(i)[1] < lip_line(p(i)[0]));
        if below { lower_lip.push(i) } else { upper_lip.push(i) }
    }
    let mut lids: [[Vec<u32>; 2]; 2] = Default::default();
    for k in 0..2 {
        let sign = [1.0, -1.0][k];
        let up: BTreeSet<u32> = EYE_UPPER[k].iter().copied().collect();
        let low: BTreeSet<u32> = EYE_LOWER[k][1..8].iter().copied().collect();
        let (outer, inner) = (p(EYE_UPPER[k][0]), p(EYE_UPPER[k][8]));
        for i in 0..N as u32 {
            if p(i)[0] * sign <= 0.0 {
                continue;
            }
            let x = p(i)[0];
            let line = if (x - inner[0]) * sign <= 0.0 {
                inner[1]
            } else if (x - outer[0]) * sign >= 0.0 {
                outer[1]
            } else {
                (interp(&EYE_UPPER[k], &pos, x) + interp(&EYE_LOWER[k], &pos, x)) / 2.0
            };
            let lower = low.contains(&i) || (!up.contains(&i) && p(i)[1] < line);
            lids[usize::from(lower)][k].push(i);
        }
    }
    let skin: Vec<u8> = animates()
        .into_iter()
        .filter(|f| !matches!(f, 3 | 23..=26 | 29 | 30 | 48..=50) && !REGION_FAPS.iter().any(|(_, fs)| fs.contains(f)))
        .collect();
    let regions = vec![
        RegionEntry { name: "upper_lid_l".into(), faps: vec![19], vertices: lids[0][0].clone() },
        RegionEntry { name: "lower_lid_l".into(), faps: vec![21], vertices: lids[1][0].clone() },
        RegionEntry { name: "upper_lid_r".into(), faps: vec![20], vertices: lids[0][1].clone() },
        RegionEntry { name: "lower_lid_r".into(), faps: vec![22], vertices: lids[1][1].clone() },
        RegionEntry { name: "upper_lip".into(), faps: REGION_FAPS[4].1.to_vec(), vertices: upper_lip },
        RegionEntry { name: "lower_lip".into(), faps: REGION_FAPS[5].1.to_vec(), vertices: lower_lip.clone() },
        RegionEntry { name: "skin".into(), faps: skin, vertices: (0..N as u32).collect() },
    ];
    let f32s = |v: V3| v.map(|c| round(c, 3) as f32);
    let eye = |e: &eyeballs::Eyeball| PartEntry { pivot: f32s(e.centre.to_array()), vertices: e.vertices.clone() };
    let hinge = [0.0, round(p(fp["9.15"])[1], 3), round(back - 1.0, 3)];
    let rig = RigEntry {
        jaw: Some(PartEntry { pivot: f32s(hinge), vertices: lower_lip }),
        head: Some(HeadEntry { pivot: f32s(neck), vertices: None }),
        eye_l: Some(eye(&eyes.eyes[0])),
        eye_r: Some(eye(&eyes.eyes[1])),
        pupil_l: eyes.eyes[0].pupil_positions.clone(),
        pupil_r: eyes.eyes[1].pupil_positions.clone(),
        tongue: Vec::new(),
    };
    // Photo PERIs: the expression frames warped onto the landmarks' places in this texture.
    let side = f64::from(TEXTURE_SIDE);
    let peris = match &src.photos {
        Some(photos) => {
            let points: Vec<[f32; 2]> =
                uv[..N].iter().map(|t| [(t[0] * side) as f32, ((1.0 - t[1]) * side) as f32]).collect();
            let feature_points = fp
                .iter()
                .filter(|&(_, &v)| (v as usize) < N)
                .filter_map(|(k, &v)| Some((fap_codec::FeaturePoint::parse(k)?, points[v as usize])))
                .collect();
            // The texture is one photograph: one view, the whole texture.
            let area = peri_engine::Rect::new(0, 0, TEXTURE_SIDE, TEXTURE_SIDE);
            let views = vec![photo_peris::View { area, points }];
            let target = photo_peris::Target { texture: texture.clone(), views, feature_points };
            photo_peris::build(&target, photos, &photo_peris::triangles(&src.mesh_pb)?)?
        }
        None => Vec::new(),
    };
    let manifest = Manifest {
        format: peri_engine::face::manifest::FORMAT.to_string(),
        name: "mediapipe".into(),
        description: "MediaPipe's canonical face mesh (468 vertices, Apache-2.0, npm @mediapipe/face_mesh \
                      0.4.1657299874) textured with NASA's public-domain astronaut portrait (scikit-image 0.26.0) \
                      through the portrait's 468 MediaPipe landmarks; lids over eyeballs that turn (their texture \
                      painted by the program, the iris's hue from the photo; the photo's eye shows toward the \
                      corners), a mouth cavity over the photo's teeth, no tongue. Made by tools/mediapipe-face."
            .into(),
        mesh: "mesh.obj".into(),
        texture: "texture.png".into(),
        feature_points: fp.clone(),
        animates: Some(animates()),
        regions,
        rig,
        peris: peris.iter().map(|b| b.entry.clone()).collect(),
    };
    let json = manifest.to_json();
    let obj = obj_text(&pos, &uv, &out_tris);
    let mut files = vec![
        ("face.json".to_string(), json.into_bytes()),
        ("mesh.obj".to_string(), obj.into_bytes()),
        ("texture.png".to_string(), peri_engine::face::texture_png(&texture)),
    ];
    files.extend(peris.into_iter().flat_map(|b| b.files));
    files.sort_by(|a, b| a.0.cmp(&b.0));
    let generated = Generated { files, feature_points: fp, crop, eyes };
    // It must load.
    let list: Vec<(&str, &[u8])> = generated.files.iter().map(|(p, b)| (p.as_str(), b.as_slice())).collect();
    let files = peri_engine::face::MemoryFiles { label: "generated:mediapipe", files: &list };
    Face::load(&files).map_err(|e| format!("the generated face does not load: {e}"))?;
    Ok(generated)
}

/// Adds an eyeball behind each eye contour (`eye_loops`, left then right): sized from the eye's
/// width, centred on the contour's mean, as far forward as lets the photo's eye (`copies[1]`,
/// `copies[2]`: the copies of the contour inside it) stay in front of the pole and every one of the
/// 468 positions within its outline stay [`eyeballs::SKIN_MARGIN`] in front of it; pushes those
/// copies behind it; paints its tile at [`EYE_TILE`] in the iris colour of the photo (the mean of
/// the texture over each iris's ring outside the pupil, [`eyeballs::brightened`] to
/// [`IRIS_BRIGHTNESS`]) and gives its corners their texture coordinates.
fn add_eyeballs(
    pos: &mut Vec<V3>,
    uv: &mut Vec<[f64; 2]>,
    tris: &mut Vec<[(u32, u32); 3]>,
    texture: &mut Texture,
    eye_loops: &[Vec<u32>; 2],
    copies: &[BTreeMap<u32, u32>; 3],
) -> Result<eyeballs::Eyeballs, String> {
    let side = f64::from(TEXTURE_SIDE);
    let (tx, ty) = EYE_TILE;
    if uv[..N].iter().any(|t| t[0] * side > f64::from(tx) - 2.0 && (1.0 - t[1]) * side > f64::from(ty) - 2.0) {
        return Err("the face reaches the eyeballs' tile".into());
    }
    let at = |v: u32| DVec3::from_array(pos[v as usize]);
    let sites = [0, 1].map(|k| {
        let lp = &eye_loops[k];
        let mean = |a: usize| lp.iter().map(|&v| pos[v as usize][a]).sum::<f64>() / lp.len() as f64;
        eyeballs::EyeSite {
            centre: DVec3::new(round(mean(0), 3), round(mean(1), 3), mean(2)),
            width: at(EYE_UPPER[k][0]).distance(at(EYE_UPPER[k][8])),
            front_z: mean(2) - EYE_SET_BACK,
            inside: copies[k + 1].values().copied().collect(),
        }
    });
    // The iris colour: the photo over the ring between each pupil's and 0.8 × its iris's radius,
    // about the contour's mean texture point (she looks into the camera).
    let mut sum = [0.0f64; 3];
    let pixels = texture.pixels();
    for (k, site) in sites.iter().enumerate() {
        let lp = &eye_loops[k];
        let mean_uv = |a: usize| lp.iter().map(|&v| uv[v as usize][a]).sum::<f64>() / lp.len() as f64;
        let (cx, cy) = (mean_uv(0) * side, (1.0 - mean_uv(1)) * side);
        let (a, b) = (EYE_UPPER[k][0] as usize, EYE_UPPER[k][8] as usize);
        let px_per_cm = (uv[a][0] - uv[b][0]).hypot(uv[a][1] - uv[b][1]) * side
            / (pos[a][0] - pos[b][0]).hypot(pos[a][1] - pos[b][1]);
        let iris = eyeballs::EYEBALL_RADIUS * site.width / eyeballs::TYPICAL_EYE_WIDTH * eyeballs::IRIS_PER_RADIUS;
        let (inner, outer) = (iris / 3.0 * px_per_cm, 0.8 * iris * px_per_cm);
        for y in (cy - outer).floor() as u32..=(cy + outer).ceil() as u32 {
            for x in (cx - outer).floor() as u32..=(cx + outer).ceil() as u32 {
                let d = (f64::from(x) + 0.5 - cx).hypot(f64::from(y) + 0.5 - cy);
                if d >= inner && d <= outer {
                    let c = pixels[(y * TEXTURE_SIDE + x) as usize];
                    (0..3).for_each(|i| sum[i] += f64::from(c[i]));
                }
            }
        }
    }
    let iris_rgb = eyeballs::brightened(sum, IRIS_BRIGHTNESS);
    let mut p3: Vec<DVec3> = pos.iter().map(|&q| DVec3::from_array(q)).collect();
    let mut added = Vec::new();
    let skin: Vec<u32> = (0..N as u32).collect();
    let eyes = eyeballs::add(&mut p3, &mut added, [&sites[0], &sites[1]], &skin, &BTreeSet::new(), iris_rgb);
    *pos = p3.iter().map(|q| q.to_array().map(|c| round(c, 3))).collect();
    // The tile, and the corners' places in it.
    let mut pixels = texture.pixels().to_vec();
    for y in 0..eyeballs::TILE {
        for x in 0..eyeballs::TILE {
            pixels[((ty + y) * TEXTURE_SIDE + tx + x) as usize] = eyeballs::tile_rgb(x, y, iris_rgb);
        }
    }
    *texture = Texture::from_pixels(TEXTURE_SIDE, TEXTURE_SIDE, pixels).expect("the same size");
    let mut uv2: Vec<DVec2> = uv.iter().map(|&t| DVec2::from_array(t)).collect();
    eyeballs::place_uvs(&mut uv2, &mut added, &eyes, EYE_TILE, (TEXTURE_SIDE, TEXTURE_SIDE));
    let old = uv.len();
    uv.extend(uv2[old..].iter().map(|t| [round(t.x, 5), round(t.y, 5)]));
    tris.extend(added);
    Ok(eyes)
}

/// The index in `list` where `key` is largest (the first such).
fn max_by(list: &[u32], key: impl Fn(u32) -> f64) -> u32 {
    let mut best = list[0];
    for &i in &list[1..] {
        if key(i) > key(best) {
            best = i;
        }
    }
    best
}

fn nearest_xy(pos: &[V3], at: [f64; 2]) -> u32 {
    let d = |i: u32| {
        let q = pos[i as usize];
        (q[0] - at[0]).powi(2) + (q[1] - at[1]).powi(2)
    };
    let all: Vec<u32> = (0..pos.len() as u32).collect();
    max_by(&all, |i| -d(i))
}

/// y of the polyline `list` at x (clamped to its ends); `list` runs monotonically in x.
fn interp(list: &[u32], pos: &[V3], x: f64) -> f64 {
    for w in list.windows(2) {
        let (a, b) = (pos[w[0] as usize], pos[w[1] as usize]);
        let (lo, hi) = if a[0] < b[0] { (a, b) } else { (b, a) };
        if x >= lo[0] && x <= hi[0] && hi[0] > lo[0] {
            return lo[1] + (hi[1] - lo[1]) * (x - lo[0]) / (hi[0] - lo[0]);
        }
    }
    let (a, b) = (pos[list[0] as usize], pos[list[list.len() - 1] as usize]);
    if (x - a[0]).abs() < (x - b[0]).abs() { a[1] } else { b[1] }
}

fn in_polygon(pt: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + n - 1) % n]);
        if (a[1] > pt[1]) != (b[1] > pt[1]) && pt[0] < (b[0] - a[0]) * (pt[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
    }
    inside
}

fn edges(tris: &[[u32; 3]]) -> BTreeMap<(u32, u32), u32> {
    let mut e = BTreeMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *e.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    e
}

/// Every consecutive pair of every contour is an edge of the mesh.
fn check_contours(tris: &[[u32; 3]]) -> Result<(), String> {
    let e = edges(tris);
    let lists: Vec<&[u32]> = vec![
        &LIP_INNER_UPPER,
        &LIP_INNER_LOWER,
        &LIP_OUTER_UPPER,
        &LIP_OUTER_LOWER,
        &EYE_UPPER[0],
        &EYE_UPPER[1],
        &EYE_LOWER[0],
        &EYE_LOWER[1],
        &BROW_UPPER[0],
        &BROW_UPPER[1],
    ];
    for l in lists {
        for w in l.windows(2) {
            if !e.contains_key(&(w[0].min(w[1]), w[0].max(w[1]))) {
                return Err(format!("contour {l:?}: {}–{} is not an edge of the mesh", w[0], w[1]));
            }
        }
    }
    Ok(())
}

/// The mesh's boundary vertices (edges used by one triangle), sorted.
fn boundary(tris: &[[u32; 3]]) -> Vec<u32> {
    let set: BTreeSet<u32> = edges(tris).into_iter().filter(|(_, n)| *n == 1).flat_map(|((a, b), _)| [a, b]).collect();
    set.into_iter().collect()
}

fn round(x: f64, decimals: i32) -> f64 {
    let s = 10f64.powi(decimals);
    let r = (x * s).round() / s;
    if r == 0.0 { 0.0 } else { r }
}

/// Catmull-Rom resampling of the `[left, top, side]` square of `photo` to `out × out`.
fn resample(photo: &Texture, crop: [u32; 3], out: u32) -> Texture {
    let (w, h) = (photo.width() as i64, photo.height() as i64);
    let src = photo.pixels();
    let scale = f64::from(crop[2]) / f64::from(out);
    let weights = |t: f64| -> [f64; 4] {
        let (t2, t3) = (t * t, t * t * t);
        [
            0.5 * (-t3 + 2.0 * t2 - t),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t),
            0.5 * (t3 - t2),
        ]
    };
    let mut pixels = Vec::with_capacity((out * out) as usize);
    for y in 0..out {
        let sy = f64::from(crop[1]) + (f64::from(y) + 0.5) * scale - 0.5;
        let (iy, wy) = (sy.floor() as i64, weights(sy - sy.floor()));
        for x in 0..out {
            let sx = f64::from(crop[0]) + (f64::from(x) + 0.5) * scale - 0.5;
            let (ix, wx) = (sx.floor() as i64, weights(sx - sx.floor()));
            let mut acc = [0.0f64; 3];
            for (j, wyj) in wy.iter().enumerate() {
                let yy = (iy - 1 + j as i64).clamp(0, h - 1);
                for (i, wxi) in wx.iter().enumerate() {
                    let xx = (ix - 1 + i as i64).clamp(0, w - 1);
                    let px = src[(yy * w + xx) as usize];
                    for c in 0..3 {
                        acc[c] += wyj * wxi * f64::from(px[c]);
                    }
                }
            }
            pixels.push(acc.map(|v| v.round().clamp(0.0, 255.0) as u8));
        }
    }
    Texture::from_pixels(out, out, pixels).expect("out × out pixels")
}

/// The OBJ: one texture coordinate per position (same index) up to the eyeballs, triangles; the
/// cavity walls' lip-edge corners use a cavity vertex's texture coordinate, the eyeballs' corners
/// their places in the tile (after the others, shared by both eyes).
fn obj_text(pos: &[V3], uv: &[[f64; 2]], tris: &[[(u32, u32); 3]]) -> String {
    let header = [
        "facecast mediapipe face: made by tools/mediapipe-face, do not edit by hand".to_string(),
        format!(
            "{} positions (0..468 MediaPipe's canonical mesh), {} triangles; +x the face's left, +y up, +z forward, cm",
            pos.len(),
            tris.len()
        ),
    ];
    peri_engine::model::obj::write_obj(&header, "mediapipe", pos, uv, tris)
}

/// Writes the folder (creating it), replacing the files of the same names.
pub fn write(dir: &Path, generated: &Generated) -> io::Result<()> {
    peri_engine::face::DirFiles(dir.to_path_buf()).write_all(&generated.files)
}

/// `tools/assets/landmarks/astronaut.json` of this checkout.
pub fn default_landmarks() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/landmarks/astronaut.json")
}
