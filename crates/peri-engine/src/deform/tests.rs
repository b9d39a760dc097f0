//! The basis on a synthetic face: a flat grid with every feature point the translational FAPs need.

use fap_codec::{FAP_TABLE, FapFrame, FeaturePoint};
use glam::Vec3;

use super::*;
use crate::model::FaceModel;
use crate::model::synthetic::flat_face;

fn face() -> FaceModel {
    flat_face(40).0
}

#[test]
fn every_translational_fap_moves_its_feature_point_by_value_times_fapu_along_its_direction() {
    let model = face();
    let fapu = model.fapu().unwrap();
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &Rig::default()).unwrap();
    let mut out = Vec::new();
    for n in (3..=68u8).filter(|&n| translational(n)) {
        let info = &FAP_TABLE[usize::from(n) - 1];
        let point = info.feature_points[0];
        let unit = fapu.unit_size(info.unit) as f32;
        for value in [250, -120] {
            let mut frame = FapFrame::default();
            frame.set(n, value);
            basis.deform(&model.mesh.positions, &frame, &mut out);
            let i = model.feature_points[&point] as usize;
            let moved = out[i] - model.mesh.positions[i];
            let want = Vec3::from_array(info.xface_direction).normalize() * unit * value as f32;
            // Within 1e-4 of the motion (value × FAPU): f32 positions far from the origin cannot
            // resolve 1e-4 of one FAPU itself (IRISD here is 0.8/1024 model units).
            assert!(
                (moved - want).length() <= 1e-4 * want.length(),
                "FAP{n} {}: moved {moved}, want {want}",
                info.name
            );
            // Nothing beyond the radius moves.
            let rho = radius(n, &fapu);
            let centre = model.mesh.positions[i];
            for (k, (p, q)) in model.mesh.positions.iter().zip(&out).enumerate() {
                if p.distance(centre) >= rho {
                    assert_eq!(p, q, "FAP{n} moved position {k} outside its radius");
                }
            }
        }
    }
}

#[test]
fn a_region_keeps_the_upper_lips_faps_off_the_lower_lip() {
    let model = face();
    // lower_t_midlip (FAP4) may move only what lies at or above the lip line (y ≥ 0.8).
    let upper: Vec<u32> =
        model.mesh.positions.iter().enumerate().filter(|(_, p)| p.y >= 0.8).map(|(i, _)| i as u32).collect();
    let regions: RegionMap = [(4u8, upper)].into_iter().collect();
    let basis = DeformationBasis::new(&model, &regions, &Rig::default()).unwrap();
    let mut frame = FapFrame::default();
    frame.set(4, 300);
    let mut out = Vec::new();
    basis.deform(&model.mesh.positions, &frame, &mut out);
    let lower = model.feature_points[&FeaturePoint::new(2, 3)] as usize;
    let upper = model.feature_points[&FeaturePoint::new(2, 2)] as usize;
    assert_eq!(out[lower], model.mesh.positions[lower], "the lower lip stays");
    assert!(out[upper].y < model.mesh.positions[upper].y, "the upper lip goes down");
    // Without the region the lower lip (0.4 below) would have followed.
    let free = DeformationBasis::new(&model, &RegionMap::new(), &Rig::default()).unwrap();
    free.deform(&model.mesh.positions, &frame, &mut out);
    assert!(out[lower].y < model.mesh.positions[lower].y);
}

#[test]
fn rotational_faps_are_not_in_the_basis_yet() {
    let basis = DeformationBasis::new(&face(), &RegionMap::new(), &Rig::default()).unwrap();
    for n in [3u8, 23, 24, 25, 26, 29, 30, 47, 48, 49, 50] {
        // (FAP3, 23–26 and 48–50 are rotations of the rig; the others are not done yet.)
        assert!(!translational(n) && basis.entries(n).is_empty(), "FAP{n}");
    }
    assert!(translational(4) && !basis.entries(4).is_empty());
}

fn jaw_rig(_model: &FaceModel) -> Rig {
    flat_face(40).1
}

