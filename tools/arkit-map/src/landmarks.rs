//! Finding the MPEG-4 feature points on the MakeHuman base mesh by geometric rules (docs/capture.md,
//! "The ARKit → FAP table", lists them), and checking what they find.

use crate::geometry::{Mesh, V3, norm, sub};
use fap_codec::FeaturePoint;
use std::collections::BTreeMap;

/// |x| at most this (model units) counts as on the symmetry plane x = 0.
pub const MIDLINE_TOLERANCE: f64 = 1e-4;
/// Left/right feature points must mirror each other (x ↦ −x) within this (model units, 0.2 mm).
pub const MIRROR_TOLERANCE: f64 = 2e-3;

/// One eyeball helper: its vertices, centre and radius.
#[derive(Clone, Debug)]
pub struct Eyeball {
    /// The helper group's vertices.
    pub vertices: Vec<usize>,
    /// Mean of the vertices.
    pub centre: V3,
    /// Mean distance of the vertices from the centre.
    pub radius: f64,
}

/// The located feature points and what was found on the way.
#[derive(Clone, Debug)]
pub struct Landmarks {
    /// Feature point → vertex, for every located point but the pupils.
    pub points: BTreeMap<FeaturePoint, usize>,
    /// The pupils 3.5 (left) and 3.6: the centre of each eyeball helper's front polygon (its
    /// frontmost vertices), which is no vertex.
    pub pupils: [V3; 2],
    /// Left (+x) then right eyeball helper.
    pub eyes: [Eyeball; 2],
    /// Per eye (left, right): the inner and outer corner of the eyelid margin's edge loop.
    pub eye_corners: [[usize; 2]; 2],
}

impl Landmarks {
    /// A located point's position.
    pub fn position(&self, mesh: &Mesh, f: FeaturePoint) -> Option<V3> {
        match (f.group, f.index) {
            (3, 5) => Some(self.pupils[0]),
            (3, 6) => Some(self.pupils[1]),
            _ => self.points.get(&f).map(|&v| mesh.p(v)),
        }
    }
}

fn fp(text: &str) -> FeaturePoint {
    FeaturePoint::parse(text).expect("feature point literal")
}

fn eyeball(mesh: &Mesh, group: &str) -> Result<Eyeball, String> {
    let vertices = mesh.group_vertices.get(group).cloned().unwrap_or_default();
    if vertices.len() < 8 {
        return Err(format!("the mesh has no eyeball helper group `{group}`"));
    }
    let n = vertices.len() as f64;
    let mut centre = [0.0; 3];
    for &v in &vertices {
        for (c, p) in centre.iter_mut().zip(mesh.p(v)) {
            *c += p / n;
        }
    }
    let radius = vertices.iter().map(|&v| norm(sub(mesh.p(v), centre))).sum::<f64>() / n;
    Ok(Eyeball { vertices, centre, radius })
}

/// Order by a key, ties to the smaller vertex id: deterministic picks.
fn pick(candidates: impl Iterator<Item = usize>, key: impl Fn(usize) -> f64) -> Option<usize> {
    candidates.min_by(|&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b)))
}

/// Follows the x = 0 profile from `start` through `first` until `stop` says so (given the previous
/// and the next vertex) or the profile forks or ends; returns the path including `start`.
fn walk_midline(mesh: &Mesh, start: usize, first: usize, stop: impl Fn(usize, usize) -> bool) -> Vec<usize> {
    let mut path = vec![start];
    let mut next = first;
    while path.len() < 10_000 {
        let prev = *path.last().unwrap_or(&start);
        if stop(prev, next) {
            break;
        }
        path.push(next);
        let onward: Vec<usize> =
            mesh.midline_neighbours(next, MIDLINE_TOLERANCE).into_iter().filter(|&n| n != prev).collect();
        match onward.as_slice() {
            [only] => next = *only,
            _ => break,
        }
    }
    path
}

fn midline_neighbour(mesh: &Mesh, v: usize, up: bool) -> Result<usize, String> {
    let ns = mesh.midline_neighbours(v, MIDLINE_TOLERANCE);
    let key = |n: usize| if up { -mesh.p(n)[1] } else { mesh.p(n)[1] };
    pick(ns.into_iter(), key).ok_or_else(|| format!("vertex {v} has no neighbour on the symmetry plane"))
}

