//! The texture, painted procedurally in linear light: every texel of the head knows the point of the
//! head it covers ([`design::param_of`]), so skin, brows, lips, lash lines, nostrils and hair are
//! drawn where the geometry has them; the parts (eyeball, lid margin, inner lips, cavity, teeth,
//! tongue) get tiles in the strip below. Wrinkles for the PERIs are painted the same way, as
//! furrows multiplied into a copy of the skin.

use peri_engine::Texture;
use peri_engine::color::{decode, encode};

use crate::design::{
    KAPPA, Lens, PSI_EAR, SHELL_ROWS, TEX, X_EYE, X_MOUTH, Y_EAR, Y_EYE, Y_HAIRLINE, Y_MOUTH, param_of, section,
    surface,
};
use crate::dmath::{Curve, cos, gauss, hash01, hyp, lerp, noise, sin, smoothstep};
use crate::mesh::{EYE_TILE_THETA, tiles};

/// Linear-light RGB.
pub type Rgb = [f64; 3];

/// An 8-bit sRGB colour in linear light (through the engine's table, as the renderer reads it).
fn srgb(r: u8, g: u8, b: u8) -> Rgb {
    [f64::from(decode(r)), f64::from(decode(g)), f64::from(decode(b))]
}

fn mix(a: Rgb, b: Rgb, t: f64) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    [lerp(a[0], b[0], t), lerp(a[1], b[1], t), lerp(a[2], b[2], t)]
}

