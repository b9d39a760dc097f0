//! The jaw as MPEG-4 players (and peri-engine's `deform`) move it: `open_jaw` (FAP3) turns the jaw
//! about its hinge, about the x axis (ear to ear), by the angle that lowers the chin (2.1) by
//! `value × MNS`; the jaw carries the chin, the lower lip and the tongue, and their own FAPs move them
//! before the jaw turns them. So a target's motion of a carried point is measured relative to the
//! jaw: what is left of it once the jaw's turn is undone.
//!
//! The hinge is where MakeHuman's default rig puts the head of its `jaw` bone: the centre of a joint
//! cube of the base mesh (`joint-mouth`), which the rig names. The lower teeth, which jawOpen moves
//! rigidly, check it: [`fit_turn_about_x`] finds the axis they turn about.

use crate::geometry::{Mesh, V3, norm, sub};

/// The rig definition inside the package folder whose `jaw` bone places the hinge.
pub const RIG_JSON: &str = "data/mpfb2/rigs/standard/rig.default.json";
/// The bone whose head is the hinge.
pub const JAW_BONE: &str = "jaw";
/// The helper group that jawOpen should turn rigidly about the hinge (the check).
pub const LOWER_TEETH: &str = "helper-lower-teeth";

/// The feature points the jaw carries, as our faces' rigs carry them (peri-engine `Rig::jaw`;
/// tools/james-face, synthetic-face and the mediapipe face put these in the jaw and leave the lip
/// corners 2.4/2.5/8.3/8.4, on the mouth's cut, and the upper lip out): the chin 2.1 and 2.10, the
/// lower inner lip 2.3/2.8/2.9, the lower outer lip 8.2/8.7/8.8 and the tongue 6.1/6.2.
pub const CARRIED: [&str; 10] = ["2.1", "2.10", "2.3", "2.8", "2.9", "8.2", "8.7", "8.8", "6.1", "6.2"];

/// `v` turned about the x axis by `angle` (radians): a positive angle lowers what lies in front
/// (+z), as glam's `Quat::from_rotation_x` does in the engine.
pub fn turn_x(v: V3, angle: f64) -> V3 {
    let (s, c) = angle.sin_cos();
    [v[0], v[1] * c - v[2] * s, v[1] * s + v[2] * c]
}

/// The angle about +x that lowers a chin at `chin` (relative to the hinge) by `drop`, clamped to what
/// the jaw's reach allows: peri-engine's `deform::jaw_angle`, in f64.
pub fn jaw_angle(chin: V3, drop: f64) -> f64 {
    // y(φ) = oy·cos φ − oz·sin φ = R·cos(φ + β), with cos β = oy / R, sin β = oz / R.
    let (oy, oz) = (chin[1], chin[2]);
    let r = oy.hypot(oz);
    if r == 0.0 {
        return 0.0;
    }
    let beta = oz.atan2(oy);
    ((oy - drop) / r).clamp(-1.0, 1.0).acos() - beta
}

/// A carried point's displacement `d` (at weight 1, from its rest position `p`) relative to a jaw
/// turned by `angle` about `hinge`: the displacement `e` such that moving the point by `e` and then
/// turning it with the jaw, as the engine does, lands where `d` takes it:
/// `hinge + turn(p + e − hinge) = p + d`, so `e = turn⁻¹(p + d − hinge) − (p − hinge)`, which is the
/// jaw-free motion `d − (turn(p − hinge) − (p − hinge))` seen in the jaw's rest frame.
pub fn relative_to_jaw(p: V3, d: V3, hinge: V3, angle: f64) -> V3 {
    let o = sub(p, hinge);
    let moved = [o[0] + d[0], o[1] + d[1], o[2] + d[2]];
    sub(turn_x(moved, -angle), o)
}

/// A rigid turn about an axis parallel to x, fitted to points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurnFit {
    /// The turn, radians (positive lowers the front).
    pub angle: f64,
    /// The axis' (y, z).
    pub centre: [f64; 2],
    /// RMS distance between the moved points and the fitted turn of their rest positions (x
    /// included: a turn about x keeps it).
    pub residual: f64,
}

