//! The rasteriser on small scenes whose right answer is known.

use glam::Vec3;

use super::*;
use crate::model::parse_obj;

/// Left half red, right half blue (in texture space: u < 0.5 red).
fn two_colour_texture() -> Texture {
    let mut t = Texture::filled(8, 8, [0, 0, 255]);
    for y in 0..8 {
        for x in 0..4 {
            t.set(x, y, [255, 0, 0]);
        }
    }
    t
}

fn quad(z: f32, reverse: bool) -> Mesh {
    let f = if reverse { "f 1/1 3/3 2/2\nf 1/1 4/4 3/3\n" } else { "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n" };
    parse_obj(&format!("v -1 -1 {z}\nv 1 -1 {z}\nv 1 1 {z}\nv -1 1 {z}\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n{f}")).unwrap()
}

fn flat_light() -> Lighting {
    Lighting { direction: Vec3::new(0.0, 0.0, -1.0), ambient: 0.0, background: [0, 0, 0] }
}

#[test]
fn a_quad_facing_the_camera_shows_its_texture_the_right_way_round() {
    let mesh = quad(0.0, false);
    let cam = Camera::facing(Vec3::ZERO, 4.0, 0.8);
    let img = render(&mesh, &mesh.positions, &two_colour_texture(), &cam, &flat_light(), (64, 64));
    assert_eq!(img.get(25, 32), [255, 0, 0], "the texture's left is the image's left");
    assert_eq!(img.get(38, 32), [0, 0, 255]);
    assert_eq!(img.get(1, 1), [0, 0, 0], "background outside the quad");
}

#[test]
fn back_faces_are_not_drawn() {
    let mesh = quad(0.0, true);
    let cam = Camera::facing(Vec3::ZERO, 4.0, 0.8);
    let img = render(&mesh, &mesh.positions, &two_colour_texture(), &cam, &flat_light(), (32, 32));
    assert!(img.pixels().iter().all(|&p| p == [0, 0, 0]));
}

#[test]
fn the_nearer_surface_wins_whatever_the_order() {
    let near = quad(0.5, false);
    let far = quad(-0.5, false);
    for (first, second, colour) in [(&near, &far, 0), (&far, &near, 1)] {
        let mut obj = String::new();
        for m in [first, second] {
            for p in &m.positions {
                obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
            }
        }
        obj += "vt 0.2 0.5\nvt 0.8 0.5\n";
        // The near quad samples red (u = 0.2), the far one blue (u = 0.8).
        let (tn, tf) = if colour == 0 { (1, 2) } else { (2, 1) };
        obj += &format!(
            "f 1/{tn} 2/{tn} 3/{tn}\nf 1/{tn} 3/{tn} 4/{tn}\nf 5/{tf} 6/{tf} 7/{tf}\nf 5/{tf} 7/{tf} 8/{tf}\n"
        );
        let mesh = parse_obj(&obj).unwrap();
        let cam = Camera::facing(Vec3::ZERO, 4.0, 0.8);
        let img = render(&mesh, &mesh.positions, &two_colour_texture(), &cam, &flat_light(), (32, 32));
        assert_eq!(img.get(16, 16), [255, 0, 0], "order {colour}: the near quad is in front");
    }
}