/// The signed turning angle (radians) of the x = 0 profile at `v`: positive where the profile bulges
/// toward the viewer (+z), as at the vermilion border of a lip.
fn profile_convexity(mesh: &Mesh, v: usize) -> f64 {
    let ns = mesh.midline_neighbours(v, MIDLINE_TOLERANCE);
    if ns.len() != 2 {
        return 0.0;
    }
    let (a, b) = if mesh.p(ns[0])[1] >= mesh.p(ns[1])[1] { (ns[0], ns[1]) } else { (ns[1], ns[0]) };
    let (pa, p, pb) = (mesh.p(a), mesh.p(v), mesh.p(b));
    let u = [p[1] - pa[1], p[2] - pa[2]];
    let w = [pb[1] - p[1], pb[2] - p[2]];
    let cos = (u[0] * w[0] + u[1] * w[1]) / ((u[0].hypot(u[1])) * (w[0].hypot(w[1])));
    let angle = cos.clamp(-1.0, 1.0).acos();
    let cross = (p[1] - pa[1]) * (pb[2] - pa[2]) - (p[2] - pa[2]) * (pb[1] - pa[1]);
    angle * cross.signum()
}

/// Splits a closed ring at its vertices of least and greatest x (the corners of an opening) and
/// returns `(min-x vertex, max-x vertex, the arc between them that holds `through`)`.
fn arc_through(mesh: &Mesh, ring: &[usize], through: usize) -> Result<(usize, usize, Vec<usize>), String> {
    let x = |v: usize| mesh.p(v)[0];
    let lo = pick(0..ring.len(), |i| x(ring[i])).ok_or("empty ring")?;
    let hi = pick(0..ring.len(), |i| -x(ring[i])).ok_or("empty ring")?;
    let n = ring.len();
    let arc = |from: usize, to: usize| {
        let mut out = vec![ring[from]];
        let mut i = from;
        while i != to {
            i = (i + 1) % n;
            out.push(ring[i]);
        }
        out
    };
    let first = arc(lo, hi);
    let arc = if first.contains(&through) { first } else { arc(hi, lo) };
    if !arc.contains(&through) {
        return Err(format!("vertex {through} is not on its ring"));
    }
    Ok((ring[lo], ring[hi], arc))
}

/// The vertex of `arc` whose x is nearest `x`.
fn nearest_x(mesh: &Mesh, arc: &[usize], x: f64) -> Result<usize, String> {
    pick(arc.iter().copied(), |v| (mesh.p(v)[0] - x).abs()).ok_or_else(|| "empty contour".to_string())
}

