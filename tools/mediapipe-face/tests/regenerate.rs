//! The committed `assets/faces/mediapipe` loads, builds a basis and animates sensibly; and, when the
//! asset cache is present, it is exactly what the program makes from it.

use std::path::{Path, PathBuf};

use fap_codec::{FapFrame, FeaturePoint};
use peri_engine::Face;

const HINT: &str =
    "re-run `cargo run -p mediapipe-face --release -- target/assets-cache assets/faces/mediapipe` and commit";

fn committed() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/faces/mediapipe")
}

/// `MEDIAPIPE_FACE_CACHE`, or the workspace's `target/assets-cache`.
fn cache() -> PathBuf {
    std::env::var_os("MEDIAPIPE_FACE_CACHE")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/assets-cache"))
}

#[test]
fn the_committed_folder_is_what_the_program_makes() {
    let cache = cache();
    if !cache.join(mediapipe_face::MESH_FILE).exists() || !cache.join(mediapipe_face::PHOTO_FILE).exists() {
        eprintln!(
            "skipped: no asset cache at {} (run tools/assets/landmarks.py, see tools/assets/README.md, \
             or set MEDIAPIPE_FACE_CACHE)",
            cache.display()
        );
        return;
    }
    let sources = mediapipe_face::Sources::read(&cache, &mediapipe_face::default_landmarks()).expect("the sources");
    let generated = mediapipe_face::generate(&sources).expect("the folder is made");
    let mut names = Vec::new();
    for (path, bytes) in &generated.files {
        let old = std::fs::read(committed().join(path)).unwrap_or_else(|e| panic!("{path}: {e}: {HINT}"));
        assert!(
            old == *bytes,
            "{path} is not what the program makes ({} bytes, committed {}): {HINT}",
            bytes.len(),
            old.len()
        );
        names.push(path.clone());
    }
    let again = mediapipe_face::generate(&sources).expect("and again");
    assert!(again.files == generated.files, "two runs give the same bytes");
    // Every file under the folder, by path relative to it (peris/ included).
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).expect("the folder") {
            let path = e.expect("an entry").path();
            if path.is_dir() {
                walk(root, &path, out);
            } else {
                out.push(path.strip_prefix(root).expect("inside").to_string_lossy().replace('\\', "/"));
            }
        }
    }
    let mut committed_names = Vec::new();
    walk(&committed(), &committed(), &mut committed_names);
    committed_names.retain(|n| n != "README.md");
    committed_names.sort();
    assert_eq!(committed_names, names, "the folder has other files than the program makes (besides README.md): {HINT}");
}

fn point(face: &Face, positions: &[glam::Vec3], g: u8, i: u8) -> glam::Vec3 {
    positions[face.model.feature_points[&FeaturePoint::new(g, i)] as usize]
}

