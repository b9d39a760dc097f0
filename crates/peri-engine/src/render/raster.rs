//! Triangle setup and the span rasteriser.
//!
//! Each triangle is drawn in two parts, above and below its middle corner. In each part one edge
//! bounds every row on the left and one on the right; where an edge crosses a row is found exactly,
//! in integers, by walking a quotient and remainder down the rows, so coverage is exactly that of
//! testing every pixel against the three edge functions. The attributes are planes over the
//! screen, evaluated at each span's first pixel and stepped along the span by their per-pixel
//! change times the pixel's offset (never accumulated). Nothing depends on which rows a worker
//! draws, so any split into bands gives the same pixels.

use std::ops::Range;

use glam::{Vec2, Vec3, Vec4};

use super::linear::{MAGIC, Sampler};
use crate::color::ENCODE_MAX;

/// Sub-pixel resolution of the coverage test.
pub(super) const SUBPIXEL: i64 = 256;

/// Snapped corners further than this from the origin (2²⁹ sub-pixels, 2 million pixels) are out of
/// range and their triangles skipped; within it every edge function fits an `i64`.
const FIXED_LIMIT: f32 = (1u32 << 29) as f32;

/// Rows per band; worker `t` of `n` draws the bands `b` with `b % n == t`.
pub(super) const BAND_ROWS: u32 = 16;

/// A mesh vertex, transformed for rasterising.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Corner {
    /// Screen position in 1/256 pixel, x right, y down.
    fixed: [i64; 2],
    /// `(x / w, y / w, shade / w, 1 / w)`, where `(x, y)` is the texel position `(u · width − ½,
    /// (1 − v) · height − ½)`: interpolated linearly in screen space, and divided by the
    /// interpolated `1 / w`, perspective-correct. `1 / w` is also the depth (nearer is larger).
    attr: Vec4,
    /// False when the corner is behind the near plane, out of the fixed-point range, or names a
    /// position the mesh lacks: its triangles are skipped.
    ok: bool,
}

impl Corner {
    /// A corner the triangles using it skip.
    pub(super) const SKIP: Corner = Corner { fixed: [0; 2], attr: Vec4::ZERO, ok: false };

    /// The corner of clip-space position `clip` with texture coordinate `uv` and Gouraud `shade`,
    /// on a `width × height` screen, for a texture of `texels` (width and height); `near` is the
    /// camera's near plane.
    #[inline]
    pub(super) fn new(
        clip: Vec4,
        uv: Vec2,
        shade: f32,
        near: f32,
        (width, height): (f32, f32),
        texels: [f32; 2],
    ) -> Corner {
        if clip.w.is_nan() || clip.w <= near * 0.999 {
            return Corner::SKIP;
        }
        // Screen space: x right, y down, pixel centres at +0.5.
        let ndc: Vec3 = clip.truncate() / clip.w;
        let (sx, sy) = ((ndc.x + 1.0) * 0.5 * width, (1.0 - ndc.y) * 0.5 * height);
        let (x, y) = (sx * SUBPIXEL as f32, sy * SUBPIXEL as f32);
        if !(x.abs() < FIXED_LIMIT && y.abs() < FIXED_LIMIT) {
            return Corner::SKIP;
        }
        let iw = 1.0 / clip.w;
        let (tx, ty) = (uv.x * texels[0] - 0.5, (1.0 - uv.y) * texels[1] - 0.5);
        Corner {
            fixed: [x.round() as i64, y.round() as i64],
            attr: Vec4::new(tx * iw, ty * iw, shade * iw, iw),
            ok: true,
        }
    }
}

/// Twice the signed area of `(a, b, p)`, exactly, in 1/256-pixel units.
#[inline]
pub(super) fn edge_fixed(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// The top-left rule: a pixel exactly on an edge belongs to the triangle only if the edge is a top
/// or a left edge, so that two triangles sharing it never both draw it.
#[inline]
pub(super) fn top_left_edge(from: [i64; 2], to: [i64; 2]) -> bool {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    (dy == 0 && dx < 0) || dy > 0
}

/// One row of the image and of the depth buffer.
pub(super) type Row<'a> = (&'a mut [[u8; 3]], &'a mut [f32]);

/// The rows of the image and depth buffer that one worker draws into: whole bands of
/// [`BAND_ROWS`] rows.
#[derive(Debug)]
pub(super) struct Rows<'a> {
    /// For every row of the image, its pixels and depths if this worker draws it.
    pub(super) rows: Vec<Option<Row<'a>>>,
    /// For every band, whether this worker draws it.
    pub(super) mine: Vec<bool>,
}

