//! # synthetic-face
//!
//! The program behind `assets/faces/synthetic`, facecast's first default face (the scanned head
//! `assets/faces/james` is now): a head mesh with a cut mouth, eye openings, eyeballs, teeth, a tongue and a
//! mouth cavity; a procedurally painted texture; the MPEG-4 feature points, regions and rig; and a
//! PERI library built with the engine's own builder. [`generate`] returns every file of the folder
//! (`docs/model-format.md`), the same bytes on every run and every machine: no clock, no platform
//! maths (see [`dmath`]), no hash-map order.
//!
//! ## Layout
//! - [`dmath`]: deterministic sine, cosine, exponential, hash noise and curves.
//! - `design`: proportions, the head surface `surface(ψ, t)`, the features' relief, the eye
//!   opening, the texture map.
//! - `mesh`: the grid, its cuts and the parts; feature points, regions, rig lists.
//! - `paint`: the texture.
//! - `peris`: the wrinkles and the PERI library.
//! - `readme`: the folder's README.
#![forbid(unsafe_code)]

pub mod design;
pub mod dmath;
pub mod mesh;
pub mod paint;
pub mod peris;
mod readme;

use std::collections::BTreeMap;
use std::io;
use std::path::Path;

use fap_codec::FeaturePoint;
use peri_engine::face::manifest::{FORMAT, HeadEntry, Manifest, PartEntry, RegionEntry, RigEntry};
use peri_engine::model::obj::write_obj;
use peri_engine::model::parse_obj;

/// The folder's name under `assets/faces/`.
pub const NAME: &str = "synthetic";

/// The FAPs confined to each region (`docs/model-format.md` §2), by region name.
pub const REGION_FAPS: [(&str, &[u8]); 10] = [
    ("upper_lid_l", &[19]),
    ("lower_lid_l", &[21]),
    ("upper_lid_r", &[20]),
    ("lower_lid_r", &[22]),
    ("upper_lip", &[4, 8, 9, 17, 51, 55, 56]),
    ("lower_lip", &[5, 10, 11, 16, 52, 57, 58]),
    ("tongue", &[43, 44, 45, 46]),
    ("eyeball_l", &[27]),
    ("eyeball_r", &[28]),
    (
        "skin",
        &[
            6, 7, 12, 13, 14, 15, 18, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 53, 54, 59, 60, 61, 62, 63, 64,
            65, 66, 67, 68,
        ],
    ),
];

/// Everything [`generate`] makes, with the numbers the README and the tests report.
#[derive(Debug)]
pub struct Generated {
    /// `(relative path, bytes)`, sorted by path.
    pub files: Vec<(String, Vec<u8>)>,
    /// The FAP19/FAP20 value that closes the eyes fully.
    pub close_eyelid: i32,
}

