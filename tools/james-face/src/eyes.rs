//! Eyeballs behind the lids: a sphere cap per eye, the rig's `eye_l`/`eye_r` (FAP23–26 turn it about
//! its centre) with its pupil (FAP29/30), textured from a painted tile below the photo.
//!
//! Only `+ − × ÷` and `sqrt`: the rings' angles are multiples of 15° (exact from square roots) or
//! given by their distance from the eye's axis, so the positions are the same on every machine.

use std::collections::{BTreeMap, BTreeSet};

use glam::{DVec2, DVec3};

/// A typical human eyeball's radius, cm, for an eye opening [`TYPICAL_EYE_WIDTH`] wide.
pub const EYEBALL_RADIUS: f64 = 1.2;
/// A typical eye opening's width (corner to corner), cm: the face's own width scales the radius.
pub const TYPICAL_EYE_WIDTH: f64 = 3.0;
/// A human iris's radius over its eyeball's: about 5.5 mm on a 12 mm-radius eyeball.
pub const IRIS_PER_RADIUS: f64 = 0.46;
/// The least depth of the lid skin in front of the eyeball, cm (what a closing lid slides over).
pub const SKIN_MARGIN: f64 = 0.1;
/// How far behind the eyeball's surface the scan's painted eye surface is pushed, cm.
pub const PUSH_BEHIND: f64 = 0.05;
/// Rows added under the tongue strip for the eyeball's tile.
pub const EYE_ROWS: u32 = 96;
/// Segments round each eyeball (every 15°).
pub const SEGMENTS: usize = 24;
/// The texture coordinate index that marks an eyeball corner until the texture places it.
pub const EYE_UV: u32 = u32::MAX - 8;

/// The tile's radius, pixels, at tile coordinate `s = 1`.
const TILE_RADIUS: f64 = 46.0;
/// Tile coordinates (0 at the pupil's centre, 1 at the tile's edge) of the pupil's edge, the middle of
/// the iris and the limbus.
const S_PUPIL: f64 = 0.12;
const S_IRIS: f64 = 0.24;
const S_LIMBUS: f64 = 0.36;
/// The sclera's rings: polar angle in degrees (multiples of 15°) and tile coordinate.
const SCLERA_RINGS: [(u32, f64); 7] =
    [(30, 0.48), (45, 0.58), (60, 0.68), (75, 0.76), (90, 0.84), (105, 0.9), (120, 0.96)];

/// One eyeball as built.
#[derive(Clone, Debug)]
pub struct Eyeball {
    /// Its centre, the pivot FAP23–26 turn it about.
    pub centre: DVec3,
    /// Its radius, cm.
    pub radius: f64,
    /// The iris's radius ([`IRIS_PER_RADIUS`] × the eyeball's) and the pupil's (a third of it), cm.
    pub iris: f64,
    pub pupil: f64,
    /// Every position of the eyeball, the pole first.
    pub vertices: Vec<u32>,
    /// The pole (the pupil's centre, feature point 3.5 / 3.6) and the pupil's edge ring.
    pub pupil_positions: Vec<u32>,
    /// How far the pole lies behind the scan's front-most eye surface at the eye's centre, cm.
    pub below_scan: f64,
    /// How many positions of the scan's painted eye surface were pushed behind the eyeball.
    pub pushed: usize,
}

/// Both eyeballs and where their corners lie in the tile.
#[derive(Clone, Debug)]
pub struct Eyeballs {
    /// Left (+x) then right.
    pub eyes: [Eyeball; 2],
    /// The iris colour, sampled from the scan's photo at the eyes' centres.
    pub iris_rgb: [u8; 3],
    /// Eyeball position → (its ring, 0 the pole; its segment).
    pub place: BTreeMap<u32, (usize, usize)>,
    /// Each ring's tile coordinate, the pole's (0) first.
    pub ring_s: Vec<f64>,
}

/// `(cos, sin)` of `k · 15°`, from square roots only.
fn unit15(k: usize) -> (f64, f64) {
    let (c15, s15) = ((6f64.sqrt() + 2f64.sqrt()) / 4.0, (6f64.sqrt() - 2f64.sqrt()) / 4.0);
    let (c30, h) = (3f64.sqrt() / 2.0, 2f64.sqrt() / 2.0);
    let base = [(1.0, 0.0), (c15, s15), (c30, 0.5), (h, h), (0.5, c30), (s15, c15)];
    let (mut c, mut s) = base[k % 6];
    for _ in 0..(k / 6) % 4 {
        (c, s) = (-s, c);
    }
    (c, s)
}

