//! # james-face
//!
//! Converts the "james" head scan of the BSD-3 `menpo3d` 0.8.6 sdist (fetched by
//! `tools/assets/fetch.sh`) into a facecast face folder (`docs/model-format.md`): the mesh turned into
//! facecast's axes and centimetres, trimmed below the neck, refined around the eyes and the mouth,
//! cut along the lip line with a mouth cavity behind it; the texture cropped to what the mesh uses and
//! resized; MPEG-4 feature points from the scan's 68 landmarks and a few geometric rules; regions and
//! a rig. [`generate`] returns every file, the same bytes on every run: no clock, no hash-map order,
//! no platform maths (only `+ − × ÷` and `sqrt`, which IEEE 754 rounds exactly).
#![forbid(unsafe_code)]

pub mod eyes;
mod readme;

use std::collections::{BTreeMap, BTreeSet, BinaryHeap};
use std::io;
use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};
use peri_engine::Face;
use peri_engine::face::MemoryFiles;
use peri_engine::face::manifest::{FORMAT, HeadEntry, Manifest, PartEntry, RegionEntry, RigEntry};
use peri_engine::model::obj::write_obj;
use peri_engine::model::parse_obj;

/// The folder's name under `assets/faces/`.
pub const NAME: &str = "james";
/// The texture's width after resizing, pixels.
pub const TEXTURE_WIDTH: u32 = 1024;
/// Rows added under the photo for the mouth cavity's strip (the lips' inside at its top, the throat
/// at its bottom).
pub const STRIP_ROWS: u32 = 32;
/// Where down the cavity strip (0 top, 1 bottom) each depth takes its colour: the lips' inside at
/// the cut, the fold behind the teeth and the roof, the upper and lower rows, the back row.
pub const CAVITY_DEPTHS: [f64; 4] = [0.0, 0.3, 0.62, 1.0];
/// The painted teeth from the middle of the mouth outward (central incisor, lateral incisor, canine,
/// two premolars, a molar): the width each shows seen from the front, cm (a real adult's crowns
/// are 8.5, 6.5, 7.5, 7, 6.5, 10 mm wide; the arch turns the back ones away).
pub const UPPER_TEETH: [f64; 6] = [0.85, 0.66, 0.52, 0.4, 0.34, 0.3];
/// The same for the lower teeth (crowns 5, 5.5, 7, 7, 7, 11 mm).
pub const LOWER_TEETH: [f64; 6] = [0.52, 0.56, 0.52, 0.4, 0.34, 0.3];
/// Rows added under the cavity strip for the upper teeth (gum at the top, biting edge at the bottom).
pub const TEETH_ROWS: u32 = 40;
/// Rows added under the upper teeth for the lower teeth (biting edge at the top, gum at the bottom).
pub const LOWER_TEETH_ROWS: u32 = 32;
/// Rows added under the teeth strip for the tongue's colour.
pub const TONGUE_ROWS: u32 = 16;
/// The tongue grid: columns across and rows from tip to back.
pub const TONGUE_GRID: (usize, usize) = (8, 4);
/// JPEG quality of the texture.
pub const JPEG_QUALITY: u8 = 90;
/// Positions lower than this far below the chin (2.1) are trimmed, cm.
pub const TRIM_BELOW_CHIN: f64 = 3.5;
/// Beside the lip corners the jaw's upper edge runs down and out by this slope (a marionette line).
pub const JAW_SIDE_SLOPE: f64 = 0.8;
/// The brightest channel of the eyeballs' iris colour (its hue is the photo's).
pub const IRIS_BRIGHTNESS: f64 = 120.0;
/// How far above the lip line the upper teeth's gum line lies, cm: a real upper incisor's crown is
/// about 1 cm tall, so a lip raised by a broad smile uncovers tooth rather than a gap.
pub const UPPER_GUM: f64 = 0.85;
/// How far below the lip line the lower teeth's gum line lies, cm.
pub const LOWER_GUM: f64 = 0.7;
/// The teeth lie at least this far behind the skin in front of them, cm.
pub const TEETH_BEHIND_SKIN: f64 = 0.3;
/// Up to this far above the chin, triangles coloured like the shirt are trimmed, cm.
pub const COLLAR_ABOVE_CHIN: f64 = 2.5;

/// The FAPs this face does not animate: the eyeballs' thrust (27, 28: the lids would have to follow),
/// the ears (65–68: under the hair).
pub const NOT_ANIMATED: [u8; 6] = [27, 28, 65, 66, 67, 68];

/// The FAPs confined to each region, by region name.
pub const REGION_FAPS: [(&str, &[u8]); 8] = [
    ("corners", &[6, 7, 12, 13, 53, 54, 59, 60]),
    ("upper_lid_l", &[19]),
    ("lower_lid_l", &[21]),
    ("upper_lid_r", &[20]),
    ("lower_lid_r", &[22]),
    ("upper_lip", &[4, 8, 9, 17, 51, 55, 56]),
    ("lower_lip", &[5, 10, 11, 16, 52, 57, 58]),
    ("tongue", &[43, 44, 45, 46]),
];

/// FAPs confined to the skin (everything but the eye openings and the mouth cavity), so brows, cheeks
/// and nose do not drag the eyes' surface.
pub const SKIN_FAPS: [u8; 16] = [31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 61, 62, 63, 64];

/// The files [`generate`] reads, from `CACHE/james/` as `fetch.sh` leaves them.
#[derive(Debug)]
pub struct Inputs {
    /// `james.obj`.
    pub obj: String,
    /// `james.jpg`.
    pub jpg: Vec<u8>,
    /// `james.ljson`.
    pub ljson: String,
    /// menpo3d's `LICENSE.txt`.
    pub licence: String,
    /// The expression frames the PERIs are built from (`CACHE/frames/` and their landmarks).
    pub photos: BTreeMap<String, photo_peris::Photo>,
    /// MediaPipe's canonical mesh slice (`CACHE/geometry_pipeline_metadata_landmarks.binarypb`): its
    /// triangles.
    pub mesh_pb: Vec<u8>,
    /// The texture's two photographs' landmarks ([`VIEWS`]).
    pub views: Vec<String>,
}

/// The landmark files of the texture's two photographs, in `tools/assets/landmarks/`: made by
/// `tools/assets/landmarks.py --image assets/faces/james/texture.jpg --crop …` on each.
pub const VIEWS: [&str; 2] = ["james-texture-a.json", "james-texture-b.json"];

/// `tools/assets/landmarks/`.
pub fn landmarks_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/landmarks")
}

impl Inputs {
    /// Reads the scan from `cache/james/`, the frames from `cache/frames/`, MediaPipe's mesh from the
    /// cache, and the landmark files from [`landmarks_dir`].
    pub fn read(cache: &Path) -> io::Result<Inputs> {
        let d = cache.join("james");
        let named = |p: &Path, e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", p.display()));
        let read = |p: &Path| std::fs::read(p).map_err(|e| named(p, e));
        let text = |p: &Path| std::fs::read_to_string(p).map_err(|e| named(p, e));
        let landmarks = landmarks_dir();
        Ok(Inputs {
            obj: text(&d.join("james.obj"))?,
            jpg: read(&d.join("james.jpg"))?,
            ljson: text(&d.join("james.ljson"))?,
            licence: text(&d.join("LICENSE.txt"))?,
            photos: photo_peris::read_photos(&cache.join("frames"), &landmarks)
                .map_err(|e| io::Error::new(io::ErrorKind::NotFound, e))?,
            mesh_pb: read(&cache.join("geometry_pipeline_metadata_landmarks.binarypb"))?,
            views: VIEWS.iter().map(|v| text(&landmarks.join(v))).collect::<io::Result<_>>()?,
        })
    }
}

/// Everything [`generate`] makes.
#[derive(Debug)]
pub struct Generated {
    /// `(relative path, bytes)`, sorted by path.
    pub files: Vec<(String, Vec<u8>)>,
}

/// A triangle corner: (position index, texture coordinate index).
type Corner = (u32, u32);

/// The mesh being worked on: double precision, positions and texture coordinates apart.
#[derive(Clone, Debug, Default)]
pub struct Work {
    /// Positions, cm, facecast's axes.
    pub pos: Vec<DVec3>,
    /// Texture coordinates (OBJ convention: v up).
    pub uv: Vec<DVec2>,
    /// Triangles, counter-clockwise seen from outside.
    pub tris: Vec<[Corner; 3]>,
}

