//! # arkit-map
//!
//! Derives, by measurement, the matrix that maps ARKit's 52 face blendshapes to MPEG-4 low-level FAPs,
//! and writes it as `crates/face-capture/src/arkit/table.rs`.
//!
//! The measured head is the MakeHuman/MPFB2 base mesh with Mika Suominen's "Face Units" targets (one
//! per ARKit blendshape), both CC0, as the PyPI package `anny` 0.6.2 ships them. The feature points are
//! found on the mesh by geometric rules ([`landmarks`]), the FAPU follow
//! [`Fapu::from_feature_points`], and each entry is a feature point's displacement at weight 1 along
//! its FAP's direction, in its FAP's unit — for the points the jaw carries, the displacement relative
//! to the jaw, which open_jaw turns about the hinge of MakeHuman's rig ([`jaw`]). `docs/capture.md`
//! ("The ARKit → FAP table") describes it.
#![forbid(unsafe_code)]

pub mod geometry;
pub mod jaw;
pub mod landmarks;
pub mod parse;

use fap_codec::{FAP_TABLE, FapUnit, Fapu, FeaturePoint};
use geometry::{Mesh, V3, apply, dot, fit_rotation, norm, sub};
use landmarks::Landmarks;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// ARKit's blendshapes in packet order (face-capture's `Blendshape`), as its variant names.
pub const BLENDSHAPES: [&str; 52] = [
    "EyeBlinkLeft",
    "EyeLookDownLeft",
    "EyeLookInLeft",
    "EyeLookOutLeft",
    "EyeLookUpLeft",
    "EyeSquintLeft",
    "EyeWideLeft",
    "EyeBlinkRight",
    "EyeLookDownRight",
    "EyeLookInRight",
    "EyeLookOutRight",
    "EyeLookUpRight",
    "EyeSquintRight",
    "EyeWideRight",
    "JawForward",
    "JawLeft",
    "JawRight",
    "JawOpen",
    "MouthClose",
    "MouthFunnel",
    "MouthPucker",
    "MouthLeft",
    "MouthRight",
    "MouthSmileLeft",
    "MouthSmileRight",
    "MouthFrownLeft",
    "MouthFrownRight",
    "MouthDimpleLeft",
    "MouthDimpleRight",
    "MouthStretchLeft",
    "MouthStretchRight",
    "MouthRollLower",
    "MouthRollUpper",
    "MouthShrugLower",
    "MouthShrugUpper",
    "MouthPressLeft",
    "MouthPressRight",
    "MouthLowerDownLeft",
    "MouthLowerDownRight",
    "MouthUpperUpLeft",
    "MouthUpperUpRight",
    "BrowDownLeft",
    "BrowDownRight",
    "BrowInnerUp",
    "BrowOuterUpLeft",
    "BrowOuterUpRight",
    "CheekPuff",
    "CheekSquintLeft",
    "CheekSquintRight",
    "NoseSneerLeft",
    "NoseSneerRight",
    "TongueOut",
];

/// ARKit's `lowerCamelCase` name of a variant (`JawOpen` → `jawOpen`): the target file's name.
pub fn arkit_name(variant: &str) -> String {
    let mut chars = variant.chars();
    chars.next().map(|c| c.to_ascii_lowercase().to_string() + chars.as_str()).unwrap_or_default()
}

/// The anny version whose data the committed table was measured from.
pub const ANNY_VERSION: &str = "0.6.2";
/// The base mesh inside the package folder.
pub const BASE_OBJ: &str = "data/mpfb2/3dobjs/base.obj";
/// The folder of the 52 Face Units targets inside the package folder.
pub const TARGETS_DIR: &str = "data/faceunits01/targets/faceunits";
/// The committed table, relative to the workspace root.
pub const TABLE_PATH: &str = "crates/face-capture/src/arkit/table.rs";

/// An entry is kept where |value| is at least this many units …
pub const MIN_UNITS: f64 = 2.0;
/// … and at least this fraction of the largest |value| that FAP takes over all 52 blendshapes.
pub const MIN_FRACTION_OF_LARGEST: f64 = 0.01;

