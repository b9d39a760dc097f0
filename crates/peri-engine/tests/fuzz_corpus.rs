//! Replays the committed fuzz corpus of the engine's decoders (`fuzz/corpus/<target>/`) and any
//! crashes found (`fuzz/regressions/<target>/`) through the checks the fuzz targets run.

use peri_engine::fuzz_checks;

#[path = "../../../fuzz/replay.rs"]
mod replay;
use replay::replay;

#[test]
fn obj_parse_corpus() {
    replay("obj_parse", fuzz_checks::obj_parse);
}

#[test]
fn ratio_png_round_trip_corpus() {
    replay("ratio_png_round_trip", fuzz_checks::ratio_png_round_trip);
}

#[test]
fn face_manifest_corpus() {
    replay("face_manifest", fuzz_checks::face_manifest);
}

/// The valid seed really loads, so the target reaches past the manifest's checks.
#[test]
fn the_manifest_seed_loads() {
    let seed =
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/corpus/face_manifest/seed-valid.json")).unwrap();
    let texture = peri_engine::face::texture_png(&peri_engine::Texture::filled(16, 16, [180, 140, 120]));
    let ratio = peri_engine::face::ratio_png::encode(&peri_engine::RatioImage::from_ratios(4, 4, &[0.7; 16]).unwrap());
    let files: [(&str, &[u8]); 4] = [
        ("face.json", &seed),
        ("mesh.obj", fuzz_checks::MANIFEST_MESH.as_bytes()),
        ("texture.png", &texture),
        ("p.png", &ratio),
    ];
    let face = peri_engine::Face::load(&peri_engine::face::MemoryFiles { label: "seed", files: &files }).unwrap();
    assert_eq!(face.peris.len(), 2);
    assert!(face.peris[1].placed);
}

#[test]
fn basis_round_trip_corpus() {
    replay("basis_round_trip", fuzz_checks::basis_round_trip);
}

/// The basis seed is the synthetic face's basis (`FACECAST_BLESS=1` rewrites it after a format
/// change), so the fuzzer starts from a complete file with every section.
#[test]
fn the_basis_seed_is_the_synthetic_face() {
    let (model, rig) = peri_engine::model::synthetic::flat_face(6);
    let basis = peri_engine::DeformationBasis::new(&model, &Default::default(), &rig).unwrap();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/corpus/basis_round_trip/seed-synthetic.bin");
    if std::env::var_os("FACECAST_BLESS").is_some() {
        std::fs::write(path, basis.to_bytes()).unwrap();
    }
    assert_eq!(std::fs::read(path).unwrap(), basis.to_bytes(), "FACECAST_BLESS=1 rewrites the seed");
}
