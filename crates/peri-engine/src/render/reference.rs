//! The first version of the renderer, kept for the tests as the reference the fast one is compared
//! against: same coverage, pixels within a level or two.

use glam::{Vec2, Vec3, Vec4};

use super::{Camera, Lighting, position_normals};
use crate::color::{encode_with, float_tables};
use crate::model::Mesh;
use crate::texture::Texture;

/// The renderer as it was before the span rasteriser and the cached linear-light texture: every
/// pixel of the bounding box tested, barycentrics per pixel, the sRGB texture decoded per sample.
pub(super) fn render(
    mesh: &Mesh,
    positions: &[Vec3],
    texture: &Texture,
    camera: &Camera,
    lighting: &Lighting,
    (width, height): (u32, u32),
) -> Texture {
    let mut image = Texture::filled(width, height, lighting.background);
    if width == 0 || height == 0 {
        return image;
    }
    let mut depth = vec![f32::INFINITY; width as usize * height as usize];
    let aspect = width as f32 / height as f32;
    let view_proj = camera.view_projection(aspect);
    let normals = position_normals(mesh, positions);
    let light = -lighting.direction.normalize_or_zero();
    let (decode, encode) = float_tables();
    // Lighting per corner (Gouraud), interpolated with the texture coordinates.
    let corner = |v: u32| -> Option<(Vec4, Vec2, f32)> {
        let vert = mesh.vertices.get(v as usize)?;
        let p = *positions.get(vert.position as usize)?;
        let clip = view_proj * p.extend(1.0);
        let uv = vert.uv.unwrap_or(Vec2::ZERO);
        let n = normals.get(vert.position as usize).copied().unwrap_or(Vec3::Z);
        let shade = lighting.ambient + (1.0 - lighting.ambient) * n.dot(light).max(0.0);
        Some((clip, uv, shade))
    };
    for tri in &mesh.triangles {
        let (Some(a), Some(b), Some(c)) = (corner(tri[0]), corner(tri[1]), corner(tri[2])) else { continue };
        if [a.0.w, b.0.w, c.0.w].iter().any(|&w| w <= camera.near * 0.999) {
            continue;
        }
        // Screen space: x right, y down, pixel centres at +0.5.
        let screen = |clip: Vec4| -> Vec3 {
            let ndc = clip.truncate() / clip.w;
            Vec3::new((ndc.x + 1.0) * 0.5 * width as f32, (1.0 - ndc.y) * 0.5 * height as f32, ndc.z)
        };
        let (sa, sb, sc) = (screen(a.0), screen(b.0), screen(c.0));
        // Coverage in exact integer arithmetic on 1/256-pixel coordinates: two triangles sharing an
        // edge compute the same edge values with opposite signs, so no pixel falls between them.
        let fixed = |v: Vec3| -> Option<[i64; 2]> {
            let (x, y) = (v.x * SUBPIXEL, v.y * SUBPIXEL);
            (x.abs() < 1e12 && y.abs() < 1e12).then(|| [x.round() as i64, y.round() as i64])
        };
        let (Some(fa), Some(fb), Some(fc)) = (fixed(sa), fixed(sb), fixed(sc)) else { continue };
        let area = edge_fixed(fa, fb, fc);
        // Counter-clockwise in model space is clockwise on a y-down screen: negative area is the front.
        if area >= 0 {
            continue;
        }
        let inv_area = 1.0 / -(area as f64);
        // Per-corner attributes divided by w, for perspective-correct interpolation.
        let (iwa, iwb, iwc) = (1.0 / a.0.w, 1.0 / b.0.w, 1.0 / c.0.w);
        let attr = |k: (Vec4, Vec2, f32), iw: f32| Vec4::new(k.1.x * iw, k.1.y * iw, k.2 * iw, iw);
        let (pa, pb, pc) = (attr(a, iwa), attr(b, iwb), attr(c, iwc));
        let min_x = sa.x.min(sb.x).min(sc.x).floor().max(0.0) as u32;
        let max_x = (sa.x.max(sb.x).max(sc.x).ceil().min(width as f32) as u32).min(width);
        let min_y = sa.y.min(sb.y).min(sc.y).floor().max(0.0) as u32;
        let max_y = (sa.y.max(sb.y).max(sc.y).ceil().min(height as f32) as u32).min(height);
        // Edges oriented so that inside is positive; stepped exactly along each row.
        let edges = [(fc, fb), (fa, fc), (fb, fa)];
        let step = edges.map(|(from, to)| -(to[1] - from[1]) * SUBPIXEL as i64);
        let top_left = edges.map(|(from, to)| top_left_edge(from, to));
        let pixels_per_row = width as usize;
        let half = SUBPIXEL as i64 / 2;
        for y in min_y..max_y {
            let start = [i64::from(min_x) * SUBPIXEL as i64 + half, i64::from(y) * SUBPIXEL as i64 + half];
            let mut w = edges.map(|(from, to)| edge_fixed(from, to, start));
            let mut entered = false;
            for x in min_x..max_x {
                let covered = (0..3).all(|e| w[e] > 0 || (w[e] == 0 && top_left[e]));
                if covered {
                    entered = true;
                    let l = w.map(|v| (v as f64 * inv_area) as f32);
                    let z = l[0] * sa.z + l[1] * sb.z + l[2] * sc.z;
                    let k = y as usize * pixels_per_row + x as usize;
                    if z < depth[k] {
                        depth[k] = z;
                        let q = pa * l[0] + pb * l[1] + pc * l[2];
                        let (uv, shade) = (Vec2::new(q.x, q.y) / q.w, q.z / q.w);
                        let texel = sample(texture, decode, uv);
                        let e = |c: f32| encode_with(encode, c * shade);
                        image.set(x, y, [e(texel[0]), e(texel[1]), e(texel[2])]);
                    }
                } else if entered {
                    break;
                }
                for e in 0..3 {
                    w[e] += step[e];
                }
            }
        }
    }
    image
}

