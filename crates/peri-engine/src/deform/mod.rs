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
//! **Eyelids** (FAP19–22) follow the eye's opening instead, when the face defines both corners of
//! that eye (3.7 and 3.11 for the left, 3.8 and 3.12 for the right): across the eye the weight is
//! `√(1 − t²)`, `t` the horizontal distance from the lid point (3.1–3.4) over its distance to the
//! corner on that side, so that on an elliptical opening every point of the lid edge meets the
//! other lid when the lid point does (a raised cosine of the distance would leave the eye open
//! toward the corners); beyond the corners nothing moves; away from the opening (above the upper
//! lid point, below the lower one) the skin follows by a raised cosine over one IRISD0. A face
//! without the corners gets the raised cosine like every other FAP.
//!
//! **Eyebrows** (FAP31–36, raise inner/middle/outer) follow the brow's line instead, when the face
//! defines all three points of that brow (4.1, 4.3, 4.5 for the left; 4.2, 4.4, 4.6 for the right):
//! along the polyline inner–middle–outer each point's weight is a smoothstep hat, 1 at its point and 0
//! at its neighbours, so the three weights sum to 1 everywhere along the brow and raising all three
//! lifts the whole brow evenly (raised cosines of the distance would sum to less between the points,
//! and on a face whose brow points lie far apart the brow would rise in a "W"); beyond the inner and
//! outer points the end point's weight stays 1. Away from the line the weight falls off by a raised
//! cosine of the distance to it, over the group's radius.
//!
//! **Cheeks** rise with the lip corners where the face defines that side's cheek point (5.3 left,
//! 5.4 right): the raise-corner FAPs (12 and 59 left, 13 and 60 right) reach along the segment from
//! the corner (the FAP's feature point) to the cheek point, with a weight that falls linearly from 1
//! at the corner to [`CHEEK_SHARE`] at the cheek point, and away from the segment by a raised cosine
//! of the distance to it, over the FAP's radius (beyond the cheek point the segment's end holds). A
//! position takes the larger of this weight and the plain raised cosine around the corner, so the
//! lips move as before and a smile's pull runs up the cheek to under the eye, as the zygomatic
//! muscle's does. A region still bounds what the FAP moves.
//!
//! Rotations come after the blend, from a [`Rig`]: `open_jaw` (FAP3) turns the jaw region about the
//! jaw pivot by the angle that lowers the chin (2.1) by `value × MNS`, and the head FAPs (48 pitch,
//! 49 yaw, 50 roll; AU = 1e-5 rad) turn the head region about the neck pivot, as `Ry(yaw) · Rx(pitch)
//! · Rz(roll)` (our order). Signs follow the FAP table: a positive pitch lowers the nose, a positive
//! yaw turns it to the face's own left (+x), a positive roll tips the crown to the face's right.
//!
//! The eyeballs (FAP23–26, AU) turn about their centres the same way, before the head carries them.
//!
//! **Tongue roll** (FAP47, AU, "concave upward"): the tongue folds along its midline, the line from
//! its body (6.2) to its tip (6.1) where the blend and the jaw have taken them. The tongue's
//! positions on one side of that line turn about it by `+value × 1e-5` rad and those on the other
//! side by `−value × 1e-5` rad, so that both sides lift by the angle and the tongue makes a U
//! (a V, on a tongue of two flat halves); positions on the midline stay. Sides are taken from the
//! rest positions: the "left" side lies toward `n = ŷ × a` from the midline, `a` the rest direction
//! from 6.2 to 6.1 (for a tongue pointing forward, `n` is +x, the face's own left). A left position
//! turns by `+θ` about `a`, which carries `n` toward `a × n`, up.
//!
//! **Pupil dilation** (FAP29 left, FAP30 right, IRISD, "growing"): the pupil's positions move
//! radially from the pupil centre (3.5 / 3.6), in the x–y plane (the plane the neutral eye looks
//! out of, along +z; depth is kept). The pupil's radius `r₀` is the largest x–y distance of its
//! positions from the centre at rest; a value `v` makes it `r = clamp(r₀ + v · IRISD / 2, 0, r_max)`,
//! so that `v` units widen the pupil's diameter by `v · IRISD`, and `r_max = max(IRISD0 / 2, r₀)`
//! keeps the pupil inside the iris (IRISD0 is the iris diameter; a neutral pupil is a third of
//! it). Each position moves by `(r / r₀ − 1) · o`, `o` its rest x–y offset from the centre: a
//! scaling about the centre that also holds where the blend has carried the pupil.
//!
//! **The lips share their positions.** The lip FAPs ([`LIP_PAIRS`]: the inner contour's FAP4–13
//! and the outer contour's FAP51–60) move overlapping parts of the same lips, and on many faces
//! the same positions: a lip corner is often one vertex for both contours (2.4 = 8.3), and the
//! falloffs of neighbouring contour points (2.7, 2.2, 2.6 along the upper lip) overlap. Streams from
//! trackers and other players send all of them, with close values, so adding their displacements
//! moves a lip by a multiple of what the frame says (a laughing frame raised james's upper lip by
//! 1.7 cm for FAP4 = −420, 0.83 cm, and pulled his corners twice as far as FAP6 said) and squeezes
//! the lip where one contour's falloff meets the other's. Instead, per frame, the active lip FAPs
//! (non-zero values) along one axis (the stretches 6, 7, 53, 54 along x, the others along y) share
//! each position `i` they reach:
//!
//! - `wₙ(i)` is FAP `n`'s weight there, its entry's length over the longest of its entries (the
//!   falloff, 1 at the feature point), and `S(i) = Σ wₙ(i)`;
//! - FAPs whose longest entries lie on the same position (their feature points are one vertex, as
//!   the corners' 2.4 and 8.3 on james) form one **anchor**; `E(i) = min(1, Σ_anchors max wₙ(i))`
//!   is how far the position follows the lips at all;
//! - each of their displacements at `i` is scaled by `E(i) / S(i)`.
//!
//! So a position moves by the values' mean, weighted by the falloffs, times `E`: one FAP alone moves
//! every position in full (`E = S = w`); two FAPs on one vertex move it by their mean, and every
//! position by that mean times their common falloff, not by their sum; a lip raised at all its
//! contour points by one value rises by that value everywhere between them (`E = 1`), so it keeps
//! its thickness. The weights and anchors depend only on the basis and are computed once
//! ([`lip_weights`]).
//!
//! The order of operations is: FAP1 and FAP2 become low-level values first ([`high_level`]:
//! facecast's viseme and expression profiles), with the frame's FAP3–68 on top; then the
//! translational blend; the jaw; the tongue roll; the pupils; the eyeballs (which carry the pupils,
//! where the rig lists the pupils' positions with the eyes); the head last. Every FAP3–68 deforms:
//! [`translational`] says which ones the basis blends, and the rig does the others.
//!
//! [`export`] writes a basis as bytes, for the browser viewer (`docs/basis-format.md`).

