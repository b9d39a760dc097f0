//! A synthetic face: a flat grid carrying every feature point the translational FAPs, the jaw and
//! the FAPU need, laid out like a face (+x is the face's own left, +y up, +z toward the viewer).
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

/// A `cells × cells` grid over x in −10..10, y in −6..14 (z = 0) mapped onto the whole texture, the
/// feature points as extra positions, and a rig: the jaw is everything below the lip line (y < 0.8), hinged behind and above
/// the mouth; the head turns about a neck pivot below and behind it.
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
    for (_, _, p) in POINTS {
        obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    let mesh = parse_obj(&obj).expect("the synthetic OBJ is well formed");
    let first = (n * n) as usize;
    let fps: BTreeMap<FeaturePoint, u32> =
        POINTS.iter().enumerate().map(|(k, (g, i, _))| (FeaturePoint::new(*g, *i), (first + k) as u32)).collect();
    let mut animated = FapMask::EMPTY;
    for f in (3..=68).filter(|&f| translational(f)) {
        animated.set(f, true);
    }
    let model = FaceModel::new(mesh, fps, animated).expect("the synthetic face is a valid model");
    let jaw: Vec<u32> =
        model.mesh.positions.iter().enumerate().filter(|(_, p)| p.y < 0.8).map(|(i, _)| i as u32).collect();
    let rig = Rig {
        jaw: Some((Vec3::new(0.0, 3.0, -6.0), jaw)),
        head: Some((Vec3::new(0.0, -8.0, -5.0), None)),
        eyes: [None, None],
        ..Rig::default()
    };
    (model, rig)
}