#[test]
fn texture_coordinates_are_perspective_correct() {
    // A quad leaning back: its near edge at z = 1, its far edge at z = −3. The texture's midpoint
    // (u = 0.5) lies at the quad's 3D midpoint, which projects left of the image's middle.
    let mesh = parse_obj(
        "v -1 -1 1\nv 3 -1 -3\nv 3 1 -3\nv -1 1 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let cam = Camera::facing(Vec3::ZERO, 4.0, 1.2);
    let img = render(&mesh, &mesh.positions, &two_colour_texture(), &cam, &flat_light(), (200, 100));
    // Find where red turns blue along the middle row.
    let row: Vec<[u8; 3]> = (0..200).map(|x| img.get(x, 50)).collect();
    let first = row.iter().position(|p| *p != [0, 0, 0]).unwrap();
    let last = row.iter().rposition(|p| *p != [0, 0, 0]).unwrap();
    let boundary = row.iter().position(|p| p[2] > p[0]).unwrap();
    // The 3D midpoint (1, 0, −1) projects here; the affine (screen) midpoint would be elsewhere.
    let view_proj = cam.view_projection(2.0);
    let mid = view_proj * Vec3::new(1.0, 0.0, -1.0).extend(1.0);
    let want = ((mid.x / mid.w + 1.0) * 0.5 * 200.0) as i64;
    assert!((boundary as i64 - want).abs() <= 1, "boundary at {boundary}, 3D midpoint at {want}");
    assert!((boundary as i64 - ((first + last) / 2) as i64).abs() > 5, "affine interpolation would put it mid-span");
}

#[test]
fn the_same_scene_renders_the_same_pixels() {
    let (model, _) = crate::model::synthetic::flat_face(20);
    let tex = two_colour_texture();
    let cam = Camera::facing(Vec3::new(0.0, 4.0, 0.0), 30.0, 0.9);
    let a = render(&model.mesh, &model.mesh.positions, &tex, &cam, &Lighting::default(), (96, 96));
    let b = render(&model.mesh, &model.mesh.positions, &tex, &cam, &Lighting::default(), (96, 96));
    assert_eq!(a, b);
    assert!(a.pixels().iter().any(|&p| p != Lighting::default().background));
}

#[test]
fn a_mesh_of_many_small_triangles_leaves_no_cracks() {
    let (model, rig) = crate::model::synthetic::flat_face(60);
    let basis = crate::deform::DeformationBasis::new(&model, &Default::default(), &rig).unwrap();
    let mut frame = fap_codec::FapFrame::default();
    frame.set(3, 300);
    frame.set(49, 20_000);
    let mut moved = Vec::new();
    basis.deform(&model.mesh.positions, &frame, &mut moved);
    let tex = Texture::filled(4, 4, [200, 200, 200]);
    let cam = Camera::facing(Vec3::new(0.0, 4.0, 0.0), 26.0, 0.9);
    let light = Lighting { ambient: 1.0, ..Lighting::default() };
    let img = render(&model.mesh, &moved, &tex, &cam, &light, (256, 256));
    // Well inside the face, every pixel is drawn.
    for y in 60..190 {
        for x in 60..190 {
            assert_ne!(img.get(x, y), light.background, "crack at ({x}, {y})");
        }
    }
}

/// The synthetic face deformed by `frame`.
fn deformed_face(cells: u32, frame: &fap_codec::FapFrame) -> (Mesh, Vec<Vec3>) {
    let (model, rig) = crate::model::synthetic::flat_face(cells);
    let basis = crate::deform::DeformationBasis::new(&model, &Default::default(), &rig).unwrap();
    let mut moved = Vec::new();
    basis.deform(&model.mesh.positions, frame, &mut moved);
    (model.mesh, moved)
}

/// The bench's frame: every FAP set, the jaw open and the head turned. The mesh folds over itself
/// in places, where two triangles lie at almost the same depth.
fn every_fap() -> fap_codec::FapFrame {
    let mut frame = fap_codec::FapFrame::default();
    for n in 3..=68u8 {
        frame.set(n, if matches!(n, 48..=50) { 20_000 } else { 150 });
    }
    frame
}

/// A mild frame: the jaw a little open, the head a little turned; no folds.
fn mild() -> fap_codec::FapFrame {
    let mut frame = fap_codec::FapFrame::default();
    frame.set(3, 200);
    frame.set(49, 8_000);
    frame
}

/// A texture without hard edges, so that a tiny change of texture coordinate is a tiny change of
/// colour.
fn smooth_texture(w: u32, h: u32) -> Texture {
    let pixels = (0..h)
        .flat_map(|y| {
            (0..w)
                .map(move |x| [(60 + x * 150 / w) as u8, (40 + y * 180 / h) as u8, (90 + (x + y) * 60 / (w + h)) as u8])
        })
        .collect();
    Texture::from_pixels(w, h, pixels).unwrap()
}

fn background_mask(img: &Texture, background: [u8; 3]) -> Vec<bool> {
    img.pixels().iter().map(|&p| p == background).collect()
}

fn max_channel_difference(a: &Texture, b: &Texture) -> u8 {
    a.pixels().iter().zip(b.pixels()).flat_map(|(p, q)| (0..3).map(move |k| p[k].abs_diff(q[k]))).max().unwrap()
}

#[test]
fn the_span_rasteriser_covers_exactly_the_pixels_the_per_pixel_test_covers() {
    let tex = smooth_texture(64, 64);
    let light = Lighting::default();
    for (frame, folds) in [(mild(), false), (every_fap(), true)] {
        let (mesh, moved) = deformed_face(40, &frame);
        for (w, h, distance) in [(256, 256, 24.0), (200, 120, 18.0), (97, 61, 30.0), (512, 512, 24.0)] {
            let cam = Camera::facing(Vec3::new(0.0, 4.0, 0.0), distance, 0.9);
            let fast = render(&mesh, &moved, &tex, &cam, &light, (w, h));
            let old = reference::render(&mesh, &moved, &tex, &cam, &light, (w, h));
            let covered = background_mask(&fast, light.background);
            assert_eq!(covered, background_mask(&old, light.background), "{w}x{h}");
            // Attributes are interpolated a little differently (planes instead of per-pixel
            // barycentrics, 1/w as the depth): colours may differ by a rounding. Where the mesh
            // folds, two triangles at almost the same depth may also swap places.
            let differ =
                fast.pixels().iter().zip(old.pixels()).filter(|(p, q)| (0..3).any(|k| p[k].abs_diff(q[k]) > 1));
            let allowed = if folds { covered.iter().filter(|&&bg| !bg).count() / 1000 } else { 0 };
            assert!(
                differ.count() <= allowed,
                "{w}x{h}, folds {folds}: max difference {}",
                max_channel_difference(&fast, &old)
            );
        }
    }
}

/// Triangles at distinct depths, each sampling one colour of the texture, with corners often
/// exactly on pixel centres and edges often exactly through them: the top-left rule decides many
/// pixels, and the rasteriser must decide them as the per-pixel test does.
#[test]
fn the_span_rasteriser_applies_the_top_left_rule_as_the_per_pixel_test_does() {
    let (w, h) = (64u32, 48u32);
    let cam = Camera::facing(Vec3::ZERO, 10.0, 0.8);
    // Model coordinates of a screen position, for points on the plane z = 0 facing the camera.
    let t = 1.0 / (cam.fov_y * 0.5).tan();
    let aspect = w as f32 / h as f32;
    let at = |sx: f32, sy: f32| {
        let (nx, ny) = (sx / w as f32 * 2.0 - 1.0, 1.0 - sy / h as f32 * 2.0);
        (nx * aspect * cam.eye.z / t, ny * cam.eye.z / t)
    };
    // A 3-wide band of one colour per triangle: small texture-coordinate errors keep the colour.
    let colours = 40u32;
    let pixels = (0..colours * 3).map(|i| [(i / 3 * 6) as u8, 255 - (i / 3 * 5) as u8, ((i / 3) * 37 % 256) as u8]);
    let tex = Texture::from_pixels(colours * 3, 1, pixels.collect()).unwrap();
    let mut seed = 12345u32;
    let mut next = |n: u32| {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 8) % n
    };
    let mut obj = String::new();
    let mut faces = String::new();
    for k in 0..colours {
        // Corners on pixel centres or half-way between them, some shared between triangles.
        let mut corner = || {
            let (sx, sy) = (next(2 * w) as f32 * 0.5 + 0.5, next(2 * h) as f32 * 0.5 + 0.5);
            at(sx, sy)
        };
        let (a, b, c) = (corner(), corner(), corner());
        let z = -(k as f32) * 0.01;
        for (x, y) in [a, b, c] {
            obj += &format!("v {x} {y} {z}\n");
        }
        obj += &format!("vt {} 0.5\n", (3 * k + 1) as f32 / (3 * colours) as f32 + 0.5 / (3 * colours) as f32);
        // Both windings: one of them faces the camera.
        let (i, t) = (3 * k + 1, k + 1);
        faces += &format!("f {i}/{t} {}/{t} {}/{t}\nf {i}/{t} {}/{t} {}/{t}\n", i + 1, i + 2, i + 2, i + 1);
    }
    let mesh = parse_obj(&(obj + &faces)).unwrap();
    let light = Lighting { ambient: 1.0, ..flat_light() };
    let fast = render(&mesh, &mesh.positions, &tex, &cam, &light, (w, h));
    let old = reference::render(&mesh, &mesh.positions, &tex, &cam, &light, (w, h));
    assert_eq!(fast, old);
}

