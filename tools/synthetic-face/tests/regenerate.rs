//! The committed face folder is exactly what the program makes, and it loads and animates.

use std::path::{Path, PathBuf};

use fap_codec::{FapFrame, FeaturePoint};
use peri_engine::Face;

const HINT: &str = "re-run `cargo run -p synthetic-face --release -- assets/faces/synthetic` and commit";

fn committed() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/faces/synthetic")
}

fn files_under(dir: &Path, prefix: &str, out: &mut Vec<String>) {
    let mut entries: Vec<_> =
        std::fs::read_dir(dir).expect("a readable folder").map(|e| e.expect("an entry")).collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = format!("{prefix}{}", e.file_name().to_string_lossy());
        if e.file_type().expect("a file type").is_dir() {
            files_under(&e.path(), &format!("{name}/"), out);
        } else {
            out.push(name);
        }
    }
}

#[test]
fn the_committed_folder_is_what_the_program_makes() {
    let generated = synthetic_face::generate();
    let tmp = std::env::temp_dir().join(format!("synthetic-face-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    synthetic_face::write(&tmp, &generated).expect("writing into a temporary folder");
    let mut fresh = Vec::new();
    files_under(&tmp, "", &mut fresh);
    for path in &fresh {
        let new = std::fs::read(tmp.join(path)).expect("the file just written");
        let old = std::fs::read(committed().join(path)).unwrap_or_else(|e| panic!("{path}: {e}: {HINT}"));
        assert!(
            new == old,
            "{path} is not what the generator makes ({} bytes, committed {}): {HINT}",
            new.len(),
            old.len()
        );
    }
    let mut old = Vec::new();
    files_under(&committed(), "", &mut old);
    assert_eq!(old, fresh, "the committed folder has other files than the generator makes: {HINT}");
    let _ = std::fs::remove_dir_all(&tmp);
    let total: usize = generated.files.iter().map(|(_, b)| b.len()).sum();
    assert!(total < 1_500_000, "the folder should stay under about 1.5 MB, it is {total} bytes");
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
    for (v, name) in
        [(fapu.irisd, "IRISD0"), (fapu.es, "ES0"), (fapu.ens, "ENS0"), (fapu.mns, "MNS0"), (fapu.mw, "MW0")]
    {
        assert!(v > 0.0, "{name} must be positive");
    }
    let ratio = fapu.es / fapu.mw;
    assert!((1.15..1.45).contains(&ratio), "eye separation / mouth width = {ratio}");
    assert!((fapu.irisd * k - 1.2).abs() < 1e-3 && (fapu.mw * k - 4.5).abs() < 1e-3, "{fapu:?}");
    assert_eq!(face.animates.len(), 66, "every low-level FAP");
    let names: Vec<&str> = face.peris.iter().map(|p| p.peri.name.as_str()).collect();
    assert_eq!(names, ["forehead", "glabella", "canthus_l", "canthus_r", "dimple_l", "dimple_r"]);
    assert!(face.peris.iter().all(|p| !p.placed && p.anchors.len() >= 3), "anchors match this texture exactly");
    assert!(face.peris.iter().filter(|p| p.side_file.is_some()).count() == 2);

    let rest = face.model.mesh.positions.clone();
    let mut out = Vec::new();
    let frame = |set: &[(u8, i32)]| {
        let mut f = FapFrame::default();
        for &(n, v) in set {
            f.set(n, v);
        }
        f
    };
    // The jaw drops the chin by the FAP's amount and parts the lips; the upper lip stays.
    basis.deform(&rest, &frame(&[(3, 400)]), &mut out);
    let mns = fapu.mns as f32;
    let drop = point(&face, &rest, 2, 1).y - point(&face, &out, 2, 1).y;
    assert!((drop - 400.0 * mns).abs() < 1e-3, "chin drop {drop}");
    assert_eq!(point(&face, &out, 2, 2), point(&face, &rest, 2, 2));
    assert!(point(&face, &out, 2, 2).y - point(&face, &out, 2, 3).y > 0.5, "the lips part");
    // The lower lip's FAP leaves the upper lip alone, and the upper lid's leaves the lower lid.
    basis.deform(&rest, &frame(&[(5, 200)]), &mut out);
    assert_eq!(point(&face, &out, 2, 2), point(&face, &rest, 2, 2));
    assert!(point(&face, &out, 2, 3).y > point(&face, &rest, 2, 3).y);
    // Closing the eyelids brings each upper lid onto its lower lid.
    let close = synthetic_face::close_eyelid_value();
    basis.deform(&rest, &frame(&[(19, close), (20, close)]), &mut out);
    for (up, low) in [(1, 3), (2, 4)] {
        assert_eq!(point(&face, &out, 3, low), point(&face, &rest, 3, low));
        assert!(point(&face, &out, 3, up).y <= point(&face, &out, 3, low).y, "3.{up} closes onto 3.{low}");
    }
    // Brows move skin, never the eyeballs.
    basis.deform(&rest, &frame(&[(31, 300), (33, 300), (35, 300)]), &mut out);
    let eye = &face.rig.eyes[0].as_ref().expect("a left eyeball").1;
    assert!(eye.iter().all(|&i| out[i as usize] == rest[i as usize]));
    assert!(point(&face, &out, 4, 3).y > point(&face, &rest, 4, 3).y);
}
