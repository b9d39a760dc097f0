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