#[test]
fn opening_the_jaw_lowers_the_chin_by_value_times_mns_and_separates_the_lips() {
    let model = face();
    let mns = model.fapu().unwrap().mns as f32;
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &jaw_rig(&model)).unwrap();
    let at = |p: (u8, u8)| model.feature_points[&FeaturePoint::new(p.0, p.1)] as usize;
    let (chin, upper, lower) = (at((2, 1)), at((2, 2)), at((2, 3)));
    let rest = &model.mesh.positions;
    let mut out = Vec::new();
    for value in [100, 400, -50] {
        let mut frame = FapFrame::default();
        frame.set(3, value);
        basis.deform(rest, &frame, &mut out);
        let drop = rest[chin].y - out[chin].y;
        let want = value as f32 * mns;
        assert!((drop - want).abs() <= 1e-4 * want.abs(), "open_jaw {value}: chin dropped {drop}, want {want}");
        let gap = (out[upper].y - out[lower].y) - (rest[upper].y - rest[lower].y);
        if value > 0 {
            assert!(gap > 0.0, "open_jaw {value}: the lips should part, gap grew by {gap}");
        }
        assert_eq!(out[upper], rest[upper], "the upper lip is not part of the jaw");
    }
}

#[test]
fn head_yaw_turns_the_head_by_its_angle() {
    let model = face();
    let rig = jaw_rig(&model);
    let pivot = rig.head.as_ref().unwrap().0;
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let nose = model.feature_points[&FeaturePoint::new(9, 3)] as usize;
    let rest = &model.mesh.positions;
    let mut out = Vec::new();
    for au in [30_000i32, -78_540, 157_080] {
        let mut frame = FapFrame::default();
        frame.set(49, au);
        basis.deform(rest, &frame, &mut out);
        let (a, b) = (rest[nose] - pivot, out[nose] - pivot);
        let turned = b.x.atan2(b.z) - a.x.atan2(a.z);
        assert!((turned - au as f32 * 1e-5).abs() < 1e-5, "yaw {au}: turned {turned} rad");
        assert!((a.y - b.y).abs() < 1e-5 && (a.length() - b.length()).abs() < 1e-4);
    }
    // A positive yaw turns the nose to the face's own left (+x).
    let mut frame = FapFrame::default();
    frame.set(49, 10_000);
    basis.deform(rest, &frame, &mut out);
    assert!(out[nose].x > rest[nose].x);
    // Positive pitch lowers the nose; positive roll tips the crown to the face's right (−x).
    let mut frame = FapFrame::default();
    frame.set(48, 10_000);
    basis.deform(rest, &frame, &mut out);
    assert!(out[nose].y < rest[nose].y);
    let brow = model.feature_points[&FeaturePoint::new(4, 1)] as usize;
    let mut frame = FapFrame::default();
    frame.set(50, 10_000);
    basis.deform(rest, &frame, &mut out);
    assert!(out[brow].x < rest[brow].x);
}

#[test]
fn eyeball_faps_turn_only_their_own_eyeball() {
    let model = face();
    let left = model.feature_points[&FeaturePoint::new(3, 5)];
    let right = model.feature_points[&FeaturePoint::new(3, 6)];
    let centre_l = model.mesh.positions[left as usize] - Vec3::new(0.0, 0.0, 1.0);
    let centre_r = model.mesh.positions[right as usize] - Vec3::new(0.0, 0.0, 1.0);
    let rig = Rig { eyes: [Some((centre_l, vec![left])), Some((centre_r, vec![right]))], ..Rig::default() };
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let rest = &model.mesh.positions;
    let mut out = Vec::new();
    let mut frame = FapFrame::default();
    frame.set(23, 20_000); // left eye looks 0.2 rad to the face's left
    frame.set(26, 10_000); // right eye looks 0.1 rad down
    basis.deform(rest, &frame, &mut out);
    let l = out[left as usize] - centre_l;
    assert!((l.x.atan2(l.z) - 0.2).abs() < 1e-5, "{l}");
    let r = out[right as usize] - centre_r;
    assert!(((-r.y).atan2(r.z) - 0.1).abs() < 1e-5, "{r}");
    let moved = rest.iter().zip(&out).filter(|(a, b)| a != b).count();
    assert_eq!(moved, 2, "only the two pupils move");
}
