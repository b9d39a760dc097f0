//! The PERI library: for each region an "expressive" copy of the texture with the skin's changes
//! painted in (forehead furrows, frown lines, crow's feet, smile creases), turned into a ratio image
//! by the engine's own five-step builder.

use std::collections::BTreeMap;

use fap_codec::FeaturePoint;
use peri_engine::Texture;
use peri_engine::face::manifest::{DrivingEntry, PeriEntry, PeriSource};
use peri_engine::peri::builder::{BuildRegion, build_ratio};
use peri_engine::texture::Rect;

use crate::design::{SHELL_ROWS, TEX, X_EYE, X_MOUTH, Y_EYE, Y_MOUTH, psi_at, texel_of};
use crate::dmath::{cos, gauss, hyp, sin, smoothstep};
use crate::paint::{Canvas, brow_y, lip_heights};

/// One furrow: a polyline in face coordinates (x, y), how much it darkens at its middle, its
/// half-width, and the highlight on its `lit` side (+1: the side to the polyline's left).
#[derive(Clone, Debug)]
struct Furrow {
    points: Vec<[f64; 2]>,
    depth: f64,
    width: f64,
    highlight: f64,
    lit: f64,
}

impl Furrow {
    /// The skin's factor at `p`: darker in the furrow, a little lighter beside it, tapering at the
    /// ends.
    fn factor(&self, p: [f64; 2]) -> f64 {
        let mut best = (f64::MAX, 0.0, 0.0);
        let total: f64 = self.points.windows(2).map(|w| hyp(w[1][0] - w[0][0], w[1][1] - w[0][1])).sum();
        let mut run = 0.0;
        for w in self.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = hyp(dx, dy);
            let s = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (len * len)).clamp(0.0, 1.0);
            let (ex, ey) = (p[0] - a[0] - s * dx, p[1] - a[1] - s * dy);
            let d = hyp(ex, ey);
            if d < best.0 {
                let side = if dx * ey - dy * ex >= 0.0 { 1.0 } else { -1.0 };
                best = (d, (run + s * len) / total, side);
            }
            run += len;
        }
        let (d, along, side) = best;
        let taper = smoothstep(0.0, 0.22, along) * smoothstep(1.0, 0.7, along);
        let dark = self.depth * gauss(d / self.width);
        let light =
            if side == self.lit { self.highlight * gauss((d - 1.9 * self.width) / (1.1 * self.width)) } else { 0.0 };
        1.0 - taper * (dark - light)
    }
}

/// A PERI to build: where, what it keeps, what it paints, what drives it.
struct Spec {
    name: &'static str,
    /// The face-coordinate box it covers: x0, x1, y0, y1.
    area: [f64; 4],
    /// Boxes of parts that geometry moves, kept at ratio 1.
    keep: Vec<[f64; 4]>,
    front: Vec<Furrow>,
    side: Option<Vec<Furrow>>,
    driving: &'static [(u8, f32)],
    fmax: f32,
    anchors: &'static [(u8, u8)],
    /// Why these FAPs and this Fmax (for the README).
    why: &'static str,
}

/// A PERI built: its manifest entry, its ratio images as PNG, and the texture pixels it covers.
#[derive(Debug)]
pub struct Built {
    /// The manifest entry.
    pub entry: PeriEntry,
    /// `(relative path, PNG)`.
    pub files: Vec<(String, Vec<u8>)>,
    /// Why this PERI is driven as it is.
    pub why: &'static str,
    /// The smallest ratio in its frontal image.
    pub darkest: f32,
    /// The largest.
    pub lightest: f32,
}

fn forehead() -> Vec<Furrow> {
    let mut out = Vec::new();
    for (k, (y0, half)) in [(3.05, 3.3), (3.72, 3.7), (4.4, 3.6), (5.08, 3.0)].into_iter().enumerate() {
        let n = 24;
        let points = (0..=n)
            .map(|i| {
                let x = -half + 2.0 * half * i as f64 / n as f64;
                let q = x / half;
                [x, y0 + 0.14 * q * q + 0.035 * sin(1.9 * x + k as f64 * 1.3)]
            })
            .collect();
        out.push(Furrow { points, depth: 0.3 - 0.02 * k as f64, width: 0.05, highlight: 0.07, lit: 1.0 });
    }
    out
}