/// The 68 landmarks in iBUG order, in facecast's frame. The LJSON file groups them as chin 0–16,
/// eye 17–22, eye 23–28, brow 29–33, nose 34–42, brow 43–47, mouth 48–67; [`ibug_to_ljson`] maps.
pub fn ibug_to_ljson(i: usize) -> usize {
    match i {
        0..=16 => i,
        17..=21 => i + 12,
        22..=26 => i + 21,
        27..=35 => i + 7,
        36..=41 => i - 19,
        42..=47 => i - 19,
        _ => i,
    }
}

#[derive(serde::Deserialize)]
struct Ljson {
    groups: BTreeMap<String, LjsonGroup>,
}
#[derive(serde::Deserialize)]
struct LjsonGroup {
    landmarks: LjsonLandmarks,
}
#[derive(serde::Deserialize)]
struct LjsonLandmarks {
    points: Vec<[f64; 3]>,
}

/// Left–right landmark pairs (iBUG numbers, the face's left first) that define the x axis.
const PAIRS: [(usize, usize); 27] = [
    (16, 0),
    (15, 1),
    (14, 2),
    (13, 3),
    (12, 4),
    (11, 5),
    (10, 6),
    (9, 7),
    (26, 17),
    (25, 18),
    (24, 19),
    (23, 20),
    (22, 21),
    (45, 36),
    (44, 37),
    (43, 38),
    (42, 39),
    (47, 40),
    (46, 41),
    (35, 31),
    (34, 32),
    (54, 48),
    (53, 49),
    (52, 50),
    (55, 59),
    (56, 58),
    (64, 60),
];

/// The frame: where the scan's axes put the face, as an origin and three unit axes.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// The midpoint of the two eyes' landmark centres, scan units.
    pub origin: DVec3,
    /// The face's left, up, forward, in scan coordinates.
    pub axes: [DVec3; 3],
    /// Scan units (millimetres) to centimetres.
    pub scale: f64,
}

impl Frame {
    fn from_landmarks(l: &[DVec3]) -> Frame {
        let x = PAIRS.iter().fold(DVec3::ZERO, |s, &(a, b)| s + (l[a] - l[b]).normalize()).normalize();
        let mean = |r: std::ops::RangeInclusive<usize>| {
            let n = r.clone().count() as f64;
            r.fold(DVec3::ZERO, |s, i| s + l[i]) / n
        };
        let up = DVec3::Y;
        let y = (up - x * up.dot(x)).normalize();
        let z = x.cross(y);
        Frame { origin: mean(36..=47), axes: [x, y, z], scale: 0.1 }
    }

    fn apply(&self, p: DVec3) -> DVec3 {
        let d = p - self.origin;
        DVec3::new(d.dot(self.axes[0]), d.dot(self.axes[1]), d.dot(self.axes[2])) * self.scale
    }
}

/// The mouth: the cut along the lip line and the cavity behind it.
#[derive(Clone, Debug, Default)]
pub struct Mouth {
    /// The cut's positions from the face's right corner to its left one (upper-lip copies).
    pub path: Vec<u32>,
    /// The lower-lip copy of each interior position of `path` (same index into `path`; the corners
    /// are not duplicated and map to themselves).
    pub lower: Vec<u32>,
    /// The cavity's upper rows (stay with the head and the upper lip).
    pub cavity_upper: Vec<u32>,
    /// The cavity's lower rows (turn with the jaw).
    pub cavity_lower: Vec<u32>,
    /// The upper teeth's edge and gum rows (one per interior position of the cut; they stay with the
    /// head).
    pub teeth: Vec<u32>,
    /// The lower teeth's edge and gum rows, the edge just behind the upper teeth's (they turn with the
    /// jaw).
    pub teeth_lower: Vec<u32>,
    /// The cavity's rows of interior positions: upper-lip copies, upper gum, upper teeth's edge,
    /// upper, back, lower, lower teeth's edge, lower gum, lower-lip copies.
    pub rows: Vec<Vec<u32>>,
    /// The tongue's grid positions, row by row from the tip, [`TONGUE_GRID`].0 + 1 to a row.
    pub tongue: Vec<u32>,
}

/// Everything about the built face that the manifest and the README need.
#[derive(Debug)]
pub struct Built {
    /// The mesh.
    pub work: Work,
    /// The frame the scan was turned by.
    pub frame: Frame,
    /// Positions of the scan, before trimming and refining.
    pub scan_positions: usize,
    /// Triangles of the scan.
    pub scan_triangles: usize,
    /// Feature point → position.
    pub fps: BTreeMap<String, u32>,
    /// Region name → positions.
    pub regions: BTreeMap<String, Vec<u32>>,
    /// The jaw's hinge and positions.
    pub jaw: ([f64; 3], Vec<u32>),
    /// The neck pivot.
    pub head_pivot: [f64; 3],
    /// The mouth.
    pub mouth: Mouth,
    /// Texture size.
    pub texture_size: (u32, u32),
    /// The eyeballs.
    pub eyes: eyes::Eyeballs,
}

/// Every file of the face folder.
pub fn generate(inputs: &Inputs) -> Result<Generated, String> {
    let (built, texture) = build(inputs);
    let obj = obj_text(&built.work);
    let parsed = parse_obj(&obj).expect("the written OBJ parses");
    let regions: Vec<RegionEntry> = built
        .regions
        .iter()
        .map(|(name, v)| {
            let faps = if name == "skin" {
                SKIN_FAPS.to_vec()
            } else {
                REGION_FAPS.iter().find(|(n, _)| n == name).map(|(_, f)| f.to_vec()).unwrap_or_default()
            };
            RegionEntry { name: name.clone(), faps, vertices: v.clone() }
        })
        .collect();
    let animates: Vec<u8> = (3..=68).filter(|f| !NOT_ANIMATED.contains(f)).collect();
    let manifest = Manifest {
        format: FORMAT.to_string(),
        name: NAME.to_string(),
        description: "The \"james\" head scan of the menpo3d 0.8.6 package (BSD-3-Clause), converted by \
                      tools/james-face: a real, textured, neutral adult head with a cut mouth over a dark \
                      cavity, eyeballs behind the lids that turn (their texture painted by \
                      the program, the iris's hue from the photo), lids that close over them, and MPEG-4 \
                      feature points from its 68 landmarks."
            .to_string(),
        mesh: "mesh.obj".to_string(),
        texture: "texture.jpg".to_string(),
        feature_points: built.fps.clone(),
        animates: Some(animates),
        regions,
        rig: RigEntry {
            jaw: Some(PartEntry { pivot: f32s(built.jaw.0), vertices: built.jaw.1.clone() }),
            head: Some(HeadEntry { pivot: f32s(built.head_pivot), vertices: None }),
            eye_l: Some(eye_part(&built.eyes.eyes[0])),
            eye_r: Some(eye_part(&built.eyes.eyes[1])),
            pupil_l: built.eyes.eyes[0].pupil_positions.clone(),
            pupil_r: built.eyes.eyes[1].pupil_positions.clone(),
            tongue: built.mouth.tongue.clone(),
        },
        peris: Vec::new(),
    };
    let peris = peris(inputs, &manifest, &obj, &texture)?;
    let manifest = Manifest { peris: peris.iter().map(|b| b.entry.clone()).collect(), ..manifest };
    let json = manifest.to_json();
    let readme = readme::text(&built, &manifest, &parsed, &peris);
    let mut files = vec![
        ("LICENSE.txt".to_string(), inputs.licence.clone().into_bytes()),
        ("README.md".to_string(), readme.into_bytes()),
        ("face.json".to_string(), json.into_bytes()),
        ("mesh.obj".to_string(), obj.into_bytes()),
        ("texture.jpg".to_string(), texture),
    ];
    files.extend(peris.into_iter().flat_map(|b| b.files));
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(Generated { files })
}

