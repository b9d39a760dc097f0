//! Reading a face: the manifest, then the mesh, the texture and each PERI, each checked against
//! what came before, so that every error names the file and the place in it.

use std::collections::{BTreeMap, BTreeSet};

use fap_codec::{FAP_COUNT, FapMask, FeaturePoint};
use glam::Vec3;

use super::manifest::{FORMAT, Manifest, PartEntry, PeriEntry};
use super::{
    Face, FaceError, FaceFiles, LibraryPeri, MANIFEST, MAX_IMAGE_BYTES, MAX_IMAGE_SIDE, MAX_MANIFEST_BYTES,
    MAX_MESH_BYTES, MAX_PERIS, Region, ratio_png, texture_point,
};
use crate::deform::Rig;
use crate::model::{FaceModel, ModelError, parse_obj};
use crate::peri::placement::Anchor;
use crate::peri::{DrivingFap, Peri};
use crate::texture::{Rect, Texture};

/// How close (pixels) every anchor must already be to its target for a PERI to be used as stored.
const PLACED_TOLERANCE: f32 = 0.01;

pub(super) fn load(files: &dyn FaceFiles) -> Result<Face, FaceError> {
    let mfile = files.display(MANIFEST);
    let bytes = files.read(MANIFEST, MAX_MANIFEST_BYTES)?;
    let manifest = parse_manifest(&mfile, &bytes)?;
    let bad = |path: String, message: String| FaceError::Manifest { file: mfile.clone(), path, message };
    if manifest.format != FORMAT {
        return Err(bad("format".into(), format!("expected \"{FORMAT}\", found \"{}\"", manifest.format)));
    }
    check_path(&manifest.mesh).map_err(|m| bad("mesh".into(), m))?;
    check_path(&manifest.texture).map_err(|m| bad("texture".into(), m))?;

    // The mesh.
    let mesh_file = files.display(&manifest.mesh);
    let mesh_bytes = files.read(&manifest.mesh, MAX_MESH_BYTES)?;
    let text = std::str::from_utf8(&mesh_bytes).map_err(|e| FaceError::Obj {
        file: mesh_file.clone(),
        error: line_column_of_byte(&mesh_bytes, e.valid_up_to(), "expected UTF-8 text, found an invalid byte"),
    })?;
    let mesh = parse_obj(text).map_err(|error| FaceError::Obj { file: mesh_file.clone(), error })?;
    let positions = mesh.positions.len();

    // Feature points, FAPs, regions and rig, against the mesh.
    let mut feature_points = BTreeMap::new();
    for (name, &vertex) in &manifest.feature_points {
        let path = format!("feature_points.\"{name}\"");
        let point = FeaturePoint::parse(name)
            .filter(|p| (2..=11).contains(&p.group) && p.index >= 1)
            .ok_or_else(|| bad(path.clone(), format!("expected a feature point such as \"2.1\", found \"{name}\"")))?;
        check_index(vertex, positions).map_err(|m| bad(path, m))?;
        feature_points.insert(point, vertex);
    }
    let animates = match &manifest.animates {
        None => {
            let mut all = FapMask::EMPTY;
            (3..=FAP_COUNT as u8).for_each(|n| all.set(n, true));
            all
        }
        Some(list) => {
            let mut mask = FapMask::EMPTY;
            for (i, &n) in list.iter().enumerate() {
                if !(3..=FAP_COUNT as u8).contains(&n) {
                    return Err(bad(format!("animates[{i}]"), format!("expected a FAP in 3..={FAP_COUNT}, found {n}")));
                }
                mask.set(n, true);
            }
            mask
        }
    };
    let mut regions = Vec::new();
    let mut confined: BTreeMap<u8, String> = BTreeMap::new();
    for (i, r) in manifest.regions.iter().enumerate() {
        for (j, &n) in r.faps.iter().enumerate() {
            let path = format!("regions[{i}].faps[{j}]");
            if !(3..=FAP_COUNT as u8).contains(&n) {
                return Err(bad(path, format!("expected a FAP in 3..={FAP_COUNT}, found {n}")));
            }
            if let Some(other) = confined.insert(n, r.name.clone()) {
                return Err(bad(path, format!("FAP{n} is already confined to region \"{other}\"")));
            }
        }
        check_indices(&r.vertices, positions).map_err(|(j, m)| bad(format!("regions[{i}].vertices[{j}]"), m))?;
        regions.push(Region { name: r.name.clone(), faps: r.faps.clone(), positions: r.vertices.clone() });
    }
    let rig = rig(&manifest, positions).map_err(|(path, m)| bad(path, m))?;

    let model = FaceModel::new(mesh, feature_points, animates).map_err(|error| {
        let file = match error {
            ModelError::UvOutOfRange { .. } | ModelError::DegenerateTriangle { .. } => mesh_file.clone(),
            _ => mfile.clone(),
        };
        FaceError::Model { file, error }
    })?;
    model.fapu().map_err(|error| FaceError::Model { file: mfile.clone(), error })?;

    // The texture.
    let texture = decode_texture(files, &manifest.texture)?;

    // The PERI library.
    if manifest.peris.len() > MAX_PERIS {
        return Err(bad("peris".into(), format!("expected at most {MAX_PERIS} PERIs, found {}", manifest.peris.len())));
    }
    let mut names = BTreeSet::new();
    let mut peris = Vec::with_capacity(manifest.peris.len());
    for (i, entry) in manifest.peris.iter().enumerate() {
        if entry.name.is_empty() || !names.insert(entry.name.as_str()) {
            return Err(bad(
                format!("peris[{i}].name"),
                format!("expected a unique, non-empty name, found \"{}\"", entry.name),
            ));
        }
        peris.push(load_peri(files, &mfile, i, entry, &model, &texture)?);
    }

    Ok(Face { manifest, model, texture, animates, regions, rig, peris })
}