fn glabella() -> Vec<Furrow> {
    let mut out = Vec::new();
    for side in [1.0, -1.0] {
        // Two vertical lines, a little apart at the top, and a faint shorter one outside each.
        let points = vec![[side * 0.3, 1.0], [side * 0.33, 1.35], [side * 0.38, 1.7], [side * 0.46, 2.05]];
        out.push(Furrow { points, depth: 0.34, width: 0.05, highlight: 0.06, lit: -side });
        let points = vec![[side * 0.62, 1.3], [side * 0.68, 1.6], [side * 0.76, 1.88]];
        out.push(Furrow { points, depth: 0.16, width: 0.04, highlight: 0.04, lit: -side });
    }
    // A shallow crease across the root of the nose.
    let points = vec![[-0.34, 1.06], [0.0, 1.0], [0.34, 1.06]];
    out.push(Furrow { points, depth: 0.14, width: 0.045, highlight: 0.04, lit: 1.0 });
    out
}

fn crows_feet(side: f64, w: f64) -> Vec<Furrow> {
    let corner = [side * (X_EYE + w + 0.22), Y_EYE + 0.03];
    let mut out = Vec::new();
    for (angle, start, len, bend, depth) in [
        (-34.0, 0.2, 0.95, -0.1, 0.22),
        (-13.0, 0.14, 1.2, -0.05, 0.28),
        (7.0, 0.14, 1.25, 0.05, 0.28),
        (27.0, 0.2, 1.0, 0.1, 0.22),
    ] {
        let a: f64 = f64::to_radians(angle);
        let (c, s) = (cos(a), sin(a));
        let n = 10;
        let points = (0..=n)
            .map(|i| {
                let r = start + len * i as f64 / n as f64;
                let q = (r - start) / len;
                // Along the direction, bending a little as it fans out.
                [corner[0] + side * (r * c - bend * q * q * s), corner[1] + r * s + bend * q * q * c]
            })
            .collect();
        out.push(Furrow { points, depth, width: 0.05, highlight: 0.05, lit: side });
    }
    out
}

fn dimple(side: f64, shift: f64, width: f64, depth: f64, highlight: f64) -> Vec<Furrow> {
    let base = [[2.55, -4.75], [2.77, -5.12], [2.88, -5.52], [2.82, -5.92], [2.62, -6.35]];
    let points = base.iter().map(|p| [side * (p[0] + shift), p[1]]).collect();
    vec![Furrow { points, depth, width, highlight, lit: -side }]
}