/// The PERI library (`tools/photo-peris`) on this face: its texture holds two photographs of the
/// head, one from each side, each with its own landmarks ([`VIEWS`]).
fn peris(inputs: &Inputs, manifest: &Manifest, obj: &str, texture: &[u8]) -> Result<Vec<photo_peris::Built>, String> {
    let json = manifest.to_json();
    let files: [(&str, &[u8]); 3] =
        [("face.json", json.as_bytes()), ("mesh.obj", obj.as_bytes()), ("texture.jpg", texture)];
    let face = Face::load(&MemoryFiles { label: "james", files: &files }).map_err(|e| e.to_string())?;
    let size = (face.texture.width(), face.texture.height());
    let views = inputs
        .views
        .iter()
        .zip(VIEWS)
        .map(|(t, name)| photo_peris::View::parse(t, size).map_err(|e| format!("{name}: {e}")))
        .collect::<Result<_, _>>()?;
    let feature_points = face.model.feature_points.keys().filter_map(|&p| Some((p, face.texture_point(p)?))).collect();
    let target = photo_peris::Target { texture: face.texture.clone(), views, feature_points };
    let triangles = photo_peris::triangles(&inputs.mesh_pb)?;
    photo_peris::build(&target, &inputs.photos, &triangles)
}

/// Writes the folder, replacing the files of the same names.
pub fn write(dir: &Path, generated: &Generated) -> io::Result<()> {
    peri_engine::face::DirFiles(dir.to_path_buf()).write_all(&generated.files)
}

fn eye_part(e: &eyes::Eyeball) -> PartEntry {
    PartEntry { pivot: f32s(e.centre.to_array()), vertices: e.vertices.clone() }
}

fn f32s(p: [f64; 3]) -> [f32; 3] {
    p.map(|v| ((v * 1000.0).round() / 1000.0) as f32)
}

