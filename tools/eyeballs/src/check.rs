//! The checks every face folder's eyeballs must pass, for the tools' tests (feature `check`):
//! spheres about the rig's pivots with their poles at 3.5 / 3.6 in the lid openings; FAP23–26
//! turn them about their centres and move nothing else; no translational FAP moves them; no other
//! surface lies on them (no z-fighting), the lids in front; a closing lid passes in front.
//! Each failure panics naming the position, feature point or FAP.

use std::collections::BTreeSet;
use std::ops::Range;

use fap_codec::{FapFrame, FeaturePoint};
use glam::Vec3;
use peri_engine::Face;

fn frame(set: &[(u8, i32)]) -> FapFrame {
    let mut f = FapFrame::default();
    for &(n, v) in set {
        f.set(n, v);
    }
    f
}

fn point(face: &Face, positions: &[Vec3], g: u8, i: u8) -> Vec3 {
    positions[face.model.feature_points[&FeaturePoint::new(g, i)] as usize]
}

/// Panics unless `face`'s eyeballs are as the module says, their radius within `radius_cm`.
pub fn eyeballs_turn_about_their_centres(face: &Face, radius_cm: Range<f32>) {
    let basis = face.basis().expect("a basis");
    let rest = face.model.mesh.positions.clone();
    let rig = &face.manifest.rig;
    let (left, right) = (rig.eye_l.as_ref().expect("eye_l"), rig.eye_r.as_ref().expect("eye_r"));
    for f in [23, 24, 25, 26, 29, 30] {
        assert!(face.animates.contains(f), "FAP{f} is animated");
    }
    assert!(face.model.fapu().expect("FAPU").irisd > 0.0, "IRISD0 is measured");
    for (eye, pupil, (up, i, low)) in [(left, &rig.pupil_l, (1, 5, 3)), (right, &rig.pupil_r, (2, 6, 4))] {
        let pole = face.model.feature_points[&FeaturePoint::new(3, i)];
        assert_eq!(eye.vertices[0], pole, "3.{i} is the eyeball's pole");
        assert!(pupil.contains(&pole) && pupil.iter().all(|p| eye.vertices.contains(p)), "the pupil turns with it");
        let centre = Vec3::from_array(eye.pivot);
        let r = rest[pole as usize].distance(centre);
        assert!(radius_cm.contains(&r), "eyeball radius {r} cm, expected {radius_cm:?}");
        for &v in &eye.vertices {
            assert!(
                (rest[v as usize].distance(centre) - r).abs() < 2e-3,
                "position {v}: not on a sphere about the pivot"
            );
        }
        for &n in face.manifest.animates.as_deref().expect("animates") {
            assert!(basis.entries(n).iter().all(|(p, _)| !eye.vertices.contains(p)), "FAP{n} moves the eyeball");
        }
        let (top, bottom) = (point(face, &rest, 3, up).y, point(face, &rest, 3, low).y);
        let y = rest[pole as usize].y;
        assert!(y < top && y > bottom, "the pupil {y} lies outside the opening {bottom}..{top}");
    }
    let mut out = Vec::new();
    basis.deform(&rest, &frame(&[(23, 30_000), (24, 30_000), (25, 30_000), (26, 30_000)]), &mut out);
    for (eye, i) in [(left, 5), (right, 6)] {
        let (a, b) = (point(face, &rest, 3, i), point(face, &out, 3, i));
        assert!(b.x > a.x + 0.2 && b.y < a.y - 0.2, "the pupil turns to the face's left and down: {a} → {b}");
        let centre = Vec3::from_array(eye.pivot);
        assert!((b.distance(centre) - a.distance(centre)).abs() < 1e-4, "3.{i} does not turn about the centre");
    }
    let eyes: BTreeSet<u32> = left.vertices.iter().chain(&right.vertices).copied().collect();
    for (i, (a, b)) in rest.iter().zip(&out).enumerate() {
        assert!(eyes.contains(&(i as u32)) || a == b, "position {i} moved with the gaze");
    }
    // Within an eyeball's outline and in front of its centre, every other position lies in front of
    // the sphere by about the skin's margin, or behind its surface (the photo's or scan's painted
    // eye, pushed back); the lid points lie in front.
    for (eye, lids) in [(left, [1, 3]), (right, [2, 4])] {
        let c = Vec3::from_array(eye.pivot);
        let r = rest[eye.vertices[0] as usize].distance(c);
        for (i, p) in rest.iter().enumerate() {
            let d = (p.x - c.x).hypot(p.y - c.y);
            if !eyes.contains(&(i as u32)) && p.z > c.z && d < r {
                let gap = p.z - (c.z + (r * r - d * d).sqrt());
                assert!(!(-0.04..=0.09).contains(&gap), "position {i} at {p} lies {gap} cm in front of the eyeball");
            }
        }
        for k in lids {
            assert!(point(face, &rest, 3, k).distance(c) > r + 0.05, "3.{k} lies behind the eyeball's surface");
        }
    }
    // A blink brings each upper lid down in front of its eyeball's pole.
    basis.deform(&rest, &frame(&[(19, 1024), (20, 1024)]), &mut out);
    for (eye, up) in [(left, 1), (right, 2)] {
        let (lid, pole) = (point(face, &out, 3, up), out[eye.vertices[0] as usize]);
        assert!(lid.z > pole.z, "the closed lid 3.{up} at {lid} lies behind the pupil at {pole}");
    }
}
