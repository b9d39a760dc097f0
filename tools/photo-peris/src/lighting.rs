//! Matching the lighting of a photographed pair before the ratio is taken. The paper's photographs
//! were lit alike; video frames are not: between a neutral and a smiling frame the head turns a
//! little under the lights and the camera's exposure follows, so `E / N` carries a broad change of
//! shading on top of the creases. That broad part is not the expression's (the mesh's shading moves
//! with the geometry), and it would show as a lighter or darker patch ending at the region's edge.
//! So the expressive image is first scaled, in linear light, by the ratio of the two images' local
//! mean luminance (a wide Gaussian): what is left in `E / N` is the detail of the skin, the creases.

use peri_engine::color::{decode, encode, luminance};
use peri_engine::{Rect, Texture};

/// The expressive image with its broad shading matched to the neutral one's inside `rect`:
/// `E · blur(Y_N) / blur(Y_E)`, the blurs over the pixels both photos `covered` (row-major over the
/// texture) within three `sigma` of the rectangle, so that what a warp left uncovered does not pull
/// the means.
pub fn match_lighting(neutral: &Texture, expressive: &Texture, covered: &[bool], rect: Rect, sigma: f32) -> Texture {
    let Window { x0, y0, x1, y1, w, h } = Window::around(neutral, rect, sigma);
    let tw_u = neutral.width() as usize;
    let mask: Vec<f32> = (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (y as usize, x as usize)))
        .map(|(y, x)| if covered[y * tw_u + x] { 1.0 } else { 0.0 })
        .collect();
    let lum = |t: &Texture| -> Vec<f32> {
        let mut v = Vec::with_capacity(w * h);
        for y in y0..y1 {
            for x in x0..x1 {
                v.push(luminance(t.get(x as u32, y as u32).map(decode)));
            }
        }
        v.iter().zip(&mask).map(|(l, m)| l * m).collect()
    };
    let weight = blur(&mask, w, h, sigma);
    let (n, e) = (blur(&lum(neutral), w, h, sigma), blur(&lum(expressive), w, h, sigma));
    let mut out = expressive.clone();
    for y in rect.y..rect.y + rect.height {
        for x in rect.x..rect.x + rect.width {
            let k = (i64::from(y) - y0) as usize * w + (i64::from(x) - x0) as usize;
            // Both means are over the same covered pixels: their weights cancel in the ratio.
            let gain = if weight[k] > 1e-3 { (n[k] / e[k].max(1e-6)).clamp(0.25, 4.0) } else { 1.0 };
            let c = expressive.get(x, y).map(|v| encode(decode(v) * gain));
            out.set(x, y, c);
        }
    }
    out
}

/// `image` with `rect` softened by a small Gaussian (per channel, in linear light): two video frames
/// never align to the pixel, and their pores and stubble would leave a mottle of dark and light
/// specks in `E / N` that is no crease. A crease is several pixels wide and survives.
pub fn soften(image: &Texture, rect: Rect, sigma: f32) -> Texture {
    let Window { x0, y0, x1, y1, w, h } = Window::around(image, rect, sigma);
    let planes: Vec<Vec<f32>> = (0..3)
        .map(|c| {
            let mut v = Vec::with_capacity(w * h);
            for y in y0..y1 {
                for x in x0..x1 {
                    v.push(decode(image.get(x as u32, y as u32)[c]));
                }
            }
            blur(&v, w, h, sigma)
        })
        .collect();
    let mut out = image.clone();
    for y in rect.y..rect.y + rect.height {
        for x in rect.x..rect.x + rect.width {
            let k = (i64::from(y) - y0) as usize * w + (i64::from(x) - x0) as usize;
            out.set(x, y, [encode(planes[0][k]), encode(planes[1][k]), encode(planes[2][k])]);
        }
    }
    out
}

/// The pixels a blur of `rect` reads: the rectangle and three sigma around it, inside the texture.
struct Window {
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
    w: usize,
    h: usize,
}

impl Window {
    fn around(texture: &Texture, rect: Rect, sigma: f32) -> Window {
        let (tw, th) = (i64::from(texture.width()), i64::from(texture.height()));
        let margin = (3.0 * sigma).ceil() as i64;
        let x0 = (i64::from(rect.x) - margin).max(0);
        let y0 = (i64::from(rect.y) - margin).max(0);
        let x1 = (i64::from(rect.x + rect.width) + margin).min(tw);
        let y1 = (i64::from(rect.y + rect.height) + margin).min(th);
        Window { x0, y0, x1, y1, w: (x1 - x0) as usize, h: (y1 - y0) as usize }
    }
}

/// A Gaussian blur of a `w × h` plane, separable, the kernel cut at three sigma and renormalised
/// at the plane's edges.
fn blur(plane: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil() as i64;
    let kernel: Vec<f32> = (-r..=r).map(|i| (-(i as f32).powi(2) / (2.0 * sigma * sigma)).exp()).collect();
    let pass = |src: &[f32], along_x: bool| -> Vec<f32> {
        let mut dst = vec![0.0; src.len()];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let (mut sum, mut weight) = (0.0, 0.0);
                for (j, &kv) in kernel.iter().enumerate() {
                    let d = j as i64 - r;
                    let (sx, sy) = if along_x { (x + d, y) } else { (x, y + d) };
                    if sx >= 0 && sy >= 0 && sx < w as i64 && sy < h as i64 {
                        sum += kv * src[sy as usize * w + sx as usize];
                        weight += kv;
                    }
                }
                dst[y as usize * w + x as usize] = sum / weight;
            }
        }
        dst
    };
    pass(&pass(plane, true), false)
}