/// The mesh, feature points, regions and rig, and the encoded texture.
pub fn build(inputs: &Inputs) -> (Built, Vec<u8>) {
    let scan = parse_obj(&inputs.obj).expect("james.obj parses");
    let ljson: Ljson = serde_json::from_str(&inputs.ljson).expect("james.ljson parses");
    let raw = &ljson.groups.values().next().expect("one landmark group").landmarks.points;
    assert_eq!(raw.len(), 68, "68 landmarks");
    let raw: Vec<DVec3> = (0..68).map(|i| DVec3::from_array(raw[ibug_to_ljson(i)])).collect();
    let frame = Frame::from_landmarks(&raw);
    let lm: Vec<DVec3> = raw.iter().map(|&p| frame.apply(p)).collect();

    // The scan as a working mesh, in facecast's frame.
    let pos: Vec<DVec3> = scan.positions.iter().map(|p| frame.apply(p.as_dvec3())).collect();
    let mut uv_index = BTreeMap::new();
    let mut corner = |v: u32| -> Corner {
        let vert = &scan.vertices[v as usize];
        let uv = vert.uv.expect("the scan has texture coordinates").as_dvec2();
        let key = (uv.x.to_bits(), uv.y.to_bits());
        let next = uv_index.len() as u32;
        let t = *uv_index.entry(key).or_insert(next);
        (vert.position, t)
    };
    let tris: Vec<[Corner; 3]> = scan.triangles.iter().map(|t| t.map(&mut corner)).collect();
    let mut uvs = vec![DVec2::ZERO; uv_index.len()];
    for (&(u, v), &i) in &uv_index {
        uvs[i as usize] = DVec2::new(f64::from_bits(u), f64::from_bits(v));
    }
    let mut w = Work { pos, uv: uvs, tris };
    let scan_positions = w.pos.len();
    let scan_triangles = w.tris.len();

    // Trim below the neck, and the shirt collar: below 2.5 cm over the chin, triangles whose photo colour at the
    // centroid is not skin (blue at least red − 10 and not dark, or bright and nearly grey); then
    // keep the largest connected piece.
    let photo = decode(&inputs.jpg);
    let chin_y = lm[8].y;
    let cut = chin_y - TRIM_BELOW_CHIN;
    w.tris.retain(|t| {
        if t.iter().any(|&(p, _)| w.pos[p as usize].y < cut) {
            return false;
        }
        let c = t.iter().fold(DVec3::ZERO, |s, &(p, _)| s + w.pos[p as usize]) / 3.0;
        if c.y >= chin_y + COLLAR_ABOVE_CHIN {
            return true;
        }
        let uv = t.iter().fold(DVec2::ZERO, |s, &(_, u)| s + w.uv[u as usize]) / 3.0;
        let [r, g, b] = sample(&photo, uv);
        let (hi, lo) = (r.max(g).max(b), r.min(g).min(b));
        let shirt = (b + 10.0 >= r && (r + g + b) / 3.0 > 60.0) || (hi > 120.0 && hi - lo < 0.25 * hi);
        !shirt
    });
    keep_largest_piece(&mut w);
    compact(&mut w);

    // Refine around the eyes (twice) and the mouth (once), so lids and lips have rows to move.
    let eye_c = [centre(&lm[42..48]), centre(&lm[36..42])];
    let mouth_c = centre(&lm[48..60]);
    let near_eyes =
        |c: DVec3, r: f64| eye_c.iter().any(|e| ((c.x - e.x) / 2.4).powi(2) + ((c.y - e.y) / r).powi(2) < 1.0);
    let near_mouth =
        |c: DVec3| ((c.x - mouth_c.x) / 3.6).powi(2) + ((c.y - mouth_c.y) / 1.6).powi(2) < 1.0 && c.z > mouth_c.z - 2.0;
    let front = |c: DVec3, e: DVec3| c.z > e.z - 2.0;
    refine(&mut w, |c| (near_eyes(c, 1.5) && eye_c.iter().any(|&e| front(c, e))) || near_mouth(c));
    refine(&mut w, |c| near_eyes(c, 1.1) && eye_c.iter().any(|&e| front(c, e)));
    let surface = w.pos.len() as u32;

    let spos: Vec<DVec3> = w.pos.clone();
    let snap = |p: DVec3| nearest(&spos, p);
    let mut fps: BTreeMap<String, u32> = BTreeMap::new();
    let mid = |a: usize, b: usize| (lm[a] + lm[b]) * 0.5;

    // The mouth cut, from the right corner (48) to the left (54) through the inner lip.
    let corner_r = snap(lm[48]);
    let corner_l = snap(lm[54]);
    let way = [corner_r, snap(mid(61, 67)), snap(mid(62, 66)), snap(mid(63, 65)), corner_l];
    let mut path = vec![way[0]];
    for pair in way.windows(2) {
        let leg = shortest_path(&w, pair[0], pair[1]);
        path.extend_from_slice(&leg[1..]);
    }
    let line: Vec<DVec3> = path.iter().map(|&p| w.pos[p as usize]).collect();
    let line_y = move |x: f64| interpolate_y(&line, x);
    let skin_z = |x: f64, y: f64| {
        spos.iter()
            .filter(|q| (q.x - x).powi(2) + (q.y - y).powi(2) < 0.09)
            .fold(f64::INFINITY, |z, q| if z.is_finite() { z.max(q.z) } else { q.z })
    };
    let mut mouth = cut_mouth(&mut w, &path, &line_y, skin_z);
    add_tongue(&mut w, &mut mouth, &line_y);
    let lower_of = |p: u32| mouth.lower[mouth.path.iter().position(|&q| q == p).expect("on the cut")];

    // Feature points on the lips.
    let on_path = |p: DVec3| *path.iter().min_by(|&&a, &&b| cmp_dist(w.pos[a as usize], w.pos[b as usize], p)).unwrap();
    let m = on_path(mid(62, 66));
    fps.insert("2.2".into(), m);
    fps.insert("2.3".into(), lower_of(m));
    let l = on_path(mid(63, 65));
    fps.insert("2.6".into(), l);
    fps.insert("2.8".into(), lower_of(l));
    let r = on_path(mid(61, 67));
    fps.insert("2.7".into(), r);
    fps.insert("2.9".into(), lower_of(r));
    for name in ["2.4", "8.3"] {
        fps.insert(name.into(), corner_l);
    }
    for name in ["2.5", "8.4"] {
        fps.insert(name.into(), corner_r);
    }
    fps.insert("8.1".into(), snap(lm[51]));
    fps.insert("8.2".into(), snap(lm[57]));
    fps.insert("8.5".into(), snap(mid(52, 53)));
    fps.insert("8.6".into(), snap(mid(49, 50)));
    fps.insert("8.7".into(), snap(mid(55, 56)));
    fps.insert("8.8".into(), snap(mid(58, 59)));
    // The tongue: tip, body, left and right borders on its grid.
    let (cols, rows) = TONGUE_GRID;
    let grid = |i: usize, j: usize| mouth.tongue[j * (cols + 1) + i];
    fps.insert("6.1".into(), grid(cols / 2, 0));
    fps.insert("6.2".into(), grid(cols / 2, rows - 1));
    fps.insert("6.3".into(), grid(cols, rows / 2));
    fps.insert("6.4".into(), grid(0, rows / 2));
    let chin = snap(lm[8]);
    fps.insert("2.1".into(), chin);
    // 2.10: the front of the chin, 40 % of the way from 2.1 up to the lower lip's middle.
    let c = w.pos[chin as usize];
    let lip_low = w.pos[fps["8.2"] as usize];
    let boss = c + (lip_low - c) * 0.4;
    fps.insert("2.10".into(), front_at(&spos, boss.x, boss.y, 0.4));

    // Eyes: lids from the landmarks' upper and lower pairs, pupils at the centre of the six.
    let eyes = [Eye::new(&lm[42..48], true), Eye::new(&lm[36..42], false)];
    fps.insert("3.1".into(), snap(mid(43, 44)));
    fps.insert("3.2".into(), snap(mid(37, 38)));
    fps.insert("3.3".into(), snap(mid(46, 47)));
    fps.insert("3.4".into(), snap(mid(40, 41)));
    fps.insert("3.7".into(), snap(lm[45]));
    fps.insert("3.8".into(), snap(lm[36]));
    fps.insert("3.11".into(), snap(lm[42]));
    fps.insert("3.12".into(), snap(lm[39]));
    // Brows.
    for (name, i) in [("4.1", 22), ("4.2", 21), ("4.3", 24), ("4.4", 19), ("4.5", 26), ("4.6", 17)] {
        fps.insert(name.into(), snap(lm[i]));
    }
    // Nose.
    for (name, i) in [("9.1", 35), ("9.2", 31), ("9.3", 30), ("9.15", 33)] {
        fps.insert(name.into(), snap(lm[i]));
    }
    // Cheeks: 5.1/5.2 halfway out from the lip corner to the jaw contour, halfway up to the nose base;
    // 5.3/5.4 under the eye's lower lid, 45 % of the way down to the nose base.
    let nose_base = lm[33];
    for (name, corner_i, jaw_i) in [("5.1", 54, 12), ("5.2", 48, 4)] {
        let x = (lm[corner_i].x + lm[jaw_i].x) * 0.5;
        let y = (lm[corner_i].y + nose_base.y) * 0.5;
        fps.insert(name.into(), front_at(&spos, x, y, 0.4));
    }
    for (name, a, b) in [("5.3", 46, 47), ("5.4", 40, 41)] {
        let lid = mid(a, b);
        let x = lm[a].x;
        let y = lid.y + (nose_base.y - lid.y) * 0.45;
        fps.insert(name.into(), front_at(&spos, x, y, 0.4));
    }

    // The rig. The jaw hinge: the midline point level with, and a centimetre behind, the jaw
    // contour's second landmarks (1 and 15, just below the ears).
    let hinge = (lm[1] + lm[15]) * 0.5;
    let jaw_pivot = DVec3::new(0.0, hinge.y, hinge.z - 1.0);
    // The neck pivot 7.1: a position of its own, on the midline a centimetre above the chin, halfway
    // between the chin and the back of the jaw contour's top (0 and 16).
    let back = (lm[0] + lm[16]) * 0.5;
    let neck = DVec3::new(0.0, c.y + 1.0, (c.z + back.z) * 0.5 - 1.0);
    w.pos.push(neck);
    let neck_index = (w.pos.len() - 1) as u32;
    fps.insert("7.1".into(), neck_index);

    // The jaw: below the lip line in front of the lip corners, below a plane rising from the corners
    // to the hinge behind them; not below 2 cm under the chin, not behind the hinge.
    let corners = (w.pos[corner_l as usize] + w.pos[corner_r as usize]) * 0.5;
    let rise = (jaw_pivot.y - 1.0 - corners.y) / (corners.z - jaw_pivot.z);
    let cut_set: BTreeSet<u32> = mouth.path.iter().chain(&mouth.lower).copied().collect();
    let mut jaw: Vec<u32> = Vec::new();
    for i in 0..surface {
        if cut_set.contains(&i) {
            continue;
        }
        let p = w.pos[i as usize];
        let outside = (p.x - w.pos[corner_l as usize].x).max(w.pos[corner_r as usize].x - p.x).max(0.0);
        let bound = line_y(p.x) - JAW_SIDE_SLOPE * outside + (corners.z - p.z).max(0.0) * rise;
        if p.y < bound && p.y > c.y - 2.0 && p.z > jaw_pivot.z {
            jaw.push(i);
        }
    }
    let interior_lower: Vec<u32> = mouth.lower[1..mouth.lower.len() - 1].to_vec();
    jaw.extend(&interior_lower);
    jaw.extend(&mouth.cavity_lower);
    jaw.extend(&mouth.tongue);
    jaw.extend(&mouth.teeth_lower);
    jaw.sort_unstable();

    // Regions.
    let mut regions: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    let (ml, mr) = (w.pos[corner_l as usize].x + 0.3, w.pos[corner_r as usize].x - 0.3);
    let nose_y = w.pos[fps["9.15"] as usize].y;
    let mut upper = Vec::new();
    let mut lower = Vec::new();
    for i in 0..surface {
        let p = w.pos[i as usize];
        if p.x > ml || p.x < mr || p.z < corners.z - 1.5 || cut_set.contains(&i) {
            continue;
        }
        let ly = line_y(p.x);
        if p.y > ly && p.y < ly + (nose_y - ly) * 0.85 {
            upper.push(i);
        } else if p.y < ly && p.y > ly + (c.y - ly) * 0.7 {
            lower.push(i);
        }
    }
    upper.extend(&mouth.path);
    upper.extend(&mouth.cavity_upper);
    lower.extend(&mouth.lower);
    lower.extend(&mouth.cavity_lower);
    upper.sort_unstable();
    upper.dedup();
    lower.sort_unstable();
    lower.dedup();
    regions.insert("upper_lip".into(), upper);
    regions.insert("lower_lip".into(), lower);
    let mut inside_eyes = BTreeSet::new();
    let mut inside_each: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
    for ((e, side), inside) in eyes.iter().zip(["l", "r"]).zip(&mut inside_each) {
        let mut up = Vec::new();
        let mut down = Vec::new();
        for i in 0..surface {
            let p = w.pos[i as usize];
            if !e.covers(p) {
                continue;
            }
            let (lo, hi) = (e.lower_y(p.x), e.upper_y(p.x));
            if p.y > lo + 0.03 && p.y < hi + 0.6 {
                up.push(i);
            }
            if p.y <= lo + 0.03 && p.y > lo - 0.4 {
                down.push(i);
            }
            if p.y > lo + 0.03 && p.y < hi - 0.03 {
                inside_eyes.insert(i);
                inside.push(i);
            }
        }
        regions.insert(format!("upper_lid_{side}"), up);
        regions.insert(format!("lower_lid_{side}"), down);
    }
    let cavity: BTreeSet<u32> = mouth
        .cavity_upper
        .iter()
        .chain(&mouth.cavity_lower)
        .chain(&mouth.tongue)
        .chain(&mouth.teeth)
        .chain(&mouth.teeth_lower)
        .copied()
        .collect();
    regions.insert("tongue".into(), mouth.tongue.clone());
    let skin: Vec<u32> = (0..surface).filter(|i| !inside_eyes.contains(i) && !cavity.contains(i)).collect();

    // Eyeballs behind the lids (`eyes`), the pupils' centres 3.5 / 3.6 at their front poles. The iris's
    // colour: he looks down, so the photo's iris lies below the eyes' centres; the mean of the photo
    // at the scan's eye-surface positions within 3 mm of each centre and at least 0.5 mm below it,
    // then brightened to IRIS_BRIGHTNESS in its brightest channel (the photo's eyes lie in the brows'
    // shadow, and the renderer shades the eyeball itself).
    let mut photo_uv: BTreeMap<u32, u32> = BTreeMap::new();
    for t in &w.tris {
        for &(p, u) in t {
            photo_uv.entry(p).or_insert(u);
        }
    }
    let mut iris_sum = [0.0f64; 3];
    for (inside, e) in inside_each.iter().zip(eye_c) {
        for &i in inside {
            let p = w.pos[i as usize];
            if (p.x - e.x).hypot(p.y - e.y) < 0.3
                && p.y < e.y - 0.05
                && let Some(&u) = photo_uv.get(&i)
            {
                let c = sample(&photo, w.uv[u as usize]);
                (0..3).for_each(|k| iris_sum[k] += c[k]);
            }
        }
    }
    let top = iris_sum[0].max(iris_sum[1]).max(iris_sum[2]).max(1e-9);
    let iris_rgb = iris_sum.map(|v| (v / top * IRIS_BRIGHTNESS).round() as u8);
    let sites = [(0, 42, 45), (1, 36, 39)].map(|(k, a, b)| eyes::EyeSite {
        centre: eye_c[k],
        width: lm[a].distance(lm[b]),
        front: front_at(&spos, eye_c[k].x, eye_c[k].y, 0.3),
        inside: inside_each[k].clone(),
    });
    let keep: BTreeSet<u32> = fps.values().copied().collect();
    let eyeballs = eyes::add(&mut w, [&sites[0], &sites[1]], &skin, &keep, iris_rgb);
    fps.insert("3.5".into(), eyeballs.eyes[0].vertices[0]);
    fps.insert("3.6".into(), eyeballs.eyes[1].vertices[0]);
    // The lip corners' FAPs move the skin (the cheeks with them), the lips and the cavity's dark rows,
    // never the teeth, the tongue or the eyes.
    let mut corners: Vec<u32> = skin.iter().chain(&mouth.cavity_upper).chain(&mouth.cavity_lower).copied().collect();
    corners.extend(mouth.path.iter().chain(&mouth.lower));
    corners.sort_unstable();
    corners.dedup();
    regions.insert("corners".into(), corners);
    regions.insert("skin".into(), skin);

    let texture = texture(&mut w, &inputs.jpg, &mouth, &eyeballs);
    let size = image_size(&texture);
    let built = Built {
        work: w,
        frame,
        scan_positions,
        scan_triangles,
        fps,
        regions,
        jaw: (jaw_pivot.to_array(), jaw),
        head_pivot: neck.to_array(),
        mouth,
        texture_size: size,
        eyes: eyeballs,
    };
    (built, texture)
}

