//! The texture decoded to linear light once, laid out for bilinear sampling.

use std::fmt;

use glam::Vec4;

use crate::color::float_tables;
use crate::texture::{Rect, Texture};

/// A texture in linear light, one `Vec4` (r, g, b, unused) per texel, with one more column and one
/// more row that repeat the last ones: the four texels of a bilinear sample are then always
/// `i`, `i + 1`, `i + stride`, `i + stride + 1`, clamped at the edges as the 8-bit texture would be.
#[derive(Clone, PartialEq)]
pub(super) struct LinearTexture {
    texels: Vec<Vec4>,
    stride: usize,
    /// Width and height as floats, and the largest texel coordinates.
    size: [f32; 2],
    max: [f32; 2],
}

impl fmt::Debug for LinearTexture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "LinearTexture({}x{})", self.size[0], self.size[1])
    }
}

impl LinearTexture {
    /// Decodes `texture` (sRGB) to linear light. An empty texture samples as white.
    pub(super) fn new(texture: &Texture) -> Self {
        let mut linear = LinearTexture { texels: Vec::new(), stride: 0, size: [0.0; 2], max: [0.0; 2] };
        linear.set(texture);
        linear
    }

    /// Replaces the texels with `texture`'s, reusing the allocation.
    pub(super) fn set(&mut self, texture: &Texture) {
        let (decode, _) = float_tables();
        self.texels.clear();
        let (w, h) = (texture.width() as usize, texture.height() as usize);
        if w == 0 || h == 0 {
            // A 1×1 white texture, padded: every sample is 1.0, as the old renderer gave.
            self.stride = 2;
            self.texels.resize(4, Vec4::ONE);
            self.size = [1.0; 2];
            self.max = [0.0; 2];
            return;
        }
        // The sampler reaches texels up to MAX_TEXEL + 1 only (a texture over 4 million texels
        // wide or tall is sampled up to there): those are all that is kept.
        let (kept_w, kept_h) = (w.min(MAX_TEXEL + 2), h.min(MAX_TEXEL + 2));
        self.stride = kept_w + 1;
        self.texels.reserve(self.stride * (kept_h + 1));
        for row in texture.pixels().chunks_exact(w).take(kept_h) {
            self.texels.extend(row[..kept_w].iter().map(|p| {
                Vec4::new(decode[usize::from(p[0])], decode[usize::from(p[1])], decode[usize::from(p[2])], 0.0)
            }));
            let last = self.texels[self.texels.len() - 1];
            self.texels.push(last);
        }
        let last_row = self.texels.len() - self.stride;
        self.texels.extend_from_within(last_row..);
        self.size = [w as f32, h as f32];
        self.max = [(w - 1).min(MAX_TEXEL) as f32, (h - 1).min(MAX_TEXEL) as f32];
    }

    /// Re-decodes the texels of `rect` from `texture`, which must be the same size as the texture
    /// last set (otherwise, or for an empty one, the whole texture is set again): the texels are then
    /// those [`LinearTexture::set`] would give, padding included.
    pub(super) fn update(&mut self, texture: &Texture, rect: Rect) {
        let (w, h) = (texture.width() as usize, texture.height() as usize);
        if w == 0 || h == 0 || self.size != [w as f32, h as f32] {
            self.set(texture);
            return;
        }
        let (decode, _) = float_tables();
        let (kept_w, kept_h) = (w.min(MAX_TEXEL + 2), h.min(MAX_TEXEL + 2));
        let (x0, y0) = ((rect.x as usize).min(kept_w), (rect.y as usize).min(kept_h));
        let x1 = (rect.x as usize).saturating_add(rect.width as usize).min(kept_w);
        let y1 = (rect.y as usize).saturating_add(rect.height as usize).min(kept_h);
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let pixels = texture.pixels();
        for y in y0..y1 {
            let (src, dst) = (&pixels[y * w + x0..y * w + x1], y * self.stride + x0);
            for (t, p) in self.texels[dst..dst + (x1 - x0)].iter_mut().zip(src) {
                *t = Vec4::new(decode[usize::from(p[0])], decode[usize::from(p[1])], decode[usize::from(p[2])], 0.0);
            }
            if x1 == kept_w {
                // The padding column repeats the last texel.
                self.texels[y * self.stride + kept_w] = self.texels[y * self.stride + kept_w - 1];
            }
        }
        if y1 == kept_h {
            // The padding row repeats the last row.
            let last = (kept_h - 1) * self.stride;
            self.texels.copy_within(last + x0..last + self.stride, kept_h * self.stride + x0);
        }
    }

