//! The committed folder loads and animates; and, when the fetched inputs are present, it is exactly
//! what the converter makes from them.

use std::io::Write;
use std::path::{Path, PathBuf};

use fap_codec::{FapFrame, FeaturePoint};
use peri_engine::Face;

const HINT: &str = "run tools/assets/fetch.sh and tools/assets/landmarks.py, then `cargo run -p james-face --release -- target/assets-cache \
                    assets/faces/james`, and commit";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn committed() -> PathBuf {
    repo().join("assets/faces/james")
}

/// `JAMES_FACE_CACHE`, else the fetch script's default `target/assets-cache` in the repository.
fn cache() -> PathBuf {
    std::env::var_os("JAMES_FACE_CACHE").map(PathBuf::from).unwrap_or_else(|| repo().join("target/assets-cache"))
}

/// Every file under `dir`, as `/`-separated paths relative to it, sorted.
fn files_in(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).expect("a readable folder") {
            let path = e.expect("an entry").path();
            if path.is_dir() {
                todo.push(path);
            } else {
                out.push(path.strip_prefix(dir).expect("inside").to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_committed_folder_is_what_the_converter_makes_when_the_inputs_are_fetched() {
    let Ok(inputs) = james_face::Inputs::read(&cache()) else {
        // Through the stderr handle, not eprintln!, so that the test harness does not capture it.
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: no fetched inputs under {} (fresh clones have none; run tools/assets/fetch.sh and tools/assets/landmarks.py to \
             check the committed folder against the converter)",
            cache().display()
        );
        return;
    };
    let generated = james_face::generate(&inputs).expect("the folder generates");
    let names: Vec<String> = generated.files.iter().map(|(p, _)| p.clone()).collect();
    for (path, new) in &generated.files {
        let old = std::fs::read(committed().join(path)).unwrap_or_else(|e| panic!("{path}: {e}: {HINT}"));
        assert!(
            new == &old,
            "{path} is not what the converter makes ({} bytes, committed {}): {HINT}",
            new.len(),
            old.len()
        );
    }
    assert_eq!(files_in(&committed()), names, "the committed folder has other files than the converter makes: {HINT}");
    // Twice the same bytes.
    let again = james_face::generate(&inputs).expect("the folder generates");
    assert!(again.files == generated.files, "two runs differ");
}

fn point(face: &Face, positions: &[glam::Vec3], g: u8, i: u8) -> glam::Vec3 {
    positions[face.model.feature_points[&FeaturePoint::new(g, i)] as usize]
}

#[test]
fn the_committed_face_loads_builds_a_basis_and_animates() {
    let face = Face::load_dir(committed()).expect("the committed face loads");
    let basis = face.basis().expect("and builds a deformation basis");
    let fapu = face.model.fapu().expect("FAPU");
    let k = 1024.0;
    let (es, mw, irisd) = (fapu.es * k, fapu.mw * k, fapu.irisd * k);
    assert!((6.0..7.0).contains(&es), "eye separation {es} cm");
    assert!((4.5..5.8).contains(&mw), "mouth width {mw} cm");
    assert!((0.35..1.3).contains(&irisd), "eye opening {irisd} cm");
    assert!(fapu.ens > 0.0 && fapu.mns > 0.0);
    let total: u64 = std::fs::read_dir(committed())
        .expect("the folder")
        .map(|e| e.expect("entry").metadata().expect("size").len())
        .sum();
    assert!(total < 3_000_000, "the folder should stay under 3 MB, it is {total} bytes");

    let rest = face.model.mesh.positions.clone();
    let mut out = Vec::new();
    let frame = |set: &[(u8, i32)]| {
        let mut f = FapFrame::default();
        for &(n, v) in set {
            f.set(n, v);
        }
        f
    };
    // The jaw drops the chin and parts the lips; the upper lip stays.
    basis.deform(&rest, &frame(&[(3, 400)]), &mut out);
    let drop = point(&face, &rest, 2, 1).y - point(&face, &out, 2, 1).y;
    assert!((drop - 400.0 * fapu.mns as f32).abs() < 1e-3, "chin drop {drop}");
    assert_eq!(point(&face, &out, 2, 2), point(&face, &rest, 2, 2));
    assert!(point(&face, &out, 2, 2).y - point(&face, &out, 2, 3).y > 0.5, "the lips part");
    // The lower lip's FAP leaves the upper lip alone.
    basis.deform(&rest, &frame(&[(5, 200)]), &mut out);
    assert_eq!(point(&face, &out, 2, 2), point(&face, &rest, 2, 2));
    assert!(point(&face, &out, 2, 3).y > point(&face, &rest, 2, 3).y);
    // The tongue's tip rises without moving the lips.
    basis.deform(&rest, &frame(&[(44, 300)]), &mut out);
    assert!(point(&face, &out, 6, 1).y > point(&face, &rest, 6, 1).y);
    assert_eq!(point(&face, &out, 2, 3), point(&face, &rest, 2, 3));
    assert_eq!(point(&face, &out, 8, 2), point(&face, &rest, 8, 2));
    // Closing the upper lids brings 3.1 / 3.2 down to their lower lids, which stay.
    basis.deform(&rest, &frame(&[(19, 1200), (20, 1200)]), &mut out);
    for (up, low) in [(1, 3), (2, 4)] {
        assert_eq!(point(&face, &out, 3, low), point(&face, &rest, 3, low));
        assert!(point(&face, &out, 3, up).y <= point(&face, &out, 3, low).y + 0.02, "3.{up} closes onto 3.{low}");
    }
}

#[test]
fn the_eyeballs_turn_about_their_centres_and_nothing_else_moves_them() {
    let face = Face::load_dir(committed()).expect("the committed face loads");
    eyeballs::check::eyeballs_turn_about_their_centres(&face, 1.0..1.4);
}

/// A broad smile moves only region `corners` (never the teeth or the tongue); the painted teeth
/// strip shows bright crowns with dark gaps between them.
#[test]
fn a_smile_leaves_the_teeth_and_the_teeth_are_painted() {
    let face = Face::load_dir(committed()).expect("the committed face loads");
    let basis = face.basis().expect("a basis");
    let rest = face.model.mesh.positions.clone();
    let mut f = FapFrame::default();
    for n in [6, 7, 12, 13, 53, 54, 59, 60] {
        f.set(n, 400);
    }
    let mut out = Vec::new();
    basis.deform(&rest, &f, &mut out);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(committed().join("face.json")).unwrap()).unwrap();
    let corners = manifest["regions"].as_array().unwrap().iter().find(|r| r["name"] == "corners").expect("corners");
    let allowed: std::collections::BTreeSet<u64> =
        corners["vertices"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    for (i, (a, b)) in rest.iter().zip(&out).enumerate() {
        assert!(a == b || allowed.contains(&(i as u64)), "position {i} outside `corners` moved with the corners");
    }
    // The upper teeth strip's middle row: crowns (bright) and the gaps between them (dark).
    let tex = image::open(committed().join("texture.jpg")).expect("the texture").into_rgb8();
    let below = james_face::STRIP_ROWS
        + james_face::TEETH_ROWS
        + james_face::LOWER_TEETH_ROWS
        + james_face::TONGUE_ROWS
        + james_face::eyes::EYE_ROWS;
    let y = tex.height() - below + james_face::STRIP_ROWS + james_face::TEETH_ROWS * 2 / 3;
    let luma: Vec<f32> = (0..tex.width())
        .map(|x| {
            let p = tex.get_pixel(x, y).0;
            0.3 * f32::from(p[0]) + 0.59 * f32::from(p[1]) + 0.11 * f32::from(p[2])
        })
        .collect();
    let mid = tex.width() as usize / 2;
    let front = &luma[mid - 300..mid + 300];
    let bright = front.iter().filter(|&&l| l > 180.0).count();
    let mut gaps = 0;
    for w in front.windows(2) {
        if w[0] > 150.0 && w[1] <= 150.0 {
            gaps += 1;
        }
    }
    assert!(bright > 150, "{bright} bright crown pixels across the front teeth");
    assert!(gaps >= 5, "{gaps} gaps between the front teeth");
}

#[test]
fn a_laughing_frame_moves_the_lips_as_far_as_it_says_keeps_their_thickness_and_lifts_the_cheeks() {
    // docs/figures/laugh.fap: a webcam track of a broad laugh, inner and outer contours both sent.
    let face = Face::load_dir(committed()).expect("the committed face loads");
    let basis = face.basis().expect("a basis");
    let fapu = face.model.fapu().expect("FAPU");
    let rest = face.model.mesh.positions.clone();
    let mut frame = FapFrame::default();
    let inner = [(4u8, -420), (5, -194), (6, 272), (7, 231), (8, -459), (9, -475), (10, -108), (11, -87), (12, 448)];
    for (n, v) in inner.into_iter().chain([(13, 491)]) {
        frame.set(n, v);
    }
    for (n, v) in [(51u8, -420), (52, -194), (53, 290), (54, 290), (55, -459), (56, -475), (57, -108)] {
        frame.set(n, v);
    }
    for (n, v) in [(58u8, -87), (59, 500), (60, 500)] {
        frame.set(n, v);
    }
    let mut out = Vec::new();
    basis.deform(&rest, &frame, &mut out);
    let moved = |g: u8, i: u8| point(&face, &out, g, i) - point(&face, &rest, g, i);
    let (mw, mns) = (fapu.mw as f32, fapu.mns as f32);
    // The left corner (2.4 = 8.3, one vertex) goes out by the mean of FAP6 and FAP53, not their sum.
    let out_l = moved(8, 3).x / mw;
    assert!((out_l - 281.0).abs() < 1.0, "the left corner went out {out_l} MW, FAP6 272 and FAP53 290");
    let up_l = moved(8, 3).y / mns;
    assert!((up_l - 474.0).abs() < 30.0, "the left corner rose {up_l} MNS, FAP12 448 and FAP59 500");
    // The upper lip's middle rises about as far as its contour FAPs say (420–475 MNS), not twice.
    let up = moved(2, 2).y / mns;
    assert!((420.0..=480.0).contains(&up), "2.2 rose {up} MNS");
    // Each lip keeps its thickness (outer contour point to inner) within 15 %.
    for (outer, inner) in [((8, 1), (2, 2)), ((8, 2), (2, 3)), ((8, 5), (2, 6)), ((8, 6), (2, 7))] {
        let t = |ps: &[glam::Vec3]| point(&face, ps, outer.0, outer.1).distance(point(&face, ps, inner.0, inner.1));
        let ratio = t(&out) / t(&rest);
        assert!((0.85..1.15).contains(&ratio), "{outer:?}–{inner:?}: thickness ×{ratio}");
    }
    // The cheeks under the eyes rise with the corners, by the engine's share; the lower lids stay.
    for (cheek, corner, lid) in [((5, 3), (8, 3), (3, 3)), ((5, 4), (8, 4), (3, 4))] {
        let share = moved(cheek.0, cheek.1).y / moved(corner.0, corner.1).y;
        assert!((0.3..0.5).contains(&share), "{cheek:?} rose ×{share} of its corner");
        assert_eq!(moved(lid.0, lid.1), glam::Vec3::ZERO, "the lower lid {lid:?} stays");
    }
}