fn specs(lens_w: f64) -> Vec<Spec> {
    let eye = |side: f64| {
        // The whole eye, with the lash line's flick past the outer corner: the builder smooths the
        // neutral beside what it keeps, so a dark line just outside the kept box would leave a ratio.
        let (x0, x1) = (side * (X_EYE - lens_w - 0.05), side * (X_EYE + lens_w + 0.27));
        [x0.min(x1), x0.max(x1), Y_EYE - 0.55, Y_EYE + 0.62]
    };
    let brow = |side: f64| {
        let (x0, x1) = (side * 0.95, side * 4.5);
        [x0.min(x1), x0.max(x1), brow_y(1.0) - 0.25, brow_y(X_EYE) + 0.25]
    };
    let lipbox = [-X_MOUTH - 0.05, X_MOUTH + 0.05, Y_MOUTH - lip_heights(0.0).1 - 0.06, Y_MOUTH + 0.72];
    let mut v = vec![
        Spec {
            name: "forehead",
            area: [-4.4, 4.4, 2.55, 5.75],
            keep: vec![brow(1.0), brow(-1.0)],
            front: forehead(),
            side: None,
            driving: &[(31, 1.0), (32, 1.0), (33, 1.0), (34, 1.0), (35, 1.0), (36, 1.0)],
            fmax: 150.0,
            anchors: &[(4, 1), (4, 2), (4, 5), (4, 6), (3, 1), (3, 2)],
            why: "Raised brows fold the forehead: F is the mean of all six brow raisers, so the furrows \
                  come with a raise of the whole brow (surprise, fear) and stay faint when only the inner \
                  brows rise (sadness, F ≈ 17). Fmax 150 ENS: facecast's fear profile raises every brow by \
                  150, surprise by 250, and the sample .fap files raise brows by up to 135–163.",
        },
        Spec {
            name: "glabella",
            area: [-1.05, 1.05, 0.75, 2.45],
            keep: vec![brow(1.0), brow(-1.0)],
            front: glabella(),
            side: None,
            driving: &[(31, -1.0), (32, -1.0), (37, 1.0), (38, 1.0)],
            fmax: 80.0,
            anchors: &[(4, 1), (4, 2), (3, 1), (3, 2)],
            why: "Frown lines come from lowering and squeezing the inner brows: F is the mean of −FAP31, \
                  −FAP32 (lowered inner brows count positive) and FAP37, FAP38 (squeeze). Fmax 80: Xface's \
                  anger.fap lowers the inner brows by 70 and squeezes by 70 (F = 70, 88 %), facecast's \
                  anger profile gives F = 100 (full).",
        },
    ];
    for side in [1.0, -1.0] {
        let (x0, x1) = (side * (X_EYE + lens_w - 0.1), side * (X_EYE + lens_w + 1.75));
        let anchors: &'static [(u8, u8)] = if side > 0.0 { &L_CANTHUS_L } else { &L_CANTHUS_R };
        v.push(Spec {
            name: if side > 0.0 { "canthus_l" } else { "canthus_r" },
            area: [x0.min(x1), x0.max(x1), Y_EYE - 1.1, Y_EYE + 1.1],
            keep: vec![eye(side)],
            front: crows_feet(side, lens_w),
            side: None,
            driving: if side > 0.0 { &[(41, 1.0), (59, 1.0)] } else { &[(42, 1.0), (60, 1.0)] },
            fmax: 100.0,
            anchors,
            why: "Crow's feet come with a true smile, which lifts the cheek and the lip corner on that side: \
                  F is the mean of lift_cheek and raise_cornerlip_o. Fmax 100: Xface's happy-for.fap (cheek \
                  50, corner 150) and pride.fap (150, 50) and facecast's joy profile (80, 120) all reach \
                  F = 100.",
        });
    }
    for side in [1.0, -1.0] {
        let (x0, x1) = (side * (X_MOUTH - 0.2), side * (X_MOUTH + 1.3));
        v.push(Spec {
            name: if side > 0.0 { "dimple_l" } else { "dimple_r" },
            area: [x0.min(x1), x0.max(x1), Y_MOUTH - 1.45, Y_MOUTH + 1.35],
            keep: vec![lipbox],
            front: dimple(side, 0.0, 0.07, 0.34, 0.08),
            // Seen from the side the crease is foreshortened: narrower, and it shows a little further
            // out on the cheek.
            side: Some(dimple(side, 0.12, 0.05, 0.3, 0.05)),
            driving: if side > 0.0 { &[(59, 1.0), (53, 1.0)] } else { &[(60, 1.0), (54, 1.0)] },
            fmax: 110.0,
            anchors: if side > 0.0 { &[(8, 3), (8, 1), (8, 2), (9, 1)] } else { &[(8, 4), (8, 1), (8, 2), (9, 2)] },
            why: "The crease beside the mouth deepens as the lip corner rises and pulls outward: F is the \
                  mean of raise_cornerlip_o and stretch_cornerlip_o on that side. Fmax 110: facecast's joy \
                  profile gives F = 110, Xface's happy-for.fap 130, VREng's joy.fap about 113.",
        });
    }
    v
}

const L_CANTHUS_L: [(u8, u8); 4] = [(3, 1), (3, 3), (4, 5), (5, 3)];
const L_CANTHUS_R: [(u8, u8); 4] = [(3, 2), (3, 4), (4, 6), (5, 4)];

