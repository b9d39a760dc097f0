//! The face's design: its proportions, the head surface as a function of two parameters, the
//! relief of the features, and the texture mapping.
//!
//! Units are centimetres of an adult head; +x is the face's own left, +y up, +z toward the viewer.
//! The head surface is `surface(ψ, t)`: `ψ` goes round the head (0 at the front, ±π at the back,
//! +π/2 the face's left side), `t` is the height `y` up to [`T_CROWN`] and then climbs over the crown
//! by elevation angle. Every horizontal row of the mesh is one `t`, every column one `ψ`, and the
//! texture coordinate is a fixed function of `(ψ, t)`, so a texel knows which point of the head it
//! paints.

use crate::dmath::{Curve, cos, exp, gauss, sin, smax, smoothstep};

/// The eye line: both eye openings are cut along this row.
pub const Y_EYE: f64 = 0.5;
/// The eyes' centres (the pupils, 3.5 and 3.6) are at x = ±X_EYE: ES0 = 2 × X_EYE.
pub const X_EYE: f64 = 2.9;
/// The eyes' opening at their middle, 3.1.y − 3.3.y: IRISD0.
pub const IRISD: f64 = 1.2;
/// Eyeball radius.
pub const EYE_R: f64 = 1.25;
/// z of the eyeball's front pole (the pupil).
pub const EYE_POLE_Z: f64 = 8.0;
/// The eyelids' thickness over the eyeball.
pub const LID_T: f64 = 0.1;
/// The share of the opening above the eye line (the upper lid's arch).
pub const KAPPA: f64 = 0.52;
/// How far past the lower lid a full close takes the upper lid's middle, in IRISD0.
pub const CLOSE_OVER: f64 = 1.15;
/// The lip line: the mouth is cut along this row.
pub const Y_MOUTH: f64 = -5.5;
/// The lip corners (8.3, 8.4) at x = ±X_MOUTH: MW0 = 2 × X_MOUTH.
pub const X_MOUTH: f64 = 2.25;
/// The nose base, 9.15: ENS0 = Y_EYE − Y_NOSE_BASE, MNS0 = Y_NOSE_BASE − Y_MOUTH.
pub const Y_NOSE_BASE: f64 = -3.5;
/// Where the rows stop being heights and start climbing over the crown.
pub const T_CROWN: f64 = 4.0;
/// Row parameter per radian of elevation over the crown.
pub const CROWN_RATE: f64 = 8.0;
/// The crown's height above [`T_CROWN`].
pub const CROWN_H: f64 = 7.3;
/// The row parameter of the top of the head.
pub const T_TOP: f64 = T_CROWN + CROWN_RATE * std::f64::consts::FRAC_PI_2;
/// The lowest row (the neck, off the bottom of a portrait).
pub const T_BOTTOM: f64 = -16.0;
/// The hairline at the forehead's middle.
pub const Y_HAIRLINE: f64 = 6.8;

/// Half-width of the head's cross-section at height t.
const A: Curve = Curve(&[
    (-16.0, 4.7),
    (-12.0, 4.7),
    (-11.2, 4.8),
    (-10.2, 5.05),
    (-8.8, 5.5),
    (-7.0, 6.05),
    (-5.0, 6.55),
    (-2.5, 6.95),
    (0.0, 7.2),
    (2.0, 7.35),
    (4.0, 7.45),
]);
/// How far the front reaches in front of the cross-section's centre.
const F: Curve = Curve(&[
    (-16.0, 5.2),
    (-12.0, 5.2),
    (-11.4, 5.6),
    (-11.0, 6.6),
    (-10.6, 7.8),
    (-10.1, 8.55),
    (-9.2, 9.0),
    (-7.5, 9.2),
    (-5.5, 9.45),
    (-3.5, 9.4),
    (-1.0, 9.3),
    (0.5, 9.25),
    (2.0, 9.3),
    (4.0, 9.0),
]);
/// How far the back reaches behind the centre.
const B: Curve = Curve(&[(-16.0, 5.0), (-9.5, 5.0), (-7.5, 7.0), (-5.0, 8.8), (-1.0, 9.8), (4.0, 9.9)]);
/// The cross-section's centre, z (the neck sits behind the face).
const ZC: Curve = Curve(&[(-16.0, -1.0), (-11.6, -1.0), (-10.6, -0.3), (-9.0, 0.0), (4.0, 0.0)]);
/// Flatness of the front half (> 0 flatter than an ellipse, < 0 a narrower, U-shaped chin).
const KF: Curve = Curve(&[
    (-16.0, 0.0),
    (-11.6, 0.0),
    (-10.6, -0.35),
    (-9.0, -0.3),
    (-7.0, 0.2),
    (-5.0, 0.7),
    (-2.0, 0.9),
    (1.0, 0.85),
    (4.0, 0.6),
]);
/// Flatness of the back half.
const KB: Curve = Curve(&[(-16.0, 0.0), (-9.0, 0.0), (-6.0, 0.3), (4.0, 0.3)]);