fn parse_manifest(file: &str, bytes: &[u8]) -> Result<Manifest, FaceError> {
    serde_json::from_slice(bytes).map_err(|e| FaceError::Json {
        file: file.to_string(),
        line: e.line(),
        column: e.column(),
        message: strip_position(&e.to_string()),
    })
}

/// serde_json appends " at line L column C"; the error carries those separately.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(k) => message[..k].to_string(),
        None => message.to_string(),
    }
}

fn line_column_of_byte(bytes: &[u8], offset: usize, message: &str) -> crate::model::ObjError {
    let before = &bytes[..offset.min(bytes.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = offset - before.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1) + 1;
    crate::model::ObjError { line, column, message: message.to_string() }
}

/// A relative path inside the folder: no `..`, no root, no drive, no backslash.
fn check_path(path: &str) -> Result<(), String> {
    let ok = !path.is_empty()
        && !path.starts_with('/')
        && !path.contains('\\')
        && !path.contains(':')
        && path.split('/').all(|part| !part.is_empty() && part != "..");
    if ok { Ok(()) } else { Err(format!("expected a relative path inside the face folder, found \"{path}\"")) }
}

fn check_index(vertex: u32, positions: usize) -> Result<(), String> {
    if (vertex as usize) < positions {
        Ok(())
    } else {
        Err(format!("expected a position index below {positions} (the mesh's `v` count), found {vertex}"))
    }
}

fn check_indices(list: &[u32], positions: usize) -> Result<(), (usize, String)> {
    match list.iter().position(|&v| v as usize >= positions) {
        Some(j) => Err((j, check_index(list[j], positions).unwrap_err())),
        None => Ok(()),
    }
}

/// A rig part, or where and why it is wrong.
type PartResult = Result<Option<(Vec3, Vec<u32>)>, (String, String)>;

fn rig(manifest: &Manifest, positions: usize) -> Result<Rig, (String, String)> {
    let r = &manifest.rig;
    let part = |name: &str, p: &Option<PartEntry>| -> PartResult {
        match p {
            None => Ok(None),
            Some(p) => {
                check_indices(&p.vertices, positions).map_err(|(j, m)| (format!("rig.{name}.vertices[{j}]"), m))?;
                Ok(Some((Vec3::from_array(p.pivot), p.vertices.clone())))
            }
        }
    };
    let list = |name: &str, l: &[u32]| -> Result<Vec<u32>, (String, String)> {
        check_indices(l, positions).map_err(|(j, m)| (format!("rig.{name}[{j}]"), m))?;
        Ok(l.to_vec())
    };
    let head = match &r.head {
        None => None,
        Some(h) => {
            if let Some(v) = &h.vertices {
                check_indices(v, positions).map_err(|(j, m)| (format!("rig.head.vertices[{j}]"), m))?;
            }
            Some((Vec3::from_array(h.pivot), h.vertices.clone()))
        }
    };
    Ok(Rig {
        jaw: part("jaw", &r.jaw)?,
        head,
        eyes: [part("eye_l", &r.eye_l)?, part("eye_r", &r.eye_r)?],
        pupils: [list("pupil_l", &r.pupil_l)?, list("pupil_r", &r.pupil_r)?],
        tongue: list("tongue", &r.tongue)?,
    })
}

fn decode_texture(files: &dyn FaceFiles, path: &str) -> Result<Texture, FaceError> {
    let file = files.display(path);
    let bytes = files.read(path, MAX_IMAGE_BYTES)?;
    super::decode_image(&bytes).map_err(|message| FaceError::Image { file, message })
}

fn load_peri(
    files: &dyn FaceFiles,
    mfile: &str,
    i: usize,
    e: &PeriEntry,
    model: &FaceModel,
    texture: &Texture,
) -> Result<LibraryPeri, FaceError> {
    let bad = |field: &str, message: String| FaceError::Manifest {
        file: mfile.to_string(),
        path: format!("peris[{i}].{field}"),
        message,
    };
    check_path(&e.front).map_err(|m| bad("front", m))?;
    if let Some(side) = &e.side {
        check_path(side).map_err(|m| bad("side", m))?;
    }
    let [x, y, w, h] = e.rect;
    let rect = Rect::new(x, y, w, h);
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(bad("rect", format!("expected a width and height in 1..={MAX_IMAGE_SIDE}, found {w}×{h}")));
    }
    let mut driving = Vec::with_capacity(e.driving.len());
    for (j, d) in e.driving.iter().enumerate() {
        if !(3..=FAP_COUNT as u8).contains(&d.fap) {
            return Err(bad(
                &format!("driving[{j}].fap"),
                format!("expected a FAP in 3..={FAP_COUNT}, found {}", d.fap),
            ));
        }
        if d.sign != 1.0 && d.sign != -1.0 {
            return Err(bad(&format!("driving[{j}].sign"), format!("expected 1 or -1, found {}", d.sign)));
        }
        driving.push(DrivingFap { fap: d.fap, sign: d.sign });
    }
    if driving.is_empty() {
        return Err(bad("driving", "expected at least one driving FAP".into()));
    }
    if !(e.fmax.is_finite() && e.fmax > 0.0) {
        return Err(bad("fmax", format!("expected a positive number, found {}", e.fmax)));
    }
    let mut anchors = Vec::with_capacity(e.anchors.len());
    for (name, &at) in &e.anchors {
        let point = FeaturePoint::parse(name).ok_or_else(|| {
            bad(&format!("anchors.\"{name}\""), format!("expected a feature point, found \"{name}\""))
        })?;
        anchors.push(Anchor { point, at });
    }
    if anchors.len() == 1 {
        return Err(bad("anchors", "expected none, or at least two anchors (one cannot fix scale)".into()));
    }
    let read_ratio = |path: &str| -> Result<crate::peri::RatioImage, FaceError> {
        let file = files.display(path);
        let bytes = files.read(path, MAX_IMAGE_BYTES)?;
        let ratio = ratio_png::decode(&bytes).map_err(|error| FaceError::Ratio { file: file.clone(), error })?;
        if (ratio.width(), ratio.height()) != (w, h) {
            return Err(FaceError::Ratio {
                file,
                error: ratio_png::RatioPngError::Ratio(crate::peri::PeriError::SizeMismatch {
                    expected: (w, h),
                    found: ratio.logs().len(),
                }),
            });
        }
        Ok(ratio)
    };
    if e.side.is_none() && e.side_source.is_some() {
        return Err(bad("side_source", "a side_source needs a side image".into()));
    }
    let front = read_ratio(&e.front)?;
    let side = e.side.as_deref().map(read_ratio).transpose()?;
    let stored = Peri::new(&e.name, rect, front, side, driving, e.fmax)
        .map_err(|err| FaceError::peri(mfile, i, &e.name, err))?;
    let size = (texture.width(), texture.height());
    let target = |p: FeaturePoint| model.feature_points.get(&p).and_then(|&v| texture_point(model, texture, v));
    let already = anchors.iter().all(|a| {
        target(a.point)
            .is_some_and(|t| (t[0] - a.at[0]).abs() <= PLACED_TOLERANCE && (t[1] - a.at[1]).abs() <= PLACED_TOLERANCE)
    });
    let (peri, placed) = if already {
        if !rect.fits(size.0, size.1) {
            return Err(bad("rect", format!("rectangle {rect} does not fit the {}×{} texture", size.0, size.1)));
        }
        (stored, false)
    } else {
        (stored.placed(&anchors, target, size).map_err(|err| FaceError::peri(mfile, i, &e.name, err))?, true)
    };
    Ok(LibraryPeri {
        peri,
        source: e.source,
        front_file: e.front.clone(),
        side_file: e.side.clone(),
        side_source: e.side.as_ref().map(|_| e.side_source.unwrap_or(e.source)),
        anchors,
        placed,
    })
}