use std::collections::BTreeMap;

use fap_codec::{FAP_COUNT, FAP_TABLE, FapFrame, FapUnit, Fapu, FeaturePoint};
use glam::{Quat, Vec2, Vec3};

use crate::model::{FaceModel, ModelError};

pub mod export;
pub mod high_level;

pub use export::BasisError;

/// Whether the basis covers FAP `n`: every low-level FAP that translates its feature point. The
/// others are the rig's: FAP3 (jaw), 23–26 (eyeballs), 29–30 (pupil dilation), 47 (tongue roll)
/// and 48–50 (head); FAP1 and FAP2 become low-level values before the blend.
pub fn translational(n: u8) -> bool {
    (3..=FAP_COUNT as u8).contains(&n) && !matches!(n, 3 | 23..=26 | 29 | 30 | 47..=50)
}

/// The inner and outer lip FAPs that move the same part of the lips: (inner, outer), FAP4–13 with
/// FAP51–60 (each pair shares its unit and its direction). All twenty are the lip FAPs that share
/// positions (see the module doc).
pub const LIP_PAIRS: [(u8, u8); 10] =
    [(4, 51), (5, 52), (6, 53), (7, 54), (8, 55), (9, 56), (10, 57), (11, 58), (12, 59), (13, 60)];

/// The axis a lip FAP moves along, for sharing: 0 (x) for the corners' stretches, 1 (y) for the
/// others; `None` for a FAP that is not a lip FAP.
pub fn lip_axis(n: u8) -> Option<usize> {
    match n {
        6 | 7 | 53 | 54 => Some(0),
        4..=13 | 51..=60 => Some(1),
        _ => None,
    }
}

