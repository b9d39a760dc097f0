//! Where a face's texture holds MediaPipe's landmarks. A plain texture is one photograph (one
//! [`View`]); a scan's texture may be an atlas of several cameras' photographs, each a view with its
//! own complete set of landmarks, found on that photograph itself.

use std::collections::BTreeMap;
use std::path::Path;

use fap_codec::FeaturePoint;
use peri_engine::{Rect, Texture};

use crate::LANDMARKS;
use crate::specs::{Layout, Side, Spec, marks};

/// One photograph in a face's texture.
#[derive(Clone, Debug)]
pub struct View {
    /// The part of the texture it occupies, pixels.
    pub area: Rect,
    /// The 468 landmarks' positions in the texture, pixels.
    pub points: Vec<[f32; 2]>,
}

impl View {
    /// Reads a landmark file of `tools/assets/landmarks.py --image` (its `landmarks`, in the texture's
    /// pixels, and its `crop`: the view's area; the whole texture without one).
    pub fn read(path: &Path, texture: (u32, u32)) -> Result<View, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        View::parse(&text, texture).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// [`View::read`] on a file's text.
    pub fn parse(text: &str, texture: (u32, u32)) -> Result<View, String> {
        let doc: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let points = crate::points_of(&doc["landmarks"])?;
        let area = match doc.get("crop") {
            None => Rect::new(0, 0, texture.0, texture.1),
            Some(c) => {
                let v: Vec<u32> = c
                    .as_array()
                    .map(|a| a.iter().filter_map(|n| n.as_u64()).map(|n| n as u32).collect())
                    .unwrap_or_default();
                let r = match v.as_slice() {
                    [x, y, w, h] => Rect::new(*x, *y, *w, *h),
                    _ => return Err("crop: expected [x, y, width, height]".into()),
                };
                if !r.fits(texture.0, texture.1) {
                    return Err(format!("crop {r} is not inside the {}×{} texture", texture.0, texture.1));
                }
                r
            }
        };
        Ok(View { area, points })
    }

    /// The width (pixels) of the face's left eye (`left`) or right eye, corner to corner.
    pub fn eye_width(&self, left: bool) -> f32 {
        let (o, i) = if left { marks::CORNERS_L } else { marks::CORNERS_R };
        dist(self.points[o], self.points[i])
    }

    /// The side of the face this view sees best: the one whose eye is widest in it.
    pub fn near_side(&self) -> Side {
        if self.eye_width(true) >= self.eye_width(false) { Side::Left } else { Side::Right }
    }

    fn contains(&self, p: [f32; 2]) -> bool {
        let a = self.area;
        p[0] >= a.x as f32 && p[1] >= a.y as f32 && p[0] < (a.x + a.width) as f32 && p[1] < (a.y + a.height) as f32
    }
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// A face's texture, its views, and its feature points there.
#[derive(Clone, Debug)]
pub struct Target {
    /// The texture (its size; its pixels show where the warp leaves a gap, and forehead furrows are
    /// painted on it).
    pub texture: Texture,
    /// Its photographs: one, or one per camera of an atlas.
    pub views: Vec<View>,
    /// Feature point → its position in the texture, pixels.
    pub feature_points: BTreeMap<FeaturePoint, [f32; 2]>,
}

impl Target {
    /// Checks the views' landmark counts.
    pub fn check(&self) -> Result<(), String> {
        match self.views.iter().position(|v| v.points.len() != LANDMARKS) {
            Some(i) => {
                Err(format!("view {i} has {} landmark points, expected {LANDMARKS}", self.views[i].points.len()))
            }
            None if self.views.is_empty() => Err("the target has no views".into()),
            None => Ok(()),
        }
    }

    /// The PERIs to build for `spec`: `(name, view index)`. A side's region is built on the view that
    /// sees that side best; a middle region once on a single view, or once per view (`NAME_l`,
    /// `NAME_r` by the side each view sees best) on an atlas.
    pub fn placements(&self, spec: &Spec) -> Vec<(String, usize)> {
        let best = |left: bool| {
            (0..self.views.len())
                .max_by(|&a, &b| self.views[a].eye_width(left).total_cmp(&self.views[b].eye_width(left)))
                .unwrap_or(0)
        };
        match spec.side {
            Side::Left => vec![(spec.name.to_string(), best(true))],
            Side::Right => vec![(spec.name.to_string(), best(false))],
            Side::Middle if self.views.len() == 1 => vec![(spec.name.to_string(), 0)],
            Side::Middle => (0..self.views.len())
                .map(|v| {
                    let suffix = if self.views[v].near_side() == Side::Left { "l" } else { "r" };
                    (format!("{}_{suffix}", spec.name), v)
                })
                .collect(),
        }
    }