/// The texel rectangle covering a face-coordinate box (its boundary sampled through the texture
/// map), clipped to the head's rows.
fn texel_rect([x0, x1, y0, y1]: [f64; 4]) -> Rect {
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for k in 0..=20 {
        let f = k as f64 / 20.0;
        for (x, y) in
            [(x0 + (x1 - x0) * f, y0), (x0 + (x1 - x0) * f, y1), (x0, y0 + (y1 - y0) * f), (x1, y0 + (y1 - y0) * f)]
        {
            let t = t_of_height(y);
            let p = texel_of(psi_at(x, t), t);
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
    }
    let x = lo[0].floor().max(0.0) as u32;
    let y = lo[1].floor().max(0.0) as u32;
    let w = (hi[0].ceil() as u32).min(TEX) - x;
    let h = (hi[1].ceil().min(SHELL_ROWS) as u32) - y;
    Rect::new(x, y, w, h)
}

/// The row parameter of height y on the front of the head.
fn t_of_height(y: f64) -> f64 {
    if y <= crate::design::T_CROWN {
        y
    } else {
        let s = ((y - crate::design::T_CROWN) / crate::design::CROWN_H).min(1.0);
        crate::design::T_CROWN + crate::design::CROWN_RATE * crate::dmath::asin(s)
    }
}

/// The expressive texture for `furrows`: the canvas with the furrows multiplied in.
fn expressive(canvas: &Canvas, rect: Rect, furrows: &[Furrow]) -> Texture {
    let mut c = canvas.clone();
    for y in rect.y..rect.y + rect.height {
        for x in rect.x..rect.x + rect.width {
            let k = (y * TEX + x) as usize;
            let Some(p) = c.points[k] else { continue };
            let f: f64 = furrows.iter().map(|f| f.factor([p[0], p[1]])).product();
            if f != 1.0 {
                c.pixels[k] = c.pixels[k].map(|v| v * f);
            }
        }
    }
    c.texture()
}

/// Builds every PERI. `texture_point` says where a feature point lies in the texture as the
/// loader will compute it.
pub fn build(
    canvas: &Canvas,
    neutral: &Texture,
    lens_w: f64,
    texture_point: impl Fn(FeaturePoint) -> [f32; 2],
) -> Vec<Built> {
    let mut out = Vec::new();
    for spec in specs(lens_w) {
        let rect = texel_rect(spec.area);
        let keep: Vec<Rect> = spec.keep.iter().filter_map(|&b| intersect(texel_rect(b), rect)).collect();
        let region = BuildRegion { rect, keep, ring: 3 };
        let ratio = |furrows: &[Furrow]| {
            let ratio = build_ratio(neutral, &expressive(canvas, rect, furrows), &region).expect("the rect fits");
            peri_engine::face::ratio_png::encode(&ratio)
        };
        let front = ratio(&spec.front);
        let logs = peri_engine::face::ratio_png::decode(&front).expect("a ratio PNG we just wrote");
        let (lo, hi) = logs.logs().iter().fold((i16::MAX, i16::MIN), |(lo, hi), &l| (lo.min(l), hi.max(l)));
        let mut files = vec![(format!("peris/{}.png", spec.name), front)];
        let side = spec.side.as_ref().map(|s| {
            let png = ratio(s);
            let path = format!("peris/{}_side.png", spec.name);
            files.push((path.clone(), png));
            path
        });
        let anchors: BTreeMap<String, [f32; 2]> = spec
            .anchors
            .iter()
            .map(|&(g, i)| {
                let p = FeaturePoint::new(g, i);
                (p.to_string(), texture_point(p))
            })
            .collect();
        let entry = PeriEntry {
            name: spec.name.to_string(),
            source: PeriSource::Synthetic,
            rect: [rect.x, rect.y, rect.width, rect.height],
            front: format!("peris/{}.png", spec.name),
            side,
            side_source: None,
            driving: spec.driving.iter().map(|&(fap, sign)| DrivingEntry { fap, sign }).collect(),
            fmax: spec.fmax,
            anchors,
        };
        let ratio_of = |l: i16| crate::dmath::exp(f64::from(l) / 1024.0 * std::f64::consts::LN_2) as f32;
        out.push(Built { entry, files, why: spec.why, darkest: ratio_of(lo), lightest: ratio_of(hi) });
    }
    out
}

fn intersect(a: Rect, b: Rect) -> Option<Rect> {
    let (x0, y0) = (a.x.max(b.x), a.y.max(b.y));
    let (x1, y1) = ((a.x + a.width).min(b.x + b.width), (a.y + a.height).min(b.y + b.height));
    (x1 > x0 && y1 > y0).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}