/// Sub-pixel resolution of the coverage test.
const SUBPIXEL: f32 = 256.0;

/// Twice the signed area of `(a, b, p)`, exactly, in 1/256-pixel units.
#[inline]
fn edge_fixed(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// The top-left rule: a pixel exactly on an edge belongs to the triangle only if the edge is a top
/// or a left edge, so that two triangles sharing it never both draw it.
#[inline]
fn top_left_edge(from: [i64; 2], to: [i64; 2]) -> bool {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    (dy == 0 && dx < 0) || dy > 0
}

/// Bilinear sample in linear light; `uv` with `(0, 0)` at the bottom-left, clamped to the edge.
fn sample(texture: &Texture, decode: &[f32; 256], uv: Vec2) -> [f32; 3] {
    let (w, h) = (texture.width(), texture.height());
    if w == 0 || h == 0 {
        return [1.0; 3];
    }
    let x = (uv.x.clamp(0.0, 1.0) * w as f32 - 0.5).clamp(0.0, (w - 1) as f32);
    let y = ((1.0 - uv.y.clamp(0.0, 1.0)) * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
    // x and y are clamped to ≥ 0, so truncation is the floor (and avoids a libm call).
    let (x0, y0) = (x as u32, y as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (tx, ty) = (x - x0 as f32, y - y0 as f32);
    let px = |x: u32, y: u32| {
        let p = texture.get(x, y);
        [decode[usize::from(p[0])], decode[usize::from(p[1])], decode[usize::from(p[2])]]
    };
    let (a, b, c, d) = (px(x0, y0), px(x1, y0), px(x0, y1), px(x1, y1));
    std::array::from_fn(|k| {
        let top = a[k] + (b[k] - a[k]) * tx;
        let bottom = c[k] + (d[k] - c[k]) * tx;
        top + (bottom - top) * ty
    })
}
