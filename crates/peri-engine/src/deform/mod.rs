//! FAP-driven deformation, as a precomputed sparse basis: for every translational FAP, the
//! displacement of each position it reaches per unit of FAP value, so that a frame is a sparse blend
//! `p = rest + Σ value(n) · basis(n)`.
//!
//! A FAP moves its feature point along its direction (`FapInfo::xface_direction`, normalised) by
//! `value × FAPU`; positions around it follow with a raised-cosine falloff, `w = (1 + cos(π d / ρ)) / 2`,
//! which is 1 at the feature point and 0 (with zero slope) at the radius ρ. A region map can restrict a
//! FAP to some positions (the upper lip's FAPs to the upper lip), which is how upper and lower lips
//! move independently.
//!
//! Rotations come after the blend, from a [`Rig`]: `open_jaw` (FAP3) turns the jaw region about the
//! jaw pivot by the angle that lowers the chin (2.1) by `value × MNS`, and the head FAPs (48 pitch,
//! 49 yaw, 50 roll; AU = 1e-5 rad) turn the head region about the neck pivot, as `Ry(yaw) · Rx(pitch)
//! · Rz(roll)` (our order). Signs follow the FAP table: a positive pitch lowers the nose, a positive
//! yaw turns it to the face's own left (+x), a positive roll tips the crown to the face's right.
//!
//! The eyeballs (FAP23–26, AU) turn about their centres the same way, before the head carries them.
//!
//! FAP1 and FAP2 become low-level values first ([`high_level`]: facecast's viseme and expression
//! profiles), with the frame's FAP3–68 on top.
//!
//! **Not here yet**: `tongue_roll` (FAP47) and pupil dilation (FAP29–30). [`translational`] says
//! which FAPs the basis blends.

use std::collections::BTreeMap;

use fap_codec::{FAP_COUNT, FAP_TABLE, FapFrame, FapUnit, Fapu};
use glam::{Quat, Vec3};

use crate::model::{FaceModel, ModelError};

pub mod high_level;

/// Whether the basis covers FAP `n`: every low-level FAP that translates its feature point.
pub fn translational(n: u8) -> bool {
    (3..=FAP_COUNT as u8).contains(&n) && !matches!(n, 3 | 23..=26 | 29 | 30 | 47..=50)
}

/// The falloff radius of FAP `n`, in model units: a fraction of a neutral-face distance, chosen per
/// FAP group so that a FAP moves its own feature and not the next one (our choice; MPEG-4 leaves
/// deformation to the player).
pub fn radius(n: u8, fapu: &Fapu) -> f32 {
    let (mw0, es0, irisd0) = (fapu.mw * 1024.0, fapu.es * 1024.0, fapu.irisd * 1024.0);
    let r = match FAP_TABLE[usize::from(n) - 1].group {
        2 | 8 => 0.4 * mw0,  // jaw, inner and outer lips
        3 => 1.0 * irisd0,   // eyelids and eyeballs
        4 | 5 => 0.35 * es0, // eyebrows, cheeks
        6 => 0.3 * mw0,      // tongue
        _ => 0.3 * es0,      // nose, ears
    };
    r as f32
}

/// Positions each FAP may move, by FAP number; a FAP without an entry may move any position within
/// its radius.
pub type RegionMap = BTreeMap<u8, Vec<u32>>;

/// The rotating parts of a face: pivots and the positions that turn about them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rig {
    /// The jaw's hinge and the positions of the jaw (chin, lower lip, lower teeth).
    pub jaw: Option<(Vec3, Vec<u32>)>,
    /// The neck pivot (feature point 7.1 when the model has it) and the head's positions (`None`:
    /// every position).
    pub head: Option<(Vec3, Option<Vec<u32>>)>,
    /// The eyeballs, left then right: each centre and the positions of that eyeball.
    pub eyes: [Option<(Vec3, Vec<u32>)>; 2],
    /// The pupils, left then right: the positions of each pupil, scaled about the eye's pupil centre (feature point 3.5 / 3.6).
    pub pupils: [Vec<u32>; 2],
    /// The tongue's positions, which tongue_roll (FAP47) curls up about the tongue's midline.
    pub tongue: Vec<u32>,
}

#[derive(Clone, Debug, PartialEq)]
struct Jaw {
    pivot: Vec3,
    positions: Vec<u32>,
    /// The chin (2.1) relative to the pivot.
    chin: Vec3,
    /// One MNS in model units.
    mns: f32,
}

/// The sparse per-FAP displacement basis of one model, and its rig.
#[derive(Clone, Debug, PartialEq)]
pub struct DeformationBasis {
    /// Per FAP number − 1: `(position, displacement per unit of FAP value)`.
    entries: Vec<Vec<(u32, Vec3)>>,
    jaw: Option<Jaw>,
    head: Option<(Vec3, Option<Vec<u32>>)>,
    eyes: [Option<(Vec3, Vec<u32>)>; 2],
}