/// Locates the feature points. See the module doc and docs/capture.md for the rules.
pub fn locate(mesh: &Mesh) -> Result<Landmarks, String> {
    let mut points = BTreeMap::new();
    let left = eyeball(mesh, "helper-l-eye")?;
    let right = eyeball(mesh, "helper-r-eye")?;
    if left.centre[0] <= 0.0 || right.centre[0] >= 0.0 {
        return Err("helper-l-eye should lie at +x (the figure's own left) and helper-r-eye at −x".into());
    }

    // Eyes: the pupil is the centre of the eyeball helper's front polygon; the eyelid margins are the skin
    // vertices nearest the pupil's height, above and below it, within 0.15 radius of the pupil's x,
    // outside the eyeball and in front of its centre (what a viewer sees of the lids).
    let mut eye_corners = [[0; 2]; 2];
    let mut pupils = [[0.0; 3]; 2];
    for (side, eye) in [&left, &right].into_iter().enumerate() {
        let (upper_fp, lower_fp) = if side == 0 { ("3.1", "3.3") } else { ("3.2", "3.4") };
        let c = eye.centre;
        let front_z = eye.vertices.iter().map(|&v| mesh.p(v)[2]).fold(f64::MIN, f64::max);
        let front: Vec<usize> = eye.vertices.iter().copied().filter(|&v| mesh.p(v)[2] >= front_z - 1e-6).collect();
        let mut pupil = [0.0; 3];
        for &v in &front {
            for (k, q) in pupil.iter_mut().enumerate() {
                *q += mesh.p(v)[k] / front.len() as f64;
            }
        }
        if (pupil[0] - c[0]).hypot(pupil[1] - c[1]) > 0.1 * eye.radius {
            return Err(format!("the front polygon of an eyeball helper ({front:?}) is off its axis"));
        }
        pupils[side] = pupil;
        let lids: Vec<usize> = (0..mesh.positions.len())
            .filter(|&v| mesh.on_surface(v))
            .filter(|&v| {
                let p = mesh.p(v);
                (p[0] - c[0]).abs() <= 0.15 * eye.radius && p[2] > c[2] && norm(sub(p, c)) > eye.radius
            })
            .collect();
        // Ties in height (a flat lid margin) go to the front edge of the margin.
        let key = |v: usize, sign: f64| sign * mesh.p(v)[1] - 1e-9 * mesh.p(v)[2];
        let upper =
            pick(lids.iter().copied().filter(|&v| mesh.p(v)[1] > c[1] && mesh.p(v)[1] < c[1] + eye.radius), |v| {
                key(v, 1.0)
            })
            .ok_or("no upper eyelid found")?;
        let lower =
            pick(lids.iter().copied().filter(|&v| mesh.p(v)[1] < c[1] && mesh.p(v)[1] > c[1] - eye.radius), |v| {
                key(v, -1.0)
            })
            .ok_or("no lower eyelid found")?;
        points.insert(fp(upper_fp), upper);
        points.insert(fp(lower_fp), lower);
        // The eye's corners: the ends (least and greatest x) of the edge loop through the upper lid point.
        let ring = mesh.ring_through(upper).ok_or("the upper eyelid point is on no closed edge loop")?;
        let (lo, hi, _) = arc_through(mesh, &ring, upper)?;
        if !(mesh.p(lo)[0] < c[0] && c[0] < mesh.p(hi)[0]) {
            return Err("the eyelid edge loop does not go round the eye".into());
        }
        // Inner = toward the midline.
        eye_corners[side] = if side == 0 { [lo, hi] } else { [hi, lo] };
    }

    // Nose tip 9.3: the frontmost x = 0 vertex between the eyes' height and one eye separation below.
    let eye_y = left.centre[1];
    let es0 = left.centre[0] - right.centre[0];
    let nose_tip = pick(
        (0..mesh.positions.len()).filter(|&v| {
            let p = mesh.p(v);
            mesh.on_surface(v) && p[0].abs() <= MIDLINE_TOLERANCE && p[1] < eye_y && p[1] > eye_y - es0
        }),
        |v| -mesh.p(v)[2],
    )
    .ok_or("no nose tip on the symmetry plane")?;
    points.insert(fp("9.3"), nose_tip);

    // Down the profile from the nose tip: 9.15 (nose base) is the first dip in z, 2.2 (the upper
    // lip's inner contour) the first vertex below which the profile turns back up into the mouth.
    let first = midline_neighbour(mesh, nose_tip, false)?;
    let down = walk_midline(mesh, nose_tip, first, |prev, next| mesh.p(next)[1] >= mesh.p(prev)[1]);
    let stomion_upper = *down.last().ok_or("empty profile")?;
    let nose_base = down
        .windows(3)
        .find(|w| mesh.p(w[1])[2] < mesh.p(w[0])[2] && mesh.p(w[1])[2] <= mesh.p(w[2])[2])
        .map(|w| w[1])
        .ok_or("no nose base (dip of the profile below the nose tip) found")?;
    points.insert(fp("9.15"), nose_base);
    points.insert(fp("2.2"), stomion_upper);

    // The mouth's edge loops are closed rings round the opening. Ring A goes through 2.2; its other
    // x = 0 vertex is on the lower lip, from which 2.3 is the highest point of the lower lip.
    let on_mid = |v: &usize| mesh.p(*v)[0].abs() <= MIDLINE_TOLERANCE;
    let ring_a = mesh.ring_through(stomion_upper).ok_or("2.2 is on no closed edge loop")?;
    let lower_a: Vec<usize> = ring_a.iter().copied().filter(on_mid).filter(|&v| v != stomion_upper).collect();
    let [lower_a] = lower_a.as_slice() else {
        return Err("the edge loop through 2.2 does not cross the symmetry plane exactly twice".into());
    };
    let up = midline_neighbour(mesh, *lower_a, true)?;
    let climb = walk_midline(mesh, *lower_a, up, |prev, next| mesh.p(next)[1] <= mesh.p(prev)[1]);
    let stomion_lower = *climb.last().ok_or("empty profile")?;
    points.insert(fp("2.3"), stomion_lower);
    let ring_b = mesh.ring_through(stomion_lower).ok_or("2.3 is on no closed edge loop")?;
    let (ir, il, upper_inner) = arc_through(mesh, &ring_a, stomion_upper)?;
    let (_, _, lower_inner) = arc_through(mesh, &ring_b, stomion_lower)?;
    points.insert(fp("2.4"), il);
    points.insert(fp("2.5"), ir);
    let (xl, xr) = (mesh.p(il)[0], mesh.p(ir)[0]);
    points.insert(fp("2.6"), nearest_x(mesh, &upper_inner, xl / 2.0)?);
    points.insert(fp("2.7"), nearest_x(mesh, &upper_inner, xr / 2.0)?);
    points.insert(fp("2.8"), nearest_x(mesh, &lower_inner, xl / 2.0)?);
    points.insert(fp("2.9"), nearest_x(mesh, &lower_inner, xr / 2.0)?);

    // The outer lip contour (vermilion border) is the ring, between 2.2 and 9.15, whose two x = 0
    // vertices together bulge the most toward the viewer (the sum of the profile's turning angles).
    let mut best: Option<(f64, usize, usize, Vec<usize>)> = None;
    for &u in down.iter().rev().skip(1).take_while(|&&u| u != nose_base) {
        let Some(ring) = mesh.ring_through(u) else { continue };
        let others: Vec<usize> = ring.iter().copied().filter(on_mid).filter(|&v| v != u).collect();
        let [l] = others.as_slice() else { continue };
        if mesh.p(*l)[1] >= mesh.p(stomion_lower)[1] {
            continue;
        }
        let score = profile_convexity(mesh, u) + profile_convexity(mesh, *l);
        if best.as_ref().is_none_or(|b| score > b.0) {
            best = Some((score, u, *l, ring));
        }
    }
    let (_, upper_outer_mid, lower_outer_mid, outer) = best.ok_or("no outer lip ring found")?;
    points.insert(fp("8.1"), upper_outer_mid);
    points.insert(fp("8.2"), lower_outer_mid);
    let (or, ol, upper_outer) = arc_through(mesh, &outer, upper_outer_mid)?;
    let (_, _, lower_outer) = arc_through(mesh, &outer, lower_outer_mid)?;
    points.insert(fp("8.3"), ol);
    points.insert(fp("8.4"), or);
    let (xl, xr) = (mesh.p(ol)[0], mesh.p(or)[0]);
    points.insert(fp("8.5"), nearest_x(mesh, &upper_outer, xl / 2.0)?);
    points.insert(fp("8.6"), nearest_x(mesh, &upper_outer, xr / 2.0)?);
    points.insert(fp("8.7"), nearest_x(mesh, &lower_outer, xl / 2.0)?);
    points.insert(fp("8.8"), nearest_x(mesh, &lower_outer, xr / 2.0)?);

    // Chin: down the profile from 8.2, past the first dip in z (labiomental fold), the next bulge
    // is 2.10 (chin boss); below it 2.1 (chin bottom) is where the profile turns more horizontal than
    // vertical (gnathion).
    let first = midline_neighbour(mesh, lower_outer_mid, false)?;
    let chin = walk_midline(mesh, lower_outer_mid, first, |prev, next| mesh.p(next)[1] >= mesh.p(prev)[1]);
    let z = |v: usize| mesh.p(v)[2];
    let fold = chin.windows(3).position(|w| z(w[1]) < z(w[0]) && z(w[1]) <= z(w[2])).ok_or("no labiomental fold")?;
    let boss = chin[fold + 1..]
        .windows(3)
        .find(|w| z(w[1]) > z(w[0]) && z(w[1]) >= z(w[2]))
        .map(|w| w[1])
        .ok_or("no chin boss")?;
    points.insert(fp("2.10"), boss);
    let from = chin.iter().position(|&v| v == boss).unwrap_or(0);
    let gnathion = chin[from..]
        .windows(2)
        .find(|w| {
            let d = sub(mesh.p(w[1]), mesh.p(w[0]));
            d[2].abs() > d[1].abs()
        })
        .map(|w| w[0])
        .ok_or("no chin bottom")?;
    points.insert(fp("2.1"), gnathion);

    // The rest by proportions, each the skin vertex a ray from the front meets at (x, y):
    // brows two iris diameters above the pupil, over the inner corner, the pupil and the outer
    // corner; nostril wings (9.1/9.2) at half-way between nose base and tip, over the inner eye
    // corners (the nose is as wide as the eyes are apart); cheeks below the outer eye corners,
    // 5.1/5.2 (puff) level with the lip corners and 5.3/5.4 (lift) half-way between the lower lid
    // and the nose base.
    let y = |points: &BTreeMap<FeaturePoint, usize>, name: &str| mesh.p(points[&fp(name)])[1];
    let ray = |x: f64, y: f64, name: &str| {
        mesh.front_vertex(x, y).ok_or_else(|| format!("no skin in front at ({x:.4}, {y:.4}) for {name}"))
    };
    for (side, corners) in eye_corners.iter().enumerate() {
        let eye = if side == 0 { &left } else { &right };
        let names = if side == 0 {
            ["3.1", "3.3", "4.1", "4.3", "4.5", "9.1", "8.3", "5.1", "5.3"]
        } else {
            ["3.2", "3.4", "4.2", "4.4", "4.6", "9.2", "8.4", "5.2", "5.4"]
        };
        let irisd0 = y(&points, names[0]) - y(&points, names[1]);
        let brow_y = eye.centre[1] + 2.0 * irisd0;
        let [inner, outer] = corners.map(|v| mesh.p(v)[0]);
        points.insert(fp(names[2]), ray(inner, brow_y, names[2])?);
        points.insert(fp(names[3]), ray(eye.centre[0], brow_y, names[3])?);
        points.insert(fp(names[4]), ray(outer, brow_y, names[4])?);
        let nostril_y = (y(&points, "9.15") + y(&points, "9.3")) / 2.0;
        let puff_y = y(&points, names[6]);
        let lift_y = (y(&points, names[1]) + y(&points, "9.15")) / 2.0;
        points.insert(fp(names[5]), ray(inner, nostril_y, names[5])?);
        points.insert(fp(names[7]), ray(outer, puff_y, names[7])?);
        points.insert(fp(names[8]), ray(outer, lift_y, names[8])?);
    }

    // Tongue tip 6.1: the tongue helper's frontmost vertex on the symmetry plane.
    if let Some(tongue) = mesh.group_vertices.get("helper-tongue") {
        let tip = pick(tongue.iter().copied().filter(|&v| mesh.p(v)[0].abs() <= MIDLINE_TOLERANCE), |v| -z(v));
        if let Some(tip) = tip {
            points.insert(fp("6.1"), tip);
        }
    }

    let landmarks = Landmarks { points, pupils, eyes: [left, right], eye_corners };
    check(mesh, &landmarks)?;
    Ok(landmarks)
}

