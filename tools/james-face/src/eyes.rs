//! Eyeballs behind the lids: the shared `eyeballs` crate (`tools/eyeballs`) on this scan's [`Work`]
//! mesh. Each eye is a sphere cap, the rig's `eye_l`/`eye_r` (FAP23–26 turn it about its centre) with
//! its pupil (FAP29/30), textured from a painted strip below the photo.
//!
//! [`Work`]: crate::Work

use std::collections::BTreeSet;

pub use eyeballs::{
    EYE_UV, EYEBALL_RADIUS, Eyeball, Eyeballs, IRIS_PER_RADIUS, PUSH_BEHIND, SEGMENTS, SKIN_MARGIN, TYPICAL_EYE_WIDTH,
};
use glam::DVec3;

/// Rows added under the tongue strip for the eyeball's tile.
pub const EYE_ROWS: u32 = eyeballs::TILE;

/// What [`add`] needs to know of each eye.
#[derive(Clone, Debug)]
pub struct EyeSite {
    /// The centre of the eye's six landmarks.
    pub centre: DVec3,
    /// The width of its opening, corner to corner, cm.
    pub width: f64,
    /// The scan's front-most surface position at the centre (within 3 mm).
    pub front: u32,
    /// The scan's positions inside the opening (the painted eye surface).
    pub inside: Vec<u32>,
}

/// Adds both eyeballs to `w`'s positions and triangles (their corners marked [`EYE_UV`]), pushes the
/// painted eye surface inside each opening behind its eyeball, and returns them. `skin` are the
/// positions that must stay in front of the eyeballs; `keep` positions are never pushed (the lid
/// feature points).
pub fn add(
    w: &mut crate::Work,
    sites: [&EyeSite; 2],
    skin: &[u32],
    keep: &BTreeSet<u32>,
    iris_rgb: [u8; 3],
) -> Eyeballs {
    let sites = sites.map(|s| eyeballs::EyeSite {
        centre: s.centre,
        width: s.width,
        front_z: w.pos[s.front as usize].z,
        inside: s.inside.clone(),
    });
    eyeballs::add(&mut w.pos, &mut w.tris, [&sites[0], &sites[1]], skin, keep, iris_rgb)
}

/// Paints the eyeball strip (rows `y0 .. y0 + EYE_ROWS` of `out`): the tile at its left (pupil,
/// iris, limbus, sclera, polar about the tile's centre), the sclera's colour elsewhere.
pub fn paint(out: &mut image::RgbImage, y0: u32, iris_rgb: [u8; 3]) {
    eyeballs::paint_strip(out, y0, iris_rgb);
}

/// Replaces every [`EYE_UV`] corner's texture coordinate by its place in the tile (`y0`: the tile's
/// top row; `ow`, `th`: the texture's size).
pub fn place_uvs(w: &mut crate::Work, eyes: &Eyeballs, y0: u32, ow: u32, th: u32) {
    eyeballs::place_uvs(&mut w.uv, &mut w.tris, eyes, (0, y0), (ow, th));
}
