//! Aligning a photograph to a face's texture space, the step before the builder: a **piecewise
//! affine warp** through corresponding points (landmarks found on the photo, and where the same
//! landmarks lie in the texture), triangle by triangle, sampled bilinearly in linear light.
//!
//! The triangles are given by the caller (for MediaPipe's 468 landmarks, the canonical face mesh's
//! own triangles), so the warp needs no triangulation of its own. Each destination pixel whose
//! centre lies in a triangle takes the photo at the same barycentric place in that triangle's photo
//! corners; pixels no triangle covers are left as they are and reported, so the builder can be told
//! to keep them.

use crate::color::{decode, encode};
use crate::texture::Texture;

/// A warped image and which of its pixels the warp wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Warped {
    /// The destination, `dst_size`, with the photo drawn into the covered pixels.
    pub image: Texture,
    /// Row-major: whether a triangle covered the pixel.
    pub covered: Vec<bool>,
}

/// What is wrong with a warp's inputs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WarpError {
    /// The two point lists differ in length.
    PointCounts {
        /// Photo points.
        src: usize,
        /// Texture points.
        dst: usize,
    },
    /// A triangle names a point the lists do not have.
    PointOutOfRange {
        /// The triangle's index.
        triangle: usize,
        /// The point it names.
        point: u32,
    },
}

impl std::fmt::Display for WarpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WarpError::PointCounts { src, dst } => {
                write!(f, "expected as many texture points as photo points, found {dst} and {src}")
            }
            WarpError::PointOutOfRange { triangle, point } => {
                write!(f, "triangle {triangle} names point {point}, which is not in the point lists")
            }
        }
    }
}

impl std::error::Error for WarpError {}

/// Warps `photo` into an image of `dst_size` (drawn over `base`, or a black image if `None`):
/// triangle `t` of `triangles` maps `src[t[k]]` (photo pixels) onto `dst[t[k]]` (destination
/// pixels), both with `(0, 0)` the top-left corner of the top-left pixel.
pub fn warp(
    photo: &Texture,
    src: &[[f32; 2]],
    dst: &[[f32; 2]],
    triangles: &[[u32; 3]],
    dst_size: (u32, u32),
    base: Option<&Texture>,
) -> Result<Warped, WarpError> {
    if src.len() != dst.len() {
        return Err(WarpError::PointCounts { src: src.len(), dst: dst.len() });
    }
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&point) = tri.iter().find(|&&i| i as usize >= src.len()) {
            return Err(WarpError::PointOutOfRange { triangle: t, point });
        }
    }
    let (w, h) = dst_size;
    let mut image = match base {
        Some(b) if (b.width(), b.height()) == dst_size => b.clone(),
        _ => Texture::filled(w, h, [0, 0, 0]),
    };
    let mut covered = vec![false; w as usize * h as usize];
    for tri in triangles {
        let [a, b, c] = tri.map(|i| dst[i as usize]);
        let [pa, pb, pc] = tri.map(|i| src[i as usize]);
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-9 || !area.is_finite() {
            continue;
        }
        let lo = |k: usize| a[k].min(b[k]).min(c[k]).floor().max(0.0);
        let hi = |k: usize, n: u32| a[k].max(b[k]).max(c[k]).ceil().min(n as f32);
        let (x0, x1, y0, y1) = (lo(0) as u32, hi(0, w) as u32, lo(1) as u32, hi(1, h) as u32);
        for y in y0..y1 {
            for x in x0..x1 {
                let p = [x as f32 + 0.5, y as f32 + 0.5];
                // Barycentric weights of p; a small slack keeps shared edges from leaving gaps.
                let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (p[1] - a[1]) * (c[0] - a[0])) / area;
                let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])) / area;
                let l0 = 1.0 - l1 - l2;
                const SLACK: f32 = -1e-5;
                if l0 < SLACK || l1 < SLACK || l2 < SLACK {
                    continue;
                }
                let k = y as usize * w as usize + x as usize;
                if covered[k] {
                    continue;
                }
                let s = [l0 * pa[0] + l1 * pb[0] + l2 * pc[0], l0 * pa[1] + l1 * pb[1] + l2 * pc[1]];
                image.set(x, y, sample(photo, s));
                covered[k] = true;
            }
        }
    }
    Ok(Warped { image, covered })
}

