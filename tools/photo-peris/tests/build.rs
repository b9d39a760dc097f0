//! The photo pipeline on frames made here (the committed landmarks of real frames, flat images), so
//! it runs without the asset cache.

use std::collections::BTreeMap;
use std::path::Path;

use fap_codec::FeaturePoint;
use peri_engine::Rect;
use peri_engine::Texture;
use peri_engine::face::PeriSource;
use photo_peris::specs::Origin;
use photo_peris::{LANDMARKS, Photo, SPECS, Target, View, build};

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

const FEATURE_POINTS: [(&str, usize); 12] = [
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
];

fn target() -> Target {
    // The astronaut's landmarks, as if the texture were the 512² photo itself.
    let points = landmarks("astronaut");
    let mut feature_points = BTreeMap::new();
    for (name, i) in FEATURE_POINTS {
        feature_points.insert(FeaturePoint::parse(name).unwrap(), points[i]);
    }
    let views = vec![View { area: Rect::new(0, 0, 512, 512), points }];
    Target { texture: Texture::filled(512, 512, [190, 150, 130]), views, feature_points }
}

fn photo_names() -> Vec<&'static str> {
    let mut names: Vec<&str> = SPECS
        .iter()
        .filter_map(|s| match s.origin {
            Origin::Photos(n, e) => Some([n, e]),
            Origin::PaintedForehead => None,
        })
        .flatten()
        .collect();
    names.sort();
    names.dedup();
    names
}

fn is_neutral(name: &str) -> bool {
    SPECS.iter().any(|s| matches!(s.origin, Origin::Photos(n, _) if n == name))
}

/// Flat frames; the expressive ones in `expressive`, with a dark horizontal line through the
/// every eighth row when `creased` (fine lines: the skin's detail, which lighting matching keeps).
fn photos(expressive: [u8; 3], creased: bool) -> BTreeMap<String, Photo> {
    let mut out = BTreeMap::new();
    for name in photo_names() {
        let neutral = is_neutral(name);
        let mut image = Texture::filled(1280, 720, if neutral { [200, 160, 140] } else { expressive });
        if creased && !neutral {
            for y in (4..720).step_by(8) {
                for x in 0..1280 {
                    image.set(x, y, [60, 48, 42]);
                }
            }
        }
        out.insert(name.to_string(), Photo { image, points: landmarks(name) });
    }
    out
}

fn ratio(b: &photo_peris::Built) -> peri_engine::peri::RatioImage {
    peri_engine::face::ratio_png::decode(&b.files[0].1).unwrap()
}

#[test]
fn identical_frames_give_ratio_one_and_the_painted_forehead_darkens() {
    let t = target();
    let tris = fan(&t.views[0].points);
    let built = build(&t, &photos([200, 160, 140], false), &tris).unwrap();
    assert_eq!(built.len(), SPECS.len());
    for b in &built {
        let r = ratio(b);
        match b.entry.source {
            PeriSource::Photo => assert!(r.logs().iter().all(|&l| l == 0), "{}: a ratio other than 1", b.entry.name),
            PeriSource::Synthetic => assert!(r.logs().iter().any(|&l| l < -256), "{}: no furrows", b.entry.name),
        }
        let [x, y, w, h] = b.entry.rect;
        assert!(x + w <= 512 && y + h <= 512 && w > 4 && h > 4, "{}: {:?}", b.entry.name, b.entry.rect);
        assert_eq!(b.entry.anchors.len(), 3);
    }
    // The smile creases have side views, synthetic and marked so.
    let dimple = built.iter().find(|b| b.entry.name == "dimple_l").unwrap();
    assert_eq!(dimple.entry.side.as_deref(), Some("peris/dimple_l_side.png"));
    assert_eq!(dimple.entry.side_source, Some(PeriSource::Synthetic));
    assert_eq!(dimple.files.len(), 2);
}

#[test]
fn a_change_of_exposure_is_matched_away_and_a_crease_is_kept() {
    let t = target();
    let tris = fan(&t.views[0].points);
    // A uniformly darker expressive frame: the camera's exposure, not the skin.
    let built = build(&t, &photos([120, 96, 84], false), &tris).unwrap();
    for b in built.iter().filter(|b| b.entry.source == PeriSource::Photo) {
        let worst = ratio(b).logs().iter().map(|l| l.unsigned_abs()).max().unwrap();
        assert!(worst <= 40, "{}: a flat change of exposure left a log ratio of {worst}/1024", b.entry.name);
    }
    // Dark lines in the expressive frames: they darken the ratio, the border ring stays exactly 1,
    // and nothing lightens past the cap.
    let built = build(&t, &photos([200, 160, 140], true), &tris).unwrap();
    for b in built.iter().filter(|b| b.entry.source == PeriSource::Photo) {
        let r = ratio(b);
        let (w, h) = (r.width() as usize, r.height() as usize);
        let darkest = r.logs().iter().min().unwrap();
        assert!(*darkest < -512, "{}: nothing darkens (darkest {darkest})", b.entry.name);
        assert!(r.logs().iter().all(|&l| l <= 207), "{}: lighter than 1.15", b.entry.name);
        for x in 0..w {
            assert_eq!((r.logs()[x], r.logs()[(h - 1) * w + x]), (0, 0), "{}", b.entry.name);
        }
    }
}

#[test]
fn on_an_atlas_of_two_photographs_each_side_is_built_on_the_view_that_sees_it_best() {
    // Two views side by side in a 1024 × 512 texture: the left one squeezes the face's left half
    // (as a camera at the face's right sees it), the right one its right half.
    let points = landmarks("astronaut");
    let mid = points[168][0];
    let squeeze = |p: [f32; 2], left_far: bool, dx: f32| {
        let far = if left_far { p[0] > mid } else { p[0] < mid };
        [if far { mid + (p[0] - mid) * 0.5 } else { p[0] } + dx, p[1]]
    };
    let a: Vec<[f32; 2]> = points.iter().map(|&p| squeeze(p, true, 0.0)).collect();
    let b: Vec<[f32; 2]> = points.iter().map(|&p| squeeze(p, false, 512.0)).collect();
    let mut feature_points = BTreeMap::new();
    for (name, i) in FEATURE_POINTS {
        // The mesh takes the face's right half from view a, its left half from view b.
        let at = if points[i][0] < mid { a[i] } else { b[i] };
        feature_points.insert(FeaturePoint::parse(name).unwrap(), at);
    }
    let views = vec![
        View { area: Rect::new(0, 0, 512, 512), points: a },
        View { area: Rect::new(512, 0, 512, 512), points: b },
    ];
    let t = Target { texture: Texture::filled(1024, 512, [190, 150, 130]), views, feature_points };
    let tris = fan(&t.views[0].points);
    let built = build(&t, &photos([200, 160, 140], true), &tris).unwrap();
    let names: Vec<&str> = built.iter().map(|b| b.entry.name.as_str()).collect();
    assert_eq!(
        names,
        ["forehead_r", "forehead_l", "glabella_r", "glabella_l", "canthus_l", "canthus_r", "dimple_l", "dimple_r"]
    );
    for b in &built {
        let [x, _, w, _] = b.entry.rect;
        let in_b = x >= 512;
        assert!(in_b || x + w <= 512, "{}: {:?} straddles the views", b.entry.name, b.entry.rect);
        let left = b.entry.name.ends_with("_l");
        assert_eq!(in_b, left, "{}: built on the wrong view", b.entry.name);
        for (p, at) in &b.entry.anchors {
            assert_eq!(at[0] >= 512.0, in_b, "{}: anchor {p} at {at:?} is in the other view", b.entry.name);
        }
    }
}