fn scale(a: Rgb, k: f64) -> Rgb {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// The texture in linear light, and the head point of every head texel.
#[derive(Clone, Debug)]
pub struct Canvas {
    /// Row-major linear RGB, [`TEX`] × [`TEX`].
    pub pixels: Vec<Rgb>,
    /// The head point `[x, y, z]` each texel of the head's rows paints (`None` in the parts' strip).
    pub points: Vec<Option<[f64; 3]>>,
}

impl Canvas {
    /// As an 8-bit sRGB texture.
    pub fn texture(&self) -> Texture {
        let pixels = self.pixels.iter().map(|c| c.map(|v| encode(v as f32))).collect();
        Texture::from_pixels(TEX, TEX, pixels).expect("TEX × TEX pixels")
    }
}

/// Paints the neutral texture.
pub fn neutral(lens: &Lens) -> Canvas {
    let n = (TEX * TEX) as usize;
    let mut pixels = vec![[0.0; 3]; n];
    let mut points = vec![None; n];
    for py in 0..TEX {
        for px in 0..TEX {
            let k = (py * TEX + px) as usize;
            let (fx, fy) = (f64::from(px) + 0.5, f64::from(py) + 0.5);
            if fy < SHELL_ROWS {
                let (psi, t) = param_of(fx, fy);
                let p = surface(psi, t);
                points[k] = Some(p);
                pixels[k] = head(lens, psi, t, p, px, py);
            } else {
                pixels[k] = part(fx, fy, px, py);
            }
        }
    }
    Canvas { pixels, points }
}

/// Skin and what lies on it.
fn head(lens: &Lens, psi: f64, t: f64, [x, y, _z]: [f64; 3], px: u32, py: u32) -> Rgb {
    let skin = srgb(226, 178, 150);
    let blush = srgb(214, 140, 124);
    let ax = x.abs();
    let side = if x >= 0.0 { 1.0 } else { -1.0 };
    let front = cos(psi) > 0.0;
    // Continuous over the head (except at the back seam, which is under hair).
    let (nu, nv) = (psi * 7.0, t);
    let mut c = skin;
    // Warmer cheeks, nose tip, ears and chin.
    let mut red = 0.0;
    if front {
        red += 0.38 * gauss((ax - 3.5) / 1.3) * gauss((y + 2.4) / 1.2);
        red += 0.22 * gauss(x / 0.7) * gauss((y + 2.6) / 0.6);
        red += 0.1 * gauss(x / 1.4) * gauss((y + 9.3) / 0.9);
    }
    red += 0.3 * gauss((psi.abs() - PSI_EAR) / 0.14) * gauss((y - Y_EAR) / 2.0);
    c = mix(c, blush, red + 0.06 * noise(nu, nv, 1.7, 11));
    // Soft variation of tone, and a fine grain.
    let lum = 1.0
        + 0.035 * noise(nu, nv, 2.4, 1)
        + 0.018 * noise(nu, nv, 0.55, 2)
        + 0.008 * (hash01(i64::from(px), i64::from(py), 3) * 2.0 - 1.0);
    c = scale(c, lum);
    if front {
        // Shading the renderer does not do: the eye sockets, the fold from the nose to the mouth,
        // under the chin.
        c = scale(c, 1.0 - 0.07 * gauss((ax - X_EYE) / 1.5) * gauss((y - 0.5) / 0.9));
        let fold = segment_distance([ax, y], [1.25, -3.2], [2.75, -5.7]);
        c = scale(c, 1.0 - 0.08 * gauss(fold / 0.16));
        c = eye_surroundings(c, lens, x, y, side);
        c = brows(c, x, y);
        c = lips(c, x, y);
        c = nostrils(c, x, y);
    }
    c = scale(c, 1.0 - 0.12 * smoothstep(-10.2, -11.2, t));
    hair(c, psi, t, y)
}

/// Lash lines, the lid crease, the inner corner.
fn eye_surroundings(mut c: Rgb, lens: &Lens, x: f64, y: f64, side: f64) -> Rgb {
    let lash = srgb(42, 30, 26);
    let dx = x - side * X_EYE;
    let out = dx * side; // > 0 toward the temple
    let w = lens.w;
    if dx.abs() < w + 0.6 && (y - Y_EYE).abs() < 1.4 {
        let up = lens.upper(side, x);
        let low = lens.lower(side, x);
        if dx.abs() < w {
            // Upper lash line, thick in the middle of the lid, and the thinner lower one.
            let thick = 0.05 + 0.05 * (1.0 - (dx / w) * (dx / w));
            let d = y - up;
            if d > -0.02 {
                c = mix(c, lash, 0.92 * smoothstep(thick, thick * 0.4, d));
            }
            let d = low - y;
            if d > -0.02 {
                c = mix(c, lash, 0.55 * smoothstep(0.045, 0.015, d));
            }
            // The lid crease follows the lid's arch, higher up.
            let crease = Y_EYE + 0.42 + 0.8 * KAPPA * lens.g(dx * 0.9);
            let taper = smoothstep(w, w * 0.5, dx.abs());
            c = scale(c, 1.0 - 0.2 * taper * gauss((y - crease) / 0.06));
            c = scale(c, 1.0 - 0.06 * taper * smoothstep(crease + 0.25, crease - 0.1, y) * smoothstep(up, up + 0.1, y));
        }
        // A flick of lash beyond the outer corner, and the pink inner corner.
        if out > w - 0.05 && out < w + 0.22 {
            let s = (out - (w - 0.05)) / 0.27;
            let line = Y_EYE + 0.02 + 0.1 * s;
            let thick = 0.06 * (1.0 - s);
            c = mix(c, lash, 0.85 * smoothstep(thick, thick * 0.3, (y - line).abs()));
        }
        if out < 0.0 {
            let corner = [side * (X_EYE - w), Y_EYE];
            let r = hyp(x - corner[0], y - corner[1]);
            c = mix(c, srgb(206, 128, 126), 0.7 * gauss(r / 0.1));
        }
    }
    c
}

/// The eyebrows: arcs from the inner end (4.1 / 4.2) over the middle (4.3 / 4.4) to the outer end
/// (4.5 / 4.6), with strands.
fn brows(c: Rgb, x: f64, y: f64) -> Rgb {
    let brow = srgb(62, 44, 34);
    let ax = x.abs();
    let u = (ax - 1.0) / 3.4;
    if !(-0.1..=1.1).contains(&u) {
        return c;
    }
    let centre = brow_y(ax) - 0.06 * (1.0 - u.clamp(0.0, 1.0));
    let half = 0.5 * (0.62 - 0.36 * u.clamp(0.0, 1.0));
    let d = (y - centre).abs();
    let along = smoothstep(-0.06, 0.1, u) * smoothstep(1.06, 0.86, u);
    let strands = 0.86 + 0.14 * noise(ax * 3.0 + 40.0, y * 16.0, 0.35, 5);
    let edge = smoothstep(half, half - 0.12, d);
    mix(c, brow, 0.95 * along * edge * strands)
}

/// The brow's middle height at |x|: through (1.0, 1.6), (2.9, 2.05), (4.4, 1.75).
pub fn brow_y(ax: f64) -> f64 {
    const BROW: Curve = Curve(&[(1.0, 1.6), (2.0, 1.92), (2.9, 2.05), (3.7, 1.98), (4.4, 1.75)]);
    BROW.at(ax)
}

/// The upper lip's vermilion border above the lip line at x (with the cupid's bow), and the
/// lower's below it.
pub fn lip_heights(x: f64) -> (f64, f64) {
    let q = (x / X_MOUTH).clamp(-1.0, 1.0);
    let env = (1.0 - q * q).sqrt();
    let ax = x.abs();
    let upper = (0.6 + 0.07 * gauss((ax - 0.45) / 0.28) - 0.1 * gauss(x / 0.16)) * env;
    let lower = 0.8 * env * (0.85 + 0.15 * env);
    (upper, lower)
}

fn lips(c: Rgb, x: f64, y: f64) -> Rgb {
    if x.abs() > X_MOUTH + 0.1 || !(Y_MOUTH - 1.0..=Y_MOUTH + 0.9).contains(&y) {
        return c;
    }
    let lip = srgb(184, 98, 96);
    let inner = srgb(132, 60, 62);
    let (hu, hl) = lip_heights(x);
    let (top, bottom) = (Y_MOUTH + hu, Y_MOUTH - hl);
    let inside = smoothstep(-0.035, 0.035, top - y) * smoothstep(-0.035, 0.035, y - bottom);
    // A light rim above the upper border.
    let c = scale(c, 1.0 + 0.05 * gauss((y - top - 0.05) / 0.04) * smoothstep(X_MOUTH, X_MOUTH - 0.4, x.abs()));
    let lines = 1.0 + 0.04 * noise(x * 9.0, y * 1.5, 0.22, 7);
    let shade = mix(lip, inner, 0.65 * gauss((y - Y_MOUTH) / 0.09));
    mix(c, scale(shade, lines), inside)
}

fn nostrils(c: Rgb, x: f64, y: f64) -> Rgb {
    let ax = x.abs();
    let r = hyp((ax - 0.5) / 0.21, (y + 3.38) / 0.1);
    let c = mix(c, srgb(66, 34, 32), smoothstep(1.0, 0.6, r));
    // The crease round each nostril's wing.
    let wing = hyp((ax - 0.95) / 0.5, (y + 3.05) / 0.38);
    scale(c, 1.0 - 0.1 * gauss((wing - 1.0) / 0.15) * smoothstep(-3.6, -2.8, y).min(1.0))
}

/// Hair above a hairline that runs from the forehead down the temples, in front of and over the
/// ears, to the nape.
fn hair(c: Rgb, psi: f64, t: f64, y: f64) -> Rgb {
    const LINE: Curve = Curve(&[
        (0.0, Y_HAIRLINE),
        (0.6, 7.0),
        (0.85, 6.5),
        (1.05, 4.6),
        (1.25, 2.6),
        (1.4, 0.6),
        (1.5, 1.6),
        (1.62, 2.2),
        (1.78, 1.2),
        (2.0, -4.0),
        (2.4, -6.5),
        (std::f64::consts::PI, -6.8),
    ]);
    let line = LINE.at(psi.abs());
    let m = smoothstep(line - 0.12, line + 0.3, y) * if t > -11.0 { 1.0 } else { 0.0 };
    if m == 0.0 {
        return c;
    }
    let dark = srgb(52, 36, 27);
    let light = srgb(92, 64, 44);
    let strand = 0.5 + 0.5 * noise(psi * 40.0, t * 2.0, 0.6, 9);
    let h = mix(dark, light, 0.35 * strand + 0.1 * noise(psi * 6.0, t, 1.5, 10));
    mix(c, h, m)
}

/// The parts' tiles.
fn part(fx: f64, fy: f64, px: u32, py: u32) -> Rgb {
    let inside = |t: [f64; 4]| fx >= t[0] && fx < t[0] + t[2] && fy >= t[1] && fy < t[1] + t[3];
    let local = |t: [f64; 4]| ((fx - t[0] - 1.5) / (t[2] - 3.0), (fy - t[1] - 1.5) / (t[3] - 3.0));
    let grain = 1.0 + 0.02 * (hash01(i64::from(px), i64::from(py), 21) * 2.0 - 1.0);
    if inside(tiles::EYE) {
        let (u, v) = local(tiles::EYE);
        return scale(eyeball(u - 0.5, 0.5 - v), grain);
    }
    if inside(tiles::MARGIN) {
        return srgb(150, 104, 94);
    }
    if inside(tiles::INNER_LIP) {
        let (_, v) = local(tiles::INNER_LIP);
        return mix(srgb(150, 66, 68), srgb(64, 18, 20), v);
    }
    if inside(tiles::CAVITY) {
        let (u, v) = local(tiles::CAVITY);
        let r = ((u - 0.5) * (u - 0.5) + (v - 0.5) * (v - 0.5)).sqrt() / 0.5;
        return scale(mix(srgb(18, 5, 7), srgb(92, 30, 34), r), grain);
    }
    if inside(tiles::TEETH) {
        let (u, v) = local(tiles::TEETH);
        return scale(teeth(u, v), grain);
    }
    if inside(tiles::TONGUE) {
        let (u, v) = local(tiles::TONGUE);
        let groove = 1.0 - 0.18 * gauss((u - 0.5) / 0.06) * smoothstep(0.1, 0.4, v);
        let back = 1.0 - 0.45 * smoothstep(0.4, 1.0, v);
        let bumps = 1.0 + 0.05 * noise(u * 10.0, v * 10.0, 0.4, 23);
        return scale(srgb(192, 94, 98), groove * back * bumps);
    }
    scale(srgb(226, 178, 150), 1.0)
}

/// The eyeball at `(du, dv)` from the tile's centre (±0.5 at the edge).
fn eyeball(du: f64, dv: f64) -> Rgb {
    let r = (du * du + dv * dv).sqrt() / 0.5;
    let theta = r * EYE_TILE_THETA;
    let pupil = srgb(8, 8, 10);
    let sclera = mix(srgb(234, 228, 222), srgb(196, 160, 156), smoothstep(34.0, 62.0, theta));
    if theta < 8.9 {
        return pupil;
    }
    // Radial streaks: a function of the direction alone.
    let (ux, uy) = if r > 0.0 { (du / (r * 0.5), dv / (r * 0.5)) } else { (1.0, 0.0) };
    let streak = noise(ux * 6.0 + 20.0, uy * 6.0 + 20.0, 0.45, 31) * 0.6 + noise(ux * 14.0, uy * 14.0, 0.5, 32) * 0.4;
    let iris = mix(srgb(52, 74, 92), srgb(112, 140, 154), 0.5 + 0.5 * streak);
    let iris = mix(iris, srgb(120, 112, 80), 0.45 * gauss((theta - 11.5) / 2.0));
    let iris = scale(iris, 1.0 - 0.55 * smoothstep(21.5, 25.5, theta));
    let iris = mix(pupil, iris, smoothstep(8.5, 9.5, theta));
    mix(iris, sclera, smoothstep(25.5, 26.8, theta))
}

/// Teeth: `u` along the arch (x from −2 to 2), `v` 0..0.5 the upper band (gum at 0), 0.5..1 the
/// lower (gum at 1).
fn teeth(u: f64, v: f64) -> Rgb {
    let x = -2.0 + 4.0 * u;
    let ax = x.abs();
    let enamel = srgb(238, 230, 212);
    let gum = srgb(198, 112, 112);
    let gaps = [0.0, 0.43, 0.78, 1.1, 1.42, 1.72, 2.0];
    let d = gaps.iter().map(|g| (ax - g).abs()).fold(f64::MAX, f64::min);
    let mut c = scale(enamel, 1.0 - 0.45 * gauss(d / 0.035) - 0.25 * smoothstep(1.0, 2.0, ax));
    let (gum_side, edge) = if v < 0.5 { (v / 0.5, 1.0 - v / 0.5) } else { (1.0 - (v - 0.5) / 0.5, (v - 0.5) / 0.5) };
    c = scale(c, 1.0 - 0.12 * smoothstep(0.85, 1.0, 1.0 - edge));
    mix(c, gum, smoothstep(0.16, 0.06, gum_side))
}

/// The distance from `p` to the segment `a b`.
pub fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let s = if len2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    hyp(p[0] - a[0] - s * dx, p[1] - a[1] - s * dy)
}

/// The head's half-width at height t (for the README).
pub fn half_width(t: f64) -> f64 {
    section(t).a
}

/// A sine, for the wrinkles' waviness.
pub fn wave(x: f64) -> f64 {
    sin(x)
}
