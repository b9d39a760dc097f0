//! The basis on a synthetic face: a flat grid with every feature point the translational FAPs need.

use fap_codec::{FAP_TABLE, FapFrame, FeaturePoint};
use glam::Vec3;

use super::*;
use crate::model::FaceModel;
use crate::model::synthetic::flat_face;

fn face() -> FaceModel {
    flat_face(40).0
}

fn at(model: &FaceModel, group: u8, index: u8) -> usize {
    model.feature_points[&FeaturePoint::new(group, index)] as usize
}

/// The positions `out` moved from `rest`.
fn moved(rest: &[Vec3], out: &[Vec3]) -> Vec<u32> {
    rest.iter().zip(out).enumerate().filter(|(_, (a, b))| a != b).map(|(i, _)| i as u32).collect()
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
            // Nothing beyond the radius moves (for a brow raise, the radius around its brow's line;
            // for a corner raise, around the segment from the corner to its cheek point).
            let rho = radius(n, &fapu);
            let centre = model.mesh.positions[i];
            let line = brow_points(n, &model)
                .map(|(points, _)| points.to_vec())
                .or_else(|| cheek_point(n, &model).map(|cheek| vec![centre, cheek]));
            let distance = |p: Vec3| match &line {
                Some(b) => (0..b.len() - 1)
                    .map(|k| {
                        let ab = b[k + 1] - b[k];
                        let t = ((p - b[k]).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
                        p.distance(b[k] + ab * t)
                    })
                    .fold(f32::MAX, f32::min),
                None => p.distance(centre),
            };
            for (k, (p, q)) in model.mesh.positions.iter().zip(&out).enumerate() {
                if distance(*p) >= rho {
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
fn the_rigs_faps_are_not_in_the_translational_basis() {
    let (model, rig) = flat_face(40);
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    for n in [3u8, 23, 24, 25, 26, 29, 30, 47, 48, 49, 50] {
        // (FAP3, 23–26 and 48–50 are rotations of the rig, 29–30 its pupils, 47 its tongue.)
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

#[test]
fn dilating_a_pupil_widens_its_diameter_by_value_times_irisd_and_never_past_the_iris() {
    let (model, rig) = flat_face(40);
    let fapu = model.fapu().unwrap();
    let (irisd, iris_radius) = (fapu.irisd as f32, (fapu.irisd * 512.0) as f32);
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let rest = &model.mesh.positions;
    let mut out = Vec::new();
    for (fap, side, centre) in [(29u8, 0usize, at(&model, 3, 5)), (30, 1, at(&model, 3, 6))] {
        let ring: Vec<u32> = rig.pupils[side].iter().copied().filter(|&i| i as usize != centre).collect();
        let radius_of = |ps: &[Vec3]| -> Vec<f32> {
            ring.iter().map(|&i| (ps[i as usize] - ps[centre]).truncate().length()).collect()
        };
        let r0 = radius_of(rest).into_iter().fold(0.0f32, f32::max);
        // The synthetic pupil is a neutral one: a third of the iris.
        assert!((r0 - iris_radius / 3.0).abs() < 1e-6, "{r0}");
        for value in [300, 120, -150, 682, 683, 5_000, -340, -400] {
            let mut frame = FapFrame::default();
            frame.set(fap, value);
            basis.deform(rest, &frame, &mut out);
            let want = (r0 + value as f32 * irisd / 2.0).clamp(0.0, iris_radius);
            for (k, r) in radius_of(&out).into_iter().enumerate() {
                assert!((r - want).abs() < 2e-6, "FAP{fap} {value}: ring position {k} at radius {r}, want {want}");
                assert!(r <= iris_radius + 1e-6, "FAP{fap} {value}: the pupil passed the iris ({r})");
            }
            if want > 0.0 && want < iris_radius {
                // value units widen the diameter by value · IRISD.
                let grown = 2.0 * (radius_of(&out)[0] - r0);
                assert!((grown - value as f32 * irisd).abs() < 4e-6, "FAP{fap} {value}: diameter grew {grown}");
            }
            // Radially: each position keeps its direction from the centre, and its depth.
            for &i in &ring {
                let (a, b) = ((rest[i as usize] - rest[centre]).truncate(), (out[i as usize] - out[centre]).truncate());
                if want > 0.0 {
                    assert!(a.normalize().dot(b.normalize()) > 1.0 - 1e-6);
                }
                assert_eq!(out[i as usize].z, rest[i as usize].z);
            }
            // Nothing but this pupil's ring moves.
            let moved = moved(rest, &out);
            assert!(!moved.is_empty() && moved.iter().all(|i| ring.contains(i)), "FAP{fap} {value}: moved {moved:?}");
        }
    }
}

#[test]
fn a_dilated_pupil_turns_with_its_eyeball() {
    let (model, rig) = flat_face(40);
    let irisd = model.fapu().unwrap().irisd as f32;
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let rest = &model.mesh.positions;
    let centre = at(&model, 3, 5);
    let ring: Vec<usize> = rig.pupils[0].iter().map(|&i| i as usize).filter(|&i| i != centre).collect();
    let r0 = (rest[ring[0]] - rest[centre]).truncate().length();
    let mut frame = FapFrame::default();
    frame.set(29, 200);
    frame.set(23, 30_000);
    let mut out = Vec::new();
    basis.deform(rest, &frame, &mut out);
    // The ring lies PUPIL_Z in front of the centre: its distance to it, kept by the turn, is that of
    // the dilated pupil.
    let want = ((r0 + 200.0 * irisd / 2.0).powi(2) + crate::model::synthetic::PUPIL_Z.powi(2)).sqrt();
    for &i in &ring {
        assert!((out[i].distance(out[centre]) - want).abs() < 2e-6);
    }
    assert!(out[centre].x > rest[centre].x, "the eyeball turned to the face's left");
}

#[test]
fn tongue_roll_lifts_both_sides_by_its_angle_and_leaves_the_midline() {
    let (model, rig) = flat_face(40);
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let rest = &model.mesh.positions;
    let (tip, body) = (at(&model, 6, 1), at(&model, 6, 2));
    let (left, right) = (at(&model, 6, 3), at(&model, 6, 4));
    let mut out = Vec::new();
    for au in [20_000i32, 5_000, 78_540] {
        let angle = au as f32 * 1e-5;
        let mut frame = FapFrame::default();
        frame.set(47, au);
        basis.deform(rest, &frame, &mut out);
        // The midline runs along z at x = 0, y = 0.8: each side turns about it, upward.
        for &i in &rig.tongue {
            let (a, b) = (rest[i as usize] - rest[body], out[i as usize] - rest[body]);
            assert!((a.z - b.z).abs() < 1e-6 && (a.truncate().length() - b.truncate().length()).abs() < 1e-6);
            if a.x == 0.0 {
                assert_eq!(a, b, "the midline stays");
                continue;
            }
            let lift = b.y.atan2(b.x.abs());
            assert!((lift - angle).abs() < 2e-6, "AU {au}: position {i} lifted by {lift} rad, want {angle}");
        }
        // Symmetric: the sides mirror each other.
        let (l, r) = (out[left], out[right]);
        assert!((l.x + r.x).abs() < 1e-6 && (l.y - r.y).abs() < 1e-6 && l.z == r.z, "{l} {r}");
        assert!(l.y > rest[left].y);
        assert_eq!((out[tip], out[body]), (rest[tip], rest[body]));
        // Nothing but the tongue's sides moves.
        let moved = moved(rest, &out);
        assert_eq!(moved.len(), 6, "6.3, 6.4 and the four corners: {moved:?}");
        assert!(moved.iter().all(|i| rig.tongue.contains(i)));
    }
}

#[test]
fn tongue_roll_follows_the_tongue_where_the_blend_took_it() {
    let (model, rig) = flat_face(40);
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let rest = &model.mesh.positions;
    let (tip, body) = (at(&model, 6, 1), at(&model, 6, 2));
    let mut raised = FapFrame::default();
    raised.set(44, 600); // raise_tongue_tip: the midline tilts up toward the tip
    let mut rolled = raised;
    rolled.set(47, 30_000);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    basis.deform(rest, &raised, &mut a);
    basis.deform(rest, &rolled, &mut b);
    assert!(a[tip].y > rest[tip].y);
    let axis = (a[tip] - a[body]).normalize();
    let distance_to_axis = |p: Vec3| (p - a[body]).reject_from_normalized(axis).length();
    for &i in &rig.tongue {
        let i = i as usize;
        let (before, after) = (a[i], b[i]);
        assert!((distance_to_axis(before) - distance_to_axis(after)).abs() < 1e-5, "position {i}");
        assert!(((before - a[body]).dot(axis) - (after - a[body]).dot(axis)).abs() < 1e-5, "position {i}");
        if rest[i].x == 0.0 {
            assert_eq!(before, after, "the midline stays where the blend took it");
        } else {
            assert!(after.y > before.y, "position {i} lifts");
        }
    }
}

#[test]
fn pupils_and_tongue_need_their_feature_points() {
    let (mut model, rig) = flat_face(8);
    model.feature_points.remove(&FeaturePoint::new(6, 2));
    assert_eq!(
        DeformationBasis::new(&model, &RegionMap::new(), &rig),
        Err(ModelError::MissingFeaturePoint { fap: 47, point: FeaturePoint::new(6, 2) })
    );
    // Without a tongue in the rig the point is not needed.
    assert!(DeformationBasis::new(&model, &RegionMap::new(), &Rig { tongue: Vec::new(), ..rig }).is_ok());
}

/// The flat face with an elliptical left eye: corners 3.7 and 3.11 at ±1.2 from 3.1/3.3 and an
/// opening of IRISD0 = 0.8; returns the model, the upper and lower edge positions, a skin position
/// 0.4 above 3.1 and one beyond the outer corner.
fn elliptical_eye() -> (FaceModel, Vec<u32>, Vec<u32>, u32, u32) {
    let mut model = face();
    let (cx, cy, a, b) = (3.0f32, 10.0f32, 1.2f32, 0.4f32);
    let mut push = |p: Vec3| {
        model.mesh.positions.push(p);
        (model.mesh.positions.len() - 1) as u32
    };
    let mut upper = Vec::new();
    let mut lower = Vec::new();
    for k in -9..=9 {
        let t = k as f32 / 10.0;
        let s = (1.0 - t * t).sqrt();
        upper.push(push(Vec3::new(cx + a * t, cy + b * s, 0.0)));
        lower.push(push(Vec3::new(cx + a * t, cy - b * s, 0.0)));
    }
    let skin = push(Vec3::new(cx, cy + b + 0.4, 0.0));
    let beyond = push(Vec3::new(cx + a + 0.1, cy + 0.05, 0.0));
    let corner_out = push(Vec3::new(cx + a, cy, 0.0));
    let corner_in = push(Vec3::new(cx - a, cy, 0.0));
    model.feature_points.insert(FeaturePoint::new(3, 1), upper[9]);
    model.feature_points.insert(FeaturePoint::new(3, 3), lower[9]);
    model.feature_points.insert(FeaturePoint::new(3, 7), corner_out);
    model.feature_points.insert(FeaturePoint::new(3, 11), corner_in);
    (model, upper, lower, skin, beyond)
}

#[test]
fn an_upper_lid_closes_the_whole_elliptical_opening_at_one_iris_diameter() {
    let (model, upper, lower, skin, beyond) = elliptical_eye();
    let mut lid: Vec<u32> = upper.clone();
    lid.extend([skin, beyond]);
    let regions = RegionMap::from([(19, lid)]);
    let basis = DeformationBasis::new(&model, &regions, &Rig::default()).unwrap();
    let rest = &model.mesh.positions;
    let mut frame = FapFrame::default();
    frame.set(19, 1024); // one IRISD0 down: 3.1 onto 3.3
    let mut out = Vec::new();
    basis.deform(rest, &frame, &mut out);
    // Every point of the edge moves √(1 − t²) as far as 3.1 does, which on an elliptical opening is
    // exactly the opening's height there: the lid closes along its whole width together.
    let full = out[upper[9] as usize] - rest[upper[9] as usize];
    for (k, (&u, &l)) in upper.iter().zip(&lower).enumerate() {
        let t = (k as f32 - 9.0) / 10.0;
        let moved = out[u as usize] - rest[u as usize];
        assert!(moved.distance(full * (1.0 - t * t).sqrt()) < 1e-5, "upper {u} moved {moved}");
        let gap = rest[u as usize].y - rest[l as usize].y;
        assert!((gap / (rest[upper[9] as usize].y - rest[lower[9] as usize].y) - (1.0 - t * t).sqrt()).abs() < 1e-5);
    }
    // The skin above follows by the raised cosine over IRISD0 (0.4 of 0.8: half way), the corner side beyond does not move.
    let skin_moved = out[skin as usize] - rest[skin as usize];
    assert!(skin_moved.distance(full * 0.5) < 1e-5, "{skin_moved} vs {full}");
    assert_eq!(out[beyond as usize], rest[beyond as usize]);
    // The lower lid is not in the region and does not move.
    assert!(lower.iter().all(|&l| out[l as usize] == rest[l as usize]));
}

#[test]
fn without_corners_the_lid_keeps_the_raised_cosine() {
    let (mut model, upper, _, _, _) = elliptical_eye();
    model.feature_points.remove(&FeaturePoint::new(3, 11));
    let basis = DeformationBasis::new(&model, &RegionMap::from([(19, upper.clone())]), &Rig::default()).unwrap();
    let rest = &model.mesh.positions;
    let mut frame = FapFrame::default();
    frame.set(19, 1024);
    let mut out = Vec::new();
    basis.deform(rest, &frame, &mut out);
    // 3.1 moves a full IRISD0; a point 0.6 across moves (1 + cos(π · d / 0.8)) / 2 as far, d its distance to 3.1.
    let (p, q) = (rest[upper[9] as usize], rest[upper[14] as usize]);
    let full = out[upper[9] as usize] - p;
    assert!((full.length() - 0.8).abs() < 1e-4);
    let d = q.distance(p);
    let w = 0.5 * (1.0 + (std::f32::consts::PI * d / 0.8).cos());
    assert!((out[upper[14] as usize] - q).distance(full * w) < 1e-5);
}

#[test]
fn the_three_brow_raises_sum_to_one_along_the_brow_and_fall_off_away_from_it() {
    // A brow whose points lie far apart (as on a scanned head): inner, middle, outer.
    let points = [Vec3::new(1.2, 1.3, 2.1), Vec3::new(4.3, 1.8, 0.9), Vec3::new(6.4, 1.4, -1.8)];
    let rho = 2.3;
    let brows: Vec<Brow> = (0..3).map(|which| Brow { points, which, rho }).collect();
    for k in 0..2 {
        for step in 0..=20 {
            let p = points[k].lerp(points[k + 1], step as f32 / 20.0);
            let sum: f32 = brows.iter().map(|b| b.weight(p)).sum();
            assert!((sum - 1.0).abs() < 1e-5, "at {p}: the weights sum to {sum}");
        }
    }
    // Each is 1 at its own point and 0 at the others.
    for (which, b) in brows.iter().enumerate() {
        for (k, &p) in points.iter().enumerate() {
            assert!((b.weight(p) - f32::from(u8::from(k == which))).abs() < 1e-6);
        }
    }
    // Half the radius above the middle point: a raised cosine's share, and nothing at the radius.
    let above = points[1] + Vec3::Y * (rho / 2.0);
    assert!((brows[1].weight(above) - 0.5).abs() < 0.05, "{}", brows[1].weight(above));
    assert_eq!(brows[1].weight(points[1] + Vec3::Y * rho * 1.01), 0.0);
}

/// The flat face with its inner lip corners on the outer ones (2.4 = 8.3, 2.5 = 8.4), as on a face
/// whose lips are one surface with a cut: the corner FAP pairs then have the very same entries.
fn shared_corners() -> FaceModel {
    let mut model = face();
    for (inner, outer) in [(4u8, 3u8), (5, 4)] {
        let i = model.feature_points[&FeaturePoint::new(8, outer)];
        model.feature_points.insert(FeaturePoint::new(2, inner), i);
    }
    model
}

fn deformed(basis: &DeformationBasis, model: &FaceModel, faps: &[(u8, i32)]) -> Vec<Vec3> {
    let mut frame = FapFrame::default();
    for &(n, v) in faps {
        frame.set(n, v);
    }
    let mut out = Vec::new();
    basis.deform(&model.mesh.positions, &frame, &mut out);
    out
}

#[test]
fn an_inner_and_outer_corner_on_one_vertex_move_it_by_their_mean_not_their_sum() {
    let model = shared_corners();
    let fapu = model.fapu().unwrap();
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &Rig::default()).unwrap();
    let rest = &model.mesh.positions;
    let corner = at(&model, 8, 3);
    for ((inner, outer), unit) in [((6u8, 53u8), Vec3::X * fapu.mw as f32), ((12, 59), Vec3::Y * fapu.mns as f32)] {
        let alone = deformed(&basis, &model, &[(inner, 200)]);
        let moved = alone[corner] - rest[corner];
        assert!((moved - unit * 200.0).length() < 1e-5, "FAP{inner} alone: {moved}");
        let outer_alone = deformed(&basis, &model, &[(outer, 200)]);
        assert_eq!(moved_all(rest, &alone), moved_all(rest, &outer_alone), "the pair's entries are the same here");
        // Both at 200, as trackers send them: the corner goes 200, not 400, and so does every
        // position both reach.
        let both = deformed(&basis, &model, &[(inner, 200), (outer, 200)]);
        for (k, (a, b)) in alone.iter().zip(&both).enumerate() {
            assert!((*a - *b).length() < 1e-5, "FAP{inner}+FAP{outer} at 200: position {k} {a} vs {b}");
        }
        // Different values: their mean.
        let mixed = deformed(&basis, &model, &[(inner, 300), (outer, 100)]);
        let moved = mixed[corner] - rest[corner];
        assert!((moved - unit * 200.0).length() < 1e-5, "FAP{inner} 300 + FAP{outer} 100: {moved}");
        // A partner that is carried at 0, or absent, takes no weight.
        let zero = deformed(&basis, &model, &[(inner, 200), (outer, 0)]);
        assert_eq!(zero, alone, "FAP{outer} = 0 must not halve FAP{inner}");
        let zero = deformed(&basis, &model, &[(inner, 0), (outer, 200)]);
        assert_eq!(zero, outer_alone, "FAP{inner} = 0 must not halve FAP{outer}");
    }
}

fn moved_all(rest: &[Vec3], out: &[Vec3]) -> Vec<Vec3> {
    rest.iter().zip(out).map(|(a, b)| *b - *a).collect()
}

#[test]
fn distinct_inner_and_outer_contours_blend_by_their_falloffs_where_both_reach() {
    // On the flat face 2.2 and 8.1 are 0.6 apart: FAP4's and FAP51's falloffs overlap.
    let model = face();
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &Rig::default()).unwrap();
    let rest = &model.mesh.positions;
    let mns = model.fapu().unwrap().mns as f32;
    let (da, db) = (
        moved_all(rest, &deformed(&basis, &model, &[(4, -300)])),
        moved_all(rest, &deformed(&basis, &model, &[(51, -300)])),
    );
    let both = moved_all(rest, &deformed(&basis, &model, &[(4, -300), (51, -300)]));
    let mut shared = 0;
    for (k, ((a, b), got)) in da.iter().zip(&db).zip(&both).enumerate() {
        // Each FAP's weight here: its displacement over the full 300 MNS. Two anchors: E = min(1, S).
        let (wa, wb) = (a.length() / (300.0 * mns), b.length() / (300.0 * mns));
        if wa + wb > 1.0 {
            shared += 1;
        }
        let want = (*a + *b) / (wa + wb).max(1.0);
        assert!((*got - want).length() < 1e-5, "position {k}: moved {got}, want {want}");
    }
    assert!(shared > 10, "the falloffs overlap past 1 ({shared} positions)");
    // So the inner lip's middle rises by FAP4's 300 MNS, not by nearly twice as much.
    let lip = at(&model, 2, 2);
    assert!((both[lip].y / mns - 300.0).abs() < 1e-2, "{}", both[lip].y / mns);
}

#[test]
fn a_lip_raised_at_all_its_contour_points_rises_by_the_value_and_keeps_its_thickness() {
    // The upper lip's three inner points (2.7, 2.2, 2.6) and three outer ones (8.6, 8.1, 8.5), all
    // raised by 250 MNS, as a tracker sends a lifted upper lip.
    let model = face();
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &Rig::default()).unwrap();
    let rest = &model.mesh.positions;
    let mns = model.fapu().unwrap().mns as f32;
    let faps: Vec<(u8, i32)> = [4u8, 8, 9, 51, 55, 56].map(|n| (n, -250)).to_vec();
    let out = deformed(&basis, &model, &faps);
    for (g, i) in [(2u8, 2u8), (2, 6), (2, 7), (8, 1), (8, 5), (8, 6)] {
        let k = at(&model, g, i);
        let rise = (out[k].y - rest[k].y) / mns;
        assert!((rise - 250.0).abs() < 0.05, "{g}.{i} rose {rise} MNS, want 250");
    }
    let thickness = |ps: &[Vec3]| ps[at(&model, 8, 1)].y - ps[at(&model, 2, 2)].y;
    assert!((thickness(&out) - thickness(rest)).abs() < 1e-4, "{} -> {}", thickness(rest), thickness(&out));
}

#[test]
fn lip_weights_survive_the_bytes() {
    let model = shared_corners();
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &Rig::default()).unwrap();
    let back = DeformationBasis::from_bytes(&basis.to_bytes()).unwrap();
    assert_eq!(back, basis);
    assert_eq!(
        deformed(&back, &model, &[(6, 120), (53, 80), (4, -200), (51, -150)]),
        deformed(&basis, &model, &[(6, 120), (53, 80), (4, -200), (51, -150)])
    );
}

#[test]
fn a_raised_lip_corner_lifts_its_cheek_by_the_cheek_share_and_not_the_other_cheek() {
    let model = face();
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &Rig::default()).unwrap();
    let rest = &model.mesh.positions;
    let mns = model.fapu().unwrap().mns as f32;
    for (n, own, other) in [(12u8, (5, 3), (5, 4)), (59, (5, 3), (5, 4)), (13, (5, 4), (5, 3)), (60, (5, 4), (5, 3))] {
        let corner = rest[model.feature_points[&FAP_TABLE[usize::from(n) - 1].feature_points[0]] as usize];
        let cheek = rest[at(&model, own.0, own.1)];
        assert!(
            corner.distance(cheek) > radius(n, &model.fapu().unwrap()),
            "the cheek lies beyond the corner's radius"
        );
        let out = deformed(&basis, &model, &[(n, 300)]);
        let rise = |p: (u8, u8)| {
            let i = at(&model, p.0, p.1);
            (out[i].y - rest[i].y) / (300.0 * mns)
        };
        assert!((rise(own) - CHEEK_SHARE).abs() < 1e-4, "FAP{n}: cheek {own:?} rose {}", rise(own));
        assert_eq!(rise(other), 0.0, "FAP{n}: the other cheek stays");
        // Halfway up, the rise lies between the corner's and the cheek's.
        let half = (corner + cheek) * 0.5;
        let k = rest.iter().enumerate().min_by(|a, b| a.1.distance(half).total_cmp(&b.1.distance(half))).unwrap().0;
        let r = (out[k].y - rest[k].y) / (300.0 * mns);
        assert!(r > CHEEK_SHARE * 0.9 && r < 1.0, "FAP{n}: halfway rose {r}");
    }
}
