//! A synthetic face: a flat grid carrying every feature point the translational FAPs, the jaw and
//! the FAPU need, laid out like a face (+x is the face's own left, +y up, +z toward the viewer), with
//! two pupils just in front of it and a small tongue behind it.
//! It is a real model — the engine treats it like any other — made to test and measure the engine
//! without a scanned head.

use std::collections::BTreeMap;

use fap_codec::{FapMask, FeaturePoint};
use glam::Vec3;

use super::{FaceModel, parse_obj};
use crate::deform::{Rig, translational};

/// The feature points, in model units: FAPU IRISD0 0.8, ES0 6, ENS0 5, MNS0 4, MW0 5.
pub const POINTS: &[(u8, u8, [f32; 3])] = &[
    (2, 1, [0.0, -4.0, 0.0]),
    (2, 2, [0.0, 1.0, 0.0]),
    (2, 3, [0.0, 0.6, 0.0]),
    (2, 4, [1.5, 0.8, 0.0]),
    (2, 5, [-1.5, 0.8, 0.0]),
    (2, 6, [0.8, 1.0, 0.0]),
    (2, 7, [-0.8, 1.0, 0.0]),
    (2, 8, [0.8, 0.6, 0.0]),
    (2, 9, [-0.8, 0.6, 0.0]),
    (2, 10, [0.0, -3.0, 0.0]),
    (3, 1, [3.0, 10.4, 0.0]),
    (3, 2, [-3.0, 10.4, 0.0]),
    (3, 3, [3.0, 9.6, 0.0]),
    (3, 4, [-3.0, 9.6, 0.0]),
    (3, 5, [3.0, 10.0, 0.0]),
    (3, 6, [-3.0, 10.0, 0.0]),
    (4, 1, [1.0, 12.0, 0.0]),
    (4, 2, [-1.0, 12.0, 0.0]),
    (4, 3, [3.0, 12.5, 0.0]),
    (4, 4, [-3.0, 12.5, 0.0]),
    (4, 5, [5.0, 12.0, 0.0]),
    (4, 6, [-5.0, 12.0, 0.0]),
    (5, 1, [4.0, 3.0, 0.0]),
    (5, 2, [-4.0, 3.0, 0.0]),
    (5, 3, [3.5, 5.0, 0.0]),
    (5, 4, [-3.5, 5.0, 0.0]),
    (6, 1, [0.0, 0.8, -0.5]),
    (6, 2, [0.0, 0.8, -1.5]),
    (6, 3, [0.6, 0.8, -1.0]),
    (6, 4, [-0.6, 0.8, -1.0]),
    (8, 1, [0.0, 1.6, 0.0]),
    (8, 2, [0.0, 0.0, 0.0]),
    (8, 3, [2.5, 0.8, 0.0]),
    (8, 4, [-2.5, 0.8, 0.0]),
    (8, 5, [1.2, 1.5, 0.0]),
    (8, 6, [-1.2, 1.5, 0.0]),
    (8, 7, [1.2, 0.1, 0.0]),
    (8, 8, [-1.2, 0.1, 0.0]),
    (9, 1, [1.0, 5.5, 0.0]),
    (9, 2, [-1.0, 5.5, 0.0]),
    (9, 3, [0.0, 6.0, 1.0]),
    (9, 15, [0.0, 5.0, 0.0]),
    (10, 1, [7.0, 9.0, 0.0]),
    (10, 2, [-7.0, 9.0, 0.0]),
    (10, 3, [7.5, 8.0, 0.0]),
    (10, 4, [-7.5, 8.0, 0.0]),
];

/// How many positions ring each pupil, at a third of the iris's radius from its centre (the neutral
/// pupil), `PUPIL_Z` in front of the face.
pub const PUPIL_RING: usize = 8;
/// How far in front of the face plane the pupil rings lie.
pub const PUPIL_Z: f32 = 0.02;
/// Where the eyeballs turn: one iris diameter behind each pupil centre.
pub const EYE_DEPTH: f32 = 0.8;
/// The tongue's positions besides 6.1–6.4: its midline's middle and its four corners (y = 0.8,
/// behind the mouth; 6.1 is the tip, 6.2 the body, 6.3 and 6.4 the sides).
pub const TONGUE: [[f32; 3]; 5] =
    [[0.0, 0.8, -1.0], [0.6, 0.8, -0.5], [-0.6, 0.8, -0.5], [0.6, 0.8, -1.5], [-0.6, 0.8, -1.5]];