#[test]
fn threads_give_the_same_pixels_as_one() {
    let (mesh, moved) = deformed_face(30, &every_fap());
    let tex = smooth_texture(32, 32);
    for (w, h) in [(160, 150), (64, 300), (33, 17)] {
        let cam = Camera::facing(Vec3::new(0.0, 4.0, 0.0), 24.0, 0.9);
        let mut renderer = Renderer::new(&tex);
        let one = renderer.render(&mesh, &moved, &cam, &Lighting::default(), (w, h));
        for threads in [2, 3, 4, 7, 64] {
            renderer.set_threads(threads);
            assert_eq!(renderer.threads(), threads);
            let many = renderer.render(&mesh, &moved, &cam, &Lighting::default(), (w, h));
            assert!(many == one, "{w}x{h}, {threads} threads");
        }
    }
    // One big quad across every band.
    let mesh = quad(0.0, false);
    let cam = Camera::facing(Vec3::ZERO, 2.5, 1.0);
    let mut renderer = Renderer::new(&two_colour_texture());
    let one = renderer.render(&mesh, &mesh.positions, &cam, &flat_light(), (90, 130));
    renderer.set_threads(5);
    assert_eq!(renderer.render(&mesh, &mesh.positions, &cam, &flat_light(), (90, 130)), one);
}