/// Bilinear sample of `photo` at pixel coordinates `s` (pixel centres at +0.5), in linear light,
/// clamped to the edge.
fn sample(photo: &Texture, s: [f32; 2]) -> [u8; 3] {
    let (w, h) = (photo.width(), photo.height());
    if w == 0 || h == 0 {
        return [0; 3];
    }
    let x = (s[0] - 0.5).clamp(0.0, (w - 1) as f32);
    let y = (s[1] - 0.5).clamp(0.0, (h - 1) as f32);
    let (x0, y0) = (x as u32, y as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (tx, ty) = (x - x0 as f32, y - y0 as f32);
    let px = |x: u32, y: u32| photo.get(x, y).map(decode);
    let (p00, p10, p01, p11) = (px(x0, y0), px(x1, y0), px(x0, y1), px(x1, y1));
    std::array::from_fn(|k| {
        let top = p00[k] + (p10[k] - p00[k]) * tx;
        let bottom = p01[k] + (p11[k] - p01[k]) * tx;
        encode(top + (bottom - top) * ty)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(w: u32, h: u32) -> Texture {
        let mut t = Texture::filled(w, h, [0, 0, 0]);
        for y in 0..h {
            for x in 0..w {
                t.set(x, y, [(x * 255 / (w - 1)) as u8, (y * 255 / (h - 1)) as u8, 128]);
            }
        }
        t
    }

    /// Two triangles covering a square.
    const SQUARE: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];

    #[test]
    fn the_identity_warp_copies_the_photo() {
        let photo = gradient(32, 24);
        let corners = [[0.0, 0.0], [32.0, 0.0], [32.0, 24.0], [0.0, 24.0]];
        let out = warp(&photo, &corners, &corners, &SQUARE, (32, 24), None).unwrap();
        assert!(out.covered.iter().all(|&c| c), "the two triangles cover every pixel, shared edge included");
        assert_eq!(out.image, photo);
    }

    #[test]
    fn a_scaled_warp_maps_points_onto_their_partners() {
        let photo = gradient(64, 64);
        let src = [[0.0, 0.0], [64.0, 0.0], [64.0, 64.0], [0.0, 64.0]];
        // Into the right half of a 64 × 32 image, squeezed: photo pixel (x, y) lands at (32 + x/2, y/2).
        let dst = [[32.0, 0.0], [64.0, 0.0], [64.0, 32.0], [32.0, 32.0]];
        let base = Texture::filled(64, 32, [9, 9, 9]);
        let out = warp(&photo, &src, &dst, &SQUARE, (64, 32), Some(&base)).unwrap();
        assert_eq!(out.image.get(3, 3), [9, 9, 9], "left half untouched");
        assert!(!out.covered[3 * 64 + 3] && out.covered[3 * 64 + 40]);
        // Destination pixel (48, 16) centre (48.5, 16.5) is photo point (33, 33): between pixels 32 and 33.
        let p = out.image.get(48, 16);
        let q = photo.get(32, 32);
        assert!(p[0].abs_diff(q[0]) <= 4 && p[1].abs_diff(q[1]) <= 4, "{p:?} vs {q:?}");
    }

    #[test]
    fn bad_inputs_are_refused() {
        let photo = gradient(4, 4);
        assert_eq!(
            warp(&photo, &[[0.0; 2]; 3], &[[0.0; 2]; 4], &[], (4, 4), None),
            Err(WarpError::PointCounts { src: 3, dst: 4 })
        );
        assert_eq!(
            warp(&photo, &[[0.0; 2]; 3], &[[0.0; 2]; 3], &[[0, 1, 7]], (4, 4), None),
            Err(WarpError::PointOutOfRange { triangle: 0, point: 7 })
        );
    }
}