/// One horizontal cross-section of the head.
#[derive(Clone, Copy, Debug)]
pub struct Section {
    /// Its height.
    pub y: f64,
    /// Half-width.
    pub a: f64,
    front: f64,
    back: f64,
    zc: f64,
    kf: f64,
    kb: f64,
}

/// The cross-section of row `t`.
pub fn section(t: f64) -> Section {
    if t <= T_CROWN {
        return Section { y: t, a: A.at(t), front: F.at(t), back: B.at(t), zc: ZC.at(t), kf: KF.at(t), kb: KB.at(t) };
    }
    let phi = ((t - T_CROWN) / CROWN_RATE).min(std::f64::consts::FRAC_PI_2);
    let s = cos(phi).max(0.0);
    let c = T_CROWN;
    Section {
        y: c + CROWN_H * sin(phi),
        a: A.at(c) * s,
        front: F.at(c) * s,
        back: B.at(c) * s,
        zc: ZC.at(c),
        kf: KF.at(c),
        kb: KB.at(c),
    }
}

/// `c` bent toward 1 (k > 0) or toward 0 (k < 0), keeping 0 and 1.
fn flat(c: f64, k: f64) -> f64 {
    c * (1.0 + k) / (1.0 + k * c)
}

/// The x of column `ψ` in row `t` (before the ears).
pub fn column_x(psi: f64, t: f64) -> f64 {
    section(t).a * sin(psi)
}

/// The column `ψ` (front half) whose x in row `t` is `x`.
pub fn psi_at(x: f64, t: f64) -> f64 {
    crate::dmath::asin(x / section(t).a)
}

/// The eyes: +1 the face's left (+x), −1 its right.
pub const SIDES: [f64; 2] = [1.0, -1.0];

/// The eyeball's centre of the eye on `side`.
pub fn eyeball_centre(side: f64) -> [f64; 3] {
    [side * X_EYE, Y_EYE, EYE_POLE_Z - EYE_R]
}

/// A point of the head: the cross-section, the relief of the features on the front, the eyelids
/// over the eyeballs and the ears.
pub fn surface(psi: f64, t: f64) -> [f64; 3] {
    let s = section(t);
    let (sp, cp) = (sin(psi), cos(psi));
    let mut x = s.a * sp;
    let y = s.y;
    let mut z = if cp >= 0.0 { s.zc + s.front * flat(cp, s.kf) } else { s.zc - s.back * flat(-cp, s.kb) };
    let front = smoothstep(0.15, 0.55, cp);
    if front > 0.0 && t <= T_CROWN + 2.0 {
        z += front * relief(x, y);
        for side in SIDES {
            let e = eyeball_centre(side);
            let (dx, dy) = (x - e[0], y - e[1]);
            let r2 = (EYE_R + LID_T) * (EYE_R + LID_T) - dx * dx - dy * dy;
            if r2 > 0.0 {
                z = smax(z, e[2] + r2.sqrt(), 0.15);
            }
        }
    }
    let e = ear(psi, y, s.a);
    if e > 0.0 {
        x += sp.signum() * e;
        z -= 0.25 * e;
    }
    [x, y, z]
}

/// The ears: a rounded flap on each side, a little behind the middle of the head.
pub const PSI_EAR: f64 = std::f64::consts::FRAC_PI_2 + 0.1;
/// The ear's middle height.
pub const Y_EAR: f64 = -0.2;

fn ear(psi: f64, y: f64, a: f64) -> f64 {
    let q = (psi.abs() - PSI_EAR) * a / 0.95;
    let v = (y - Y_EAR) / 2.0;
    let r2 = q * q + v * v;
    if r2 >= 1.0 {
        return 0.0;
    }
    let rim = 1.0 - r2;
    1.05 * rim * rim * (0.75 + 0.25 * smoothstep(0.2, 0.9, r2))
}

