//! Picking: which point of the texture a pixel of a rendered image shows. With it, landmarks found
//! on a rendered face (by a detector run on the render) become points in the face's texture space,
//! the partners a photograph's landmarks are warped onto (`peri::warp`).

use glam::{Vec2, Vec3};

use super::Camera;
use crate::model::Mesh;

/// The texture coordinate (OBJ's `(0, 0)` bottom-left) that the image point `at` (pixels, `(0, 0)`
/// the top-left corner) shows in a `width × height` render of `mesh` at `positions` by `camera`:
/// the nearest front-facing triangle whose projection contains it, interpolated perspective-
/// correctly. `None` where only background shows.
pub fn pick_uv(
    mesh: &Mesh,
    positions: &[Vec3],
    camera: &Camera,
    (width, height): (u32, u32),
    at: [f32; 2],
) -> Option<Vec2> {
    let view_proj = camera.view_projection(width as f32 / height.max(1) as f32);
    let mut best: Option<(f32, Vec2)> = None;
    for tri in &mesh.triangles {
        let mut corners = [(Vec2::ZERO, 0.0f32, Vec2::ZERO); 3];
        let mut ok = true;
        for (k, &v) in tri.iter().enumerate() {
            let Some(vert) = mesh.vertices.get(v as usize) else {
                ok = false;
                break;
            };
            let Some(&p) = positions.get(vert.position as usize) else {
                ok = false;
                break;
            };
            let clip = view_proj * p.extend(1.0);
            if clip.w <= camera.near * 0.999 {
                ok = false;
                break;
            }
            let screen =
                Vec2::new((clip.x / clip.w + 1.0) * 0.5 * width as f32, (1.0 - clip.y / clip.w) * 0.5 * height as f32);
            corners[k] = (screen, 1.0 / clip.w, vert.uv.unwrap_or(Vec2::ZERO));
        }
        if !ok {
            continue;
        }
        let [(a, ia, ua), (b, ib, ub), (c, ic, uc)] = corners;
        let area = (b - a).perp_dot(c - a);
        // Front faces are clockwise on a y-down screen (the renderer's rule).
        if area >= 0.0 {
            continue;
        }
        let p = Vec2::from_array(at);
        let l1 = (p - a).perp_dot(c - a) / area;
        let l2 = (b - a).perp_dot(p - a) / area;
        let l0 = 1.0 - l1 - l2;
        if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
            continue;
        }
        let iw = l0 * ia + l1 * ib + l2 * ic;
        // The nearest surface has the largest 1/w.
        if best.is_some_and(|(w, _)| w >= iw) {
            continue;
        }
        let uv = (ua * (l0 * ia) + ub * (l1 * ib) + uc * (l2 * ic)) / iw;
        best = Some((iw, uv));
    }
    best.map(|(_, uv)| uv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::parse_obj;

    #[test]
    fn a_facing_quad_shows_its_texture_where_the_render_does() {
        let mesh = parse_obj(
            "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
        )
        .unwrap();
        let cam = Camera::facing(Vec3::ZERO, 4.0, 0.8);
        let size = (64, 64);
        let centre = pick_uv(&mesh, &mesh.positions, &cam, size, [32.0, 32.0]).unwrap();
        assert!((centre - Vec2::splat(0.5)).length() < 1e-4, "{centre}");
        // Right of centre is larger u, above is larger v (the image's y runs down).
        let right = pick_uv(&mesh, &mesh.positions, &cam, size, [40.0, 32.0]).unwrap();
        let up = pick_uv(&mesh, &mesh.positions, &cam, size, [32.0, 24.0]).unwrap();
        assert!(right.x > 0.5 && (right.y - 0.5).abs() < 1e-4 && up.y > 0.5, "{right} {up}");
        assert_eq!(pick_uv(&mesh, &mesh.positions, &cam, size, [1.0, 1.0]), None, "background");
        // The pixel the renderer paints at a texture point is where pick finds that point.
        let flat = crate::render::Lighting { direction: Vec3::NEG_Z, ambient: 1.0, background: [0, 0, 0] };
        let mut tex = crate::texture::Texture::filled(16, 16, [0, 0, 0]);
        tex.set(12, 4, [255, 255, 255]); // u ≈ 0.78, v ≈ 0.72
        let img = crate::render::render(&mesh, &mesh.positions, &tex, &cam, &flat, size);
        let (bx, by) =
            (0..64u32).flat_map(|y| (0..64u32).map(move |x| (x, y))).max_by_key(|&(x, y)| img.get(x, y)[0]).unwrap();
        let uv = pick_uv(&mesh, &mesh.positions, &cam, size, [bx as f32 + 0.5, by as f32 + 0.5]).unwrap();
        let texel = [(uv.x * 16.0) as u32, ((1.0 - uv.y) * 16.0) as u32];
        assert_eq!(texel, [12, 4], "pixel ({bx}, {by}) picks uv {uv}");
    }
}