    /// Width and height: texture coordinates times these, less ½, are texel positions.
    pub(super) fn size(&self) -> [f32; 2] {
        self.size
    }

    /// The texels and their layout, for a loop that samples many times.
    #[inline]
    pub(super) fn view(&self) -> Sampler<'_> {
        Sampler {
            texels: &self.texels,
            stride: u32::try_from(self.stride).expect("at most MAX_TEXEL + 3"),
            high: self.max,
        }
    }
}

/// A borrowed [`LinearTexture`] whose fields a sampling loop keeps in registers.
#[derive(Clone, Copy, Debug)]
pub(super) struct Sampler<'a> {
    texels: &'a [Vec4],
    stride: u32,
    /// The largest texel coordinates, `width − 1` and `height − 1`.
    high: [f32; 2],
}

/// 2²³: adding it to a float in `0..2²³` rounds it to an integer, which the low 23 bits of the
/// sum then hold.
pub(super) const MAGIC: f32 = (1u32 << 23) as f32;

/// 1.5 · 2²³: adding it to a float in `−2²²..2²²` rounds it to an integer, and the low 22 bits of
/// the sum hold it if it is not negative.
const FLOOR_MAGIC: f32 = (3u32 << 22) as f32;

/// The low 22 bits.
const TEXEL_MASK: u32 = (1 << 22) - 1;

/// The largest texel coordinate the sampler reaches: `FLOOR_MAGIC` rounds exactly below 2²².
const MAX_TEXEL: usize = (1 << 22) - 1;

impl Sampler<'_> {
    /// Four pixels' texel positions `(x, y)` (`(0, 0)` the centre of the top-left texel), one
    /// lane each, clamped to the texture and split into texels and bilinear weights, the weights
    /// multiplied by `scale`, for [`Sampler::fetch`].
    ///
    /// A position is clamped to the texture (NaN to 0: glam's `max` and `min` then agree on every
    /// target, and clamp infinities too; clamping the position also clamps `u` and `v` to 0..=1),
    /// then split into the texel `round(x − ½)` (the floor, except that an exact integer `x` may give
    /// `x − 1` with weight 1, the same sample to a rounding) and the weight, exactly.
    #[inline(always)]
    pub(super) fn positions(&self, x: Vec4, y: Vec4, scale: Vec4) -> Positions {
        let split = |v: Vec4, high: f32| {
            let v = Vec4::select(v.cmpeq(v), v, Vec4::ZERO).max(Vec4::ZERO).min(Vec4::splat(high));
            let rounded = (v - Vec4::splat(0.5)) + Vec4::splat(FLOOR_MAGIC);
            let weight = v - (rounded - Vec4::splat(FLOOR_MAGIC));
            (rounded.to_array().map(|r| r.to_bits() & TEXEL_MASK), weight)
        };
        let (x0, tx) = split(x, self.high[0]);
        let (y0, ty) = split(y, self.high[1]);
        let (sx, sy) = (Vec4::ONE - tx, Vec4::ONE - ty);
        let (top, bottom) = (sy * scale, ty * scale);
        let weights = [sx * top, tx * top, sx * bottom, tx * bottom].map(|w| w.to_array());
        Positions { x0, y0, weights }
    }

    /// The bilinear sample in linear light at texel `(x0, y0)` with weights (top-left, top-right,
    /// bottom-left, bottom-right) from [`Sampler::positions`]. The lane `w` is meaningless.
    #[inline(always)]
    pub(super) fn fetch(&self, x0: u32, y0: u32, weights: [f32; 4]) -> Vec4 {
        // A `u32` stride: `stride + 2` cannot wrap, so one range check covers the four texels.
        let stride = self.stride as usize;
        let i = y0 as usize * stride + x0 as usize;
        let quad = &self.texels[i..i + stride + 2];
        let w = weights.map(Vec4::splat);
        (quad[0] * w[0] + quad[1] * w[1]) + (quad[stride] * w[2] + quad[stride + 1] * w[3])
    }
}

/// Four pixels' texels and bilinear weights, from [`Sampler::positions`].
#[derive(Clone, Copy, Debug)]
pub(super) struct Positions {
    pub(super) x0: [u32; 4],
    pub(super) y0: [u32; 4],
    /// Per corner (top-left, top-right, bottom-left, bottom-right), per lane.
    pub(super) weights: [[f32; 4]; 4],
}