/// The features' relief, added to z on the front of the head.
pub fn relief(x: f64, y: f64) -> f64 {
    let fade = smoothstep(-11.0, -10.2, y);
    if fade == 0.0 {
        return 0.0;
    }
    let mut d = 0.0;
    let ax = x.abs();
    // Brow ridge, a little lower at the glabella, arching with the brows.
    let brow_y = 1.9 - 0.12 * (ax / 3.0) * (ax / 3.0);
    d += 0.42 * gauss((y - brow_y) / 0.55) * gauss(ax / 4.6) * gauss(ax / 4.6);
    d -= 0.1 * gauss(x / 0.6) * gauss((y - 1.5) / 0.5);
    // Eye sockets, and a slight hollow under each eye.
    d -= 1.25 * gauss((ax - X_EYE) / 1.55) * gauss((y - 0.55) / 1.05);
    d -= 0.12 * gauss((ax - X_EYE) / 0.9) * gauss((y + 0.7) / 0.4);
    // Cheekbones and cheeks.
    d += 0.45 * gauss((ax - 3.7) / 1.5) * gauss((y + 1.2) / 1.1);
    d += 0.3 * gauss((ax - 3.2) / 1.4) * gauss((y + 3.5) / 1.4);
    d += nose(x, y);
    // The muzzle: the teeth push the lips and the skin around them forward.
    d += 0.55 * gauss(x / 2.6) * gauss((y + 5.3) / 1.9);
    // Philtrum: two ridges and the groove between them.
    let philtrum = smoothstep(-5.05, -4.7, y) * (1.0 - smoothstep(-3.9, -3.6, y));
    d += philtrum * (0.06 * gauss((ax - 0.33) / 0.14) - 0.05 * gauss(x / 0.16));
    // Lips: the upper and lower vermilion, the groove where they meet, the recessed corners.
    let lips = lip_envelope(x);
    d += 0.28 * lips * gauss((y + 5.12) / 0.3);
    d += 0.38 * lips * gauss((y + 5.95) / 0.36);
    d -= 0.18 * gauss(x / 2.1) * gauss((y - Y_MOUTH) / 0.09);
    d -= 0.2 * gauss((ax - X_MOUTH - 0.05) / 0.3) * gauss((y - Y_MOUTH) / 0.3);
    // The fold under the lower lip, and the chin.
    d -= 0.32 * gauss(x / 1.8) * gauss((y + 7.3) / 0.45);
    d += 0.65 * gauss(x / 1.5) * gauss((y + 9.1) / 0.95);
    d * fade
}

/// 1 across the lips' middle, falling to about 0.2 at the corners.
pub fn lip_envelope(x: f64) -> f64 {
    let q = x / 2.0;
    exp(-q * q * q * q)
}

/// The nose: a ridge from between the eyes to the tip, the wings (alae) and the nostrils.
fn nose(x: f64, y: f64) -> f64 {
    const HEIGHT: Curve = Curve(&[
        (-3.7, 0.0),
        (-3.5, 0.2),
        (-3.3, 0.75),
        (-3.05, 1.45),
        (-2.8, 1.9),
        (-2.5, 2.05),
        (-2.0, 1.8),
        (-1.0, 1.15),
        (0.0, 0.6),
        (0.8, 0.3),
        (1.3, 0.12),
        (1.8, 0.0),
    ]);
    const WIDTH: Curve = Curve(&[(-3.5, 0.92), (-2.6, 0.82), (-1.5, 0.62), (0.0, 0.5), (1.3, 0.5)]);
    if !(-4.0..=2.0).contains(&y) {
        return 0.0;
    }
    let h = HEIGHT.at(y).max(0.0);
    let q = x / WIDTH.at(y);
    let ridge = if q.abs() < 1.6 { 0.5 * (1.0 + cos(std::f64::consts::PI * q / 1.6)) } else { 0.0 };
    let mut d = h * ridge;
    let ax = x.abs();
    d += 0.85 * gauss((ax - 0.95) / 0.5) * gauss((y + 3.05) / 0.38);
    d += 0.35 * gauss(x / 1.25) * gauss((y + 2.9) / 0.55);
    d -= 0.25 * gauss((ax - 0.5) / 0.22) * gauss((y + 3.38) / 0.12);
    d
}

/// The upper lid's height above the eye line at `dx` from the eye's middle is `KAPPA × g(dx)`,
/// the lower lid's depth below it `(1 − KAPPA) × g(dx)`; [`Lens`] holds `g`.
#[derive(Clone, Debug)]
pub struct Lens {
    /// Half-width of the opening (the corners are at ±w).
    pub w: f64,
    table: Vec<f64>,
}

/// Table step of [`Lens`], cm.
const LENS_STEP: f64 = 0.005;