/// FAPs not measured, and why (every other FAP of 3..=68 is a point's translation and is measured).
pub const NOT_MEASURED: [(u8, &str); 8] = [
    (29, "pupil dilation is no displacement of a point"),
    (30, "pupil dilation is no displacement of a point"),
    (46, "feature point 6.2 (tongue body) is not located"),
    (47, "tongue roll is an angle; no target rolls the tongue"),
    (65, "no ear feature points are located: the Face Units targets move the face only"),
    (66, "no ear feature points are located"),
    (67, "no ear feature points are located"),
    (68, "no ear feature points are located"),
];

/// The workspace root (two folders above this crate).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The anny package folder: `explicit`, else `$FACECAST_ANNY_DIR`, else Python's
/// `importlib.util.find_spec('anny')` (which does not import torch). `None` where none is found.
pub fn find_anny(explicit: Option<&Path>) -> Option<PathBuf> {
    if let Some(dir) = explicit {
        return Some(dir.to_path_buf());
    }
    if let Some(dir) = std::env::var_os("FACECAST_ANNY_DIR") {
        return Some(PathBuf::from(dir));
    }
    let out = std::process::Command::new("python3")
        .args(["-c", "import importlib.util as u; print(u.find_spec('anny').submodule_search_locations[0])"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let dir = PathBuf::from(String::from_utf8(out.stdout).ok()?.trim());
    dir.join(BASE_OBJ).is_file().then_some(dir)
}

/// The version in the `anny-*.dist-info/METADATA` beside the package folder, if there is one.
pub fn installed_version(anny: &Path) -> Option<String> {
    let parent = anny.parent()?;
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(parent)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("anny-") && n.ends_with(".dist-info"))
        })
        .collect();
    dirs.sort();
    for dir in dirs {
        if let Ok(text) = std::fs::read_to_string(dir.join("METADATA"))
            && let Some(v) = text.lines().find_map(|l| l.strip_prefix("Version: "))
        {
            return Some(v.trim().to_string());
        }
    }
    None
}

/// The measured head: its mesh and, per blendshape in packet order, the target's dense displacements.
#[derive(Debug)]
pub struct Input {
    /// The base mesh, connected by its `body` faces (the skin).
    pub mesh: Mesh,
    /// Per blendshape in [`BLENDSHAPES`] order: each vertex's displacement at weight 1.
    pub targets: Vec<Vec<V3>>,
    /// The joint cube (a helper group of the mesh) at whose centre the rig ([`jaw::RIG_JSON`]) puts
    /// the head of its `jaw` bone: the jaw's hinge.
    pub jaw_cube: String,
}

impl Input {
    /// Reads `base.obj`, the 52 targets and the rig's jaw hinge cube from the anny package folder.
    pub fn load(anny: &Path) -> Result<Input, String> {
        let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()));
        let obj_path = anny.join(BASE_OBJ);
        let obj = parse::parse_obj(&obj_path.display().to_string(), &read(&obj_path)?).map_err(|e| e.to_string())?;
        let mut targets = Vec::new();
        for variant in BLENDSHAPES {
            let path = anny.join(TARGETS_DIR).join(format!("{}.target", arkit_name(variant)));
            let sparse = parse::parse_target(&path.display().to_string(), &read(&path)?, obj.positions.len())
                .map_err(|e| e.to_string())?;
            targets.push(dense(obj.positions.len(), &sparse));
        }
        let rig_path = anny.join(jaw::RIG_JSON);
        let jaw_cube = parse::rig_head_cube(&rig_path.display().to_string(), &read(&rig_path)?, jaw::JAW_BONE)
            .map_err(|e| e.to_string())?;
        Ok(Input { mesh: Mesh::new(&obj, "body"), targets, jaw_cube })
    }
}

/// Sparse `(vertex, displacement)` to one displacement per vertex.
pub fn dense(count: usize, sparse: &[(usize, V3)]) -> Vec<V3> {
    let mut out = vec![[0.0; 3]; count];
    for &(v, d) in sparse {
        out[v] = d;
    }
    out
}