#[test]
fn a_kept_renderer_gives_what_render_gives_frame_after_frame() {
    let (mesh, moved) = deformed_face(20, &every_fap());
    let (tex, other) = (smooth_texture(40, 30), two_colour_texture());
    let cam = Camera::facing(Vec3::new(0.0, 4.0, 0.0), 24.0, 0.9);
    let light = Lighting::default();
    let mut renderer = Renderer::new(&tex);
    // Sizes change between frames: the buffers follow.
    for size in [(96, 96), (40, 70), (96, 96), (0, 5), (128, 64)] {
        let want = render(&mesh, &moved, &tex, &cam, &light, size);
        assert_eq!(renderer.render(&mesh, &moved, &cam, &light, size), want, "{size:?}");
    }
    renderer.set_texture(&other);
    assert_eq!(
        renderer.render(&mesh, &moved, &cam, &light, (80, 80)),
        render(&mesh, &moved, &other, &cam, &light, (80, 80))
    );
}

#[test]
fn an_empty_texture_renders_white_and_an_empty_image_is_empty() {
    let mesh = quad(0.0, false);
    let cam = Camera::facing(Vec3::ZERO, 4.0, 0.8);
    let img = render(&mesh, &mesh.positions, &Texture::filled(0, 0, [0; 3]), &cam, &flat_light(), (32, 32));
    assert_eq!(img.get(16, 16), [255, 255, 255]);
    let old = reference::render(&mesh, &mesh.positions, &Texture::filled(0, 0, [0; 3]), &cam, &flat_light(), (32, 32));
    assert_eq!(img, old);
    for size in [(0, 0), (0, 9), (9, 0)] {
        let img = render(&mesh, &mesh.positions, &two_colour_texture(), &cam, &flat_light(), size);
        assert_eq!((img.width(), img.height()), size);
    }
}

