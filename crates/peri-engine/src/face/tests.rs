//! Loading face folders, good and bad, from files in memory.

use std::collections::BTreeMap;

use fap_codec::{FAP_TABLE, FeaturePoint};

use super::manifest::{DrivingEntry, FORMAT, PeriEntry};
use super::*;
use crate::model::synthetic::POINTS;
use crate::peri::RatioImage;
use crate::texture::Rect;

/// A 100 × 100-cell grid over x in −10..10, y in −6..14 with the synthetic feature points snapped
/// to it, a 64 × 64 texture, one PERI: the files of a face folder.
struct Fixture {
    manifest: Manifest,
    obj: String,
    texture: Vec<u8>,
    ratio: Vec<u8>,
}

const CELLS: u32 = 100;

fn snapped(p: [f32; 3]) -> u32 {
    let i = ((p[0] + 10.0) / 0.2).round() as u32;
    let j = ((p[1] + 6.0) / 0.2).round() as u32;
    j * (CELLS + 1) + i
}

fn fixture() -> Fixture {
    let n = CELLS + 1;
    let mut obj = String::new();
    for j in 0..n {
        for i in 0..n {
            obj += &format!("v {} {} 0\n", -10.0 + i as f32 * 0.2, -6.0 + j as f32 * 0.2);
        }
    }
    for j in 0..n {
        for i in 0..n {
            obj += &format!("vt {} {}\n", i as f32 / CELLS as f32, j as f32 / CELLS as f32);
        }
    }
    for j in 0..CELLS {
        for i in 0..CELLS {
            let a = j * n + i + 1;
            let (b, c, d) = (a + 1, a + n + 1, a + n);
            obj += &format!("f {a}/{a} {b}/{b} {c}/{c}\nf {a}/{a} {c}/{c} {d}/{d}\n");
        }
    }
    let feature_points: BTreeMap<String, u32> =
        POINTS.iter().map(|(g, i, p)| (format!("{g}.{i}"), snapped(*p))).collect();
    let have = |p: &FeaturePoint| feature_points.contains_key(&p.to_string());
    let animates: Vec<u8> =
        FAP_TABLE.iter().filter(|f| f.number >= 3 && f.feature_points.iter().all(have)).map(|f| f.number).collect();
    let mut texture = Texture::filled(64, 64, [200, 150, 120]);
    texture.set(3, 4, [10, 20, 30]);
    let ratio = RatioImage::from_ratios(8, 4, &[0.5; 32]).unwrap();
    let manifest = Manifest {
        format: FORMAT.into(),
        name: "grid".into(),
        description: String::new(),
        mesh: "mesh.obj".into(),
        texture: "texture.png".into(),
        feature_points,
        animates: Some(animates),
        regions: vec![],
        rig: Default::default(),
        peris: vec![PeriEntry {
            name: "forehead".into(),
            source: PeriSource::Synthetic,
            rect: [20, 10, 8, 4],
            front: "peris/forehead.png".into(),
            side: None,
            side_source: None,
            driving: vec![DrivingEntry { fap: 31, sign: 1.0 }],
            fmax: 300.0,
            anchors: BTreeMap::new(),
        }],
    };
    Fixture { manifest, obj, texture: texture_png(&texture), ratio: ratio_png::encode(&ratio) }
}

fn load_with(f: &Fixture, manifest_json: &str) -> Result<Face, FaceError> {
    let files: [(&str, &[u8]); 4] = [
        ("face.json", manifest_json.as_bytes()),
        ("mesh.obj", f.obj.as_bytes()),
        ("texture.png", &f.texture),
        ("peris/forehead.png", &f.ratio),
    ];
    Face::load(&MemoryFiles { label: "test", files: &files })
}

fn load(f: &Fixture) -> Result<Face, FaceError> {
    load_with(f, &serde_json::to_string_pretty(&f.manifest).unwrap())
}