/// `|d|`, summed in the order the basis format writes (`(x·x + y·y) + z·z`, then the square root), so
/// that the browser's reader computes the same weights bit for bit.
fn length(d: Vec3) -> f32 {
    (d.x * d.x + d.y * d.y + d.z * d.z).sqrt()
}

/// The lip FAPs' weights and anchors (see the module doc), by FAP number − 1.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LipWeights {
    /// The weight of each entry, in order: its length over the longest of the FAP's entries. Empty
    /// for the other FAPs and for a lip FAP without entries.
    pub weights: Vec<Vec<f32>>,
    /// The position of the FAP's longest entry (the first of the longest), its anchor; `u32::MAX`
    /// where `weights` is empty.
    pub anchors: Vec<u32>,
}

/// The [`LipWeights`] of a basis's entries.
pub fn lip_weights(entries: &[Vec<(u32, Vec3)>]) -> LipWeights {
    let mut out = LipWeights { weights: vec![Vec::new(); entries.len()], anchors: vec![u32::MAX; entries.len()] };
    for (k, list) in entries.iter().enumerate() {
        if u8::try_from(k + 1).ok().and_then(lip_axis).is_none() {
            continue;
        }
        let (mut anchor, mut longest) = (u32::MAX, 0.0f32);
        for &(i, d) in list {
            if length(d) > longest {
                (anchor, longest) = (i, length(d));
            }
        }
        if longest > 0.0 {
            out.weights[k] = list.iter().map(|&(_, d)| length(d) / longest).collect();
            out.anchors[k] = anchor;
        }
    }
    out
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

/// The corners of the eye an eyelid FAP (19–22) closes, when the face defines both.
fn eyelid_corners(n: u8, model: &FaceModel) -> Option<[Vec3; 2]> {
    let (a, b) = match n {
        19 | 21 => ((3, 7), (3, 11)),
        20 | 22 => ((3, 8), (3, 12)),
        _ => return None,
    };
    Some([model.point(FeaturePoint::new(a.0, a.1))?, model.point(FeaturePoint::new(b.0, b.1))?])
}

/// The falloff of an eyelid FAP on a face whose eye corners are known (see the module doc).
#[derive(Clone, Copy, Debug)]
struct Eyelid {
    /// The lid point (3.1–3.4).
    at: Vec3,
    /// Horizontal distance from the lid point to the corner on the −x and on the +x side.
    reach: [f32; 2],
    /// +1 for an upper lid (its skin lies above), −1 for a lower one.
    away: f32,
    /// How far from the opening the skin follows: one IRISD0.
    rho: f32,
}

impl Eyelid {
    fn new(n: u8, at: Vec3, corners: [Vec3; 2], irisd0: f32) -> Self {
        let (lo, hi) = (corners[0].x.min(corners[1].x), corners[0].x.max(corners[1].x));
        // A lid point outside its corners would be a broken face; keep a tiny reach so nothing divides by zero.
        let reach = [(at.x - lo).max(1e-6), (hi - at.x).max(1e-6)];
        Eyelid { at, reach, away: if matches!(n, 19 | 20) { 1.0 } else { -1.0 }, rho: irisd0.max(1e-6) }
    }

    fn weight(&self, p: Vec3) -> f32 {
        let dx = p.x - self.at.x;
        let t = dx.abs() / self.reach[usize::from(dx > 0.0)];
        if t >= 1.0 {
            return 0.0;
        }
        let across = (1.0 - t * t).sqrt();
        let beyond = ((p.y - self.at.y) * self.away).max(0.0);
        let along =
            if beyond < self.rho { 0.5 * (1.0 + (std::f32::consts::PI * beyond / self.rho).cos()) } else { 0.0 };
        across * along
    }
}

/// The brow points (inner, middle, outer) of the brow a raise FAP (31–36) moves, when the face
/// defines all three, and which of them the FAP moves.
fn brow_points(n: u8, model: &FaceModel) -> Option<([Vec3; 3], usize)> {
    if !(31..=36).contains(&n) {
        return None;
    }
    let first = if n % 2 == 1 { 1 } else { 2 };
    let p = |k: u8| model.point(FeaturePoint::new(4, first + 2 * k));
    Some(([p(0)?, p(1)?, p(2)?], usize::from((n - 31) / 2)))
}

/// The falloff of a brow raise FAP on a face whose brow points are known (see the module doc).
#[derive(Clone, Copy, Debug)]
struct Brow {
    /// Inner, middle and outer point.
    points: [Vec3; 3],
    /// Which of them the FAP moves.
    which: usize,
    /// How far from the brow's line the skin follows.
    rho: f32,
}

impl Brow {
    fn weight(&self, p: Vec3) -> f32 {
        // The nearest point of the polyline: its parameter s (0 inner, 1 middle, 2 outer) and distance.
        let (mut s, mut e) = (0.0f32, f32::MAX);
        for k in 0..2 {
            let (a, b) = (self.points[k], self.points[k + 1]);
            let ab = b - a;
            let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
            let d = p.distance(a + ab * t);
            if d < e {
                (s, e) = (k as f32 + t, d);
            }
        }
        if e >= self.rho {
            return 0.0;
        }
        let off = (s - self.which as f32).abs();
        let hat = if off >= 1.0 {
            0.0
        } else {
            let x = 1.0 - off;
            x * x * (3.0 - 2.0 * x)
        };
        hat * 0.5 * (1.0 + (std::f32::consts::PI * e / self.rho).cos())
    }
}

/// The share of a lip corner's rise that the cheek point above it takes (see the module doc): a
/// broad smile that lifts the corner a centimetre lifts the cheek under the eye by about 4 mm.
pub const CHEEK_SHARE: f32 = 0.4;

/// The cheek point a raise-corner FAP draws up with it: 5.3 for 12 and 59, 5.4 for 13 and 60.
fn cheek_point(n: u8, model: &FaceModel) -> Option<Vec3> {
    match n {
        12 | 59 => model.point(FeaturePoint::new(5, 3)),
        13 | 60 => model.point(FeaturePoint::new(5, 4)),
        _ => None,
    }
}

/// The falloff of a raise-corner FAP toward its cheek (see the module doc).
#[derive(Clone, Copy, Debug)]
struct CornerCheek {
    corner: Vec3,
    cheek: Vec3,
    rho: f32,
}

impl CornerCheek {
    /// The distance from `p` to the segment and how far along it `p` lies (0 corner, 1 cheek).
    fn along(&self, p: Vec3) -> (f32, f32) {
        let ab = self.cheek - self.corner;
        let t = ((p - self.corner).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
        (p.distance(self.corner + ab * t), t)
    }

    fn weight(&self, p: Vec3) -> f32 {
        let (d, t) = self.along(p);
        if d >= self.rho {
            return 0.0;
        }
        (1.0 - (1.0 - CHEEK_SHARE) * t) * 0.5 * (1.0 + (std::f32::consts::PI * d / self.rho).cos())
    }
}

/// Positions each FAP may move, by FAP number; a FAP without an entry may move any position within
/// its radius.
pub type RegionMap = BTreeMap<u8, Vec<u32>>;

/// The rotating parts of a face: pivots and the positions that turn about them, and the pupils and
/// the tongue. Positions the model does not have are left out of the basis (`deform()` would skip
/// them anyway); an empty list is a part the model lacks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rig {
    /// The jaw's hinge and the positions of the jaw (chin, lower lip, lower teeth).
    pub jaw: Option<(Vec3, Vec<u32>)>,
    /// The neck pivot (feature point 7.1 when the model has it) and the head's positions (`None`:
    /// every position).
    pub head: Option<(Vec3, Option<Vec<u32>>)>,
    /// The eyeballs, left then right: each centre and the positions of that eyeball.
    pub eyes: [Option<(Vec3, Vec<u32>)>; 2],
    /// The pupils, left then right: the positions of each pupil, scaled about the eye's pupil centre
    /// (feature point 3.5 / 3.6) by `dilate_l_pupil` / `dilate_r_pupil` (FAP29 / FAP30). List them
    /// in the eye too, so that they turn with the eyeball.
    pub pupils: [Vec<u32>; 2],
    /// The tongue's positions, which tongue_roll (FAP47) curls up about the tongue's midline (from
    /// feature point 6.2 to 6.1, both needed).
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

/// One pupil, ready to dilate.
#[derive(Clone, Debug, PartialEq)]
struct Pupil {
    /// `(position, its rest x–y offset from the pupil centre)`.
    positions: Vec<(u32, Vec2)>,
    /// `r₀`: the largest offset's length.
    radius: f32,
    /// How much one unit of the FAP widens the radius: IRISD / 2.
    growth: f32,
    /// `r_max`: the widest the pupil may become, `max(IRISD0 / 2, r₀)`.
    limit: f32,
}

/// The tongue, ready to roll.
#[derive(Clone, Debug, PartialEq)]
struct Tongue {
    /// Feature point 6.1's position: where the midline ends.
    tip: u32,
    /// Feature point 6.2's position: where the midline starts, and the pivot.
    body: u32,
    /// The positions on the side toward `ŷ × (tip − body)` at rest (for a tongue pointing forward,
    /// the face's own left), which turn by `+θ`.
    left: Vec<u32>,
    /// The positions on the other side, which turn by `−θ`.
    right: Vec<u32>,
}

/// The sparse per-FAP displacement basis of one model, and its rig.
#[derive(Clone, Debug, PartialEq)]
pub struct DeformationBasis {
    /// How many positions the model has; every index below is less.
    position_count: u32,
    /// Per FAP number − 1: `(position, displacement per unit of FAP value)`.
    entries: Vec<Vec<(u32, Vec3)>>,
    /// [`lip_weights`] of `entries`.
    lips: LipWeights,
    jaw: Option<Jaw>,
    head: Option<(Vec3, Option<Vec<u32>>)>,
    eyes: [Option<(Vec3, Vec<u32>)>; 2],
    pupils: [Option<Pupil>; 2],
    tongue: Option<Tongue>,
}

impl DeformationBasis {
    /// The basis of `model` for every translational FAP whose feature points it defines, and the
    /// rotations `rig` gives (the jaw needs feature point 2.1, a pupil its centre 3.5 / 3.6, the
    /// tongue 6.1 and 6.2).
    pub fn new(model: &FaceModel, regions: &RegionMap, rig: &Rig) -> Result<Self, ModelError> {
        let fapu = model.fapu()?;
        let rest = &model.mesh.positions;
        let position_count = u32::try_from(rest.len()).unwrap_or(u32::MAX);
        let present = |list: &[u32]| -> Vec<u32> { list.iter().copied().filter(|&i| i < position_count).collect() };
        let need = |fap: u8, point: FeaturePoint| {
            let index = *model.feature_points.get(&point).ok_or(ModelError::MissingFeaturePoint { fap, point })?;
            Ok::<_, ModelError>((index, rest[index as usize]))
        };
        let mut entries = vec![Vec::new(); FAP_COUNT];
        for n in (3..=FAP_COUNT as u8).filter(|&n| translational(n)) {
            let info = &FAP_TABLE[usize::from(n) - 1];
            let Some(centre) = info.feature_points.first().and_then(|&p| model.point(p)) else { continue };
            let unit = fapu.unit_size(info.unit) as f32;
            debug_assert!(info.unit != FapUnit::Au);
            let direction = Vec3::from_array(info.xface_direction).normalize_or_zero() * unit;
            let rho = radius(n, &fapu);
            let lid =
                eyelid_corners(n, model).map(|corners| Eyelid::new(n, centre, corners, fapu.irisd as f32 * 1024.0));
            let brow = brow_points(n, model).map(|(points, which)| Brow { points, which, rho: rho.max(1e-6) });
            let cheek = cheek_point(n, model).map(|cheek| CornerCheek { corner: centre, cheek, rho: rho.max(1e-6) });
            let mut reach = |i: u32, p: Vec3| {
                let w = match (&lid, &brow) {
                    (Some(lid), _) => lid.weight(p),
                    (None, Some(brow)) => brow.weight(p),
                    (None, None) => {
                        let d = p.distance(centre);
                        let w = if d < rho { 0.5 * (1.0 + (std::f32::consts::PI * d / rho).cos()) } else { 0.0 };
                        cheek.map_or(w, |c| w.max(c.weight(p)))
                    }
                };
                if w > 0.0 {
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
                let chin_point = FeaturePoint::new(2, 1);
                let chin =
                    model.point(chin_point).ok_or(ModelError::MissingFeaturePoint { fap: 3, point: chin_point })?;
                Some(Jaw { pivot: *pivot, positions: present(positions), chin: chin - *pivot, mns: fapu.mns as f32 })
            }
            None => None,
        };
        let head = rig.head.as_ref().map(|(pivot, positions)| (*pivot, positions.as_deref().map(present)));
        let eyes = rig.eyes.clone().map(|eye| eye.map(|(centre, positions)| (centre, present(&positions))));
        let mut pupils = [None, None];
        let centres = [(29u8, FeaturePoint::new(3, 5)), (30, FeaturePoint::new(3, 6))];
        for (k, (fap, point)) in centres.into_iter().enumerate() {
            let listed = present(&rig.pupils[k]);
            if listed.is_empty() {
                continue;
            }
            let (_, centre) = need(fap, point)?;
            let positions: Vec<(u32, Vec2)> =
                listed.into_iter().map(|i| (i, (rest[i as usize] - centre).truncate())).collect();
            let radius = positions.iter().map(|(_, o)| o.length()).fold(0.0f32, f32::max);
            let irisd = fapu.irisd as f32;
            pupils[k] = Some(Pupil { positions, radius, growth: irisd / 2.0, limit: (irisd * 512.0).max(radius) });
        }
        let listed = present(&rig.tongue);
        let tongue = if listed.is_empty() {
            None
        } else {
            let (tip, tip_at) = need(47, FeaturePoint::new(6, 1))?;
            let (body, body_at) = need(47, FeaturePoint::new(6, 2))?;
            let side = Vec3::Y.cross(tip_at - body_at).normalize_or_zero();
            let (mut left, mut right) = (Vec::new(), Vec::new());
            for i in listed.into_iter().filter(|&i| i != tip && i != body) {
                let s = (rest[i as usize] - body_at).dot(side);
                if s > 0.0 {
                    left.push(i);
                } else if s < 0.0 {
                    right.push(i);
                }
            }
            Some(Tongue { tip, body, left, right })
        };
        let lips = lip_weights(&entries);
        Ok(DeformationBasis { position_count, entries, lips, jaw, head, eyes, pupils, tongue })
    }

    /// `E(i) / S(i)` per axis (see the module doc) over the frame's active lip FAPs, per position;
    /// empty for an axis with fewer than two active lip FAPs (the scale is then 1). Sums run over the
    /// FAPs in the order of (axis, anchor, FAP number), and within a FAP over its entries in order.
    fn lip_scale(&self, frame: &FapFrame, active: &impl Fn(u8) -> bool, count: usize) -> [Vec<f32>; 2] {
        let mut lips: Vec<(usize, u32, u8)> = frame
            .mask
            .iter()
            .filter(|&n| active(n))
            .filter_map(|n| {
                let anchor = *self.lips.anchors.get(usize::from(n) - 1)?;
                Some((lip_axis(n)?, anchor, n)).filter(|_| anchor != u32::MAX)
            })
            .collect();
        lips.sort_unstable();
        let mut out = [Vec::new(), Vec::new()];
        for (axis, scale) in out.iter_mut().enumerate() {
            let group: Vec<(u32, u8)> = lips.iter().filter(|l| l.0 == axis).map(|l| (l.1, l.2)).collect();
            if group.len() < 2 {
                continue;
            }
            let (mut sum, mut reach, mut most) = (vec![0f32; count], vec![0f32; count], vec![0f32; count]);
            for (k, &(anchor, n)) in group.iter().enumerate() {
                let pairs = || self.entries(n).iter().zip(&self.lips.weights[usize::from(n) - 1]);
                for (&(i, _), &w) in pairs() {
                    if let (Some(s), Some(m)) = (sum.get_mut(i as usize), most.get_mut(i as usize)) {
                        *s += w;
                        *m = m.max(w);
                    }
                }
                // The anchor ends: its largest weights join E.
                if group.get(k + 1).is_none_or(|next| next.0 != anchor) {
                    for &(a, m) in &group[..=k] {
                        if a != anchor {
                            continue;
                        }
                        for &(i, _) in self.entries(m) {
                            if let (Some(e), Some(x)) = (reach.get_mut(i as usize), most.get_mut(i as usize)) {
                                *e += *x;
                                *x = 0.0;
                            }
                        }
                    }
                }
            }
            *scale = sum.iter().zip(&reach).map(|(&s, &e)| if s > 0.0 { e.min(1.0) / s } else { 1.0 }).collect();
        }
        out
    }

    /// How many positions the model has (the basis names no position at or beyond this).
    pub fn position_count(&self) -> u32 {
        self.position_count
    }

    /// The `(position, displacement per unit)` entries of FAP `n`.
    pub fn entries(&self, n: u8) -> &[(u32, Vec3)] {
        self.entries.get(usize::from(n).wrapping_sub(1)).map_or(&[], Vec::as_slice)
    }

    /// `out = rest + Σ value(n) · basis(n)` over the frame's translational FAPs (FAP1/FAP2 turned
    /// into their profiles first; the active lip FAPs share the positions they reach together: see
    /// the module doc), then the jaw, the tongue roll, the pupils, the eyeballs and the head. `out`
    /// is resized to `rest`.
    pub fn deform(&self, rest: &[Vec3], frame: &FapFrame, out: &mut Vec<Vec3>) {
        let frame = &high_level::effective_frame(frame);
        out.clear();
        out.extend_from_slice(rest);
        let active = |n: u8| translational(n) && frame.get(n).is_some_and(|v| v != 0);
        let scale = self.lip_scale(frame, &active, rest.len());
        for n in frame.mask.iter().filter(|&n| active(n)) {
            let value = frame.values[usize::from(n) - 1] as f32;
            let scale = lip_axis(n).map_or(&[][..], |axis| scale[axis].as_slice());
            for &(i, d) in self.entries(n) {
                let mut step = d * value;
                if let Some(&f) = scale.get(i as usize) {
                    step = Vec3::new(step.x * f, step.y * f, step.z * f);
                }
                if let Some(p) = out.get_mut(i as usize) {
                    *p += step;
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
        if let (Some(tongue), Some(value)) = (&self.tongue, frame.get(47)) {
            tongue.roll(value as f32 * 1e-5, out);
        }
        for (pupil, n) in self.pupils.iter().zip([29u8, 30]) {
            if let (Some(pupil), Some(value)) = (pupil, frame.get(n)) {
                pupil.dilate(value as f32, out);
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

impl Tongue {
    /// Turns each side about the midline, as it lies in `out`, by `±angle`.
    fn roll(&self, angle: f32, out: &mut [Vec3]) {
        let (Some(&tip), Some(&body)) = (out.get(self.tip as usize), out.get(self.body as usize)) else { return };
        let axis = (tip - body).normalize_or_zero();
        if angle == 0.0 || axis == Vec3::ZERO {
            return;
        }
        for (positions, angle) in [(&self.left, angle), (&self.right, -angle)] {
            let turn = Quat::from_axis_angle(axis, angle);
            for &i in positions {
                if let Some(p) = out.get_mut(i as usize) {
                    *p = body + turn * (*p - body);
                }
            }
        }
    }
}

impl Pupil {
    /// Moves the pupil's positions so that its radius becomes `r₀ + value · growth`, within
    /// `0..=limit`.
    fn dilate(&self, value: f32, out: &mut [Vec3]) {
        if value == 0.0 || self.radius <= 0.0 {
            return;
        }
        // max/min rather than clamp: no panic whatever a decoded basis holds.
        let radius = (self.radius + value * self.growth).max(0.0).min(self.limit);
        let scale = (radius - self.radius) / self.radius;
        for &(i, offset) in &self.positions {
            if let Some(p) = out.get_mut(i as usize) {
                p.x += offset.x * scale;
                p.y += offset.y * scale;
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
