//! The properties the fuzz targets of the engine's decoders check, kept in the library so that
//! `fuzz/` and the corpus replay test (`tests/fuzz_corpus.rs`) run exactly the same code. Each
//! function takes arbitrary bytes and panics only when a property is broken — a bug in this crate.

use crate::face::{Face, MemoryFiles, ratio_png, texture_png};
use crate::model::parse_obj;
use crate::texture::Texture;

/// OBJ: whatever parses is a consistent mesh (every index in range).
pub fn obj_parse(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(mesh) = parse_obj(text) else { return };
    for v in &mesh.vertices {
        assert!((v.position as usize) < mesh.positions.len());
    }
    for t in &mesh.triangles {
        assert!(t.iter().all(|&i| (i as usize) < mesh.vertices.len()));
    }
}

/// Ratio PNGs: whatever decodes encodes back to a PNG that decodes to the same ratio image.
pub fn ratio_png_round_trip(data: &[u8]) {
    let Ok(ratio) = ratio_png::decode(data) else { return };
    let again = ratio_png::decode(&ratio_png::encode(&ratio)).expect("an encoded ratio image decodes");
    assert_eq!(again, ratio);
}

/// The small face the manifest target loads: twelve positions (a quad and the FAPU feature
/// points), a 16 × 16 texture and a 4 × 4 ratio image.
pub const MANIFEST_MESH: &str = "v -10 -10 0\nv 10 -10 0\nv 10 20 0\nv -10 20 0\n\
v 3 10.4 0\nv 3 9.6 0\nv 3 10 0\nv -3 10 0\nv 0 5 0\nv 0 2 0\nv 2.5 1.5 0\nv -2.5 1.5 0\n\
vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";

/// `face.json`: any manifest either loads into a face whose parts are consistent, or is refused
/// with an error; never a panic. The mesh, texture and one ratio image are fixed.
pub fn face_manifest(data: &[u8]) {
    let texture = texture_png(&Texture::filled(16, 16, [180, 140, 120]));
    let ratio = ratio_png::encode(&crate::peri::RatioImage::from_ratios(4, 4, &[0.7; 16]).expect("valid ratios"));
    let files: [(&str, &[u8]); 4] =
        [("face.json", data), ("mesh.obj", MANIFEST_MESH.as_bytes()), ("texture.png", &texture), ("p.png", &ratio)];
    let Ok(face) = Face::load(&MemoryFiles { label: "fuzz", files: &files }) else { return };
    let n = face.model.mesh.positions.len();
    assert!(face.model.feature_points.values().all(|&v| (v as usize) < n));
    assert!(face.regions.iter().all(|r| r.positions.iter().all(|&v| (v as usize) < n)));
    for p in &face.peris {
        assert!(p.peri.rect.fits(face.texture.width(), face.texture.height()));
    }
    let _ = face.basis();
}

/// Deformation bases: whatever reads writes back to the same bytes, and deforms without panicking.
pub fn basis_round_trip(data: &[u8]) {
    let Ok(basis) = crate::DeformationBasis::from_bytes(data) else { return };
    let bytes = basis.to_bytes();
    assert_eq!(crate::DeformationBasis::from_bytes(&bytes).as_ref(), Ok(&basis));
    assert_eq!(bytes, data, "a basis has one encoding");
    let rest = vec![glam::Vec3::ZERO; basis.position_count() as usize];
    let mut frame = fap_codec::FapFrame::default();
    for n in 3..=68u8 {
        frame.set(n, 100);
    }
    let mut out = Vec::new();
    basis.deform(&rest, &frame, &mut out);
}
