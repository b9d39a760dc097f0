//! # eyeballs
//!
//! Eyeballs for the face tools (`tools/james-face`, `tools/mediapipe-face`): behind each eye opening
//! a sphere cap sized from the opening, which the manifest lists as the rig's `eye_l`/`eye_r` (FAP23–26
//! turn it about its centre) with its pupil (`pupil_l`/`pupil_r`, FAP29/30), textured from a painted
//! tile (pupil, iris, limbus, sclera) that the tool places somewhere in its texture.
//!
//! A tool says where each eye is ([`EyeSite`]: the opening's centre and width, how far forward the
//! eye's own surface lies, the surface positions inside the opening) and which positions are skin;
//! [`add`] places each eyeball as far forward as the skin allows, pushes the surface inside the
//! opening behind it, and appends the caps to the tool's positions and triangles, their corners'
//! texture coordinates marked [`EYE_UV`]; the tool paints the tile ([`paint_tile`] or
//! [`paint_strip`]) and [`place_uvs`] gives the marked corners their places in it.
//!
//! Only `+ − × ÷` and `sqrt`: the rings' angles are multiples of 15° (exact from square roots) or
//! given by their distance from the eye's axis, so the positions are the same on every machine.
#![forbid(unsafe_code)]

#[cfg(feature = "check")]
pub mod check;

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
/// How far behind the eyeball's surface the eye's own surface inside the opening is pushed, cm.
pub const PUSH_BEHIND: f64 = 0.05;
/// The tile's side, pixels (a square; [`paint_strip`] paints a strip this many rows tall).
pub const TILE: u32 = 96;
/// Segments round each eyeball (every 15°).
pub const SEGMENTS: usize = 24;
/// The polar angle of the cap's last ring, degrees from the pupil.
pub const CAP_DEGREES: u32 = 120;
/// The texture coordinate index that marks an eyeball corner until [`place_uvs`] places it.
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
    [(30, 0.48), (45, 0.58), (60, 0.68), (75, 0.76), (90, 0.84), (105, 0.9), (CAP_DEGREES, 0.96)];

/// One eyeball as built.
#[derive(Clone, Debug)]
pub struct Eyeball {
    /// Its centre, the pivot FAP23–26 turn it about.
    pub centre: DVec3,
    /// Its radius, cm.
    pub radius: f64,
    /// The iris's radius ([`IRIS_PER_RADIUS`] × the eyeball's), cm.
    pub iris: f64,
    /// The pupil's radius (a third of the iris's), cm.
    pub pupil: f64,
    /// Every position of the eyeball, the pole first.
    pub vertices: Vec<u32>,
    /// The pole (the pupil's centre, feature point 3.5 / 3.6) and the pupil's edge ring.
    pub pupil_positions: Vec<u32>,
    /// How far the pole lies behind the eye's own front surface ([`EyeSite::front_z`]), cm.
    pub below_front: f64,
    /// How many positions of the eye's own surface inside the opening were pushed behind the eyeball.
    pub pushed: usize,
}

/// Both eyeballs and where their corners lie in the tile.
#[derive(Clone, Debug)]
pub struct Eyeballs {
    /// Left (+x) then right.
    pub eyes: [Eyeball; 2],
    /// The iris colour the tile is painted with.
    pub iris_rgb: [u8; 3],
    /// Eyeball position → (its ring, 0 the pole; its segment).
    pub place: BTreeMap<u32, (usize, usize)>,
    /// Each ring's tile coordinate, the pole's (0) first.
    pub ring_s: Vec<f64>,
}

/// `(cos, sin)` of `k · 15°`, from square roots only.
pub fn unit15(k: usize) -> (f64, f64) {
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
    /// The centre of the eye's opening (its landmarks' or contour's mean): the eyeball's axis.
    pub centre: DVec3,
    /// The width of its opening, corner to corner, cm.
    pub width: f64,
    /// z of the eye's own front-most surface at the centre: the pole lies no further forward.
    pub front_z: f64,
    /// The face's positions inside the opening (the photographed or painted eye), pushed behind the
    /// eyeball where it lies.
    pub inside: Vec<u32>,
}