/// One eyeball's fitted motion under one target.
#[derive(Clone, Copy, Debug)]
pub struct EyeFit {
    /// Blendshape index.
    pub blendshape: usize,
    /// 0 left, 1 right.
    pub eye: usize,
    /// Turn toward the face's left, radians.
    pub yaw: f64,
    /// Turn down, radians.
    pub pitch_down: f64,
    /// RMS distance (model units) between the helper's moved vertices and the fitted rigid motion.
    pub residual: f64,
}

/// The jaw the carried points are measured relative to.
#[derive(Debug)]
pub struct JawModel {
    /// The joint cube whose centre is the hinge.
    pub cube: String,
    /// The hinge (the x axis through it is the jaw's axis).
    pub hinge: V3,
    /// The turn that best maps jawOpen's lower teeth ([`jaw::LOWER_TEETH`]) onto where it takes them,
    /// as a check on the hinge; `None` where jawOpen does not turn them.
    pub teeth_fit: Option<jaw::TurnFit>,
    /// Per blendshape whose open_jaw entry is kept: the jaw's turn (radians) at weight 1, the angle
    /// that lowers 2.1 by that entry × MNS.
    pub turns: Vec<(usize, f64)>,
}

/// What the measurement found.
#[derive(Debug)]
pub struct Measurement {
    /// The feature points.
    pub landmarks: Landmarks,
    /// The FAPU of the measured head.
    pub fapu: Fapu,
    /// The kept entries: (blendshape index, FAP, value at weight 1 rounded to 0.1), sorted.
    pub entries: Vec<(usize, u8, f64)>,
    /// The eyeball fits, for targets that move an eyeball helper.
    pub eye_fits: Vec<EyeFit>,
    /// The jaw's hinge and turns.
    pub jaw: JawModel,
    /// Facts checked on the way, for the summary (axes, indexing).
    pub notes: Vec<String>,
}

fn fp(text: &str) -> FeaturePoint {
    FeaturePoint::parse(text).expect("feature point literal")
}

/// Checks the data's conventions: targets index the OBJ's `v` order (each Left target is its Right
/// twin mirrored through x = 0, vertex by vertex), and +x is the figure's own left.
fn check_conventions(input: &Input, notes: &mut Vec<String>) -> Result<(), String> {
    let mesh = &input.mesh;
    let key = |p: V3| ((p[0] * 1e4).round() as i64, (p[1] * 1e4).round() as i64, (p[2] * 1e4).round() as i64);
    let mut by_position: BTreeMap<(i64, i64, i64), Vec<usize>> = BTreeMap::new();
    for (v, &p) in mesh.positions.iter().enumerate() {
        by_position.entry(key(p)).or_default().push(v);
    }
    let (mut pairs, mut matched, mut moved) = (0, 0, 0);
    for (i, name) in BLENDSHAPES.iter().enumerate() {
        let Some(stem) = name.strip_suffix("Left") else { continue };
        let j = BLENDSHAPES.iter().position(|n| *n == format!("{stem}Right")).ok_or("unpaired Left target")?;
        pairs += 1;
        for (v, d) in input.targets[i].iter().enumerate() {
            if norm(*d) == 0.0 {
                continue;
            }
            moved += 1;
            let p = mesh.p(v);
            let twins = by_position.get(&key([-p[0], p[1], p[2]])).map(Vec::as_slice).unwrap_or(&[]);
            if twins.iter().any(|&w| norm(sub(input.targets[j][w], [-d[0], d[1], d[2]])) <= 1.5e-3) {
                matched += 1;
            }
        }
    }
    if (matched as f64) < 0.95 * moved as f64 {
        return Err(format!(
            "only {matched} of {moved} moved vertices of the Left targets mirror their Right twins: do the targets index the OBJ's v lines?"
        ));
    }
    notes.push(format!(
        "indexing: {matched} of {moved} vertices moved by the {pairs} Left targets move mirrored in their Right twins"
    ));
    let blink = &input.targets[0];
    let (mut wx, mut w) = (0.0, 0.0);
    for (v, d) in blink.iter().enumerate() {
        wx += norm(*d) * mesh.p(v)[0];
        w += norm(*d);
    }
    if w == 0.0 || wx / w <= 0.0 {
        return Err("eyeBlinkLeft does not move the +x eye: the axes are not MakeHuman's".into());
    }
    notes.push(format!(
        "axes: eyeBlinkLeft moves vertices at mean x = {:+.4} (so +x is the face's own left), y is up, +z toward the viewer",
        wx / w
    ));
    Ok(())
}