/// The rings of an eyeball of radius `r`: `(sin θ, cos θ, tile coordinate)` from the pole outwards.
fn rings(r: f64, iris: f64, pupil: f64) -> Vec<(f64, f64, f64)> {
    let by_radius = |rho: f64, s: f64| {
        let q = (rho / r).min(0.45);
        (q, (1.0 - q * q).sqrt(), s)
    };
    let mut out = vec![by_radius(pupil, S_PUPIL), by_radius((pupil + iris) * 0.5, S_IRIS), by_radius(iris, S_LIMBUS)];
    for (deg, s) in SCLERA_RINGS {
        let (c, sn) = unit15((deg / 15) as usize);
        out.push((sn, c, s));
    }
    out
}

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
    let mut place = BTreeMap::new();
    let mut ring_s = vec![0.0];
    let eyes = sites.map(|site| {
        let r = EYEBALL_RADIUS * site.width / TYPICAL_EYE_WIDTH;
        // Anatomical proportions, not IRISD0: the FAPU's "iris diameter" is measured as the lids'
        // distance, and this scan's lids are low (0.53 cm apart), which made a staring pinpoint iris.
        let iris = r * IRIS_PER_RADIUS;
        let pupil = iris / 3.0;
        let (cx, cy) = (site.centre.x, site.centre.y);
        let front_z = w.pos[site.front as usize].z;
        let d2 = |p: DVec3| (p.x - cx) * (p.x - cx) + (p.y - cy) * (p.y - cy);
        // The centre's depth: the pole no further forward than the scan's eye surface, and every skin
        // position in front of the sphere (within its outline, in front of its back) by the margin.
        let mut cz = front_z - r;
        for &i in skin {
            let p = w.pos[i as usize];
            let d = d2(p);
            if d < r * r && p.z > front_z - 2.0 * r {
                cz = cz.min(p.z - SKIN_MARGIN - (r * r - d).sqrt());
            }
        }
        let centre = DVec3::new(cx, cy, cz);
        // The painted surface inside the opening goes behind the sphere, where the sphere is.
        let mut pushed = 0;
        for &i in &site.inside {
            if keep.contains(&i) {
                continue;
            }
            let p = w.pos[i as usize];
            let d = d2(p);
            if d < r * r {
                let z = cz + (r * r - d).sqrt() - PUSH_BEHIND;
                if p.z > z {
                    w.pos[i as usize].z = z;
                    pushed += 1;
                }
            }
        }
        // The sphere cap: the pole, then rings of SEGMENTS positions.
        let table = rings(r, iris, pupil);
        if ring_s.len() == 1 {
            ring_s.extend(table.iter().map(|t| t.2));
        }
        let pole = w.pos.len() as u32;
        w.pos.push(centre + DVec3::new(0.0, 0.0, r));
        place.insert(pole, (0, 0));
        let mut ring_v: Vec<Vec<u32>> = Vec::new();
        for (k, &(sn, c, _)) in table.iter().enumerate() {
            let mut ring = Vec::new();
            for seg in 0..SEGMENTS {
                let (ca, sa) = unit15(seg);
                let i = w.pos.len() as u32;
                w.pos.push(centre + DVec3::new(r * sn * ca, r * sn * sa, r * c));
                place.insert(i, (k + 1, seg));
                ring.push(i);
            }
            ring_v.push(ring);
        }
        for seg in 0..SEGMENTS {
            let s1 = (seg + 1) % SEGMENTS;
            w.tris.push([(pole, EYE_UV), (ring_v[0][seg], EYE_UV), (ring_v[0][s1], EYE_UV)]);
            for k in 0..ring_v.len() - 1 {
                let (a, b, c, d) = (ring_v[k][seg], ring_v[k + 1][seg], ring_v[k + 1][s1], ring_v[k][s1]);
                w.tris.push([(a, EYE_UV), (b, EYE_UV), (c, EYE_UV)]);
                w.tris.push([(a, EYE_UV), (c, EYE_UV), (d, EYE_UV)]);
            }
        }
        let vertices: Vec<u32> = (pole..w.pos.len() as u32).collect();
        let pupil_positions = std::iter::once(pole).chain(ring_v[0].iter().copied()).collect();
        Eyeball { centre, radius: r, iris, pupil, vertices, pupil_positions, below_scan: front_z - (cz + r), pushed }
    });
    Eyeballs { eyes, iris_rgb, place, ring_s }
}