/// Adds both eyeballs to the positions `pos` and triangles `tris` (their corners marked [`EYE_UV`]),
/// pushes each site's `inside` positions behind its eyeball, and returns them. `skin` are the
/// positions that must stay [`SKIN_MARGIN`] in front of the eyeballs; `keep` positions are never
/// pushed (the lid feature points). Left first (+x), then right.
pub fn add(
    pos: &mut Vec<DVec3>,
    tris: &mut Vec<[(u32, u32); 3]>,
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
        // distance, which on a face with low lids would make a staring pinpoint iris.
        let iris = r * IRIS_PER_RADIUS;
        let pupil = iris / 3.0;
        let (cx, cy) = (site.centre.x, site.centre.y);
        let front_z = site.front_z;
        let d2 = |p: DVec3| (p.x - cx) * (p.x - cx) + (p.y - cy) * (p.y - cy);
        // The centre's depth: the pole no further forward than the eye's surface, and every skin
        // position in front of the sphere (within its outline, in front of its back) by the margin.
        let mut cz = front_z - r;
        for &i in skin {
            let p = pos[i as usize];
            let d = d2(p);
            if d < r * r && p.z > front_z - 2.0 * r {
                cz = cz.min(p.z - SKIN_MARGIN - (r * r - d).sqrt());
            }
        }
        let centre = DVec3::new(cx, cy, cz);
        // The surface inside the opening goes behind the sphere, where the sphere is.
        let mut pushed = 0;
        for &i in &site.inside {
            if keep.contains(&i) {
                continue;
            }
            let p = pos[i as usize];
            let d = d2(p);
            if d < r * r {
                let z = cz + (r * r - d).sqrt() - PUSH_BEHIND;
                if p.z > z {
                    pos[i as usize].z = z;
                    pushed += 1;
                }
            }
        }
        // The sphere cap: the pole, then rings of SEGMENTS positions.
        let table = rings(r, iris, pupil);
        if ring_s.len() == 1 {
            ring_s.extend(table.iter().map(|t| t.2));
        }
        let pole = pos.len() as u32;
        pos.push(centre + DVec3::new(0.0, 0.0, r));
        place.insert(pole, (0, 0));
        let mut ring_v: Vec<Vec<u32>> = Vec::new();
        for (k, &(sn, c, _)) in table.iter().enumerate() {
            let mut ring = Vec::new();
            for seg in 0..SEGMENTS {
                let (ca, sa) = unit15(seg);
                let i = pos.len() as u32;
                pos.push(centre + DVec3::new(r * sn * ca, r * sn * sa, r * c));
                place.insert(i, (k + 1, seg));
                ring.push(i);
            }
            ring_v.push(ring);
        }
        for seg in 0..SEGMENTS {
            let s1 = (seg + 1) % SEGMENTS;
            tris.push([(pole, EYE_UV), (ring_v[0][seg], EYE_UV), (ring_v[0][s1], EYE_UV)]);
            for k in 0..ring_v.len() - 1 {
                let (a, b, c, d) = (ring_v[k][seg], ring_v[k + 1][seg], ring_v[k + 1][s1], ring_v[k][s1]);
                tris.push([(a, EYE_UV), (b, EYE_UV), (c, EYE_UV)]);
                tris.push([(a, EYE_UV), (c, EYE_UV), (d, EYE_UV)]);
            }
        }
        let vertices: Vec<u32> = (pole..pos.len() as u32).collect();
        let pupil_positions = std::iter::once(pole).chain(ring_v[0].iter().copied()).collect();
        Eyeball { centre, radius: r, iris, pupil, vertices, pupil_positions, below_front: front_z - (cz + r), pushed }
    });
    Eyeballs { eyes, iris_rgb, place, ring_s }
}