#[test]
fn a_good_folder_loads_with_everything_it_names() {
    let f = fixture();
    let face = load(&f).unwrap();
    assert_eq!(face.model.mesh.positions.len(), 101 * 101);
    assert_eq!(face.texture.get(3, 4), [10, 20, 30]);
    assert_eq!(face.peris.len(), 1);
    let p = &face.peris[0];
    assert!(!p.placed);
    assert_eq!(p.peri.rect, Rect::new(20, 10, 8, 4));
    assert_eq!(p.peri.front, RatioImage::from_ratios(8, 4, &[0.5; 32]).unwrap());
    // FAPU from the snapped points: ES0 = 3.5.x − 3.6.x = 6.
    assert!((face.model.fapu().unwrap().es * 1024.0 - 6.0).abs() < 1e-4);
    assert!(face.basis().is_ok());
}

#[test]
fn ratio_pngs_store_log_ratios_exactly() {
    let logs: Vec<i16> = (0..64).map(|k| (k * 97 % 6145) as i16 - 3072).collect();
    let r = RatioImage::from_logs(16, 4, logs).unwrap();
    assert_eq!(ratio_png::decode(&ratio_png::encode(&r)).unwrap(), r);
}

#[test]
fn a_peri_whose_anchors_lie_elsewhere_is_placed_by_them() {
    let mut f = fixture();
    // Anchors 2.4 px left of where the face's feature points lie: the PERI moves right by as much.
    let face = load(&f).unwrap();
    let mut anchors = BTreeMap::new();
    for p in ["4.1", "4.5", "3.5"] {
        let [x, y] = face.texture_point(FeaturePoint::parse(p).unwrap()).unwrap();
        anchors.insert(p.to_string(), [x - 2.4, y]);
    }
    f.manifest.peris[0].anchors = anchors;
    let face = load(&f).unwrap();
    let p = &face.peris[0];
    assert!(p.placed);
    assert_eq!((p.peri.rect.x, p.peri.rect.y), (22, 10), "{}", p.peri.rect);
    // Own anchors: used as stored.
    let own: BTreeMap<String, [f32; 2]> = ["4.1", "4.5", "3.5"]
        .iter()
        .map(|p| (p.to_string(), face.texture_point(FeaturePoint::parse(p).unwrap()).unwrap()))
        .collect();
    f.manifest.peris[0].anchors = own;
    assert!(!load(&f).unwrap().peris[0].placed);
}

fn error_of(f: &Fixture, json: &str) -> String {
    load_with(f, json).unwrap_err().to_string()
}

#[test]
fn json_errors_carry_line_and_column() {
    let f = fixture();
    assert_eq!(
        error_of(&f, "{\n  \"format\": 3\n}"),
        "test/face.json:2:13: invalid type: integer `3`, expected a string"
    );
    let good = serde_json::to_string_pretty(&f.manifest).unwrap();
    let misspelt = good.replacen("\"fmax\"", "\"f_max\"", 1);
    let e = error_of(&f, &misspelt);
    assert!(e.starts_with("test/face.json:") && e.contains("unknown field `f_max`"), "{e}");
}

#[test]
fn bad_values_name_their_place_in_the_manifest() {
    let f = fixture();
    type Edit = Box<dyn Fn(&mut Manifest)>;
    let cases: Vec<(Edit, &str)> = vec![
        (Box::new(|m| m.format = "facecast-face/9".into()), "format: expected \"facecast-face/1\""),
        (Box::new(|m| m.mesh = "../mesh.obj".into()), "mesh: expected a relative path inside the face folder"),
        (Box::new(|m| m.peris[0].driving[0].fap = 2), "peris[0].driving[0].fap: expected a FAP in 3..=68, found 2"),
        (Box::new(|m| m.peris[0].driving[0].sign = 0.5), "peris[0].driving[0].sign: expected 1 or -1"),
        (Box::new(|m| m.peris[0].fmax = 0.0), "peris[0].fmax: expected a positive number"),
        (Box::new(|m| m.peris[0].rect = [60, 10, 8, 4]), "peris[0].rect: rectangle 8x4+60+10 does not fit the 64×64"),
        (
            Box::new(|m| {
                m.feature_points.insert("2.1".into(), 999_999);
            }),
            "feature_points.\"2.1\": expected a position index below 10201",
        ),
        (
            Box::new(|m| {
                m.feature_points.insert("two.one".into(), 1);
            }),
            "feature_points.\"two.one\": expected a feature point",
        ),
        (Box::new(|m| m.animates = Some(vec![3, 69])), "animates[1]: expected a FAP in 3..=68, found 69"),
        (
            Box::new(|m| {
                m.feature_points.remove("2.1");
            }),
            "FAP3 (open_jaw) moves feature point 2.1, which the model does not define",
        ),
        (Box::new(|m| m.peris.push(m.peris[0].clone())), "peris[1].name: expected a unique"),
        (Box::new(|m| m.peris[0].front = "peris/missing.png".into()), "test/peris/missing.png: no such file"),
        (Box::new(|m| m.peris[0].rect = [20, 10, 8, 5]), "test/peris/forehead.png: expected 8×5 values, found 32"),
        (Box::new(|m| m.peris[0].front = "mesh.obj".into()), "test/mesh.obj: not a readable PNG"),
        (
            Box::new(|m| {
                m.peris[0].anchors.insert("4.1".into(), [1.0, 1.0]);
            }),
            "peris[0].anchors: expected none, or at least two",
        ),
    ];
    for (edit, expected) in cases {
        let mut m = f.manifest.clone();
        edit(&mut m);
        let e = error_of(&f, &serde_json::to_string(&m).unwrap());
        assert!(e.contains(expected), "expected «{expected}» in «{e}»");
    }
}