#[test]
fn the_committed_face_loads_builds_a_basis_and_animates() {
    let face = Face::load_dir(committed()).expect("the committed face loads");
    let basis = face.basis().expect("and builds a deformation basis");
    let fapu = face.model.fapu().expect("FAPU");
    let ratio = fapu.es / fapu.mw;
    assert!((1.1..1.45).contains(&ratio), "eye separation / mouth width = {ratio}");
    assert_eq!(face.animates.len(), mediapipe_face::animates().len());
    // The 468 MediaPipe vertices come first, then the copies, the cavity, the neck pivot and the
    // eyeballs.
    let rest = face.model.mesh.positions.clone();
    assert!(rest.len() > mediapipe_face::N);
    for v in &face.model.mesh.vertices {
        let uv = v.uv.expect("every drawn vertex has a texture coordinate");
        assert!((0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y));
    }
    // Axes: the face's left eye is at +x, the eyes above the nose above the mouth, the nose forward.
    let (l, r) = (point(&face, &rest, 3, 5), point(&face, &rest, 3, 6));
    assert!(l.x > 0.0 && r.x < 0.0);
    assert!(l.y > point(&face, &rest, 9, 15).y && point(&face, &rest, 9, 15).y > point(&face, &rest, 2, 2).y);
    assert!(point(&face, &rest, 9, 3).z > point(&face, &rest, 2, 2).z);

    let frame = |set: &[(u8, i32)]| {
        let mut f = FapFrame::default();
        for &(n, v) in set {
            f.set(n, v);
        }
        f
    };
    let mut out = Vec::new();
    // The jaw drops the chin and parts the lips; the upper lip stays.
    basis.deform(&rest, &frame(&[(3, 400)]), &mut out);
    assert!(point(&face, &rest, 2, 1).y - point(&face, &out, 2, 1).y > 0.5, "the chin drops");
    assert_eq!(point(&face, &out, 2, 2), point(&face, &rest, 2, 2));
    assert!(
        point(&face, &out, 2, 2).y - point(&face, &out, 2, 3).y
            > point(&face, &rest, 2, 2).y - point(&face, &rest, 2, 3).y + 0.3
    );
    // The lower lip's FAP leaves the upper lip alone, and the upper lid's leaves the lower lid.
    basis.deform(&rest, &frame(&[(5, 200)]), &mut out);
    assert_eq!(point(&face, &out, 2, 2), point(&face, &rest, 2, 2));
    assert!(point(&face, &out, 2, 3).y > point(&face, &rest, 2, 3).y);
    basis.deform(&rest, &frame(&[(19, 1024), (20, 1024)]), &mut out);
    for (up, low) in [(1, 3), (2, 4)] {
        assert_eq!(point(&face, &out, 3, low), point(&face, &rest, 3, low));
        assert!(point(&face, &out, 3, up).y < point(&face, &rest, 3, up).y - 0.5, "3.{up} comes down");
    }
    // A smile raises and widens the lip corners.
    basis.deform(&rest, &frame(&[(53, 200), (54, 200), (59, 200), (60, 200)]), &mut out);
    assert!(point(&face, &out, 8, 3).x > point(&face, &rest, 8, 3).x);
    assert!(point(&face, &out, 8, 4).x < point(&face, &rest, 8, 4).x);
    assert!(point(&face, &out, 8, 3).y > point(&face, &rest, 8, 3).y);
    // Brows move up.
    basis.deform(&rest, &frame(&[(31, 300), (33, 300), (35, 300)]), &mut out);
    assert!(point(&face, &out, 4, 3).y > point(&face, &rest, 4, 3).y);
}

/// The eyeballs (`tools/eyeballs`): spheres about the rig's pivots with their pupils, their poles
/// 3.5 / 3.6 in the lid openings; FAP23–26 turn them about their centres and move nothing else; no
/// other surface lies on them (no z-fighting), the lids in front; a closing lid passes in front.
#[test]
fn the_eyeballs_turn_about_their_centres_and_nothing_else_moves_them() {
    let face = Face::load_dir(committed()).expect("the committed face loads");
    eyeballs::check::eyeballs_turn_about_their_centres(&face, 0.9..1.3);
}

/// The eyeballs' tile lies in the texture's bottom-right corner, which no face triangle reads, and
/// is painted: a dark pupil at its centre, the iris around it in the photo's hue, the sclera light.
#[test]
fn the_eyeballs_tile_is_painted_where_the_face_does_not_reach() {
    let face = Face::load_dir(committed()).expect("the committed face loads");
    let (tx, ty) = mediapipe_face::EYE_TILE;
    let side = face.texture.width();
    let tile = eyeballs::TILE;
    assert_eq!((tx + tile, ty + tile), (side, face.texture.height()));
    let eyes: std::collections::BTreeSet<u32> = face
        .manifest
        .rig
        .eye_l
        .iter()
        .chain(&face.manifest.rig.eye_r)
        .flat_map(|e| e.vertices.iter().copied())
        .collect();
    for v in &face.model.mesh.vertices {
        let uv = v.uv.expect("a texture coordinate");
        let (x, y) = (uv.x * side as f32, (1.0 - uv.y) * side as f32);
        let in_tile = x >= tx as f32 && y >= ty as f32;
        assert_eq!(in_tile, eyes.contains(&v.position), "position {} reads ({x}, {y})", v.position);
    }
    let px = |x: u32, y: u32| face.texture.pixels()[(y * side + x) as usize];
    let luma = |c: [u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>() / 3;
    let half = tile / 2;
    assert!(luma(px(tx + half, ty + half)) < 20, "the pupil is dark");
    let iris = px(tx + half + 12, ty + half);
    assert!(iris[0] > iris[2] + 20, "the iris is the photo's brown: {iris:?}");
    assert!(luma(px(tx + half + 30, ty + half)) > 120, "the sclera is light");
}