fn decode(jpg: &[u8]) -> image::RgbImage {
    image::load_from_memory_with_format(jpg, image::ImageFormat::Jpeg).expect("james.jpg decodes").to_rgb8()
}

/// The photo's colour at a texture coordinate (nearest pixel).
fn sample(img: &image::RgbImage, uv: DVec2) -> [f64; 3] {
    let x = ((uv.x * f64::from(img.width())) as u32).min(img.width() - 1);
    let y = (((1.0 - uv.y) * f64::from(img.height())) as u32).min(img.height() - 1);
    img.get_pixel(x, y).0.map(f64::from)
}

/// Keeps only the triangles of the largest piece connected through shared positions.
fn keep_largest_piece(w: &mut Work) {
    let mut parent: Vec<u32> = (0..w.pos.len() as u32).collect();
    fn root(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            parent[i as usize] = parent[parent[i as usize] as usize];
            i = parent[i as usize];
        }
        i
    }
    for t in &w.tris {
        for k in 1..3 {
            let (a, b) = (root(&mut parent, t[0].0), root(&mut parent, t[k].0));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
            }
        }
    }
    let mut count: BTreeMap<u32, usize> = BTreeMap::new();
    for t in &w.tris {
        *count.entry(root(&mut parent, t[0].0)).or_default() += 1;
    }
    let Some((&big, _)) = count.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0))) else { return };
    w.tris.retain(|t| root(&mut parent, t[0].0) == big);
}

fn image_size(jpeg: &[u8]) -> (u32, u32) {
    let img = image::load_from_memory(jpeg).expect("the texture decodes");
    (img.width(), img.height())
}

fn centre(p: &[DVec3]) -> DVec3 {
    p.iter().fold(DVec3::ZERO, |s, &q| s + q) / p.len() as f64
}

fn cmp_dist(a: DVec3, b: DVec3, p: DVec3) -> std::cmp::Ordering {
    a.distance_squared(p).total_cmp(&b.distance_squared(p))
}

fn nearest(pos: &[DVec3], p: DVec3) -> u32 {
    let mut best = 0;
    for (i, q) in pos.iter().enumerate() {
        if q.distance_squared(p) < pos[best].distance_squared(p) {
            best = i;
        }
    }
    best as u32
}

/// The front-most position within `r` of (x, y) seen from the front.
fn front_at(pos: &[DVec3], x: f64, y: f64, r: f64) -> u32 {
    let mut best: Option<usize> = None;
    for (i, q) in pos.iter().enumerate() {
        if (q.x - x).powi(2) + (q.y - y).powi(2) < r * r && best.is_none_or(|b| q.z > pos[b].z) {
            best = Some(i);
        }
    }
    best.expect("a position near the point") as u32
}

/// y of the polyline (sorted by x or not: its segments are searched) at x, clamped at its ends.
fn interpolate_y(line: &[DVec3], x: f64) -> f64 {
    let (first, last) = (line[0], line[line.len() - 1]);
    let (lo, hi) = if first.x < last.x { (first, last) } else { (last, first) };
    if x <= lo.x {
        return lo.y;
    }
    if x >= hi.x {
        return hi.y;
    }
    for s in line.windows(2) {
        let (a, b) = if s[0].x < s[1].x { (s[0], s[1]) } else { (s[1], s[0]) };
        if x >= a.x && x <= b.x && b.x > a.x {
            return a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x);
        }
    }
    let near = line.iter().min_by(|a, b| (a.x - x).abs().total_cmp(&(b.x - x).abs())).expect("a line");
    near.y
}

/// An eye opening from its six landmarks (iBUG order within the eye: corner, two upper, corner, two
/// lower).
#[derive(Clone, Debug)]
pub struct Eye {
    upper: Vec<DVec3>,
    lower: Vec<DVec3>,
    x_range: (f64, f64),
    z_min: f64,
}

impl Eye {
    fn new(l: &[DVec3], _left: bool) -> Eye {
        let upper = vec![l[0], l[1], l[2], l[3]];
        let lower = vec![l[3], l[4], l[5], l[0]];
        let (a, b) = (l[0].x.min(l[3].x), l[0].x.max(l[3].x));
        let z_min = centre(l).z - 1.0;
        Eye { upper, lower, x_range: (a - 0.1, b + 0.1), z_min }
    }
    fn covers(&self, p: DVec3) -> bool {
        p.x > self.x_range.0 && p.x < self.x_range.1 && p.z > self.z_min
    }
    fn upper_y(&self, x: f64) -> f64 {
        interpolate_y(&self.upper, x)
    }
    fn lower_y(&self, x: f64) -> f64 {
        interpolate_y(&self.lower, x)
    }
}

/// Drops unused positions and texture coordinates, keeping the order of the rest.
fn compact(w: &mut Work) {
    let mut used_p = vec![u32::MAX; w.pos.len()];
    let mut used_t = vec![u32::MAX; w.uv.len()];
    let (mut np, mut nt) = (Vec::new(), Vec::new());
    let mut mark_p = vec![false; w.pos.len()];
    let mut mark_t = vec![false; w.uv.len()];
    for t in &w.tris {
        for &(p, u) in t {
            mark_p[p as usize] = true;
            mark_t[u as usize] = true;
        }
    }
    for (i, &m) in mark_p.iter().enumerate() {
        if m {
            used_p[i] = np.len() as u32;
            np.push(w.pos[i]);
        }
    }
    for (i, &m) in mark_t.iter().enumerate() {
        if m {
            used_t[i] = nt.len() as u32;
            nt.push(w.uv[i]);
        }
    }
    for t in &mut w.tris {
        for c in t.iter_mut() {
            *c = (used_p[c.0 as usize], used_t[c.1 as usize]);
        }
    }
    w.pos = np;
    w.uv = nt;
}