/// Every file of the face folder.
pub fn generate() -> Generated {
    let built = mesh::build();
    let obj = obj_text(&built.mesh);
    let parsed = parse_obj(&obj).expect("the generated OBJ parses");
    let canvas = paint::neutral(&built.lens);
    let texture = canvas.texture();
    let fps: BTreeMap<FeaturePoint, u32> = built.feature_points.iter().copied().collect();
    // Where the loader will find each feature point in the texture: the texture coordinate of the
    // first drawn vertex at its position, as parsed back from the file.
    let texture_point = |p: FeaturePoint| -> [f32; 2] {
        let position = fps[&p];
        let v = parsed.vertices.iter().find(|v| v.position == position).expect("a drawn feature point");
        let uv = v.uv.expect("every vertex has a texture coordinate");
        let size = design::TEX as f32;
        [uv.x * size, (1.0 - uv.y) * size]
    };
    let peris = peris::build(&canvas, &texture, built.lens.w, texture_point);

    let regions = region_entries(&built);
    let rig = RigEntry {
        jaw: Some(PartEntry { pivot: f32s(mesh::JAW_PIVOT), vertices: built.jaw.clone() }),
        head: Some(HeadEntry { pivot: f32s(mesh::HEAD_PIVOT), vertices: None }),
        eye_l: Some(PartEntry { pivot: f32s(design::eyeball_centre(1.0)), vertices: built.eyes[0].clone() }),
        eye_r: Some(PartEntry { pivot: f32s(design::eyeball_centre(-1.0)), vertices: built.eyes[1].clone() }),
        pupil_l: built.pupils[0].clone(),
        pupil_r: built.pupils[1].clone(),
        tongue: built.tongue.clone(),
    };
    let manifest = Manifest {
        format: FORMAT.to_string(),
        name: NAME.to_string(),
        description: "A synthetic head made by a program (tools/synthetic-face): a smooth adult face with a \
                      cut mouth, eye openings over separate eyeballs, teeth, a tongue and a mouth cavity, a \
                      procedurally painted texture and synthetic PERIs (forehead, glabella, crow's feet, \
                      smile creases). facecast's first default face, kept as a test face with eyeballs and painted PERIs."
            .to_string(),
        mesh: "mesh.obj".to_string(),
        texture: "texture.png".to_string(),
        feature_points: fps.iter().map(|(p, &v)| (p.to_string(), v)).collect(),
        animates: None,
        regions,
        rig,
        peris: peris.iter().map(|p| p.entry.clone()).collect(),
    };
    let json = manifest.to_json();
    let close_eyelid = close_eyelid_value();
    let readme = readme::text(&readme::Facts {
        manifest: &manifest,
        built: &built,
        parsed: &parsed,
        peris: &peris,
        close_eyelid,
    });

    let mut files = vec![
        ("README.md".to_string(), readme.into_bytes()),
        ("face.json".to_string(), json.into_bytes()),
        ("mesh.obj".to_string(), obj.into_bytes()),
        ("texture.png".to_string(), peri_engine::face::texture_png(&texture)),
    ];
    for p in peris {
        files.extend(p.files);
    }
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Generated { files, close_eyelid }
}

/// Writes the folder (creating it and `peris/`), replacing the files of the same names.
pub fn write(dir: &Path, generated: &Generated) -> io::Result<()> {
    peri_engine::face::DirFiles(dir.to_path_buf()).write_all(&generated.files)
}

/// The FAP19/FAP20 value that takes the upper lid's middle [`design::CLOSE_OVER`] × IRISD0 down
/// (the FAP's direction is (0, −1, 0.5), so only 2/√5 of its travel is downward).
pub fn close_eyelid_value() -> i32 {
    (design::CLOSE_OVER * 1024.0 * 1.25f64.sqrt()).ceil() as i32
}

fn f32s(p: [f64; 3]) -> [f32; 3] {
    p.map(|v| ((v * 1000.0).round() / 1000.0) as f32)
}

fn region_entries(b: &mesh::Built) -> Vec<RegionEntry> {
    let lists: [(&str, &Vec<u32>); 10] = [
        ("upper_lid_l", &b.upper_lid[0]),
        ("lower_lid_l", &b.lower_lid[0]),
        ("upper_lid_r", &b.upper_lid[1]),
        ("lower_lid_r", &b.lower_lid[1]),
        ("upper_lip", &b.upper_lip),
        ("lower_lip", &b.lower_lip),
        ("tongue", &b.tongue),
        ("eyeball_l", &b.eyes[0]),
        ("eyeball_r", &b.eyes[1]),
        ("skin", &b.skin),
    ];
    lists
        .iter()
        .map(|(name, vertices)| {
            let faps = REGION_FAPS.iter().find(|(n, _)| n == name).map(|(_, f)| f.to_vec()).unwrap_or_default();
            RegionEntry { name: name.to_string(), faps, vertices: vertices.to_vec() }
        })
        .collect()
}

/// The OBJ: positions (mm precision is plenty: three decimals of a centimetre), one texture
/// coordinate per drawn vertex, triangles.
pub fn obj_text(m: &mesh::Mesh) -> String {
    let header = [
        "facecast synthetic face: made by tools/synthetic-face, do not edit by hand".to_string(),
        format!(
            "{} positions, {} texture coordinates, {} triangles; +x the face's left, +y up, +z forward, cm",
            m.positions.len(),
            m.verts.len(),
            m.tris.len()
        ),
    ];
    let uvs: Vec<[f64; 2]> = m.verts.iter().map(|(_, texel)| design::uv_of_texel(*texel)).collect();
    let tris: Vec<[(u32, u32); 3]> = m.tris.iter().map(|t| t.map(|v| (m.verts[v as usize].0, v))).collect();
    write_obj(&header, "synthetic", &m.positions, &uvs, &tris)
}