/// The tile's colour at pixel `(x, y)` (from its top-left corner; any `x`, `y`: the sclera goes on
/// past the tile's edge): pupil, iris, limbus, sclera, polar about the tile's centre.
pub fn tile_rgb(x: u32, y: u32, iris_rgb: [u8; 3]) -> [u8; 3] {
    let half = f64::from(TILE) / 2.0;
    let iris = iris_rgb.map(f64::from);
    let smooth = |a: f64, b: f64, x: f64| {
        let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let mix = |a: [f64; 3], b: [f64; 3], t: f64| [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t);
    let px = 1.0 / TILE_RADIUS;
    let (dx, dy) = (f64::from(x) + 0.5 - half, f64::from(y) + 0.5 - half);
    let s = (dx * dx + dy * dy).sqrt() / TILE_RADIUS;
    // The sclera: off-white, greyer and pinker towards the back of the eye; not paper white (an
    // eye lies in the brows' shadow).
    let sclera = mix([156.0, 148.0, 140.0], [128.0, 112.0, 106.0], smooth(0.5, 0.8, s));
    // The iris: the given colour, a lighter ring near the pupil, darker towards the limbus, a fine
    // radial grain (a function of the pixel, deterministic).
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
    let c = if x < TILE { c } else { sclera };
    c.map(|v| v.round().clamp(0.0, 255.0) as u8)
}

/// Paints the tile into `out` with its top-left corner at `(x0, y0)`.
pub fn paint_tile(out: &mut image::RgbImage, x0: u32, y0: u32, iris_rgb: [u8; 3]) {
    for y in 0..TILE {
        for x in 0..TILE {
            out.put_pixel(x0 + x, y0 + y, image::Rgb(tile_rgb(x, y, iris_rgb)));
        }
    }
}

/// Paints a strip across the whole width of `out`, rows `y0 .. y0 + TILE`: the tile at its left, the
/// sclera's colour elsewhere.
pub fn paint_strip(out: &mut image::RgbImage, y0: u32, iris_rgb: [u8; 3]) {
    for y in 0..TILE {
        for x in 0..out.width() {
            out.put_pixel(x, y0 + y, image::Rgb(tile_rgb(x, y, iris_rgb)));
        }
    }
}

/// Replaces every [`EYE_UV`] corner's texture coordinate by its place in the tile, appending the
/// coordinates to `uv` (OBJ convention, v up) in the order the corners first appear; both eyes share
/// them. `(x0, y0)`: the tile's top-left pixel; `(width, height)`: the texture's size.
pub fn place_uvs(
    uv: &mut Vec<DVec2>,
    tris: &mut [[(u32, u32); 3]],
    eyes: &Eyeballs,
    (x0, y0): (u32, u32),
    (width, height): (u32, u32),
) {
    let half = f64::from(TILE) / 2.0;
    let mut index: BTreeMap<(usize, usize), u32> = BTreeMap::new();
    for t in tris {
        for c in t.iter_mut().filter(|c| c.1 == EYE_UV) {
            let (ring, seg) = eyes.place[&c.0];
            let next = uv.len() as u32;
            let idx = *index.entry((ring, if ring == 0 { 0 } else { seg })).or_insert(next);
            if idx == next {
                let (ca, sa) = unit15(seg);
                let s = eyes.ring_s[ring] * TILE_RADIUS;
                let (x, y) = (f64::from(x0) + half + s * ca, f64::from(y0) + half - s * sa);
                uv.push(DVec2::new(x / f64::from(width), 1.0 - y / f64::from(height)));
            }
            c.1 = idx;
        }
    }
}

/// A photographed iris's mean colour, brightened so that its brightest channel is `brightness` (the
/// photographed eye lies in shadow, and the renderer shades the eyeball itself): its hue kept.
pub fn brightened(mean: [f64; 3], brightness: f64) -> [u8; 3] {
    let top = mean[0].max(mean[1]).max(mean[2]).max(1e-9);
    mean.map(|v| (v / top * brightness).round().clamp(0.0, 255.0) as u8)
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

    /// Two flat sheets of skin with a square hole each, the eye's own surface inside it.
    fn two_eyes() -> (Vec<DVec3>, Vec<u32>, [EyeSite; 2]) {
        let mut pos = Vec::new();
        let mut skin = Vec::new();
        let mut inside = [Vec::new(), Vec::new()];
        for (k, cx) in [3.0, -3.0].into_iter().enumerate() {
            for j in -8i32..=8 {
                for i in -8i32..=8 {
                    let (x, y) = (cx + f64::from(i) * 0.25, f64::from(j) * 0.25);
                    let hole = i.abs() <= 4 && j.abs() <= 1;
                    // The skin lies at z = 0; the eye's own surface inside the opening bulges 2 mm
                    // in front of it.
                    pos.push(DVec3::new(x, y, if hole { 0.2 } else { 0.0 }));
                    let p = (pos.len() - 1) as u32;
                    if hole { inside[k].push(p) } else { skin.push(p) }
                }
            }
        }
        let site = |k: usize, cx: f64| EyeSite {
            centre: DVec3::new(cx, 0.0, 0.0),
            width: 2.5,
            front_z: 0.2,
            inside: inside[k].clone(),
        };
        (pos, skin, [site(0, 3.0), site(1, -3.0)])
    }

    #[test]
    fn the_caps_lie_on_their_spheres_behind_the_skin_and_face_outward() {
        let (mut pos, skin, sites) = two_eyes();
        let rest = pos.clone();
        let mut tris = Vec::new();
        let eyes = add(&mut pos, &mut tris, [&sites[0], &sites[1]], &skin, &BTreeSet::new(), [90, 60, 30]);
        let per_eye = 1 + SEGMENTS * 10;
        assert_eq!(pos.len(), rest.len() + 2 * per_eye);
        assert_eq!(tris.len(), 2 * (SEGMENTS + 2 * 9 * SEGMENTS));
        for (e, site) in eyes.eyes.iter().zip(&sites) {
            let r = EYEBALL_RADIUS * 2.5 / TYPICAL_EYE_WIDTH;
            assert!((e.radius - r).abs() < 1e-12);
            assert_eq!((e.centre.x, e.centre.y), (site.centre.x, site.centre.y));
            assert_eq!(e.vertices.len(), per_eye);
            assert_eq!(e.pupil_positions.len(), 1 + SEGMENTS);
            assert_eq!(pos[e.vertices[0] as usize], e.centre + DVec3::new(0.0, 0.0, r), "the pole first");
            for &v in &e.vertices {
                assert!((pos[v as usize].distance(e.centre) - r).abs() < 1e-9, "on the sphere");
            }
            // Every skin position within the outline lies at least the margin in front of the sphere,
            // and the tightest one exactly so (the eyeball is as far forward as it may be).
            let mut tightest = f64::MAX;
            for &i in &skin {
                let p = pos[i as usize];
                let d = (p.x - e.centre.x).hypot(p.y - e.centre.y);
                if d < r {
                    let gap = p.z - (e.centre.z + (r * r - d * d).sqrt());
                    assert!(gap >= SKIN_MARGIN - 1e-12, "skin {i} only {gap} cm in front");
                    tightest = tightest.min(gap);
                }
            }
            assert!((tightest - SKIN_MARGIN).abs() < 1e-9, "{tightest}");
            assert!(e.below_front > 0.0 && e.pushed > 0, "{e:?}");
            // The eye's own surface was pushed behind the sphere where the sphere is, left elsewhere.
            for &i in &site.inside {
                let (p, q) = (pos[i as usize], rest[i as usize]);
                let d = (p.x - e.centre.x).hypot(p.y - e.centre.y);
                if d < r {
                    assert!(p.z <= e.centre.z + (r * r - d * d).sqrt() - PUSH_BEHIND + 1e-12);
                } else {
                    assert_eq!(p, q);
                }
            }
        }
        // Counter-clockwise seen from outside: every triangle's normal points away from its centre.
        for t in &tris {
            let [a, b, c] = t.map(|(p, _)| pos[p as usize]);
            let e = eyes.eyes.iter().find(|e| e.vertices.contains(&t[0].0)).unwrap();
            let n = (b - a).cross(c - a);
            assert!(n.dot((a + b + c) / 3.0 - e.centre) > 0.0, "{t:?} faces inward");
            assert!(t.iter().all(|c| c.1 == EYE_UV));
        }
    }

    #[test]
    fn the_corners_take_their_places_in_the_tile() {
        let (mut pos, skin, sites) = two_eyes();
        let mut tris = Vec::new();
        let eyes = add(&mut pos, &mut tris, [&sites[0], &sites[1]], &skin, &BTreeSet::new(), [90, 60, 30]);
        let mut uv = vec![DVec2::ZERO; 3];
        let (x0, y0, w, h) = (400, 100, 512, 256);
        place_uvs(&mut uv, &mut tris, &eyes, (x0, y0), (w, h));
        // One coordinate per ring and segment (one for the pole), shared by both eyes.
        assert_eq!(uv.len(), 3 + 1 + 10 * SEGMENTS);
        let mut img = image::RgbImage::new(w, h);
        paint_tile(&mut img, x0, y0, eyes.iris_rgb);
        for t in &tris {
            for &(p, i) in t {
                let (ring, _) = eyes.place[&p];
                let t = uv[i as usize];
                let (x, y) = (t.x * f64::from(w), (1.0 - t.y) * f64::from(h));
                assert!(x > f64::from(x0) && x < f64::from(x0 + TILE) && y > f64::from(y0) && y < f64::from(y0 + TILE));
                // The pole and the pupil ring read the pupil's black; the sclera rings the sclera.
                let px = img.get_pixel(x as u32, y as u32).0;
                let luma = px.iter().map(|&c| u32::from(c)).sum::<u32>() / 3;
                match ring {
                    0 => assert!(luma < 20, "the pole reads {px:?}"),
                    4.. => assert!(luma > 100, "sclera ring {ring} reads {px:?}"),
                    _ => {}
                }
            }
        }
    }

    #[test]
    fn the_strip_is_the_tile_then_sclera() {
        let mut img = image::RgbImage::new(200, 100);
        paint_strip(&mut img, 4, [100, 60, 20]);
        assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0], "above the strip untouched");
        assert_eq!(img.get_pixel(48, 52).0, tile_rgb(48, 48, [100, 60, 20]));
        assert_eq!(img.get_pixel(150, 52).0, img.get_pixel(199, 10).0, "sclera past the tile");
        assert_eq!(brightened([30.0, 20.0, 10.0], 120.0), [120, 80, 40]);
    }
}