/// Splits every triangle whose centroid `pick` chooses into four (edge midpoints), and its
/// neighbours into two or three so that no edge is left with a midpoint on one side only.
fn refine(w: &mut Work, pick: impl Fn(DVec3) -> bool) {
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut split: BTreeSet<(u32, u32)> = BTreeSet::new();
    for t in &w.tris {
        let c = (w.pos[t[0].0 as usize] + w.pos[t[1].0 as usize] + w.pos[t[2].0 as usize]) / 3.0;
        if pick(c) {
            for k in 0..3 {
                split.insert(key(t[k].0, t[(k + 1) % 3].0));
            }
        }
    }
    let mut mid_p: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    let mut mid_t: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    let tris = std::mem::take(&mut w.tris);
    let mut out = Vec::with_capacity(tris.len() * 2);
    for t in tris {
        let mut mids: [Option<Corner>; 3] = [None; 3];
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if split.contains(&key(a.0, b.0)) {
                let pk = key(a.0, b.0);
                let p = *mid_p.entry(pk).or_insert_with(|| {
                    w.pos.push((w.pos[a.0 as usize] + w.pos[b.0 as usize]) * 0.5);
                    (w.pos.len() - 1) as u32
                });
                let tk = key(a.1, b.1);
                let u = *mid_t.entry(tk).or_insert_with(|| {
                    w.uv.push((w.uv[a.1 as usize] + w.uv[b.1 as usize]) * 0.5);
                    (w.uv.len() - 1) as u32
                });
                mids[k] = Some((p, u));
            }
        }
        match mids.iter().filter(|m| m.is_some()).count() {
            0 => out.push(t),
            3 => {
                let [m0, m1, m2] = mids.map(|m| m.expect("three midpoints"));
                out.push([t[0], m0, m2]);
                out.push([m0, t[1], m1]);
                out.push([m2, m1, t[2]]);
                out.push([m0, m1, m2]);
            }
            1 => {
                let k = mids.iter().position(|m| m.is_some()).expect("one midpoint");
                let m = mids[k].expect("one midpoint");
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                out.push([a, m, c]);
                out.push([m, b, c]);
            }
            _ => {
                // Two: rotate so that the unsplit edge is (c, a): edges (a, b) and (b, c) split.
                let k = mids.iter().position(|m| m.is_none()).expect("one edge unsplit");
                let (a, b, c) = (t[(k + 1) % 3], t[(k + 2) % 3], t[k]);
                let mab = mids[(k + 1) % 3].expect("split");
                let mbc = mids[(k + 2) % 3].expect("split");
                out.push([mab, b, mbc]);
                out.push([a, mab, mbc]);
                out.push([a, mbc, c]);
            }
        }
    }
    w.tris = out;
}

/// The shortest path along edges from `from` to `to` (Dijkstra; ties broken by index).
fn shortest_path(w: &Work, from: u32, to: u32) -> Vec<u32> {
    let mut adj: BTreeMap<u32, BTreeSet<u32>> = BTreeMap::new();
    for t in &w.tris {
        for k in 0..3 {
            let (a, b) = (t[k].0, t[(k + 1) % 3].0);
            adj.entry(a).or_default().insert(b);
            adj.entry(b).or_default().insert(a);
        }
    }
    #[derive(PartialEq)]
    struct Item(f64, u32);
    impl Eq for Item {}
    impl PartialOrd for Item {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Item {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
        }
    }
    let mut dist: BTreeMap<u32, f64> = BTreeMap::new();
    let mut prev: BTreeMap<u32, u32> = BTreeMap::new();
    let mut heap = BinaryHeap::new();
    dist.insert(from, 0.0);
    heap.push(Item(0.0, from));
    while let Some(Item(d, v)) = heap.pop() {
        if v == to {
            break;
        }
        if d > dist[&v] {
            continue;
        }
        for &n in &adj[&v] {
            let nd = d + w.pos[v as usize].distance(w.pos[n as usize]);
            if dist.get(&n).is_none_or(|&old| nd < old) {
                dist.insert(n, nd);
                prev.insert(n, v);
                heap.push(Item(nd, n));
            }
        }
    }
    let mut path = vec![to];
    while *path.last().expect("a path") != from {
        path.push(prev[path.last().expect("a path")]);
    }
    path.reverse();
    path
}

/// Duplicates the cut's interior positions for the triangles below the lip line, and builds the
/// cavity behind the opening.
fn cut_mouth(w: &mut Work, path: &[u32], line_y: impl Fn(f64) -> f64, skin_z: impl Fn(f64, f64) -> f64) -> Mouth {
    let n = path.len();
    assert!(n >= 4, "a lip line of several edges");
    let interior: BTreeMap<u32, usize> = path[1..n - 1].iter().enumerate().map(|(i, &p)| (p, i + 1)).collect();
    let mut lower = path.to_vec();
    for slot in lower.iter_mut().take(n - 1).skip(1) {
        w.pos.push(w.pos[*slot as usize]);
        *slot = (w.pos.len() - 1) as u32;
    }
    for t in &mut w.tris {
        if !t.iter().any(|c| interior.contains_key(&c.0)) {
            continue;
        }
        let c = (w.pos[t[0].0 as usize] + w.pos[t[1].0 as usize] + w.pos[t[2].0 as usize]) / 3.0;
        if c.y < line_y(c.x) {
            for corner in t.iter_mut() {
                if let Some(&k) = interior.get(&corner.0) {
                    corner.0 = lower[k];
                }
            }
        }
    }
    // The cavity: behind each interior position of the cut, upper teeth hanging behind the upper lip
    // (their gum line high enough that a raised lip shows tooth, not a dark gap), lower teeth just
    // behind the upper teeth's edge, and an upper, a back and a lower row, deepest in the middle;
    // fans close it at the corners. The teeth follow a dental arch: further back toward the corners,
    // and never closer than TEETH_BEHIND_SKIN to the skin in front of them. Texture coordinates are set
    // by `texture` (the dark and the teeth strips) from the code each corner carries.
    let mut m = Mouth { path: path.to_vec(), lower: lower.clone(), ..Mouth::default() };
    let (mut teeth, mut up_row, mut back_row, mut low_row) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut low_teeth, mut teeth_gum, mut low_gum) = (Vec::new(), Vec::new(), Vec::new());
    let push = |w: &mut Work, p: DVec3, row: &mut Vec<u32>| {
        w.pos.push(p);
        row.push((w.pos.len() - 1) as u32);
    };
    let behind = |p: DVec3| DVec3::new(p.x, p.y, p.z.min(skin_z(p.x, p.y) - TEETH_BEHIND_SKIN));
    for (k, &p) in path.iter().enumerate().take(n - 1).skip(1) {
        let t = k as f64 / (n - 1) as f64;
        let s = 4.0 * t * (1.0 - t);
        // The teeth's height profile: full across the front, shorter only near the corners.
        let h = s.sqrt();
        let base = w.pos[p as usize];
        let arch = 0.3 + 0.45 * (1.0 - s);
        push(w, behind(base + DVec3::new(0.0, UPPER_GUM * h, -arch - 0.15)), &mut teeth_gum);
        push(w, behind(base + DVec3::new(0.0, -0.2 * h, -arch)), &mut teeth);
        push(w, base + DVec3::new(0.0, 0.6 * s, -(arch + 0.45 + 0.45 * s)), &mut up_row);
        push(w, base + DVec3::new(0.0, 0.0, -(arch + 0.9 + 0.6 * s)), &mut back_row);
        push(w, base + DVec3::new(0.0, -0.6 * s, -(arch + 0.55 + 0.45 * s)), &mut low_row);
        push(w, behind(base + DVec3::new(0.0, -0.05 * h, -arch - 0.12)), &mut low_teeth);
        push(w, behind(base + DVec3::new(0.0, -LOWER_GUM * h, -arch - 0.25)), &mut low_gum);
    }
    m.teeth.extend(&teeth_gum);
    m.teeth_lower = low_teeth.clone();
    m.teeth_lower.extend(&low_gum);
    m.teeth = teeth.clone();
    m.cavity_upper = up_row.clone();
    m.cavity_upper.extend(&back_row);
    m.cavity_lower = low_row.clone();
    let rows: [&[u32]; 9] =
        [&path[1..n - 1], &teeth_gum, &teeth, &up_row, &back_row, &low_row, &low_teeth, &low_gum, &lower[1..n - 1]];
    // Each strip's two rows' codes (see `CavityCode`).
    use CavityCode::*;
    let codes = [
        (Lip, Roof),
        (Gum, Edge),
        (Roof, Mid),
        (Mid, Back),
        (Back, Mid),
        (Mid, Roof),
        (LowerEdge, LowerGum),
        (Roof, Lip),
    ];
    let (cr, cl) = (path[0], path[n - 1]);
    for (r, &(ca, cb)) in codes.iter().enumerate() {
        let (a, b) = (rows[r], rows[r + 1]);
        let (ma, mb) = (|p: u32| (p, CAVITY_MARK + ca as u32), |p: u32| (p, CAVITY_MARK + cb as u32));
        for k in 0..a.len() - 1 {
            w.tris.push([ma(a[k]), ma(a[k + 1]), mb(b[k + 1])]);
            w.tris.push([ma(a[k]), mb(b[k + 1]), mb(b[k])]);
        }
        let last = a.len() - 1;
        w.tris.push([ma(cr), ma(a[0]), mb(b[0])]);
        w.tris.push([ma(a[last]), ma(cl), mb(b[last])]);
    }
    m.rows = rows.iter().map(|r| r.to_vec()).collect();
    // Two-sided: every cavity triangle also with the opposite winding, so the renderer's back-face
    // culling never opens a hole when the lips and the jaw fold the strips over.
    let back: Vec<[Corner; 3]> = w.tris.iter().filter(|t| t[0].1 >= CAVITY_MARK).map(|t| [t[0], t[2], t[1]]).collect();
    w.tris.extend(back);
    m
}