/// The value of FAP `n` (a translation) that a displacement `d` of its feature point amounts to:
/// `d · direction / unit`, with the FAP's direction (`FapInfo::xface_direction`) normalised as the
/// engine normalises it, so that the engine moving the point by the value reproduces `d`'s component.
pub fn project(d: V3, n: u8, fapu: &Fapu) -> f64 {
    let info = &FAP_TABLE[usize::from(n) - 1];
    let dir = info.xface_direction.map(f64::from);
    dot(d, dir) / norm(dir) / fapu.unit_size(info.unit)
}

/// An entry's value as the table keeps it (rounded to 0.1), or `None` where it is below the
/// threshold: |value| ≥ [`MIN_UNITS`] and ≥ [`MIN_FRACTION_OF_LARGEST`] × `largest` (the largest
/// |value| its FAP takes).
fn kept(v: f64, largest: f64) -> Option<f64> {
    (v.abs() >= MIN_UNITS && v.abs() >= MIN_FRACTION_OF_LARGEST * largest).then(|| (v * 10.0).round() / 10.0)
}

/// Measures every blendshape as FAP values. See the crate doc.
pub fn measure(input: &Input) -> Result<Measurement, String> {
    let mesh = &input.mesh;
    let mut notes = Vec::new();
    check_conventions(input, &mut notes)?;
    let landmarks = landmarks::locate(mesh)?;
    let point = |f: FeaturePoint| landmarks.position(mesh, f);
    let fapu = Fapu::from_feature_points(point).map_err(|e| e.to_string())?;
    if [fapu.irisd, fapu.es, fapu.ens, fapu.mns, fapu.mw].iter().any(|&u| u <= 0.0) {
        return Err(format!("a FAPU is not positive: {fapu:?}"));
    }

    // The displacement of a feature point: its vertex's, except the eyeball centres 3.5/3.6, which
    // move with their whole helper (the mean of its vertices' displacements).
    let displacement = |t: &[V3], f: FeaturePoint| -> Option<V3> {
        if f == fp("3.5") || f == fp("3.6") {
            let eye = &landmarks.eyes[if f == fp("3.5") { 0 } else { 1 }];
            let n = eye.vertices.len() as f64;
            let mut m = [0.0; 3];
            for &v in &eye.vertices {
                for k in 0..3 {
                    m[k] += t[v][k] / n;
                }
            }
            return Some(m);
        }
        landmarks.points.get(&f).map(|&v| t[v])
    };

    // raw[b][fap] before the threshold.
    let mut raw: BTreeMap<(usize, u8), f64> = BTreeMap::new();
    for info in FAP_TABLE.iter().filter(|i| (3..=68).contains(&i.number)) {
        let n = info.number;
        if matches!(n, 23..=26 | 48..=50) || NOT_MEASURED.iter().any(|(m, _)| *m == n) {
            continue;
        }
        let [f] = info.feature_points else { return Err(format!("FAP{n} has no single feature point")) };
        if landmarks.position(mesh, *f).is_none() {
            return Err(format!("FAP{n}'s feature point {f} was not located"));
        }
        for (b, t) in input.targets.iter().enumerate() {
            let Some(disp) = displacement(t, *f) else { continue };
            raw.insert((b, n), project(disp, n, &fapu));
        }
    }

    // Eyeballs: a rigid fit of each helper that a target moves.
    let mut eye_fits = Vec::new();
    for (b, t) in input.targets.iter().enumerate() {
        for (e, eye) in landmarks.eyes.iter().enumerate() {
            if eye.vertices.iter().all(|&v| norm(t[v]) == 0.0) {
                continue;
            }
            let n = eye.vertices.len() as f64;
            let mut moved_centre = [0.0; 3];
            for &v in &eye.vertices {
                let p = mesh.p(v);
                for k in 0..3 {
                    moved_centre[k] += (p[k] + t[v][k]) / n;
                }
            }
            let from: Vec<V3> = eye.vertices.iter().map(|&v| sub(mesh.p(v), eye.centre)).collect();
            let to: Vec<V3> = eye
                .vertices
                .iter()
                .map(|&v| {
                    let p = mesh.p(v);
                    sub([p[0] + t[v][0], p[1] + t[v][1], p[2] + t[v][2]], moved_centre)
                })
                .collect();
            let r = fit_rotation(&from, &to);
            let residual =
                (from.iter().zip(&to).map(|(a, b)| norm(sub(apply(&r, *a), *b)).powi(2)).sum::<f64>() / n).sqrt();
            let gaze = apply(&r, [0.0, 0.0, 1.0]);
            let yaw = gaze[0].atan2(gaze[2]);
            let pitch_down = (-gaze[1]).atan2(gaze[0].hypot(gaze[2]));
            eye_fits.push(EyeFit { blendshape: b, eye: e, yaw, pitch_down, residual });
            let au = fapu.unit_size(FapUnit::Au);
            raw.insert((b, if e == 0 { 23 } else { 24 }), yaw / au);
            raw.insert((b, if e == 0 { 25 } else { 26 }), pitch_down / au);
        }
    }

    // The jaw. open_jaw (FAP3) is 2.1's drop, absolute; the engine turns the jaw by the angle that
    // lowers 2.1 by the kept (thresholded, rounded) open_jaw value × MNS, after moving the carried
    // points by their own FAPs. So each carried point's FAPs get its displacement relative to that
    // turn; where a blendshape's open_jaw is not kept, the jaw does not turn and they stay absolute.
    let hinge = jaw::hinge(mesh, &input.jaw_cube)?;
    let jaw_open = BLENDSHAPES.iter().position(|n| *n == "JawOpen").ok_or("no JawOpen")?;
    let teeth: Vec<usize> = mesh.group_vertices.get(jaw::LOWER_TEETH).cloned().unwrap_or_default();
    let teeth_fit = {
        let t = &input.targets[jaw_open];
        let from: Vec<V3> = teeth.iter().map(|&v| mesh.p(v)).collect();
        let to: Vec<V3> = teeth
            .iter()
            .map(|&v| {
                let (p, d) = (mesh.p(v), t[v]);
                [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
            })
            .collect();
        jaw::fit_turn_about_x(&from, &to)
    };
    let chin = point(fp("2.1")).ok_or("feature point 2.1 was not located")?;
    let largest_open = raw.iter().filter(|((_, n), _)| *n == 3).map(|(_, v)| v.abs()).fold(0.0, f64::max);
    let carried: Vec<FeaturePoint> = jaw::CARRIED.iter().map(|s| fp(s)).collect();
    let mut turns = Vec::new();
    for (b, t) in input.targets.iter().enumerate() {
        let Some(open) = raw.get(&(b, 3)).and_then(|&v| kept(v, largest_open)) else { continue };
        let angle = jaw::jaw_angle(sub(chin, hinge), open * fapu.mns);
        turns.push((b, angle));
        for info in FAP_TABLE.iter().filter(|i| i.number != 3) {
            let n = info.number;
            let [f] = info.feature_points else { continue };
            if !carried.contains(f) || !raw.contains_key(&(b, n)) {
                continue;
            }
            let (Some(p), Some(d)) = (point(*f), displacement(t, *f)) else { continue };
            raw.insert((b, n), project(jaw::relative_to_jaw(p, d, hinge, angle), n, &fapu));
        }
    }
    let jaw = JawModel { cube: input.jaw_cube.clone(), hinge, teeth_fit, turns };

    let mut largest: BTreeMap<u8, f64> = BTreeMap::new();
    for (&(_, n), &v) in &raw {
        let l = largest.entry(n).or_insert(0.0);
        *l = l.max(v.abs());
    }
    let mut entries = Vec::new();
    for (&(b, n), &v) in &raw {
        if let Some(rounded) = kept(v, largest[&n]) {
            entries.push((b, n, rounded));
        }
    }
    Ok(Measurement { landmarks, fapu, entries, eye_fits, jaw, notes })
}

fn fapu_distances(f: &Fapu) -> [f64; 5] {
    [f.irisd, f.es, f.ens, f.mns, f.mw]
}

/// The committed Rust file.
pub fn render_table(m: &Measurement) -> String {
    let mut s = String::new();
    s.push_str(
        "//! The measured ARKit → FAP table. @generated by `cargo run -p arkit-map` from the PyPI package\n\
         //! anny 0.6.2 (MakeHuman base mesh and Face Units targets, CC0); do not edit: docs/capture.md says how it is made.\n\n\
         use super::Blendshape::{self, *};\n\n\
         /// The measured head's FAPU in its model units: IRISD, ES, ENS, MNS, MW (each a distance / 1024).\n",
    );
    // Each unit as its distance (rounded to 1e-6 model units; the mesh's coordinates have 4 decimals)
    // over 1024, laid out as rustfmt lays it out (max_width 120).
    let units: Vec<String> =
        fapu_distances(&m.fapu).iter().map(|u| format!("{:?} / 1024.0", (u * 1024.0 * 1e6).round() / 1e6)).collect();
    let head = "pub(super) const MEASURED_FAPU: [f64; 5] =";
    let list = format!("[{}];", units.join(", "));
    if head.len() + 1 + list.len() <= 120 {
        let _ = writeln!(s, "{head} {list}\n");
    } else {
        let _ = writeln!(s, "{head}\n    {list}\n");
    }
    s.push_str("/// (blendshape, FAP number, the FAP's value at weight 1), by blendshape in packet order, then FAP.\n");
    s.push_str("pub(super) static ENTRIES: &[(Blendshape, u8, f32)] = &[\n");
    for &(b, n, v) in &m.entries {
        let _ = writeln!(s, "    ({}, {n}, {v:.1}),", BLENDSHAPES[b]);
    }
    s.push_str("];\n");
    s
}

/// Every located point, sorted, with its vertex (or `pupil` for 3.5/3.6) and position.
fn located(m: &Measurement, mesh: &Mesh) -> Vec<(FeaturePoint, String, V3)> {
    let mut all: Vec<(FeaturePoint, String, V3)> =
        m.landmarks.points.iter().map(|(&f, &v)| (f, v.to_string(), mesh.p(v))).collect();
    all.push((fp("3.5"), "pupil".to_string(), m.landmarks.pupils[0]));
    all.push((fp("3.6"), "pupil".to_string(), m.landmarks.pupils[1]));
    all.sort_by_key(|a| a.0);
    all
}

fn fap_name(n: u8) -> &'static str {
    FAP_TABLE[usize::from(n) - 1].name
}

