//! Placing a PERI on another face's texture by its anchor feature points.
//!
//! A PERI is built in one texture space; each of its anchors says where a feature point lies there
//! (the dimple: 8.3 and 2.4; the forehead: 4.1–4.6). A face model knows where the same feature
//! points lie in its own texture. The map between the two is fitted — an affine map by least squares
//! from three or more anchors, a similarity (rotation, uniform scale, shift) from two — and the ratio
//! image is resampled through it, so one PERI library serves many face models without hand placement.

use fap_codec::FeaturePoint;

use super::ratio::{MAX_LOG, RatioImage};
use super::{Peri, PeriError};
use crate::texture::Rect;

/// A feature point and where it lies in a texture, in pixels (`(0, 0)` is the top-left corner of
/// the top-left pixel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// The MPEG-4 feature point.
    pub point: FeaturePoint,
    /// Its position in texture pixels.
    pub at: [f32; 2],
}

/// `x' = m[0]·x + m[1]·y + m[2]`, `y' = m[3]·x + m[4]·y + m[5]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine(pub [f32; 6]);

impl Affine {
    /// Maps a point.
    pub fn apply(&self, [x, y]: [f32; 2]) -> [f32; 2] {
        let m = self.0;
        [m[0] * x + m[1] * y + m[2], m[3] * x + m[4] * y + m[5]]
    }

    /// The inverse map, if the map is not degenerate.
    pub fn inverse(&self) -> Option<Affine> {
        let [a, b, c, d, e, f] = self.0.map(f64::from);
        let det = a * e - b * d;
        if det.abs() < 1e-12 {
            return None;
        }
        let (ia, ib, id, ie) = (e / det, -b / det, -d / det, a / det);
        Some(Affine([ia, ib, -(ia * c + ib * f), id, ie, -(id * c + ie * f)].map(|v| v as f32)))
    }

    /// The map taking `from` points onto `to` points: least-squares affine from three or more
    /// pairs, similarity from two. `None` when the points are too few, collinear or coincident.
    pub fn fit(from: &[[f32; 2]], to: &[[f32; 2]]) -> Option<Affine> {
        match from.len().min(to.len()) {
            0 | 1 => None,
            2 => similarity(from[0], from[1], to[0], to[1]),
            _ => least_squares(from, to),
        }
    }
}

fn similarity(p0: [f32; 2], p1: [f32; 2], q0: [f32; 2], q1: [f32; 2]) -> Option<Affine> {
    let (dx, dy) = (f64::from(p1[0] - p0[0]), f64::from(p1[1] - p0[1]));
    let (ex, ey) = (f64::from(q1[0] - q0[0]), f64::from(q1[1] - q0[1]));
    let n = dx * dx + dy * dy;
    if n < 1e-12 {
        return None;
    }
    // q = s·R·p + t with s·R = [[a, −b], [b, a]].
    let a = (dx * ex + dy * ey) / n;
    let b = (dx * ey - dy * ex) / n;
    let tx = f64::from(q0[0]) - (a * f64::from(p0[0]) - b * f64::from(p0[1]));
    let ty = f64::from(q0[1]) - (b * f64::from(p0[0]) + a * f64::from(p0[1]));
    Some(Affine([a, -b, tx, b, a, ty].map(|v| v as f32)))
}

fn least_squares(from: &[[f32; 2]], to: &[[f32; 2]]) -> Option<Affine> {
    // Normal equations: (AᵀA) m = Aᵀb with rows [x, y, 1], once per output coordinate.
    let mut ata = [[0f64; 3]; 3];
    let mut atb = [[0f64; 3]; 2];
    for (p, q) in from.iter().zip(to) {
        let row = [f64::from(p[0]), f64::from(p[1]), 1.0];
        for i in 0..3 {
            for j in 0..3 {
                ata[i][j] += row[i] * row[j];
            }
            atb[0][i] += row[i] * f64::from(q[0]);
            atb[1][i] += row[i] * f64::from(q[1]);
        }
    }
    let inv = invert3(ata)?;
    let solve = |b: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| (0..3).map(|j| inv[i][j] * b[j]).sum()) };
    let (mx, my) = (solve(atb[0]), solve(atb[1]));
    Some(Affine([mx[0], mx[1], mx[2], my[0], my[1], my[2]].map(|v| v as f32)))
}

fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    // Collinear points make AᵀA singular; scale the test by its size so pixel units do not matter.
    let scale = m[0][0].abs().max(m[1][1].abs()).max(1.0);
    if det.abs() < 1e-9 * scale * scale {
        return None;
    }
    let c = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let adj = [
        [c(1, 2, 1, 2), -c(0, 2, 1, 2), c(0, 1, 1, 2)],
        [-c(1, 2, 0, 2), c(0, 2, 0, 2), -c(0, 1, 0, 2)],
        [c(1, 2, 0, 1), -c(0, 2, 0, 1), c(0, 1, 0, 1)],
    ];
    Some(adj.map(|row| row.map(|v| v / det)))
}

/// Why a PERI could not be placed.
#[derive(Clone, Debug, PartialEq)]
pub enum PlacementError {
    /// The target lacks this anchor's feature point.
    MissingPoint(FeaturePoint),
    /// Fewer than two shared anchors, or anchors on one line.
    Degenerate,
    /// The placed rectangle falls outside the target texture.
    Outside,
    /// The resampled ratio image could not be made.
    Peri(PeriError),
}

impl std::fmt::Display for PlacementError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlacementError::MissingPoint(p) => write!(f, "the target face has no feature point {p}"),
            PlacementError::Degenerate => write!(f, "expected two or more anchors not on one line"),
            PlacementError::Outside => write!(f, "the placed PERI falls outside the target texture"),
            PlacementError::Peri(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PlacementError {}

impl Peri {
    /// This PERI placed on a texture of `size` whose feature points are `target(point)`: `anchors`
    /// say where those points lie in this PERI's own texture space. The ratio image is resampled
    /// bilinearly in log space; the result covers the bounding box of the mapped rectangle (clipped
    /// to the texture), with ratio 1 where it falls outside the source.
    pub fn placed(
        &self,
        anchors: &[Anchor],
        target: impl Fn(FeaturePoint) -> Option<[f32; 2]>,
        size: (u32, u32),
    ) -> Result<Peri, PlacementError> {
        let mut from = Vec::with_capacity(anchors.len());
        let mut to = Vec::with_capacity(anchors.len());
        for a in anchors {
            from.push(a.at);
            to.push(target(a.point).ok_or(PlacementError::MissingPoint(a.point))?);
        }
        let map = Affine::fit(&from, &to).ok_or(PlacementError::Degenerate)?;
        let back = map.inverse().ok_or(PlacementError::Degenerate)?;
        let r = self.rect;
        let corners = [[r.x, r.y], [r.x + r.width, r.y], [r.x, r.y + r.height], [r.x + r.width, r.y + r.height]]
            .map(|[x, y]| map.apply([x as f32, y as f32]));
        let lo = |k: usize| corners.iter().map(|c| c[k]).fold(f32::INFINITY, f32::min).floor().max(0.0);
        let hi =
            |k: usize, max: u32| corners.iter().map(|c| c[k]).fold(f32::NEG_INFINITY, f32::max).ceil().min(max as f32);
        let (x0, y0, x1, y1) = (lo(0), lo(1), hi(0, size.0), hi(1, size.1));
        if !(x1 > x0 && y1 > y0) {
            return Err(PlacementError::Outside);
        }
        let rect = Rect::new(x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32);
        let resample = |img: &RatioImage| -> Result<RatioImage, PeriError> {
            let mut logs = Vec::with_capacity(rect.area());
            for j in 0..rect.height {
                for i in 0..rect.width {
                    let centre = [(rect.x + i) as f32 + 0.5, (rect.y + j) as f32 + 0.5];
                    let [u, v] = back.apply(centre);
                    logs.push(sample_log(img, u - r.x as f32 - 0.5, v - r.y as f32 - 0.5));
                }
            }
            RatioImage::from_logs(rect.width, rect.height, logs)
        };
        let front = resample(&self.front).map_err(PlacementError::Peri)?;
        let side = self.side.as_ref().map(resample).transpose().map_err(PlacementError::Peri)?;
        Peri::new(&self.name, rect, front, side, self.driving.clone(), self.fmax).map_err(PlacementError::Peri)
    }
}

/// Bilinear in log space at pixel coordinates `(u, v)` of `img` (pixel centres at integers);
/// outside the image the ratio is 1.
fn sample_log(img: &RatioImage, u: f32, v: f32) -> i16 {
    let (w, h) = (img.width() as i64, img.height() as i64);
    if !(u > -1.0 && v > -1.0 && u < w as f32 && v < h as f32) {
        return 0;
    }
    let (fu, fv) = (u.floor(), v.floor());
    let (tu, tv) = (u - fu, v - fv);
    let at = |x: i64, y: i64| -> f32 {
        if x < 0 || y < 0 || x >= w || y >= h { 0.0 } else { f32::from(img.logs()[(y * w + x) as usize]) }
    };
    let (x, y) = (fu as i64, fv as i64);
    let top = at(x, y) * (1.0 - tu) + at(x + 1, y) * tu;
    let bottom = at(x, y + 1) * (1.0 - tu) + at(x + 1, y + 1) * tu;
    let l = top * (1.0 - tv) + bottom * tv;
    l.round().clamp(-f32::from(MAX_LOG), f32::from(MAX_LOG)) as i16
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::peri::DrivingFap;

    fn gradient_peri(rect: Rect) -> Peri {
        let ratios: Vec<f32> =
            (0..rect.area()).map(|k| 0.5 + (k as u32 % rect.width) as f32 / rect.width as f32).collect();
        let front = RatioImage::from_ratios(rect.width, rect.height, &ratios).unwrap();
        Peri::new("dimple_l", rect, front, None, vec![DrivingFap { fap: 53, sign: 1.0 }], 100.0).unwrap()
    }

    fn anchors(points: &[[f32; 2]]) -> Vec<Anchor> {
        points.iter().enumerate().map(|(i, &at)| Anchor { point: FeaturePoint::new(8, i as u8 + 1), at }).collect()
    }

    #[test]
    fn the_same_anchors_place_a_peri_where_it_was() {
        let peri = gradient_peri(Rect::new(20, 30, 16, 12));
        let a = anchors(&[[20.0, 30.0], [36.0, 30.0], [20.0, 42.0]]);
        let placed = peri.placed(&a, |p| a.iter().find(|x| x.point == p).map(|x| x.at), (64, 64)).unwrap();
        assert_eq!(placed.rect, peri.rect);
        assert_eq!(placed.front, peri.front);
    }

    #[test]
    fn a_larger_face_gets_a_scaled_and_shifted_peri() {
        let peri = gradient_peri(Rect::new(10, 10, 20, 20));
        let a = anchors(&[[10.0, 10.0], [30.0, 10.0], [10.0, 30.0], [30.0, 30.0]]);
        let target = |p: FeaturePoint| {
            let k = a.iter().position(|x| x.point == p)?;
            let [x, y] = a[k].at;
            Some([100.0 + 2.0 * (x - 10.0), 50.0 + 2.0 * (y - 10.0)])
        };
        let placed = peri.placed(&a, target, (256, 256)).unwrap();
        assert_eq!(placed.rect, Rect::new(100, 50, 40, 40));
        // The left edge stays dark, the right edge bright, as in the source.
        let (l, r) = (placed.front.ratio(1, 20), placed.front.ratio(38, 20));
        assert!((l - peri.front.ratio(0, 10)).abs() < 0.03, "{l}");
        assert!((r - peri.front.ratio(19, 10)).abs() < 0.03, "{r}");
    }

    #[test]
    fn two_anchors_fit_a_similarity() {
        let m = Affine::fit(&[[0.0, 0.0], [10.0, 0.0]], &[[5.0, 5.0], [5.0, 25.0]]).unwrap();
        let p = m.apply([10.0, 10.0]);
        assert!((p[0] + 15.0).abs() < 1e-4 && (p[1] - 25.0).abs() < 1e-4, "{p:?}");
        let back = m.inverse().unwrap().apply(p);
        assert!((back[0] - 10.0).abs() < 1e-4 && (back[1] - 10.0).abs() < 1e-4);
    }

    #[test]
    fn missing_or_degenerate_anchors_are_errors() {
        let peri = gradient_peri(Rect::new(0, 0, 8, 8));
        let a = anchors(&[[0.0, 0.0], [4.0, 4.0], [8.0, 8.0]]);
        let same = |p: FeaturePoint| a.iter().find(|x| x.point == p).map(|x| x.at);
        assert_eq!(peri.placed(&a, same, (16, 16)), Err(PlacementError::Degenerate));
        assert_eq!(peri.placed(&a[..1], same, (16, 16)), Err(PlacementError::Degenerate));
        let missing = peri.placed(&a, |p| if p.index == 2 { None } else { same(p) }, (16, 16));
        assert_eq!(missing, Err(PlacementError::MissingPoint(FeaturePoint::new(8, 2))));
        let b = anchors(&[[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]]);
        let far_b = |p: FeaturePoint| b.iter().find(|x| x.point == p).map(|x| [x.at[0] + 1000.0, x.at[1]]);
        assert_eq!(peri.placed(&b, far_b, (16, 16)), Err(PlacementError::Outside));
    }
}