#[test]
fn a_ratio_beyond_three_octaves_names_its_pixel() {
    let mut f = fixture();
    // Re-encode a 16-bit image with one sample out of range, by hand.
    let mut samples = [ratio_png::ZERO; 32];
    samples[9] = ratio_png::ZERO + 4000;
    let bytes: Vec<u8> = samples.iter().flat_map(|s| s.to_ne_bytes()).collect();
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &bytes,
        8,
        4,
        image::ExtendedColorType::L16,
    )
    .unwrap();
    f.ratio = png;
    let e = load(&f).unwrap_err().to_string();
    assert!(e.starts_with("test/peris/forehead.png: pixel (1, 1): expected a ratio in 1/8..=8"), "{e}");
    // An 8-bit PNG is not a ratio image.
    f.ratio = f.texture.clone();
    let e = load(&f).unwrap_err().to_string();
    assert!(e.contains("expected a 16-bit greyscale PNG"), "{e}");
}

#[test]
fn mesh_errors_name_the_obj_and_its_line() {
    let mut f = fixture();
    f.obj = "v 0 0 0\nv 1 x 0\n".into();
    let e = load(&f).unwrap_err().to_string();
    assert!(e.starts_with("test/mesh.obj:2:5: expected a number"), "{e}");
    let mut f = fixture();
    f.obj = f.obj.replacen("vt 0 0\n", "vt 0 1.5\n", 1);
    let e = load(&f).unwrap_err().to_string();
    assert!(e.starts_with("test/mesh.obj: vertex") && e.contains("texture coordinate in 0..=1"), "{e}");
    let mut f = fixture();
    f.texture = b"GIF89a not really".to_vec();
    let e = load(&f).unwrap_err().to_string();
    assert!(e.starts_with("test/texture.png: expected a PNG or JPEG image"), "{e}");
}

#[test]
fn a_folder_on_disk_loads_and_refuses_oversized_files() {
    let f = fixture();
    let dir = std::env::temp_dir().join(format!("facecast-face-test-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("peris")).unwrap();
    std::fs::write(dir.join("face.json"), serde_json::to_string(&f.manifest).unwrap()).unwrap();
    std::fs::write(dir.join("mesh.obj"), &f.obj).unwrap();
    std::fs::write(dir.join("texture.png"), &f.texture).unwrap();
    std::fs::write(dir.join("peris/forehead.png"), &f.ratio).unwrap();
    assert!(Face::load_dir(&dir).is_ok());
    let files = DirFiles(dir.clone());
    assert!(matches!(files.read("mesh.obj", 10), Err(FaceError::TooLarge { limit: 10, .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_manifest_writer_keeps_field_order_and_puts_number_arrays_on_one_line() {
    let f = fixture();
    let text = f.manifest.to_json();
    assert!(text.starts_with("{\n  \"format\": \"facecast-face/1\",\n  \"name\": \"grid\""), "{}", &text[..80]);
    assert!(text.contains("\"rect\": [20, 10, 8, 4]"), "number arrays on one line");
    assert!(text.ends_with("}\n"));
    let back: Manifest = serde_json::from_str(&text).unwrap();
    assert_eq!(back, f.manifest);
}