/// The left/right pairs among the located points, and the points on the symmetry plane.
pub const MIRROR_PAIRS: [(&str, &str); 15] = [
    ("2.4", "2.5"),
    ("2.6", "2.7"),
    ("2.8", "2.9"),
    ("3.1", "3.2"),
    ("3.3", "3.4"),
    ("3.5", "3.6"),
    ("4.1", "4.2"),
    ("4.3", "4.4"),
    ("4.5", "4.6"),
    ("5.1", "5.2"),
    ("5.3", "5.4"),
    ("8.3", "8.4"),
    ("8.5", "8.6"),
    ("8.7", "8.8"),
    ("9.1", "9.2"),
];

/// Points on the symmetry plane.
pub const MIDLINE_POINTS: [&str; 9] = ["2.1", "2.2", "2.3", "2.10", "8.1", "8.2", "9.3", "9.15", "6.1"];

/// Checks the located points: left/right pairs mirror each other, midline points have x ≈ 0, the
/// left ones are at +x, and the points are in the order a face has them from top to bottom.
pub fn check(mesh: &Mesh, landmarks: &Landmarks) -> Result<(), String> {
    let get =
        |name: &str| landmarks.position(mesh, fp(name)).ok_or_else(|| format!("feature point {name} not located"));
    for (l, r) in MIRROR_PAIRS {
        let (pl, pr) = (get(l)?, get(r)?);
        let off = [pl[0] + pr[0], pl[1] - pr[1], pl[2] - pr[2]];
        if norm(off) > MIRROR_TOLERANCE || pl[0] <= 0.0 {
            return Err(format!("feature points {l} {pl:?} and {r} {pr:?} do not mirror each other"));
        }
    }
    for name in MIDLINE_POINTS {
        if let Ok(p) = get(name)
            && p[0].abs() > MIDLINE_TOLERANCE
        {
            return Err(format!("feature point {name} {p:?} is off the symmetry plane"));
        }
    }
    let order = ["4.3", "3.1", "3.5", "3.3", "9.3", "9.15", "8.1", "2.2", "2.3", "8.2", "2.10", "2.1"];
    for pair in order.windows(2) {
        if get(pair[0])?[1] < get(pair[1])?[1] {
            return Err(format!("feature point {} is below {}", pair[0], pair[1]));
        }
    }
    Ok(())
}
