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
