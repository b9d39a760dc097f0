//! `facecast model inspect`.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::ExitCode;

use fap_codec::fap_info;
use peri_engine::Face;
use peri_engine::face::PeriSource;
use serde::Serialize;

use crate::commands::face_arg;
use crate::out::outln;

#[derive(Debug, Serialize)]
struct FeaturePointReport {
    /// Position index.
    position: u32,
    /// Model units.
    at: [f32; 3],
    /// Texture pixels, when the position is drawn with a texture coordinate.
    texture: Option<[f32; 2]>,
}

#[derive(Debug, Serialize)]
struct FapuReport {
    /// Model units per FAPU.
    irisd: f64,
    es: f64,
    ens: f64,
    mns: f64,
    mw: f64,
    /// The neutral distances themselves (FAPU × 1024), model units.
    irisd0: f64,
    es0: f64,
    ens0: f64,
    mns0: f64,
    mw0: f64,
}

#[derive(Debug, Serialize)]
struct DrivingReport {
    fap: u8,
    name: &'static str,
    sign: f32,
}

#[derive(Debug, Serialize)]
struct RectReport {
    x: u32,
    y: u32,
    width: u32,
    height: u32,
}

#[derive(Debug, Serialize)]
struct PeriReport {
    name: String,
    driving_faps: Vec<DrivingReport>,
    fmax: f32,
    rect: RectReport,
    has_side_view: bool,
    source: &'static str,
    /// Where the side view came from, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    side_source: Option<&'static str>,
    front: String,
    side: Option<String>,
    anchors: Vec<String>,
    /// Whether loading resampled it onto this face by its anchors.
    placed: bool,
    /// The smallest and largest ratio of the frontal image.
    ratio_range: [f32; 2],
}

#[derive(Debug, Serialize)]
struct RegionReport {
    name: String,
    faps: Vec<u8>,
    positions: usize,
}

#[derive(Debug, Serialize)]
struct RigReport {
    jaw: Option<usize>,
    head: Option<usize>,
    eye_l: Option<usize>,
    eye_r: Option<usize>,
    pupil_l: usize,
    pupil_r: usize,
    tongue: usize,
}

#[derive(Debug, Serialize)]
struct Report {
    model: String,
    name: String,
    description: String,
    /// Positions (what deformation moves and feature points name).
    vertices: usize,
    /// Drawn vertices (a position on a texture seam is drawn by several).
    drawn_vertices: usize,
    triangles: usize,
    texture: [u32; 2],
    feature_points: BTreeMap<String, FeaturePointReport>,
    fapu: FapuReport,
    animates: Vec<u8>,
    regions: Vec<RegionReport>,
    rig: RigReport,
    peris: Vec<PeriReport>,
}

pub fn run(model: Option<&Path>, json: bool) -> Result<ExitCode, String> {
    let face = face_arg::load_face(model)?;
    let label = model.map_or_else(face_arg::embedded_label, |m| m.display().to_string());
    let report = report(&face, label)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?);
    } else {
        print_text(&report);
    }
    Ok(ExitCode::SUCCESS)
}