/// Texture coordinate indices from here up mark cavity corners until [`texture`] places them:
/// `CAVITY_MARK + CavityCode`.
const CAVITY_MARK: u32 = u32::MAX - 24;

/// Where in the strips a cavity corner takes its colour.
#[derive(Clone, Copy, Debug)]
enum CavityCode {
    /// The roof just behind the teeth, and the fold between the lips' inside and the gums.
    Roof = 1,
    /// The upper and lower rows.
    Mid = 2,
    /// The back row: darkest.
    Back = 3,
    /// The upper teeth's gum, behind the upper lip.
    Gum = 4,
    /// The upper teeth's biting edge.
    Edge = 5,
    /// The lips' inside at the cut: lip-coloured, lit.
    Lip = 6,
    /// The lower teeth's biting edge.
    LowerEdge = 7,
    /// The lower teeth's gum, behind the lower lip.
    LowerGum = 8,
}

/// The texture coordinate index that marks a tongue corner until [`texture`] places it.
const TONGUE_UV: u32 = u32::MAX - 1;

/// A tongue in the cavity, behind the lower lip: a grid [`TONGUE_GRID`] 0.6 × the mouth's width across
/// and 1.3 cm long, its tip 0.45 cm behind the cut and 0.25 cm under it, rising 0.35 cm to its back
/// (so that an open mouth shows its top), its borders curving down and back; two-sided.
fn add_tongue(w: &mut Work, mouth: &mut Mouth, line_y: &impl Fn(f64) -> f64) {
    let line: Vec<DVec3> = mouth.path.iter().map(|&p| w.pos[p as usize]).collect();
    let xz: Vec<DVec3> = line.iter().map(|p| DVec3::new(p.x, p.z, 0.0)).collect();
    let (a, b) = (line[0].x, line[line.len() - 1].x);
    let (mid, half) = ((a + b) * 0.5, (b - a).abs() * 0.3);
    let (cols, rows) = TONGUE_GRID;
    let first = w.pos.len() as u32;
    for j in 0..=rows {
        let v = j as f64 / rows as f64;
        for i in 0..=cols {
            let u = 2.0 * i as f64 / cols as f64 - 1.0;
            let x = mid + half * u;
            let front = interpolate_y(&xz, x) - 0.45 - 0.25 * u * u;
            let z = front - 1.3 * v;
            let y = line_y(x) - 0.25 + 0.35 * v - 0.25 * u * u;
            w.pos.push(DVec3::new(x, y, z));
        }
    }
    mouth.tongue = (first..w.pos.len() as u32).collect();
    let at = |i: usize, j: usize| (first + (j * (cols + 1) + i) as u32, TONGUE_UV);
    for j in 0..rows {
        for i in 0..cols {
            let (p00, p10, p11, p01) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            for t in [[p00, p11, p10], [p00, p01, p11]] {
                w.tris.push(t);
                w.tris.push([t[0], t[2], t[1]]);
            }
        }
    }
}

/// Crops the photo to what the mesh uses, resizes it to [`TEXTURE_WIDTH`], adds the cavity's dark
/// strip below, remaps every texture coordinate, and returns the JPEG.
fn texture(w: &mut Work, jpg: &[u8], mouth: &Mouth, eyeballs: &eyes::Eyeballs) -> Vec<u8> {
    let img = decode(jpg);
    let (iw, ih) = (f64::from(img.width()), f64::from(img.height()));
    let used: BTreeSet<u32> = w.tris.iter().flatten().filter(|c| c.1 < CAVITY_MARK).map(|c| c.1).collect();
    let (mut x0, mut y0, mut x1, mut y1) = (iw, ih, 0.0f64, 0.0f64);
    for &t in &used {
        let uv = w.uv[t as usize];
        let (x, y) = (uv.x * iw, (1.0 - uv.y) * ih);
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let margin = 8.0;
    let (cx, cy) = (((x0 - margin).floor()).max(0.0), ((y0 - margin).floor()).max(0.0));
    let (cw, ch) = (((x1 + margin).ceil()).min(iw) - cx, ((y1 + margin).ceil()).min(ih) - cy);
    let crop = image::imageops::crop_imm(&img, cx as u32, cy as u32, cw as u32, ch as u32).to_image();
    let ow = TEXTURE_WIDTH;
    let oh = (ch * f64::from(ow) / cw).round() as u32;
    let resized = image::imageops::resize(&crop, ow, oh, image::imageops::FilterType::Lanczos3);
    let total_h = oh + STRIP_ROWS + TEETH_ROWS + LOWER_TEETH_ROWS + TONGUE_ROWS + eyes::EYE_ROWS;
    let mut out = image::RgbImage::new(ow, total_h);
    image::imageops::replace(&mut out, &resized, 0, 0);
    // The cut's length along the lips, cm: the teeth are painted to their real widths along it.
    let cut_length: f64 = mouth.path.windows(2).map(|e| w.pos[e[0] as usize].distance(w.pos[e[1] as usize])).sum();
    paint_cavity(&mut out, oh);
    paint_teeth(&mut out, oh + STRIP_ROWS, TEETH_ROWS, &UPPER_TEETH, cut_length, 1.0);
    paint_teeth(&mut out, oh + STRIP_ROWS + TEETH_ROWS, LOWER_TEETH_ROWS, &LOWER_TEETH, cut_length, 0.82);
    // The tongue's rows: pink, a little darker towards the bottom (the back of the tongue).
    for y in 0..TONGUE_ROWS {
        let f = f64::from(y) / f64::from(TONGUE_ROWS - 1);
        let rgb = [(168.0 - 50.0 * f) as u8, (84.0 - 30.0 * f) as u8, (88.0 - 30.0 * f) as u8];
        for x in 0..ow {
            out.put_pixel(x, oh + STRIP_ROWS + TEETH_ROWS + LOWER_TEETH_ROWS + y, image::Rgb(rgb));
        }
    }
    // The eyeballs' rows: the painted tile (`eyes::paint`).
    let eye_top = oh + STRIP_ROWS + TEETH_ROWS + LOWER_TEETH_ROWS + TONGUE_ROWS;
    eyes::paint(&mut out, eye_top, eyeballs.iris_rgb);
    let th = f64::from(total_h);
    for uv in &mut w.uv {
        let (x, y) = (uv.x * iw, (1.0 - uv.y) * ih);
        let (nx, ny) = ((x - cx) / cw * f64::from(ow), (y - cy) / ch * f64::from(oh));
        *uv = DVec2::new(nx / f64::from(ow), 1.0 - ny / th);
    }
    eyes::place_uvs(w, eyeballs, eye_top, ow, total_h);
    // Cavity coordinates: along the strips by column (position along the cut), down them by code.
    let n = mouth.path.len();
    let mut column: BTreeMap<u32, usize> = BTreeMap::new();
    for row in &mouth.rows {
        for (k, &p) in row.iter().enumerate() {
            column.insert(p, k + 1);
        }
    }
    column.insert(mouth.path[0], 0);
    column.insert(mouth.path[n - 1], n - 1);
    let dark = |depth: f64| f64::from(oh) + 1.0 + depth * f64::from(STRIP_ROWS - 2);
    let teeth_top = f64::from(oh + STRIP_ROWS);
    let lower_top = teeth_top + f64::from(TEETH_ROWS);
    let mut cav_uv: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for t in &mut w.tris {
        for c in t.iter_mut().filter(|c| c.1 >= CAVITY_MARK && c.1 < TONGUE_UV) {
            let k = column[&c.0];
            let row = match c.1 - CAVITY_MARK {
                1 => dark(CAVITY_DEPTHS[1]),
                2 => dark(CAVITY_DEPTHS[2]),
                3 => dark(CAVITY_DEPTHS[3]),
                4 => teeth_top + 0.5,
                5 => teeth_top + f64::from(TEETH_ROWS) - 0.5,
                6 => dark(CAVITY_DEPTHS[0]),
                7 => lower_top + 0.5,
                _ => lower_top + f64::from(LOWER_TEETH_ROWS) - 0.5,
            };
            let u = (0.05 + 0.9 * k as f64 / (n - 1) as f64).clamp(0.0, 1.0);
            let next = w.uv.len() as u32;
            let idx = *cav_uv.entry((c.0, c.1)).or_insert(next);
            if idx == next {
                w.uv.push(DVec2::new(u, 1.0 - row / th));
            }
            c.1 = idx;
        }
    }
    // Tongue coordinates: across the strip by column, down its middle rows by row.
    let (cols, rows) = TONGUE_GRID;
    let mut tongue_uv: BTreeMap<u32, u32> = BTreeMap::new();
    for t in &mut w.tris {
        for c in t.iter_mut().filter(|c| c.1 == TONGUE_UV) {
            let k = mouth.tongue.iter().position(|&q| q == c.0).expect("a tongue position");
            let (i, j) = (k % (cols + 1), k / (cols + 1));
            let u = 0.1 + 0.8 * i as f64 / cols as f64;
            let row = f64::from(oh + STRIP_ROWS + TEETH_ROWS + LOWER_TEETH_ROWS)
                + 4.0
                + f64::from(TONGUE_ROWS - 8) * j as f64 / rows as f64;
            let next = w.uv.len() as u32;
            let idx = *tongue_uv.entry(c.0).or_insert(next);
            if idx == next {
                w.uv.push(DVec2::new(u, 1.0 - row / th));
            }
            c.1 = idx;
        }
    }
    let mut bytes = Vec::new();
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, JPEG_QUALITY);
    out.write_with_encoder(enc).expect("the texture encodes");
    bytes
}