/// The turn about an axis parallel to x that best maps `from` onto `to` (least squares in the y–z
/// plane: the 2-D Procrustes angle of the centred points, and the axis as the fixed point of the
/// motion). `None` for fewer than two points or a turn too small to place an axis (under 1e-6 rad).
pub fn fit_turn_about_x(from: &[V3], to: &[V3]) -> Option<TurnFit> {
    let n = from.len().min(to.len());
    if n < 2 {
        return None;
    }
    let mean = |ps: &[V3]| {
        let mut m = [0.0; 3];
        for p in &ps[..n] {
            for k in 0..3 {
                m[k] += p[k] / n as f64;
            }
        }
        m
    };
    let (pc, qc) = (mean(from), mean(to));
    let (mut cross, mut dotted) = (0.0, 0.0);
    for (p, q) in from.iter().zip(to).take(n) {
        let (a, b) = ([p[1] - pc[1], p[2] - pc[2]], [q[1] - qc[1], q[2] - qc[2]]);
        cross += a[0] * b[1] - a[1] * b[0];
        dotted += a[0] * b[0] + a[1] * b[1];
    }
    // In (y, z), turn_x is the rotation by +angle: y' = y c − z s, z' = y s + z c.
    let angle = cross.atan2(dotted);
    if angle.abs() < 1e-6 {
        return None;
    }
    // The axis c: (I − R) c = qc − R pc, in (y, z).
    let (s, c) = angle.sin_cos();
    let rp = [pc[1] * c - pc[2] * s, pc[1] * s + pc[2] * c];
    let rhs = [qc[1] - rp[0], qc[2] - rp[1]];
    let m = [[1.0 - c, s], [-s, 1.0 - c]];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let centre = [(rhs[0] * m[1][1] - m[0][1] * rhs[1]) / det, (m[0][0] * rhs[1] - m[1][0] * rhs[0]) / det];
    let axis = [0.0, centre[0], centre[1]];
    let residual = (from
        .iter()
        .zip(to)
        .take(n)
        .map(|(p, q)| {
            let t = turn_x(sub(*p, axis), angle);
            norm(sub([t[0], t[1] + axis[1], t[2] + axis[2]], *q)).powi(2)
        })
        .sum::<f64>()
        / n as f64)
        .sqrt();
    Some(TurnFit { angle, centre, residual })
}

/// The hinge: the centre (mean of its vertices) of the base mesh's helper group `cube`.
pub fn hinge(mesh: &Mesh, cube: &str) -> Result<V3, String> {
    let vertices = mesh.group_vertices.get(cube).map(Vec::as_slice).unwrap_or(&[]);
    if vertices.is_empty() {
        return Err(format!("the base mesh has no joint cube `{cube}` (the rig's {JAW_BONE} bone's head)"));
    }
    let mut c = [0.0; 3];
    for &v in vertices {
        for (k, q) in c.iter_mut().enumerate() {
            *q += mesh.p(v)[k] / vertices.len() as f64;
        }
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jaw_angle_lowers_the_chin_by_the_drop() {
        let chin = [0.0, -0.7, 0.8];
        for drop in [-0.1, 0.0, 0.05, 0.3] {
            let a = jaw_angle(chin, drop);
            let moved = turn_x(chin, a);
            assert!((moved[1] - (chin[1] - drop)).abs() < 1e-12, "{drop}: {moved:?}");
            assert!((norm(moved) - norm(chin)).abs() < 1e-12);
        }
        // A positive angle lowers the front and, for a chin below the hinge, takes it back.
        let a = jaw_angle(chin, 0.3);
        assert!(a > 0.0 && turn_x(chin, a)[2] < chin[2]);
        assert_eq!(jaw_angle([0.0; 3], 1.0), 0.0);
    }

    #[test]
    fn relative_motion_undoes_the_jaw() {
        let (hinge, angle) = ([0.0, 6.9, 0.6], 0.3);
        let p = [0.1, 6.6, 1.5];
        // A point that only rides the jaw has no motion of its own.
        let o = sub(p, hinge);
        let t = turn_x(o, angle);
        let rides = sub(t, o);
        let e = relative_to_jaw(p, rides, hinge, angle);
        assert!(norm(e) < 1e-12, "{e:?}");
        // Moving by e and then turning with the jaw lands where d takes the point.
        let d = [0.02, -0.4, -0.1];
        let e = relative_to_jaw(p, d, hinge, angle);
        let moved = turn_x([o[0] + e[0], o[1] + e[1], o[2] + e[2]], angle);
        let landed = [moved[0] + hinge[0], moved[1] + hinge[1], moved[2] + hinge[2]];
        assert!(norm(sub(landed, [p[0] + d[0], p[1] + d[1], p[2] + d[2]])) < 1e-12);
    }

    #[test]
    fn the_turn_fit_finds_axis_and_angle() {
        let (axis, angle) = ([0.0, 6.84, 0.66], 0.36);
        let from = [[0.0, 6.5, 1.4], [0.3, 6.6, 1.0], [-0.3, 6.45, 1.2], [0.1, 6.7, 1.3]];
        let to: Vec<V3> = from
            .iter()
            .map(|&p| {
                let t = turn_x(sub(p, axis), angle);
                [t[0] + axis[0], t[1] + axis[1], t[2] + axis[2]]
            })
            .collect();
        let fit = fit_turn_about_x(&from, &to).expect("a turn");
        assert!((fit.angle - angle).abs() < 1e-12);
        assert!((fit.centre[0] - axis[1]).abs() < 1e-9 && (fit.centre[1] - axis[2]).abs() < 1e-9, "{fit:?}");
        assert!(fit.residual < 1e-9);
        assert_eq!(fit_turn_about_x(&from, &from), None);
    }
}
