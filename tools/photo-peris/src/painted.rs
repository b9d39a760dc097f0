//! What no photographed pair gives: forehead furrows painted on the face's own texture (the clips
//! have no raised-brow frame), and the smile creases' side views (no clip is filmed from the side).
//! Both are marked `source: synthetic` in the manifest.

use peri_engine::peri::RatioImage;
use peri_engine::{Rect, Texture};

use crate::specs::marks;
use crate::view::View;

/// Furrows across the forehead: how far each lies from the brows' top towards the face outline's
/// top, and how dark its middle is (a factor off the skin's colour).
const FURROWS: [(f32, f32); 4] = [(0.26, 0.22), (0.43, 0.24), (0.60, 0.21), (0.76, 0.15)];
/// A furrow's half-width, and the lit ridge's offset above it and strength, in eye widths.
const FURROW_WIDTH: f32 = 0.035;
const RIDGE_OFFSET: f32 = 0.07;
const RIDGE_LIGHT: f32 = 0.06;
/// Points a furrow is sampled at, from the face's right to its left.
const SAMPLES: usize = 96;

/// A point `t` (0..1 by arc length) along the polyline through `set`'s landmarks.
pub(crate) fn along(points: &[[f32; 2]], set: &[usize], t: f32) -> [f32; 2] {
    let p: Vec<[f32; 2]> = set.iter().map(|&i| points[i]).collect();
    let lens: Vec<f32> =
        p.windows(2).map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt()).collect();
    let total: f32 = lens.iter().sum();
    let mut left = t.clamp(0.0, 1.0) * total;
    for (k, &len) in lens.iter().enumerate() {
        if left <= len || k == lens.len() - 1 {
            let s = if len > 0.0 { (left / len).min(1.0) } else { 0.0 };
            return [p[k][0] + s * (p[k + 1][0] - p[k][0]), p[k][1] + s * (p[k + 1][1] - p[k][1])];
        }
        left -= len;
    }
    p[0]
}

/// How much darker than the skin just above the brows a pixel may be (octaves of luminance) and
/// still take furrows fully, and from where it takes none: hair over the forehead is several times
/// darker than the skin it covers, while the skin's own shading stays within about one octave.
const DARKER: (f32, f32) = (0.5, 1.0);

fn lum(c: [u8; 3]) -> f32 {
    peri_engine::color::luminance(c.map(peri_engine::color::decode)).max(1e-4)
}

/// The neutral texture with forehead furrows painted into `rect`: each furrow runs between the
/// brows' top line and the face outline's top, bending with both, a little wavy, fading out at its
/// ends, with a lit ridge just above it; pixels much darker than the skin just above the brows (a
/// fringe of hair) take less of them, or none.
pub fn forehead(texture: &Texture, view: &View, rect: Rect) -> Texture {
    let unit = view.eye_width(true).max(view.eye_width(false));
    // The skin: the median luminance along the line a tenth of the way up from the brows.
    let mut samples: Vec<f32> = (0..=40)
        .map(|s| {
            let t = 0.2 + 0.6 * s as f32 / 40.0;
            let (b, top) = (along(&view.points, marks::BROW_TOP, t), along(&view.points, marks::FOREHEAD_TOP, t));
            let x = (b[0] + 0.1 * (top[0] - b[0])).clamp(0.0, texture.width() as f32 - 1.0);
            let y = (b[1] + 0.1 * (top[1] - b[1])).clamp(0.0, texture.height() as f32 - 1.0);
            lum(texture.get(x as u32, y as u32))
        })
        .collect();
    samples.sort_by(f32::total_cmp);
    let skin = samples[samples.len() / 2];
    let skin_like = |c: [u8; 3]| {
        let darker = (skin / lum(c)).log2().max(0.0);
        1.0 - smooth((darker - DARKER.0) / (DARKER.1 - DARKER.0))
    };
    let furrows: Vec<(Vec<[f32; 2]>, f32)> = FURROWS
        .iter()
        .enumerate()
        .map(|(k, &(f, depth))| {
            let line = (0..=SAMPLES)
                .map(|s| {
                    let t = 0.06 + 0.88 * s as f32 / SAMPLES as f32;
                    let b = along(&view.points, marks::BROW_TOP, t);
                    let top = along(&view.points, marks::FOREHEAD_TOP, t);
                    let wave = 0.04 * unit * (9.0 * t + 1.3 * k as f32).sin();
                    [b[0] + f * (top[0] - b[0]), b[1] + f * (top[1] - b[1]) + wave]
                })
                .collect();
            (line, depth)
        })
        .collect();
    let mut out = texture.clone();
    let (w, r) = (FURROW_WIDTH * unit, RIDGE_OFFSET * unit);
    for y in rect.y..rect.y + rect.height {
        for x in rect.x..rect.x + rect.width {
            let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
            let mut factor = 1.0f32;
            for (line, depth) in &furrows {
                // The nearest sample: its distance, where along the furrow, and whether p is above it.
                let (k, d2) = line
                    .iter()
                    .map(|q| (q[0] - px).powi(2) + (q[1] - py).powi(2))
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap_or((0, f32::MAX));
                let d = d2.sqrt();
                if d > 4.0 * (w + r) {
                    continue;
                }
                let t = k as f32 / SAMPLES as f32;
                let taper = smooth(t / 0.2) * smooth((1.0 - t) / 0.3);
                let above = py < line[k][1];
                let dark = depth * (-(d / w).powi(2)).exp();
                let light = if above { RIDGE_LIGHT * (-((d - r) / w).powi(2)).exp() } else { 0.0 };
                factor *= 1.0 - taper * (dark - light);
            }
            if factor != 1.0 {
                let factor = 1.0 + (factor - 1.0) * skin_like(texture.get(x, y));
                let c = out.get(x, y).map(|v| (f32::from(v) * factor).round().clamp(0.0, 255.0) as u8);
                out.set(x, y, c);
            }
        }
    }
    out
}

fn smooth(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// A side view made from a front ratio image: every log ratio times `gain`, kept inside the
/// format's range. It stands for the same crease seen at an angle, deeper where it already is.
pub fn side_view(front: &RatioImage, gain: f32) -> RatioImage {
    let limit = f32::from(peri_engine::peri::ratio::MAX_LOG);
    let logs = front.logs().iter().map(|&l| (f32::from(l) * gain).round().clamp(-limit, limit) as i16).collect();
    RatioImage::from_logs(front.width(), front.height(), logs).expect("the same size as a valid ratio image")
}