fn report(face: &Face, model: String) -> Result<Report, String> {
    let m = &face.model;
    let fapu = m.fapu().map_err(|e| format!("{model}: {e}"))?;
    let feature_points = m
        .feature_points
        .iter()
        .map(|(p, &v)| {
            let at = m.mesh.positions[v as usize].to_array();
            (p.to_string(), FeaturePointReport { position: v, at, texture: face.texture_point(*p) })
        })
        .collect();
    let peris = face
        .peris
        .iter()
        .map(|lp| {
            let p = &lp.peri;
            let logs = p.front.logs();
            let lo = logs.iter().copied().min().unwrap_or(0);
            let hi = logs.iter().copied().max().unwrap_or(0);
            let ratio = |l: i16| 2f32.powf(f32::from(l) / 1024.0);
            PeriReport {
                name: p.name.clone(),
                driving_faps: p
                    .driving
                    .iter()
                    .map(|d| DrivingReport { fap: d.fap, name: fap_info(d.fap).map_or("?", |i| i.name), sign: d.sign })
                    .collect(),
                fmax: p.fmax,
                rect: RectReport { x: p.rect.x, y: p.rect.y, width: p.rect.width, height: p.rect.height },
                has_side_view: p.side.is_some(),
                source: lp.source.as_str(),
                side_source: lp.side_source.map(PeriSource::as_str),
                front: lp.front_file.clone(),
                side: lp.side_file.clone(),
                anchors: lp.anchors.iter().map(|a| a.point.to_string()).collect(),
                placed: lp.placed,
                ratio_range: [ratio(lo), ratio(hi)],
            }
        })
        .collect();
    let r = &face.rig;
    Ok(Report {
        model,
        name: face.manifest.name.clone(),
        description: face.manifest.description.clone(),
        vertices: m.mesh.positions.len(),
        drawn_vertices: m.mesh.vertices.len(),
        triangles: m.mesh.triangles.len(),
        texture: [face.texture.width(), face.texture.height()],
        feature_points,
        fapu: FapuReport {
            irisd: fapu.irisd,
            es: fapu.es,
            ens: fapu.ens,
            mns: fapu.mns,
            mw: fapu.mw,
            irisd0: fapu.irisd * 1024.0,
            es0: fapu.es * 1024.0,
            ens0: fapu.ens * 1024.0,
            mns0: fapu.mns * 1024.0,
            mw0: fapu.mw * 1024.0,
        },
        animates: face.animates.iter().collect(),
        regions: face
            .regions
            .iter()
            .map(|g| RegionReport { name: g.name.clone(), faps: g.faps.clone(), positions: g.positions.len() })
            .collect(),
        rig: RigReport {
            jaw: r.jaw.as_ref().map(|j| j.1.len()),
            head: r.head.as_ref().map(|h| h.1.as_ref().map_or(m.mesh.positions.len(), Vec::len)),
            eye_l: r.eyes[0].as_ref().map(|e| e.1.len()),
            eye_r: r.eyes[1].as_ref().map(|e| e.1.len()),
            pupil_l: r.pupils[0].len(),
            pupil_r: r.pupils[1].len(),
            tongue: r.tongue.len(),
        },
        peris,
    })
}

fn print_text(r: &Report) {
    outln!("model      {}", r.model);
    outln!("name       {}", r.name);
    if !r.description.is_empty() {
        outln!("about      {}", r.description);
    }
    outln!("mesh       {} vertices ({} drawn), {} triangles", r.vertices, r.drawn_vertices, r.triangles);
    outln!("texture    {}×{}", r.texture[0], r.texture[1]);
    let f = &r.fapu;
    outln!(
        "FAPU       IRISD0 {:.4}  ES0 {:.4}  ENS0 {:.4}  MNS0 {:.4}  MW0 {:.4}  (model units)",
        f.irisd0,
        f.es0,
        f.ens0,
        f.mns0,
        f.mw0
    );
    let mut names: Vec<&str> = r.feature_points.keys().map(String::as_str).collect();
    names.sort_by_key(|n| fap_codec::FeaturePoint::parse(n));
    outln!("points     {}: {}", names.len(), names.join(" "));
    outln!("animates   {} of the 66 low-level FAPs", r.animates.len());
    for g in &r.regions {
        let faps: Vec<String> = g.faps.iter().map(u8::to_string).collect();
        outln!("region     {:<12} {:>6} positions, FAPs {}", g.name, g.positions, faps.join(" "));
    }
    let part = |n: Option<usize>| n.map_or("-".to_string(), |n| n.to_string());
    outln!(
        "rig        jaw {}  head {}  eyes {}/{}  pupils {}/{}  tongue {}",
        part(r.rig.jaw),
        part(r.rig.head),
        part(r.rig.eye_l),
        part(r.rig.eye_r),
        r.rig.pupil_l,
        r.rig.pupil_r,
        r.rig.tongue
    );
    outln!("peris      {}", r.peris.len());
    for p in &r.peris {
        let driving: Vec<String> = p
            .driving_faps
            .iter()
            .map(|d| format!("{}FAP{} {}", if d.sign < 0.0 { "−" } else { "" }, d.fap, d.name))
            .collect();
        outln!(
            "  {:<12} {:<9} {}x{}+{}+{}{}{}  Fmax {}  ratio {:.2}..{:.2}",
            p.name,
            p.source,
            p.rect.width,
            p.rect.height,
            p.rect.x,
            p.rect.y,
            match p.side_source {
                Some(s) if s != p.source => format!("  +side ({s})"),
                Some(_) => "  +side".to_string(),
                None => String::new(),
            },
            if p.placed { "  (placed by anchors)" } else { "" },
            p.fmax,
            p.ratio_range[0],
            p.ratio_range[1]
        );
        outln!("  {:<12} driven by {}", "", driving.join(", "));
    }
}
