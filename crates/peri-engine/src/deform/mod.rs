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
//! **Not here yet** (they are rotations, not translations): `open_jaw` (FAP3) rotating the jaw, the
//! eyeball rotations (FAP23–26), `tongue_roll` (FAP47), the head rotations (FAP48–50), pupil
//! dilation (FAP29–30), and FAP1/FAP2 profiles. [`translational`] says which FAPs the basis covers.

use std::collections::BTreeMap;

use fap_codec::{FAP_COUNT, FAP_TABLE, FapFrame, FapUnit, Fapu};
use glam::Vec3;

use crate::model::{FaceModel, ModelError};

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

/// The sparse per-FAP displacement basis of one model.
#[derive(Clone, Debug, PartialEq)]
pub struct DeformationBasis {
    /// Per FAP number − 1: `(position, displacement per unit of FAP value)`.
    entries: Vec<Vec<(u32, Vec3)>>,
}

impl DeformationBasis {
    /// The basis of `model` for every translational FAP whose feature points it defines.
    pub fn new(model: &FaceModel, regions: &RegionMap) -> Result<Self, ModelError> {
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
        Ok(DeformationBasis { entries })
    }

    /// The `(position, displacement per unit)` entries of FAP `n`.
    pub fn entries(&self, n: u8) -> &[(u32, Vec3)] {
        self.entries.get(usize::from(n).wrapping_sub(1)).map_or(&[], Vec::as_slice)
    }

    /// `out = rest + Σ value(n) · basis(n)` over the frame's translational FAPs. `out` is resized
    /// to `rest`.
    pub fn deform(&self, rest: &[Vec3], frame: &FapFrame, out: &mut Vec<Vec3>) {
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
    }
}

#[cfg(test)]
mod tests;