    /// The first three of `spec`'s anchor feature points that the face has inside view `v`, not
    /// (nearly) on one line.
    pub fn anchors(&self, spec: &Spec, v: usize) -> Option<BTreeMap<String, [f32; 2]>> {
        let view = &self.views[v];
        let unit = view.eye_width(true).max(view.eye_width(false));
        let mut chosen: Vec<(FeaturePoint, [f32; 2])> = Vec::new();
        for &(g, i) in spec.anchors {
            let p = FeaturePoint::new(g, i);
            let Some(&at) = self.feature_points.get(&p) else { continue };
            if !view.contains(at) || chosen.iter().any(|(_, q)| dist(*q, at) < 0.05 * unit) {
                continue;
            }
            if let [(_, a), (_, b)] = chosen.as_slice() {
                // Twice the triangle's area over its longest side: its height, at least a tenth of an eye.
                let cross = ((b[0] - a[0]) * (at[1] - a[1]) - (b[1] - a[1]) * (at[0] - a[0])).abs();
                let longest = dist(*a, *b).max(dist(*a, at)).max(dist(*b, at));
                if cross / longest < 0.1 * unit {
                    continue;
                }
            }
            chosen.push((p, at));
            if chosen.len() == 3 {
                return Some(chosen.into_iter().map(|(p, at)| (p.to_string(), at)).collect());
            }
        }
        None
    }
}

/// The rectangle `layout` gives on view `view`, clipped to the view's area.
pub fn layout(layout: Layout, view: &View, size: (u32, u32)) -> Option<Rect> {
    let pts = &view.points;
    let b = match layout {
        Layout::Around(set, grow) => {
            let b = bbox(pts, set);
            let (gx, gy) = ((b[2] - b[0]) * grow, (b[3] - b[1]) * grow);
            [b[0] - gx, b[1] - gy, b[2] + gx, b[3] + gy]
        }
        Layout::Beside(corner, w, h, shift) => {
            // Units and "outward" come from the eye on the corner's side, inner to outer corner, so
            // that nothing is measured across the face's middle.
            let left = [263, 291].contains(&corner);
            let (outer, inner) = if left { marks::CORNERS_L } else { marks::CORNERS_R };
            let (o, i) = (pts[outer], pts[inner]);
            let unit = dist(o, i);
            let out = if o[0] >= i[0] { 1.0 } else { -1.0 };
            let c = pts[corner];
            let cx = c[0] + out * (shift + w / 2.0) * unit;
            [cx - w * unit / 2.0, c[1] - h * unit / 2.0, cx + w * unit / 2.0, c[1] + h * unit / 2.0]
        }
        Layout::Forehead => {
            // Up to 0.88 of the way from the brows' top to the outline's top, which lies at or in
            // the hairline: the furrows stop at 0.76, and the builder's border ring stays on skin.
            let brows = bbox(pts, marks::BROW_TOP);
            let top = bbox(pts, marks::FOREHEAD_TOP);
            let upper = (0..=32)
                .map(|s| {
                    let t = s as f32 / 32.0;
                    let (b, o) = (
                        crate::painted::along(pts, marks::BROW_TOP, t),
                        crate::painted::along(pts, marks::FOREHEAD_TOP, t),
                    );
                    b[1] + 0.88 * (o[1] - b[1])
                })
                .fold(f32::MAX, f32::min);
            [brows[0].min(top[0]), upper, brows[2].max(top[2]), brows[3]]
        }
    };
    let a = view.area;
    let clipped = [
        b[0].max(a.x as f32),
        b[1].max(a.y as f32),
        b[2].min((a.x + a.width) as f32),
        b[3].min((a.y + a.height) as f32),
    ];
    (clipped[2] - clipped[0] >= 4.0 && clipped[3] - clipped[1] >= 4.0).then(|| rect_of(clipped, size))
}

/// The box of `set`'s points: `[x0, y0, x1, y1]`.
pub fn bbox(points: &[[f32; 2]], set: &[usize]) -> [f32; 4] {
    let mut b = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
    for &i in set {
        let p = points[i];
        b = [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])];
    }
    b
}

/// The pixels a box covers, inside a texture of `size`.
pub fn rect_of(b: [f32; 4], size: (u32, u32)) -> Rect {
    let x0 = b[0].floor().clamp(0.0, size.0 as f32 - 1.0) as u32;
    let y0 = b[1].floor().clamp(0.0, size.1 as f32 - 1.0) as u32;
    let x1 = (b[2].ceil().clamp(0.0, size.0 as f32) as u32).max(x0 + 1);
    let y1 = (b[3].ceil().clamp(0.0, size.1 as f32) as u32).max(y0 + 1);
    Rect::new(x0, y0, x1 - x0, y1 - y0)
}