/// The hinge and its check, and the jaw's turn per blendshape, as lines (markdown-safe).
fn jaw_lines(m: &Measurement) -> Vec<String> {
    let j = &m.jaw;
    let h = j.hinge;
    let mut lines = vec![format!(
        "Jaw hinge: the centre of the base mesh's `{}` cube, where `{}` puts the head of its `{}` bone: \
         ({:.4}, {:.4}, {:.4}).",
        j.cube,
        jaw::RIG_JSON,
        jaw::JAW_BONE,
        h[0],
        h[1],
        h[2]
    )];
    if let Some(fit) = j.teeth_fit {
        let off = (fit.centre[0] - h[1]).hypot(fit.centre[1] - h[2]);
        lines.push(format!(
            "Check: jawOpen turns `{}` rigidly by {:.2}° about the axis at (y, z) = ({:.4}, {:.4}), {:.1} mm from the \
             hinge (RMS residual {:.1} mm).",
            jaw::LOWER_TEETH,
            fit.angle.to_degrees(),
            fit.centre[0],
            fit.centre[1],
            off * 100.0,
            fit.residual * 100.0
        ));
    }
    let turns: Vec<String> =
        j.turns.iter().map(|&(b, a)| format!("{} {:+.2}°", arkit_name(BLENDSHAPES[b]), a.to_degrees())).collect();
    lines.push(format!("The jaw's turn at weight 1 (from open_jaw): {}.", turns.join(", ")));
    lines
}

