//! The photo pipeline on frames made here (the committed landmarks of real frames, flat images), so
//! it runs without the asset cache.

use std::collections::BTreeMap;
use std::path::Path;

use fap_codec::FeaturePoint;
use peri_engine::Texture;
use photo_peris::{LANDMARKS, Photo, SPECS, Target, build};

fn landmarks(name: &str) -> Vec<[f32; 2]> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/landmarks").join(format!("{name}.json"));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    doc["landmarks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap() as f32, p[1].as_f64().unwrap() as f32])
        .collect()
}

/// A fan of triangles over the landmarks: every landmark joined to its two successors around the
/// first one (enough to cover their hull for this test).
fn fan(points: &[[f32; 2]]) -> Vec<[u32; 3]> {
    let c = points.iter().fold([0.0f32; 2], |a, p| [a[0] + p[0] / LANDMARKS as f32, a[1] + p[1] / LANDMARKS as f32]);
    let mut order: Vec<usize> = (0..LANDMARKS).collect();
    order.sort_by(|&a, &b| {
        let ang = |i: usize| (points[i][1] - c[1]).atan2(points[i][0] - c[0]);
        ang(a).total_cmp(&ang(b))
    });
    let hub = order[0] as u32;
    order.windows(2).skip(1).map(|w| [hub, w[0] as u32, w[1] as u32]).collect()
}

fn target() -> Target {
    // The astronaut's landmarks, as if the texture were the 512² photo itself.
    let points = landmarks("astronaut");
    let mut feature_points = BTreeMap::new();
    for (name, i) in [
        ("4.1", 285),
        ("4.2", 55),
        ("9.15", 2),
        ("3.7", 263),
        ("3.11", 362),
        ("4.5", 276),
        ("3.8", 33),
        ("3.12", 133),
        ("4.6", 46),
        ("8.3", 291),
        ("8.4", 61),
        ("8.1", 0),
    ] {
        feature_points.insert(FeaturePoint::parse(name).unwrap(), points[i]);
    }
    Target { texture: Texture::filled(512, 512, [190, 150, 130]), points, feature_points }
}

fn photos(expressive: [u8; 3]) -> BTreeMap<String, Photo> {
    let mut out = BTreeMap::new();
    for spec in SPECS {
        for (k, name) in [spec.pair.0, spec.pair.1].into_iter().enumerate() {
            let colour = if k == 0 { [200, 160, 140] } else { expressive };
            out.insert(name.to_string(), Photo { image: Texture::filled(640, 360, colour), points: landmarks(name) });
        }
    }
    out
}

#[test]
fn identical_frames_give_ratio_one_everywhere() {
    let t = target();
    let tris = fan(&t.points);
    let built = build(&t, &photos([200, 160, 140]), &tris).unwrap();
    assert_eq!(built.len(), SPECS.len());
    for b in &built {
        let r = peri_engine::face::ratio_png::decode(&b.png).unwrap();
        assert!(r.logs().iter().all(|&l| l == 0), "{}: a ratio other than 1", b.entry.name);
        let [x, y, w, h] = b.entry.rect;
        assert!(x + w <= 512 && y + h <= 512 && w > 4 && h > 4, "{}: {:?}", b.entry.name, b.entry.rect);
        assert_eq!(b.entry.anchors.len(), 3);
    }
}

#[test]
fn a_darker_expressive_frame_darkens_inside_and_keeps_the_border() {
    let t = target();
    let tris = fan(&t.points);
    let built = build(&t, &photos([100, 80, 70]), &tris).unwrap();
    for b in &built {
        let r = peri_engine::face::ratio_png::decode(&b.png).unwrap();
        let (w, h) = (r.width() as usize, r.height() as usize);
        assert!(r.logs().iter().any(|&l| l < -512), "{}: nothing darkens", b.entry.name);
        // Step 3: the border ring is copied, ratio exactly 1.
        for x in 0..w {
            assert_eq!((r.logs()[x], r.logs()[(h - 1) * w + x]), (0, 0), "{}", b.entry.name);
        }
    }
}