/// Linear interpolation through `stops` (position, colour), positions increasing, clamped at the ends.
fn ramp(stops: &[(f64, [f64; 3])], t: f64) -> [f64; 3] {
    let (first, last) = (stops[0], stops[stops.len() - 1]);
    if t <= first.0 {
        return first.1;
    }
    for s in stops.windows(2) {
        let ((a, ca), (b, cb)) = (s[0], s[1]);
        if t <= b {
            let f = (t - a) / (b - a);
            return [0, 1, 2].map(|k| ca[k] + (cb[k] - ca[k]) * f);
        }
    }
    last.1
}

fn rgb8(c: [f64; 3]) -> image::Rgb<u8> {
    image::Rgb(c.map(|v| v.round().clamp(0.0, 255.0) as u8))
}

/// The mouth's share of light at `u` along the strips (the cut's ends at 0.05 and 0.95): 1 in the
/// middle, falling to about a third at the corners, where the cheeks shade the inside of the mouth.
fn mouth_light(u: f64) -> f64 {
    let e = (((u - 0.5) / 0.45) * ((u - 0.5) / 0.45)).min(1.0);
    1.0 - 0.65 * e * e
}

/// The cavity strip, rows `top .. top + STRIP_ROWS`, painted (not photographed): down the strip the
/// depth into the mouth, from the lips' moist inside (pink-red) through the fold behind the teeth to
/// the throat (near black); along it darker toward the corners ([`mouth_light`]).
fn paint_cavity(out: &mut image::RgbImage, top: u32) {
    let stops = [
        (CAVITY_DEPTHS[0], [128.0, 52.0, 57.0]),
        (CAVITY_DEPTHS[1], [96.0, 36.0, 40.0]),
        (CAVITY_DEPTHS[2], [40.0, 13.0, 15.0]),
        (CAVITY_DEPTHS[3], [9.0, 3.0, 4.0]),
    ];
    let width = out.width();
    for y in 0..STRIP_ROWS {
        let c = ramp(&stops, f64::from(y) / f64::from(STRIP_ROWS - 1));
        for x in 0..width {
            let l = mouth_light((f64::from(x) + 0.5) / f64::from(width));
            out.put_pixel(x, top + y, rgb8(c.map(|v| v * l)));
        }
    }
}

/// A teeth strip, rows `top .. top + rows`, painted (not photographed): the gum at the top, the
/// biting edge at the bottom (the lower teeth's strip is read upside down). Along the strip, teeth of
/// `widths` (cm, from the middle outward, the cut being `cut_length` cm from u = 0.05 to 0.95), each
/// a rounded crown lit brightest down its middle, a scalloped gum line that dips between teeth, a
/// thin shadow between neighbours, an edge that rounds off at the crown's corners and turns a little
/// translucent; teeth further back darker, as in a real smile, and `light` over all of it.
fn paint_teeth(out: &mut image::RgbImage, top: u32, rows: u32, widths: &[f64], cut_length: f64, light: f64) {
    let width = out.width();
    let depth_light = [1.0, 0.94, 0.84, 0.7, 0.58, 0.48];
    let behind = [52.0, 26.0, 28.0];
    for x in 0..width {
        let u = (f64::from(x) + 0.5) / f64::from(width);
        let along = ((u - 0.5) / 0.9 * cut_length).abs();
        // Which tooth, and how far across it (0 toward the middle of the mouth, 1 away).
        let (mut start, mut tooth) = (0.0, None);
        for (i, &w) in widths.iter().enumerate() {
            if along < start + w {
                tooth = Some((i, (along - start) / w));
                break;
            }
            start += w;
        }
        let l = light * mouth_light(u);
        for y in 0..rows {
            let t = (f64::from(y) + 0.5) / f64::from(rows);
            let c = match tooth {
                None => behind,
                Some((i, fx)) => {
                    let q = 4.0 * fx * (1.0 - fx);
                    let f = depth_light[i.min(depth_light.len() - 1)];
                    let gum_line = 0.2 + 0.17 * (1.0 - q);
                    let edge = 1.0 - 0.16 * (1.0 - q) * (1.0 - q);
                    let side = fx.min(1.0 - fx);
                    if t < gum_line {
                        let g = ramp(&[(0.0, [150.0, 68.0, 76.0]), (gum_line, [200.0, 106.0, 112.0])], t);
                        g.map(|v| v * f)
                    } else if t > edge || side < 0.035 {
                        behind.map(|v| v * f)
                    } else {
                        let enamel = ramp(
                            &[
                                (gum_line, [214.0, 196.0, 168.0]),
                                (gum_line + 0.12, [238.0, 232.0, 214.0]),
                                (0.86, [240.0, 236.0, 222.0]),
                                (1.0, [196.0, 200.0, 206.0]),
                            ],
                            t,
                        );
                        let shade = (0.68 + 0.32 * q.sqrt()) * (0.7 + 0.3 * ((side - 0.035) / 0.06).min(1.0));
                        enamel.map(|v| v * shade * f)
                    }
                }
            };
            out.put_pixel(x, top + y, rgb8(c.map(|v| v * l)));
        }
    }
}

/// The OBJ: positions in cm to 0.001, texture coordinates to 1e-5, triangles.
pub fn obj_text(w: &Work) -> String {
    let header = [
        "facecast \"james\" face: made by tools/james-face from menpo3d 0.8.6's james.obj, do not edit by hand"
            .to_string(),
        format!(
            "{} positions, {} texture coordinates, {} triangles; +x the face's left, +y up, +z forward, cm",
            w.pos.len(),
            w.uv.len(),
            w.tris.len()
        ),
    ];
    let positions: Vec<[f64; 3]> = w.pos.iter().map(|p| p.to_array()).collect();
    let uvs: Vec<[f64; 2]> = w.uv.iter().map(|t| [t.x.clamp(0.0, 1.0), t.y.clamp(0.0, 1.0)]).collect();
    write_obj(&header, "james", &positions, &uvs, &w.tris)
}