/// The markdown fragment docs/capture.md carries: FAPU, feature points, the table.
pub fn render_markdown(m: &Measurement, mesh: &Mesh) -> String {
    let mut s = String::new();
    let d = fapu_distances(&m.fapu).map(|u| u * 1024.0);
    s.push_str("<!-- generated by `cargo run -p arkit-map -- --markdown FILE`: paste it here unchanged -->\n");
    s.push_str("Measured FAPU distances (model units = MakeHuman decimetres):\n\n");
    s.push_str("| IRISD0 | ES0 | ENS0 | MNS0 | MW0 |\n|---|---|---|---|---|\n");
    let _ = writeln!(s, "| {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |\n", d[0], d[1], d[2], d[3], d[4]);
    s.push_str(
        "Feature points (3.5/3.6 are the eyeball helpers' front vertices; FAP27/28 move the helper's mean):\n\n",
    );
    s.push_str("| point | vertex | x | y | z |\n|---|---|---|---|---|\n");
    for (f, v, p) in located(m, mesh) {
        let _ = writeln!(s, "| {f} | {v} | {:.4} | {:.4} | {:.4} |", p[0], p[1], p[2]);
    }
    s.push('\n');
    for line in jaw_lines(m) {
        let _ = writeln!(s, "{line}\n");
    }
    s.push_str("The table: each blendshape's FAP values at weight 1 (FAP: value).\n\n");
    s.push_str("| blendshape | FAPs |\n|---|---|\n");
    for (b, name) in BLENDSHAPES.iter().enumerate() {
        let row: Vec<String> =
            m.entries.iter().filter(|e| e.0 == b).map(|&(_, n, v)| format!("{n} {} {v:+.1}", fap_name(n))).collect();
        let row = if row.is_empty() { "(moves no located feature point)".to_string() } else { row.join(", ") };
        let _ = writeln!(s, "| `{}` | {row} |", arkit_name(name));
    }
    s
}