/// What every worker reads.
#[derive(Clone, Copy, Debug)]
pub(super) struct Scene<'a> {
    /// One per mesh vertex.
    pub(super) corners: &'a [Corner],
    /// The mesh's triangles, drawn in this order.
    pub(super) triangles: &'a [[u32; 3]],
    /// The texture in linear light.
    pub(super) texture: Sampler<'a>,
    /// The linear → sRGB table.
    pub(super) encode: &'a [u8; ENCODE_LEN],
    /// Image size.
    pub(super) width: u32,
    /// Image height.
    pub(super) height: u32,
}

/// `(⌊n / d⌋, n mod d)` for `d > 0`, exactly: an estimate through `inv_d ≈ 1 / d`, then corrected.
/// `|n| ≤ 2⁶¹` and `d ≥ 256` keep the estimate within a few units.
#[inline]
fn floor_div(n: i64, d: i64, inv_d: f64) -> (i64, i64) {
    let mut q = (n as f64 * inv_d) as i64;
    let mut r = n - q * d;
    while r < 0 {
        q -= 1;
        r += d;
    }
    while r >= d {
        q += 1;
        r -= d;
    }
    (q, r)
}

/// A sloped edge walked down the rows: where it crosses each row, exactly, in pixels from the
/// bounding box's first column.
///
/// With the edge function `e(i) = e₀ + s · i` along a row (bias for the top-left rule included),
/// the inside is `e(i) > 0`. For `s > 0` that is `i ≥ ⌊−e₀ / s⌋ + 1`; for `s < 0`, `i < −⌊−e₀ / |s|⌋`.
/// `−e₀` changes by a constant from row to row, so `⌊−e₀ / |s|⌋` and its remainder step by a
/// constant quotient and remainder, with a carry.
#[derive(Clone, Copy, Debug)]
struct Walk {
    /// `⌊−e₀ / d⌋` on the current row, and the remainder.
    quotient: i64,
    remainder: i64,
    /// `|s|`.
    d: i64,
    /// The change of `−e₀` per row, divided by `d`: quotient and remainder.
    step_quotient: i64,
    step_remainder: i64,
}

impl Walk {
    /// The walk of `edge` from row `y` (`dy` rows below the bounding box's first).
    #[inline]
    fn new(edge: &EdgeFn, dy: i64) -> Walk {
        let d = edge.step_x.abs();
        let (quotient, remainder) = floor_div(-edge.at(dy), d, edge.inv_d);
        let (step_quotient, step_remainder) = floor_div(-edge.step_y, d, edge.inv_d);
        Walk { quotient, remainder, d, step_quotient, step_remainder }
    }

    /// On to the next row.
    #[inline(always)]
    fn step(&mut self) {
        let remainder = self.remainder + self.step_remainder;
        let carry = i64::from(remainder >= self.d);
        self.quotient += self.step_quotient + carry;
        self.remainder = remainder - (self.d & -carry);
    }
}

/// One edge function of a triangle, oriented so that the inside is positive.
#[derive(Clone, Copy, Debug)]
struct EdgeFn {
    /// At the centre of the bounding box's first pixel, plus 1 for a top or left edge (a pixel
    /// exactly on it is inside): the inside is then `> 0`.
    at_origin: i64,
    /// Change per pixel right and per row down.
    step_x: i64,
    step_y: i64,
    /// `1 / |step_x|`, for [`floor_div`].
    inv_d: f64,
}

impl EdgeFn {
    /// At the first column of the bounding box, `dy` rows down (bias included).
    #[inline]
    fn at(&self, dy: i64) -> i64 {
        self.at_origin + self.step_y * dy
    }
}

/// The first pixel whose centre is at or right of (below) `f`, in 1/256 pixel.
#[inline]
fn first_pixel(f: i64) -> i64 {
    -((SUBPIXEL / 2 - f) >> 8)
}

/// The last pixel whose centre is at or left of (above) `f`.
#[inline]
fn last_pixel(f: i64) -> i64 {
    (f - SUBPIXEL / 2) >> 8
}

