//! Building a PERI's ratio image from a neutral and an expressive image of the same face, aligned to
//! the model's texture space: the paper's five steps.
//!
//! 1. **Select** the region (`BuildRegion::rect`), a little larger than the feature.
//! 2. **Copy** the parts that geometry already moves (the lips, for a dimple) from the expressive
//!    image into the neutral one, so their ratio is exactly 1 (`BuildRegion::keep`).
//! 3. **Copy the border ring** the same way, so the ratio fades to exactly 1 at the edge and the PERI
//!    never shows as a patch (`BuildRegion::ring`).
//! 4. **Smooth the seams** those copies leave: every neutral pixel within two pixels of a copied one
//!    becomes the 5×5 Gaussian of its neighbourhood. Copied pixels are never changed, so they keep
//!    ratio 1.
//! 5. **Divide** luminance: `R = Y(expressive) / Y(modified neutral)`, in linear light, with a floor
//!    under the neutral luminance so that dark pixels do not blow up, clamped to 1/8..=8.

use super::PeriError;
use super::ratio::RatioImage;
use crate::color::{decode, luminance};
use crate::texture::{Rect, Texture};

/// The smallest neutral luminance divided by (linear light): below it, noise would dominate.
pub const LUMINANCE_FLOOR: f32 = 0.002;

/// What to build from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BuildRegion {
    /// The PERI's rectangle in texture space.
    pub rect: Rect,
    /// Parts inside it that the mesh deformation shows (lips, eyes): copied, ratio 1.
    pub keep: Vec<Rect>,
    /// Width of the border ring copied from the expressive image, in pixels (at least 1).
    pub ring: u32,
}

/// The 5×5 binomial kernel, an integer approximation of a Gaussian with σ ≈ 1 (weights sum to 256).
const KERNEL: [u32; 5] = [1, 4, 6, 4, 1];

/// Builds the ratio image of `region` from aligned neutral and expressive textures.
pub fn build_ratio(neutral: &Texture, expressive: &Texture, region: &BuildRegion) -> Result<RatioImage, PeriError> {
    let size = (neutral.width(), neutral.height());
    if size != (expressive.width(), expressive.height()) {
        return Err(PeriError::ImageSizes { neutral: size, expressive: (expressive.width(), expressive.height()) });
    }
    let r = region.rect;
    for rect in std::iter::once(&r).chain(&region.keep) {
        if !rect.fits(size.0, size.1) {
            return Err(PeriError::RectOutside { rect: *rect, size });
        }
    }
    let (w, h) = (r.width as usize, r.height as usize);
    let ring = region.ring.max(1);
    // Steps 1–3, in linear light over the region: which pixels are copied, and the modified neutral.
    let mut copied = vec![false; w * h];
    let mut neutral_lin = vec![[0f32; 3]; w * h];
    let mut expressive_lin = vec![[0f32; 3]; w * h];
    for j in 0..h {
        for i in 0..w {
            let (x, y) = (r.x + i as u32, r.y + j as u32);
            let k = j * w + i;
            let on_ring =
                (i as u32) < ring || (j as u32) < ring || (w - 1 - i) < ring as usize || (h - 1 - j) < ring as usize;
            let keep = region.keep.iter().any(|k| k.contains(x, y));
            copied[k] = on_ring || keep;
            expressive_lin[k] = expressive.get(x, y).map(decode);
            neutral_lin[k] = if copied[k] { expressive_lin[k] } else { neutral.get(x, y).map(decode) };
        }
    }
    // Step 4: Gaussian on the neutral side of every seam, from a snapshot, clamped to the region.
    let snapshot = neutral_lin.clone();
    for j in 0..h {
        for i in 0..w {
            let k = j * w + i;
            if copied[k] || !near_copied(&copied, w, h, i, j) {
                continue;
            }
            let mut acc = [0f32; 3];
            for (dj, wj) in KERNEL.iter().enumerate() {
                for (di, wi) in KERNEL.iter().enumerate() {
                    let ii = (i + di).saturating_sub(2).min(w - 1);
                    let jj = (j + dj).saturating_sub(2).min(h - 1);
                    let p = snapshot[jj * w + ii];
                    let weight = (wi * wj) as f32 / 256.0;
                    for c in 0..3 {
                        acc[c] += weight * p[c];
                    }
                }
            }
            neutral_lin[k] = acc;
        }
    }
    // Step 5: the luminance ratio. Copied pixels are equal on both sides, so exactly 1.
    let ratios: Vec<f32> = neutral_lin
        .iter()
        .zip(&expressive_lin)
        .zip(&copied)
        .map(|((n, e), &c)| if c { 1.0 } else { luminance(*e) / luminance(*n).max(LUMINANCE_FLOOR) })
        .map(|v| v.max(f32::MIN_POSITIVE))
        .collect();
    RatioImage::from_ratios(r.width, r.height, &ratios)
}

fn near_copied(copied: &[bool], w: usize, h: usize, i: usize, j: usize) -> bool {
    let (i0, i1) = (i.saturating_sub(2), (i + 2).min(w - 1));
    let (j0, j1) = (j.saturating_sub(2), (j + 2).min(h - 1));
    (j0..=j1).any(|jj| (i0..=i1).any(|ii| copied[jj * w + ii]))
}