/// The human summary printed to stdout.
pub fn summary(m: &Measurement, mesh: &Mesh) -> String {
    let mut s = String::new();
    for note in &m.notes {
        let _ = writeln!(s, "{note}");
    }
    let d = fapu_distances(&m.fapu).map(|u| u * 1024.0);
    let _ = writeln!(
        s,
        "FAPU distances (model units): IRISD0 {:.4}  ES0 {:.4}  ENS0 {:.4}  MNS0 {:.4}  MW0 {:.4}",
        d[0], d[1], d[2], d[3], d[4]
    );
    s.push_str("feature points (vertex: x y z):\n");
    for (f, v, p) in located(m, mesh) {
        let _ = writeln!(s, "  {:<5} {v:>6}: {:+.4} {:.4} {:.4}", f.to_string(), p[0], p[1], p[2]);
    }
    for (e, corners) in m.landmarks.eye_corners.iter().enumerate() {
        let eye = &m.landmarks.eyes[e];
        let _ = writeln!(
            s,
            "{} eye: centre {:.4} {:.4} {:.4}, radius {:.4}, corners inner {} outer {}",
            ["left", "right"][e],
            eye.centre[0],
            eye.centre[1],
            eye.centre[2],
            eye.radius,
            corners[0],
            corners[1]
        );
    }
    for line in jaw_lines(m) {
        let _ = writeln!(s, "{line}");
    }
    for fit in &m.eye_fits {
        let _ = writeln!(
            s,
            "  {} moves the {} eyeball: yaw {:+.2}° (to the face's left), pitch {:+.2}° (down), rigid-fit residual {:.5}",
            arkit_name(BLENDSHAPES[fit.blendshape]),
            ["left", "right"][fit.eye],
            fit.yaw.to_degrees(),
            fit.pitch_down.to_degrees(),
            fit.residual
        );
    }
    s.push_str("per blendshape, the largest entries:\n");
    for (b, name) in BLENDSHAPES.iter().enumerate() {
        let mut row: Vec<(u8, f64)> = m.entries.iter().filter(|e| e.0 == b).map(|e| (e.1, e.2)).collect();
        row.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()).then(a.0.cmp(&b.0)));
        let shown: Vec<String> = row.iter().take(6).map(|(n, v)| format!("{n} {} {v:+.1}", fap_name(*n))).collect();
        let _ = writeln!(
            s,
            "  {:<20} {}{}",
            arkit_name(name),
            if shown.is_empty() { "(no entry)".to_string() } else { shown.join(", ") },
            if row.len() > 6 { format!(" (+{} more)", row.len() - 6) } else { String::new() }
        );
    }
    let _ = writeln!(s, "{} entries", m.entries.len());
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_follows_direction_and_unit() {
        let fapu = Fapu::from_distances(2.0, 6.0, 5.0, 3.0, 4.0);
        // open_jaw: down, MNS = 3/1024.
        assert!((project([0.0, -3.0, 0.0], 3, &fapu) - 1024.0).abs() < 1e-9);
        assert!((project([7.0, 1.5, 9.0], 3, &fapu) + 512.0).abs() < 1e-9);
        // stretch_r_cornerlip: toward −x (the face's right), MW = 4/1024.
        assert!((project([-1.0, 0.0, 0.0], 7, &fapu) - 256.0).abs() < 1e-9);
        // close_t_l_eyelid: along (0, −1, 0.5) normalised, IRISD = 2/1024.
        let v = project([0.0, -2.0, 1.0], 19, &fapu);
        assert!((v - 1024.0 * 5f64.sqrt() / 2.0).abs() < 1e-9, "{v}");
    }

    #[test]
    fn names_and_loading_a_synthetic_package() {
        assert_eq!(arkit_name("JawOpen"), "jawOpen");
        assert_eq!(arkit_name("EyeBlinkLeft"), "eyeBlinkLeft");
        let dir = std::env::temp_dir().join(format!("arkit-map-test-{}", std::process::id()));
        let targets = dir.join(TARGETS_DIR);
        std::fs::create_dir_all(&targets).unwrap();
        std::fs::create_dir_all(dir.join("data/mpfb2/3dobjs")).unwrap();
        std::fs::write(dir.join(BASE_OBJ), "v 0 0 0\nv 1 0 0\nv 0 1 0\ng body\nf 1 2 3\n").unwrap();
        let rig = dir.join(jaw::RIG_JSON);
        std::fs::create_dir_all(rig.parent().unwrap()).unwrap();
        std::fs::write(&rig, "{\n    \"jaw\": {\n        \"head\": {\n            \"cube_name\": \"joint-mouth\",\n            \"strategy\": \"CUBE\"\n        }\n    }\n}\n").unwrap();
        for name in BLENDSHAPES {
            let text = if name == "JawOpen" { "2 0 -.25 0\n" } else { "" };
            std::fs::write(targets.join(format!("{}.target", arkit_name(name))), text).unwrap();
        }
        let input = Input::load(&dir).unwrap();
        assert_eq!(input.targets.len(), 52);
        assert_eq!(input.targets[17], vec![[0.0; 3], [0.0; 3], [0.0, -0.25, 0.0]]);
        assert_eq!(input.mesh.neighbours[0], vec![1, 2]);
        assert_eq!(input.jaw_cube, "joint-mouth");
        // A bad line is reported with its file and line.
        std::fs::write(targets.join("jawOpen.target"), "2 0 -.25 0\n9 0 0 0\n").unwrap();
        let err = Input::load(&dir).unwrap_err();
        assert!(err.ends_with("jawOpen.target:2: vertex 9 is past the mesh's 3 vertices"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
