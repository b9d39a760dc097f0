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
        Corner { fixed: [round(x), round(y)], attr: Vec4::new(tx * iw, ty * iw, shade * iw, iw), ok: true }
    }
}

/// `x.round()` (half away from zero) for `|x| < 2²⁹`, without a call to libm: the truncation, and
/// one more away from zero if the fraction is a half or more (exact: below 2²³ the fraction is
/// exactly representable, above it `x` has none).
#[inline]
pub(super) fn round(x: f32) -> i64 {
    let t = x as i64;
    let fraction = x - t as f32;
    t + i64::from(fraction >= 0.5) - i64::from(fraction <= -0.5)
}

/// Twice the signed area of `(a, b, p)`, exactly, in 1/256-pixel units.
#[inline]
pub(super) fn edge_fixed(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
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

/// `(⌊n / d⌋, n mod d)` for `d > 0`, exactly: an estimate through `inv_d ≈ 1 / d`, then corrected
/// (a few steps at most while `|n / d| < 2⁵⁴`).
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
/// For the edge from `p` down to `q` (`dy = q.y − p.y > 0`, `dx = q.x − p.x`), the line function
/// `l(x, y) = dy · (x − p.x) − dx · (y − p.y)` is positive right of the line. Along a row, at pixel
/// `i` from the first column, `l = l₀ + 256 · dy · i`, so the first pixel with `l > 0` is
/// `⌊−l₀ / (256 · dy)⌋ + 1`; `−l₀` grows by `256 · dx` a row, so the quotient and remainder step by
/// a constant quotient and remainder, with a carry.
#[derive(Clone, Copy, Debug)]
struct Walk {
    /// `⌊−l₀ / d⌋` on the current row, and the remainder.
    quotient: i64,
    remainder: i64,
    /// `256 · dy`.
    d: i64,
    /// `256 · dx` divided by `d`: quotient and remainder.
    step_quotient: i64,
    step_remainder: i64,
}

impl Walk {
    /// The walk of the edge from `p` down to `q` (`q` strictly lower), from the row whose centre is
    /// `row_y`, with the bounding box's first column centred on `column_x` (1/256 pixel).
    #[inline]
    fn new(p: [i64; 2], q: [i64; 2], column_x: i64, row_y: i64) -> Walk {
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let d = dy * SUBPIXEL;
        let inv_d = 1.0 / d as f64;
        let l0 = dy * (column_x - p[0]) - dx * (row_y - p[1]);
        let (quotient, remainder) = floor_div(-l0, d, inv_d);
        // 1 / dy is 256 / d, exactly.
        let (step_quotient, step_remainder) = floor_div(dx, dy, inv_d * SUBPIXEL as f64);
        Walk { quotient, remainder, d, step_quotient, step_remainder: step_remainder * SUBPIXEL }
    }

    /// The first pixel right of the line on the current row (from the first column).
    #[inline(always)]
    fn first_right(&self) -> i64 {
        self.quotient + 1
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
/// row through the middle corner, where it meets the other short edge and agrees with it (both run
/// the same way round the triangle, so the fill rule treats them alike).
///
/// The fill rule is the per-pixel test's (`reference.rs`): edges taken round a front face (which
/// runs down its right edges and up its left ones, right along its top and left along its bottom),
/// a pixel centred exactly on an edge that runs down, or left, is inside. So a pixel on a right or a
/// bottom edge is inside, one on a left or a top edge is not, and of two triangles sharing an edge
/// exactly one draws it.
pub(super) fn draw(scene: &Scene<'_>, rows: &mut Rows<'_>) {
    let (width, height) = (i64::from(scene.width), i64::from(scene.height));
    let band_rows = i64::from(BAND_ROWS);
    let corner = |v: u32| scene.corners.get(v as usize).filter(|c| c.ok);
    for tri in scene.triangles {
        let (Some(a), Some(b), Some(c)) = (corner(tri[0]), corner(tri[1]), corner(tri[2])) else { continue };
        let area = edge_fixed(a.fixed, b.fixed, c.fixed);
        // Counter-clockwise in model space is clockwise on a y-down screen: negative area is the front.
        if area >= 0 {
            continue;
        }
        // Corners by height: top, middle, bottom.
        let (mut top, mut mid, mut bottom) = (a.fixed, b.fixed, c.fixed);
        if mid[1] < top[1] {
            (top, mid) = (mid, top);
        }
        if bottom[1] < mid[1] {
            (mid, bottom) = (bottom, mid);
            if mid[1] < top[1] {
                (top, mid) = (mid, top);
            }
        }
        // Rows centred at or below the top (strictly below a flat top), at or above the bottom.
        let flat_top = top[1] == mid[1];
        let y0 = first_pixel(top[1] + i64::from(flat_top)).max(0);
        let y1 = (last_pixel(bottom[1]) + 1).min(height);
        if y0 >= y1 {
            continue;
        }
        // The bands the triangle reaches; none of them this worker's, nothing to do.
        if !rows.mine[(y0 / band_rows) as usize..=((y1 - 1) / band_rows) as usize].contains(&true) {
            continue;
        }
        let x0 = first_pixel(a.fixed[0].min(b.fixed[0]).min(c.fixed[0])).max(0);
        let x1 = (last_pixel(a.fixed[0].max(b.fixed[0]).max(c.fixed[0])) + 1).min(width);
        if x0 >= x1 {
            continue;
        }
        let span = x1 - x0;
        let (column_x, row_y) = (x0 * SUBPIXEL + SUBPIXEL / 2, y0 * SUBPIXEL + SUBPIXEL / 2);
        // The long edge (top to bottom) bounds the rows on the left if the middle corner is right
        // of it; the short edges, upper (top to middle) and lower (middle to bottom), the other side.
        let long_left = edge_fixed(top, bottom, mid) < 0;
        // The first row centred at or below the middle corner (none for a flat bottom, whose
        // lower edge is horizontal: the upper edge bounds every row).
        let mid_row = if mid[1] == bottom[1] { y1 } else { first_pixel(mid[1]).clamp(y0, y1) };
        let strip = Strip { planes: Planes::new(a, b, c, area, [column_x, row_y]), x0, y0, span };
        let mut long = Walk::new(top, bottom, column_x, row_y);
        let mut run = |ys: Range<i64>, mut short: Walk| {
            let (left, right) = if long_left { (&mut long, &mut short) } else { (&mut short, &mut long) };
            strip.draw(scene, rows, ys, left, right);
        };
        if y0 < mid_row {
            run(y0..mid_row, Walk::new(top, mid, column_x, row_y));
        }
        if mid_row < y1 {
            run(mid_row..y1, Walk::new(mid, bottom, column_x, mid_row * SUBPIXEL + SUBPIXEL / 2));
        }
    }
}

/// The attributes of a triangle as planes over the screen: at the centre of the bounding box's
/// first pixel, and their change per pixel right and per row down.
#[derive(Clone, Copy, Debug)]
struct Planes {
    q: Vec4,
    dqdx: Vec4,
    dqdy: Vec4,
}

impl Planes {
    /// The planes through the attributes of `a`, `b` and `c` (`area` = `edge_fixed(a, b, c)`,
    /// not 0), evaluated from `origin` (1/256 pixel).
    #[inline]
    fn new(a: &Corner, b: &Corner, c: &Corner, area: i64, origin: [i64; 2]) -> Planes {
        let [dx1, dy1] = [b.fixed[0] - a.fixed[0], b.fixed[1] - a.fixed[1]];
        let [dx2, dy2] = [c.fixed[0] - a.fixed[0], c.fixed[1] - a.fixed[1]];
        // Per pixel: the corners are in 1/256 pixel.
        let inv = SUBPIXEL as f64 / area as f64;
        let coefficient = |v: i64| (v as f64 * inv) as f32;
        let (d1, d2) = (b.attr - a.attr, c.attr - a.attr);
        let dqdx = d1 * coefficient(dy2) + d2 * coefficient(-dy1);
        let dqdy = d1 * coefficient(-dx2) + d2 * coefficient(dx1);
        let to_pixels = 1.0 / SUBPIXEL as f32;
        let (ox, oy) = ((origin[0] - a.fixed[0]) as f32 * to_pixels, (origin[1] - a.fixed[1]) as f32 * to_pixels);
        Planes { q: a.attr + dqdx * ox + dqdy * oy, dqdx, dqdy }
    }
}

/// Rows of one triangle between one left and one right edge.
#[derive(Clone, Copy, Debug)]
struct Strip {
    planes: Planes,
    /// The bounding box's first column, and the row the planes start from.
    x0: i64,
    y0: i64,
    /// The bounding box's width: every span lies within `0..span` from `x0`.
    span: i64,
}

impl Strip {
    /// Draws the rows `ys`; `left` and `right` are the walks of the edges bounding them, on the first
    /// row, and are left on the row after the last.
    #[inline(never)]
    fn draw(&self, scene: &Scene<'_>, rows: &mut Rows<'_>, ys: Range<i64>, left: &mut Walk, right: &mut Walk) {
        let planes = self.planes;
        let d = planes.dqdx;
        let dq = [Vec4::splat(d.x), Vec4::splat(d.y), Vec4::splat(d.z), Vec4::splat(d.w)];
        for y in ys {
            let lo = left.first_right().max(0);
            let hi = right.first_right().min(self.span);
            left.step();
            right.step();
            if lo >= hi {
                continue;
            }
            let Some((pixels, depths)) = rows.rows.get_mut(y as usize).and_then(Option::as_mut) else { continue };
            let q = planes.q + planes.dqdy * (y - self.y0) as f32 + planes.dqdx * lo as f32;
            let (from_x, to_x) = ((self.x0 + lo) as usize, (self.x0 + hi) as usize);
            shade_span(scene, &mut depths[from_x..to_x], &mut pixels[from_x..to_x], q, &dq);
        }
    }
}

/// Depth-tests, samples, lights and writes one span; `q` is the attributes' value at its first
/// pixel, `dq` their change per pixel, each lane splatted (`dq[k]` is `dq.k` in every lane).
///
/// Four pixels at a time, a lane each: the perspective divide, the texel positions and the bilinear
/// weights times the shade (lanes past the span's end are computed and ignored); then per pixel
/// the depth test, the four texels and the encode. Each pixel's values are those of `q + dq · i`,
/// computed alike whatever lane it falls in.
#[inline(always)]
fn shade_span(scene: &Scene<'_>, depth: &mut [f32], pixels: &mut [[u8; 3]], q: Vec4, dq: &[Vec4; 4]) {
    let (encode, texture) = (scene.encode, scene.texture);
    let q = [Vec4::splat(q.x), Vec4::splat(q.y), Vec4::splat(q.z), Vec4::splat(q.w)];
    let mut i = Vec4::new(0.0, 1.0, 2.0, 3.0);
    for (depth, pixels) in depth.chunks_mut(4).zip(pixels.chunks_mut(4)) {
        let w = q[3] + dq[3] * i;
        let r = Vec4::ONE / w;
        let x = (q[0] + dq[0] * i) * r;
        let y = (q[1] + dq[1] * i) * r;
        let s = (q[2] + dq[2] * i) * r;
        i += Vec4::splat(4.0);
        // Finite and ≥ 0 (NaN to 0), and scaled to the encode table's 0..=65535.
        let s = Vec4::select(s.cmpeq(s), s, Vec4::ZERO).max(Vec4::ZERO) * ENCODE_MAX as f32;
        let s = s.min(Vec4::splat(f32::MAX));
        let at = texture.positions(x, y, s);
        let w = w.to_array();
        for (j, (d, px)) in depth.iter_mut().zip(pixels.iter_mut()).enumerate() {
            if w[j] > *d {
                *d = w[j];
                let weights = [at.weights[0][j], at.weights[1][j], at.weights[2][j], at.weights[3][j]];
                *px = encode_rgb(encode, texture.fetch(at.x0[j], at.y0[j], weights));
            }
        }
    }
}

/// Linear light, already scaled to the encode table's 0..=65535 (through the shade), to 8-bit sRGB,
/// three channels: each clamped to 65535 and rounded to the nearest index by adding 2²³.
#[inline(always)]
fn encode_rgb(encode: &[u8; ENCODE_LEN], c: Vec4) -> [u8; 3] {
    // `c` is ≥ 0 and not NaN (texels times finite weights ≥ 0, summed; at most +∞): glam's `min`
    // then agrees on every target.
    let k = (c.min(Vec4::splat(ENCODE_MAX as f32)) + Vec4::splat(MAGIC)).to_array();
    let index = |v: f32| (v.to_bits() & ENCODE_MAX as u32) as usize;
    [encode[index(k[0])], encode[index(k[1])], encode[index(k[2])]]
}

/// Entries in the linear → sRGB table.
pub(super) const ENCODE_LEN: usize = ENCODE_MAX as usize + 1;