#[test]
fn triangles_off_the_screen_or_behind_the_camera_are_clipped_or_skipped() {
    // A quad much larger than the view: clipped to the screen on every side.
    let mesh = parse_obj("v -50 -50 0\nv 50 -50 0\nv 50 50 0\nv -50 50 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n").unwrap();
    let cam = Camera::facing(Vec3::ZERO, 4.0, 0.8);
    let tex = smooth_texture(16, 16);
    let img = render(&mesh, &mesh.positions, &tex, &cam, &flat_light(), (40, 30));
    assert!(img.pixels().iter().all(|&p| p != [0, 0, 0]));
    assert_eq!(img, reference::render(&mesh, &mesh.positions, &tex, &cam, &flat_light(), (40, 30)));
    // The camera inside the mesh's plane span but the quad behind it: nothing drawn.
    let behind = Camera { eye: Vec3::new(0.0, 0.0, -1.0), target: Vec3::new(0.0, 0.0, -5.0), ..cam };
    let img = render(&mesh, &mesh.positions, &tex, &behind, &flat_light(), (40, 30));
    assert!(img.pixels().iter().all(|&p| p == [0, 0, 0]));
    // Corners far beyond the fixed-point range, and not a number: skipped, not a panic.
    let wild = parse_obj("v -1e30 -1 0\nv 1e30 -1 0\nv 0 1 0\nv NaN 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 4 5 6\n");
    if let Ok(wild) = wild {
        let img = render(&wild, &wild.positions, &tex, &cam, &flat_light(), (40, 30));
        assert_eq!((img.width(), img.height()), (40, 30));
    }
}

#[test]
fn snapping_rounds_as_f32_round_does() {
    let mut seed = 7u64;
    let mut values = vec![0.0, -0.0, 0.49999997, 0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 8388607.5, -8388607.5, 8388609.0];
    for _ in 0..20_000 {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        // Magnitudes from 2⁻⁴ to 2²⁹, both signs, and the halves around them.
        let magnitude = 2f32.powi((seed >> 59) as i32 - 4 + ((seed >> 40) % 2) as i32);
        let x = ((seed >> 8) as u32 as f32 / u32::MAX as f32 * 2.0 - 1.0) * magnitude;
        let half = x.trunc() + 0.5f32.copysign(x);
        values.extend([x, half, half.next_up(), half.next_down()]);
    }
    for v in values.into_iter().filter(|v| v.abs() < (1u32 << 29) as f32) {
        assert_eq!(raster::round(v), v.round() as i64, "{v}");
    }
}

#[test]
fn updating_rectangles_of_the_texture_is_setting_all_of_it() {
    let texel = |x: u32, y: u32, k: u32| [(x * 7 + y * 3 + k) as u8, (x * 11 + k * 5) as u8, (y * 13 + k) as u8];
    let paint = |k: u32| {
        let mut t = Texture::filled(37, 23, [0, 0, 0]);
        for y in 0..23 {
            for x in 0..37 {
                t.set(x, y, texel(x, y, 0));
            }
        }
        // Rectangles that differ: one inside, one on the right and bottom edges, one over the top-left.
        for (x0, y0, w, h) in [(5, 4, 6, 5), (30, 17, 7, 6), (0, 0, 3, 2)] {
            for y in y0..y0 + h {
                for x in x0..x0 + w {
                    t.set(x, y, texel(x, y, k));
                }
            }
        }
        t
    };
    let (before, after) = (paint(0), paint(90));
    let mut updated = LinearTexture::new(&before);
    for r in [Rect::new(5, 4, 6, 5), Rect::new(30, 17, 7, 6), Rect::new(0, 0, 3, 2), Rect::new(40, 0, 5, 5)] {
        updated.update(&after, r);
    }
    assert!(updated == LinearTexture::new(&after), "the updated texels differ from the whole texture's");
    // A texture of another size is set whole.
    let other = Texture::filled(8, 8, [200, 100, 50]);
    updated.update(&other, Rect::new(0, 0, 1, 1));
    assert!(updated == LinearTexture::new(&other));
}