impl DeformationBasis {
    /// The basis of `model` for every translational FAP whose feature points it defines, and the
    /// rotations `rig` gives (the jaw needs feature point 2.1).
    pub fn new(model: &FaceModel, regions: &RegionMap, rig: &Rig) -> Result<Self, ModelError> {
        let fapu = model.fapu()?;
        let mut entries = vec![Vec::new(); FAP_COUNT];
        for n in (3..=FAP_COUNT as u8).filter(|&n| translational(n)) {
            let info = &FAP_TABLE[usize::from(n) - 1];
            let Some(centre) = info.feature_points.first().and_then(|&p| model.point(p)) else { continue };
            let unit = fapu.unit_size(info.unit) as f32;
            debug_assert!(info.unit != FapUnit::Au);
            let direction = Vec3::from_array(info.xface_direction).normalize_or_zero() * unit;
            let rho = radius(n, &fapu);
            let mut reach = |i: u32, p: Vec3| {
                let d = p.distance(centre);
                if d < rho {
                    let w = 0.5 * (1.0 + (std::f32::consts::PI * d / rho).cos());
                    entries[usize::from(n) - 1].push((i, direction * w));
                }
            };
            match regions.get(&n) {
                Some(allowed) => {
                    for &i in allowed {
                        if let Some(&p) = model.mesh.positions.get(i as usize) {
                            reach(i, p);
                        }
                    }
                }
                None => {
                    for (i, &p) in model.mesh.positions.iter().enumerate() {
                        reach(i as u32, p);
                    }
                }
            }
        }
        let jaw = match &rig.jaw {
            Some((pivot, positions)) => {
                let chin_point = fap_codec::FeaturePoint::new(2, 1);
                let chin =
                    model.point(chin_point).ok_or(ModelError::MissingFeaturePoint { fap: 3, point: chin_point })?;
                Some(Jaw { pivot: *pivot, positions: positions.clone(), chin: chin - *pivot, mns: fapu.mns as f32 })
            }
            None => None,
        };
        Ok(DeformationBasis { entries, jaw, head: rig.head.clone(), eyes: rig.eyes.clone() })
    }

    /// The `(position, displacement per unit)` entries of FAP `n`.
    pub fn entries(&self, n: u8) -> &[(u32, Vec3)] {
        self.entries.get(usize::from(n).wrapping_sub(1)).map_or(&[], Vec::as_slice)
    }

    /// `out = rest + Σ value(n) · basis(n)` over the frame's translational FAPs (FAP1/FAP2 turned
    /// into their profiles first), then the jaw, eyeball and head rotations. `out` is resized to
    /// `rest`.
    pub fn deform(&self, rest: &[Vec3], frame: &FapFrame, out: &mut Vec<Vec3>) {
        let frame = &high_level::effective_frame(frame);
        out.clear();
        out.extend_from_slice(rest);
        for n in frame.mask.iter().filter(|&n| translational(n)) {
            let value = frame.values[usize::from(n) - 1] as f32;
            if value == 0.0 {
                continue;
            }
            for &(i, d) in self.entries(n) {
                if let Some(p) = out.get_mut(i as usize) {
                    *p += d * value;
                }
            }
        }
        if let (Some(jaw), Some(value)) = (&self.jaw, frame.get(3)) {
            let angle = jaw_angle(jaw.chin, value as f32 * jaw.mns);
            let turn = Quat::from_rotation_x(angle);
            for &i in &jaw.positions {
                if let Some(p) = out.get_mut(i as usize) {
                    *p = jaw.pivot + turn * (*p - jaw.pivot);
                }
            }
        }
        // Eyeballs turn about their centres before the head carries them: yaw (23 left eye, 24 right)
        // toward the face's left is positive, pitch (25, 26) downward is positive.
        for (eye, (yaw_fap, pitch_fap)) in self.eyes.iter().zip([(23u8, 25u8), (24, 26)]) {
            let Some((centre, positions)) = eye else { continue };
            let au = |n: u8| frame.get(n).unwrap_or(0) as f32 * 1e-5;
            let (yaw, pitch) = (au(yaw_fap), au(pitch_fap));
            if yaw != 0.0 || pitch != 0.0 {
                let turn = Quat::from_rotation_y(yaw) * Quat::from_rotation_x(pitch);
                for &i in positions {
                    if let Some(p) = out.get_mut(i as usize) {
                        *p = *centre + turn * (*p - *centre);
                    }
                }
            }
        }
        if let Some((pivot, positions)) = &self.head {
            let au = |n: u8| frame.get(n).unwrap_or(0) as f32 * 1e-5;
            let (pitch, yaw, roll) = (au(48), au(49), au(50));
            if pitch != 0.0 || yaw != 0.0 || roll != 0.0 {
                let turn = Quat::from_rotation_y(yaw) * Quat::from_rotation_x(pitch) * Quat::from_rotation_z(roll);
                let apply = |p: Vec3| *pivot + turn * (p - *pivot);
                match positions {
                    Some(list) => {
                        for &i in list {
                            if let Some(p) = out.get_mut(i as usize) {
                                *p = apply(*p);
                            }
                        }
                    }
                    None => out.iter_mut().for_each(|p| *p = apply(*p)),
                }
            }
        }
    }
}

/// The rotation about +x (a positive angle lowers what lies in front of the pivot) that lowers a
/// chin at `chin` (relative to the pivot) by `drop`, clamped to what the jaw's reach allows.
fn jaw_angle(chin: Vec3, drop: f32) -> f32 {
    // y(φ) = oy·cos φ − oz·sin φ = R·cos(φ + β), with cos β = oy / R, sin β = oz / R.
    let (oy, oz) = (chin.y, chin.z);
    let r = (oy * oy + oz * oz).sqrt();
    if r == 0.0 {
        return 0.0;
    }
    let beta = oz.atan2(oy);
    ((oy - drop) / r).clamp(-1.0, 1.0).acos() - beta
}

#[cfg(test)]
mod tests;