/// Draws every triangle of `scene`, in order, into the rows `rows` holds.
///
/// Each triangle is drawn in two parts, rows centred above its middle corner and the others: in
/// each, one edge bounds every row on the left and one on the right, walked down the rows. The third
/// edge adds nothing there: its line crosses the part's rows outside the triangle, except on the
/// row through the middle corner, where it meets the other short edge, and the two short edges run
/// the same way (both down or both up the screen), so they have the same top-left bias and agree
/// on every pixel of that row.
pub(super) fn draw(scene: &Scene<'_>, rows: &mut Rows<'_>) {
    let (width, height) = (i64::from(scene.width), i64::from(scene.height));
    let band_rows = i64::from(BAND_ROWS);
    let corner = |v: u32| scene.corners.get(v as usize).filter(|c| c.ok);
    for tri in scene.triangles {
        let (Some(a), Some(b), Some(c)) = (corner(tri[0]), corner(tri[1]), corner(tri[2])) else { continue };
        let f = [a.fixed, b.fixed, c.fixed];
        let mut y0 = first_pixel(f[0][1].min(f[1][1]).min(f[2][1])).max(0);
        let mut y1 = (last_pixel(f[0][1].max(f[1][1]).max(f[2][1])) + 1).min(height);
        if y0 >= y1 {
            continue;
        }
        // The bands the triangle reaches; none of them this worker's, nothing to do.
        if !rows.mine[(y0 / band_rows) as usize..=((y1 - 1) / band_rows) as usize].contains(&true) {
            continue;
        }
        let area = edge_fixed(f[0], f[1], f[2]);
        // Counter-clockwise in model space is clockwise on a y-down screen: negative area is the front.
        if area >= 0 {
            continue;
        }
        let x0 = first_pixel(f[0][0].min(f[1][0]).min(f[2][0])).max(0);
        let x1 = (last_pixel(f[0][0].max(f[1][0]).max(f[2][0])) + 1).min(width);
        if x0 >= x1 {
            continue;
        }
        let span = x1 - x0;
        // The edge functions' origin: the centre of the bounding box's first pixel.
        let y_origin = y0;
        let origin = [x0 * SUBPIXEL + SUBPIXEL / 2, y_origin * SUBPIXEL + SUBPIXEL / 2];
        // Edge k runs between the corners other than k.
        let ends = [(f[2], f[1]), (f[0], f[2]), (f[1], f[0])];
        let exact = ends.map(|(from, to)| edge_fixed(from, to, origin));
        let edges: [EdgeFn; 3] = std::array::from_fn(|k| {
            let (from, to) = ends[k];
            let step_x = -(to[1] - from[1]) * SUBPIXEL;
            EdgeFn {
                at_origin: exact[k] + i64::from(top_left_edge(from, to)),
                step_x,
                step_y: (to[0] - from[0]) * SUBPIXEL,
                inv_d: if step_x != 0 { 1.0 / step_x.abs() as f64 } else { 0.0 },
            }
        });
        // A horizontal edge limits the rows instead of the spans.
        for e in &edges {
            if e.step_x == 0 {
                let (q, _) = floor_div(-e.at_origin, e.step_y.abs(), 1.0 / e.step_y.abs() as f64);
                if e.step_y > 0 {
                    y0 = y0.max(y_origin + q + 1);
                } else {
                    y1 = y1.min(y_origin - q);
                }
            }
        }
        if y0 >= y1 {
            continue;
        }
        // Corners by height: the long edge joins the top and bottom ones, opposite the middle one;
        // the upper edge is opposite the bottom corner, the lower edge opposite the top one.
        let mut order = [0, 1, 2];
        order.sort_by_key(|&k| f[k][1]);
        let [top, mid, bottom] = order;
        let (long, upper, lower) = (edges[mid], edges[bottom], edges[top]);
        // The first row below or through the middle corner; the part above it uses the upper
        // edge, the part below the lower one (a horizontal edge has no part of its own).
        let mid_row = if upper.step_x == 0 {
            y0
        } else if lower.step_x == 0 {
            y1
        } else {
            first_pixel(f[mid][1]).clamp(y0, y1)
        };
        // Attributes as planes over the screen: their value at the bounding box's first pixel
        // (from the exact barycentrics there) and their change per pixel right and down.
        let inv_area = 1.0 / -(area as f64);
        let weight = |e: i64| (e as f64 * inv_area) as f32;
        let (l, lx, ly) = (exact.map(weight), edges.map(|e| weight(e.step_x)), edges.map(|e| weight(e.step_y)));
        let (pa, pb, pc) = (a.attr, b.attr, c.attr);
        let planes = Planes {
            q: pa * l[0] + pb * l[1] + pc * l[2],
            dqdx: pa * lx[0] + pb * lx[1] + pc * lx[2],
            dqdy: pa * ly[0] + pb * ly[1] + pc * ly[2],
        };
        let long_left = long.step_x > 0;
        let mut long_walk = Walk::new(&long, y0 - y_origin);
        let strip = Strip { planes: &planes, x0, y_origin, span };
        let mut run = |ys: Range<i64>, mut short: Walk| {
            let (left, right) = if long_left { (&mut long_walk, &mut short) } else { (&mut short, &mut long_walk) };
            strip.draw(scene, rows, ys, left, right);
        };
        if y0 < mid_row {
            run(y0..mid_row, Walk::new(&upper, y0 - y_origin));
        }
        if mid_row < y1 {
            run(mid_row..y1, Walk::new(&lower, mid_row - y_origin));
        }
    }
}