/// A `cells × cells` grid over x in −10..10, y in −6..14 (z = 0) mapped onto the whole texture, the
/// feature points as extra positions, a pupil (a fan of [`PUPIL_RING`] triangles about 3.5 / 3.6)
/// on each eye, a tongue of eight triangles behind the mouth, and a rig: the jaw is everything below
/// the lip line (y < 0.8), hinged behind and above the mouth; the eyeballs (the pupils) turn about
/// centres [`EYE_DEPTH`] behind the pupil centres; the head turns about a neck pivot below and
/// behind it. The extra positions take the same planar texture mapping as the grid.
pub fn flat_face(cells: u32) -> (FaceModel, Rig) {
    let cells = cells.max(1);
    let n = cells + 1;
    let step = 20.0 / cells as f32;
    let mut obj = String::new();
    for j in 0..n {
        for i in 0..n {
            obj += &format!("v {} {} 0\n", -10.0 + i as f32 * step, -6.0 + j as f32 * step);
        }
    }
    // A planar texture mapping: the grid covers the whole texture.
    for j in 0..n {
        for i in 0..n {
            obj += &format!("vt {} {}\n", i as f32 / cells as f32, j as f32 / cells as f32);
        }
    }
    for j in 0..cells {
        for i in 0..cells {
            let a = j * n + i + 1;
            let (b, c, d) = (a + 1, a + n + 1, a + n);
            obj += &format!("f {a}/{a} {b}/{b} {c}/{c}\nf {a}/{a} {c}/{c} {d}/{d}\n");
        }
    }
    let point_at = |g: u8, i: u8| POINTS.iter().position(|&(pg, pi, _)| (pg, pi) == (g, i)).expect("a listed point");
    // Positions after the grid: the feature points, the two pupil rings, the tongue's others.
    let mut extra: Vec<[f32; 3]> = POINTS.iter().map(|(_, _, p)| *p).collect();
    let pupil_radius = {
        let (top, bottom) = (POINTS[point_at(3, 1)].2, POINTS[point_at(3, 3)].2);
        (top[1] - bottom[1]) / 6.0 // a third of the iris's radius (IRISD0 = 3.1.y − 3.3.y)
    };
    let mut pupil_rings = [Vec::new(), Vec::new()];
    for (ring, centre) in pupil_rings.iter_mut().zip([point_at(3, 5), point_at(3, 6)]) {
        let c = POINTS[centre].2;
        for k in 0..PUPIL_RING {
            let a = std::f32::consts::TAU * k as f32 / PUPIL_RING as f32;
            ring.push(extra.len());
            extra.push([c[0] + pupil_radius * a.cos(), c[1] + pupil_radius * a.sin(), PUPIL_Z]);
        }
    }
    let tongue_first = extra.len();
    extra.extend_from_slice(&TONGUE);
    let first = (n * n) as usize;
    for p in &extra {
        obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for p in &extra {
        obj += &format!("vt {} {}\n", (p[0] + 10.0) / 20.0, (p[1] + 6.0) / 20.0);
    }
    // 1-based OBJ corners of the extra positions.
    let corner = |k: usize| {
        let v = first + k + 1;
        format!("{v}/{v}")
    };
    for (ring, centre) in pupil_rings.iter().zip([point_at(3, 5), point_at(3, 6)]) {
        for k in 0..PUPIL_RING {
            let (a, b) = (ring[k], ring[(k + 1) % PUPIL_RING]);
            obj += &format!("f {} {} {}\n", corner(centre), corner(a), corner(b));
        }
    }
    // The tongue: a 3 × 3 patch, columns right (−x), midline, left (+x); rows tip, middle, body.
    let t = |k: usize| tongue_first + k;
    let patch = [[t(2), point_at(6, 1), t(1)], [point_at(6, 4), t(0), point_at(6, 3)], [t(4), point_at(6, 2), t(3)]];
    for row in 0..2 {
        for col in 0..2 {
            let (a, b, c, d) = (patch[row][col], patch[row][col + 1], patch[row + 1][col + 1], patch[row + 1][col]);
            obj +=
                &format!("f {} {} {}\nf {} {} {}\n", corner(a), corner(b), corner(c), corner(a), corner(c), corner(d));
        }
    }
    let mesh = parse_obj(&obj).expect("the synthetic OBJ is well formed");
    let index = |k: usize| (first + k) as u32;
    let fps: BTreeMap<FeaturePoint, u32> =
        POINTS.iter().enumerate().map(|(k, (g, i, _))| (FeaturePoint::new(*g, *i), index(k))).collect();
    let mut animated = FapMask::EMPTY;
    for f in (3..=68).filter(|&f| translational(f) || matches!(f, 29 | 30 | 47)) {
        animated.set(f, true);
    }
    let model = FaceModel::new(mesh, fps, animated).expect("the synthetic face is a valid model");
    let jaw: Vec<u32> =
        model.mesh.positions.iter().enumerate().filter(|(_, p)| p.y < 0.8).map(|(i, _)| i as u32).collect();
    let centres = [point_at(3, 5), point_at(3, 6)];
    let pupils: [Vec<u32>; 2] =
        [0, 1].map(|k| std::iter::once(centres[k]).chain(pupil_rings[k].iter().copied()).map(index).collect());
    let eyes = [0, 1].map(|k| Some((Vec3::from_array(POINTS[centres[k]].2) - Vec3::Z * EYE_DEPTH, pupils[k].clone())));
    let mut tongue: Vec<u32> = [(6, 1), (6, 2), (6, 3), (6, 4)].map(|(g, i)| index(point_at(g, i))).to_vec();
    tongue.extend((0..TONGUE.len()).map(|k| index(tongue_first + k)));
    let rig = Rig {
        jaw: Some((Vec3::new(0.0, 3.0, -6.0), jaw)),
        head: Some((Vec3::new(0.0, -8.0, -5.0), None)),
        eyes,
        pupils,
        tongue,
    };
    (model, rig)
}