impl Lens {
    /// The opening whose every point the upper lid reaches at the same FAP19 value.
    ///
    /// `close_t_l_eyelid` moves the upper lid's middle (3.1) down by `value × IRISD` and every
    /// other lid position by the engine's raised cosine of its distance to 3.1, with a radius of one
    /// IRISD0 (`deform::radius`). So the opening at `dx` must be at most what the lid travels there
    /// when the middle has gone [`CLOSE_OVER`] × IRISD0: solved here point by point, with the lid
    /// edge's true 3D position, as a fixed point.
    pub fn solve() -> Lens {
        let xc = X_EYE;
        let at = |dx: f64, g: f64| -> [f64; 3] {
            let t = Y_EYE + KAPPA * g;
            surface(psi_at(xc + dx, t), t)
        };
        let top = at(0.0, IRISD);
        let gap = |dx: f64| -> f64 {
            let mut g = IRISD;
            for _ in 0..80 {
                let p = at(dx, g);
                let (ex, ey, ez) = (p[0] - top[0], p[1] - top[1], p[2] - top[2]);
                let d = (ex * ex + ey * ey + ez * ez).sqrt();
                let w = if d < IRISD { 0.5 * (1.0 + cos(std::f64::consts::PI * d / IRISD)) } else { 0.0 };
                let target = (0.98 * CLOSE_OVER * IRISD * w).min(IRISD);
                g = 0.5 * g + 0.5 * target;
            }
            g
        };
        let mut table = Vec::new();
        loop {
            let dx = table.len() as f64 * LENS_STEP;
            let g = gap(dx);
            if g < 0.004 || dx > 2.0 {
                break;
            }
            table.push(g);
        }
        let w = table.len() as f64 * LENS_STEP;
        table.push(0.0);
        Lens { w, table }
    }

    /// The opening at `dx` from the eye's middle (0 outside the corners).
    pub fn g(&self, dx: f64) -> f64 {
        let u = dx.abs() / LENS_STEP;
        let i = u.floor() as usize;
        if i + 1 >= self.table.len() {
            return 0.0;
        }
        let f = u - i as f64;
        self.table[i] * (1.0 - f) + self.table[i + 1] * f
    }

    /// The upper lid edge's height at `x` for the eye on `side`.
    pub fn upper(&self, side: f64, x: f64) -> f64 {
        Y_EYE + KAPPA * self.g(x - side * X_EYE)
    }

    /// The lower lid edge's height.
    pub fn lower(&self, side: f64, x: f64) -> f64 {
        Y_EYE - (1.0 - KAPPA) * self.g(x - side * X_EYE)
    }
}

/// Texture layout: the head takes rows 0..[`SHELL_ROWS`] of the 512 × 512 texture, the parts'
/// tiles the strip below.
pub const TEX: u32 = 512;
/// Pixel rows of the head's texture.
pub const SHELL_ROWS: f64 = 448.0;

/// `ψ` → texture column (pixels): the face's front gets two thirds of the width.
const U_KNOTS: [(f64, f64); 6] = [
    (-std::f64::consts::PI, 0.0),
    (-std::f64::consts::FRAC_PI_2, 38.0),
    (-PSI_FRONT, 88.0),
    (PSI_FRONT, 424.0),
    (std::f64::consts::FRAC_PI_2, 474.0),
    (std::f64::consts::PI, 512.0),
];
/// The column where x = 6 on the eye line.
const PSI_FRONT: f64 = 0.9848;
/// `t` → texture row (pixels, from the top).
const V_KNOTS: [(f64, f64); 4] = [(T_BOTTOM, 448.0), (-11.0, 418.0), (7.5, 28.0), (T_TOP, 0.0)];

fn piecewise(knots: &[(f64, f64)], x: f64) -> f64 {
    let i = knots.windows(2).position(|w| x <= w[1].0).unwrap_or(knots.len() - 2);
    let ((x0, y0), (x1, y1)) = (knots[i], knots[i + 1]);
    y0 + (y1 - y0) * ((x - x0) / (x1 - x0))
}

fn inverse(knots: &[(f64, f64)], y: f64) -> f64 {
    let ascending = knots[1].1 > knots[0].1;
    let i = knots.windows(2).position(|w| if ascending { y <= w[1].1 } else { y >= w[1].1 }).unwrap_or(knots.len() - 2);
    let ((x0, y0), (x1, y1)) = (knots[i], knots[i + 1]);
    x0 + (x1 - x0) * ((y - y0) / (y1 - y0))
}

/// The texture pixel `(column, row)` of head point `(ψ, t)`.
pub fn texel_of(psi: f64, t: f64) -> [f64; 2] {
    [piecewise(&U_KNOTS, psi), piecewise(&V_KNOTS, t)]
}

/// The head point `(ψ, t)` a texture pixel position paints (inverse of [`texel_of`]).
pub fn param_of(px: f64, py: f64) -> (f64, f64) {
    (inverse(&U_KNOTS, px), inverse(&V_KNOTS, py))
}

/// A texture pixel position as an OBJ texture coordinate (v up).
pub fn uv_of_texel([px, py]: [f64; 2]) -> [f64; 2] {
    [px / f64::from(TEX), 1.0 - py / f64::from(TEX)]
}