/// The attributes of a triangle as planes over the screen: at the bounding box's first pixel, and
/// their change per pixel right and per row down.
#[derive(Clone, Copy, Debug)]
struct Planes {
    q: Vec4,
    dqdx: Vec4,
    dqdy: Vec4,
}

/// Rows of one triangle between one left and one right edge.
#[derive(Clone, Copy, Debug)]
struct Strip<'p> {
    planes: &'p Planes,
    /// The bounding box's first column and first row.
    x0: i64,
    y_origin: i64,
    /// The bounding box's width: every span lies within `0..span` from `x0`.
    span: i64,
}

impl Strip<'_> {
    /// Draws the rows `ys`; `left` and `right` are the walks of the edges bounding them, on the first
    /// row, and are left on the row after the last.
    #[inline(never)]
    fn draw(&self, scene: &Scene<'_>, rows: &mut Rows<'_>, ys: Range<i64>, left: &mut Walk, right: &mut Walk) {
        let planes = *self.planes;
        for y in ys {
            let lo = (left.quotient + 1).max(0);
            let hi = (-right.quotient).min(self.span);
            left.step();
            right.step();
            if lo >= hi {
                continue;
            }
            let Some((pixels, depths)) = rows.rows.get_mut(y as usize).and_then(Option::as_mut) else { continue };
            let q = planes.q + planes.dqdy * (y - self.y_origin) as f32 + planes.dqdx * lo as f32;
            let (from_x, to_x) = ((self.x0 + lo) as usize, (self.x0 + hi) as usize);
            shade_span(scene, &mut depths[from_x..to_x], &mut pixels[from_x..to_x], q, planes.dqdx);
        }
    }
}

/// Depth-tests, samples, lights and writes one span; `q` is the attributes' value at its first
/// pixel, `dq` their change per pixel.
#[inline(always)]
fn shade_span(scene: &Scene<'_>, depth: &mut [f32], pixels: &mut [[u8; 3]], q: Vec4, dq: Vec4) {
    let (encode, texture) = (scene.encode, scene.texture);
    let mut fi = 0.0f32;
    for (d, px) in depth.iter_mut().zip(pixels.iter_mut()) {
        let qi = q + dq * fi;
        fi += 1.0;
        if qi.w > *d {
            *d = qi.w;
            let (texel, shade) = texture.sample(qi * (1.0 / qi.w));
            *px = encode_rgb(encode, texel * shade);
        }
    }
}

/// Linear light to 8-bit sRGB, three channels: each clamped to 0..=1 and scaled to the encode
/// table's 0..=65535, rounded to the nearest index by adding 2²³.
#[inline(always)]
fn encode_rgb(encode: &[u8; ENCODE_LEN], c: Vec4) -> [u8; 3] {
    // `c` is finite and ≥ 0 (a texel times a finite shade ≥ 0): glam's `max`/`min` then agree
    // on every target.
    let c = c.max(Vec4::ZERO).min(Vec4::ONE);
    let k = (c * ENCODE_MAX as f32 + Vec4::splat(MAGIC)).to_array();
    let index = |v: f32| (v.to_bits() & ENCODE_MAX as u32) as usize;
    [encode[index(k[0])], encode[index(k[1])], encode[index(k[2])]]
}

/// Entries in the linear → sRGB table.
pub(super) const ENCODE_LEN: usize = ENCODE_MAX as usize + 1;