/// Paints the eyeball strip (rows `y0 .. y0 + EYE_ROWS` of `out`): the tile at its left (pupil,
/// iris, limbus, sclera, polar about the tile's centre), the sclera's colour elsewhere.
pub fn paint(out: &mut image::RgbImage, y0: u32, iris_rgb: [u8; 3]) {
    let half = f64::from(EYE_ROWS) / 2.0;
    let iris = iris_rgb.map(f64::from);
    let smooth = |a: f64, b: f64, x: f64| {
        let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let mix = |a: [f64; 3], b: [f64; 3], t: f64| [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t);
    let px = 1.0 / TILE_RADIUS;
    for y in 0..EYE_ROWS {
        for x in 0..out.width() {
            let (dx, dy) = (f64::from(x) + 0.5 - half, f64::from(y) + 0.5 - half);
            let s = (dx * dx + dy * dy).sqrt() / TILE_RADIUS;
            // The sclera: off-white, greyer and pinker towards the back of the eye.
            // Lit as the scan's eye region is (in the brows' shadow): not paper white.
            let sclera = mix([156.0, 148.0, 140.0], [128.0, 112.0, 106.0], smooth(0.5, 0.8, s));
            // The iris: the sampled colour, a lighter ring near the pupil, darker towards the limbus,
            // a fine radial grain (a function of the pixel, deterministic).
            let f = ((s - S_PUPIL) / (S_LIMBUS - S_PUPIL)).clamp(0.0, 1.0);
            let grain = {
                let h = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) % 1000;
                1.0 + 0.08 * (f64::from(h) / 1000.0 - 0.5)
            };
            let shade = (1.25 - 0.55 * f + 0.2 * (1.0 - ((f - 0.25) / 0.15).powi(2)).max(0.0)) * grain;
            let iris_c = iris.map(|c| (c * shade).min(255.0));
            let limbus = iris.map(|c| c * 0.45);
            let mut c = mix(iris_c, limbus, smooth(S_LIMBUS - 0.05, S_LIMBUS - px, s));
            c = mix(c, sclera, smooth(S_LIMBUS - px, S_LIMBUS + px, s));
            c = mix([10.0, 9.0, 9.0], c, smooth(S_PUPIL - px, S_PUPIL + px, s));
            let c = if x < EYE_ROWS { c } else { sclera };
            let rgb = c.map(|v| v.round().clamp(0.0, 255.0) as u8);
            out.put_pixel(x, y0 + y, image::Rgb(rgb));
        }
    }
}

/// Replaces every [`EYE_UV`] corner's texture coordinate by its place in the tile (`y0`: the tile's
/// top row; `ow`, `th`: the texture's size).
pub fn place_uvs(w: &mut crate::Work, eyes: &Eyeballs, y0: u32, ow: u32, th: u32) {
    let half = f64::from(EYE_ROWS) / 2.0;
    let mut index: BTreeMap<(usize, usize), u32> = BTreeMap::new();
    for t in &mut w.tris {
        for c in t.iter_mut().filter(|c| c.1 == EYE_UV) {
            let (ring, seg) = eyes.place[&c.0];
            let next = w.uv.len() as u32;
            let idx = *index.entry((ring, if ring == 0 { 0 } else { seg })).or_insert(next);
            if idx == next {
                let (ca, sa) = unit15(seg);
                let s = eyes.ring_s[ring] * TILE_RADIUS;
                let (x, y) = (half + s * ca, f64::from(y0) + half - s * sa);
                w.uv.push(DVec2::new(x / f64::from(ow), 1.0 - y / f64::from(th)));
            }
            c.1 = idx;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifteen_degree_steps_are_unit_and_in_order() {
        for k in 0..SEGMENTS {
            let (c, s) = unit15(k);
            let angle = (k as f64 * 15.0).to_radians();
            assert!((c - angle.cos()).abs() < 1e-12 && (s - angle.sin()).abs() < 1e-12, "{k}");
        }
    }

    #[test]
    fn rings_go_outwards() {
        let t = rings(1.2, 0.27, 0.09);
        for pair in t.windows(2) {
            assert!(pair[1].1 < pair[0].1 && pair[1].2 > pair[0].2, "{pair:?}");
        }
        assert!((t[2].0 * 1.2 - 0.27).abs() < 1e-12, "the limbus ring lies at the iris's radius");
    }
}
