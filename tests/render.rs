//! End-to-end tests of `facecast render`, `model inspect` and `peri build`, on the embedded face
//! and on a copy of its folder; and the golden images.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use image::AnimationDecoder;

fn facecast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facecast")).args(args).output().expect("facecast runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture() -> String {
    root().join("tests/fixtures/golden.fap").to_str().unwrap().to_string()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facecast-render-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(args: &[&str]) -> Output {
    let o = facecast(args);
    assert!(o.status.success(), "facecast {}: {}", args.join(" "), stderr(&o));
    o
}

fn fails(args: &[&str], expected: &str) {
    let o = facecast(args);
    assert_eq!(o.status.code(), Some(2), "facecast {} should fail: {}", args.join(" "), stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(expected), "facecast {}: expected «{expected}» in «{e}»", args.join(" "));
    // One line (clap adds a hint line to argument errors).
    let lines = e.lines().filter(|l| !l.trim().is_empty() && !l.starts_with("For more information")).count();
    assert_eq!(lines, 1, "one line: {e}");
}

fn rgb(path: &Path) -> image::RgbImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).into_rgb8()
}

#[test]
fn a_png_a_folder_a_gif_and_a_webp() {
    let dir = temp_dir("outputs");
    let png = dir.join("one.png");
    ok(&["render", &fixture(), "--out", png.to_str().unwrap(), "--frame", "2", "--size", "96"]);
    assert_eq!(rgb(&png).dimensions(), (96, 96));

    let compare = dir.join("compare.png");
    ok(&["render", &fixture(), "--out", compare.to_str().unwrap(), "--frame", "1", "--size", "64", "--compare"]);
    let c = rgb(&compare);
    assert_eq!(c.dimensions(), (128, 64));
    // The smile's PERIs change the right half, never the geometry: the halves differ, only a little.
    let (mut differ, mut total) = (0, 0);
    for y in 0..64 {
        for x in 0..64 {
            total += 1;
            if c.get_pixel(x, y) != c.get_pixel(x + 64, y) {
                differ += 1;
            }
        }
    }
    assert!(differ > 0 && differ < total / 2, "{differ} of {total} pixels differ between the views");

    let folder = dir.join("frames");
    ok(&["render", &fixture(), "--out", folder.to_str().unwrap(), "--size", "32"]);
    let mut names: Vec<String> =
        std::fs::read_dir(&folder).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["frame_00000.png", "frame_00001.png", "frame_00002.png", "frame_00003.png", "frame_00004.png"]);

    let gif = dir.join("a.gif");
    ok(&["render", &fixture(), "--out", gif.to_str().unwrap(), "--size", "48"]);
    let file = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
    let frames = image::codecs::gif::GifDecoder::new(file).unwrap().into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 5);
    assert!(frames.iter().all(|f| f.delay().numer_denom_ms() == (40, 1)), "25 fps is 40 ms a frame");

    let webp = dir.join("a.webp");
    ok(&["render", &fixture(), "--out", webp.to_str().unwrap(), "--size", "48", "--no-peri"]);
    let decoder =
        image::codecs::webp::WebPDecoder::new(std::io::BufReader::new(std::fs::File::open(&webp).unwrap())).unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 5);
    // Lossless: each frame is the folder's PNG of the same frame, drawn without PERIs.
    let no_peri = dir.join("no-peri");
    ok(&["render", &fixture(), "--out", no_peri.to_str().unwrap(), "--size", "48", "--no-peri"]);
    for (i, f) in frames.iter().enumerate() {
        let png = rgb(&no_peri.join(format!("frame_{i:05}.png")));
        let webp_rgb = image::DynamicImage::ImageRgba8(f.buffer().clone()).into_rgb8();
        assert!(png == webp_rgb, "frame {i} differs between the WebP and the PNG");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn render_refuses_bad_requests_in_one_line() {
    let dir = temp_dir("errors");
    let out = dir.join("x.png");
    let out = out.to_str().unwrap();
    fails(&["render", &fixture(), "--out", dir.join("x.bmp").to_str().unwrap()], "expected an output ending in .png");
    fails(&["render", &fixture(), "--out", out, "--frame", "5"], "--frame 5: expected an index below 5");
    fails(&["render", &fixture(), "--out", out, "--model", "/no/such/face"], "expected a face folder");
    let bad = dir.join("bad.fap");
    std::fs::write(&bad, "2.1 x 25 1\n0 0 1\n").unwrap();
    fails(&["render", bad.to_str().unwrap(), "--out", out], "bad.fap:2:");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn model_inspect_json_has_the_documented_keys() {
    let o = ok(&["model", "inspect", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["vertices", "triangles", "feature_points", "fapu", "peris"] {
        assert!(!v[key].is_null(), "{key} missing");
    }
    assert!(v["vertices"].as_u64().unwrap() > 0 && v["triangles"].as_u64().unwrap() > 0);
    let peris = v["peris"].as_array().unwrap();
    assert!(!peris.is_empty());
    for p in peris {
        for key in ["name", "driving_faps", "fmax", "rect", "has_side_view", "source"] {
            assert!(!p[key].is_null(), "PERI {}: {key} missing", p["name"]);
        }
        assert!(["photo", "synthetic"].contains(&p["source"].as_str().unwrap()));
    }
    // FAPU come from the feature points: ES0 = 3.5.x − 3.6.x.
    let fp = &v["feature_points"];
    let es0 = fp["3.5"]["at"][0].as_f64().unwrap() - fp["3.6"]["at"][0].as_f64().unwrap();
    assert!((v["fapu"]["es0"].as_f64().unwrap() - es0).abs() < 1e-4, "{es0} vs {}", v["fapu"]["es0"]);
    let text = ok(&["model", "inspect"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("FAPU"));
}

/// The embedded face is the scanned head, with at least six PERIs: photographed glabella, crow's
/// feet and smile creases; the forehead and the creases' side views said to be synthetic.
#[test]
fn the_default_face_is_james_with_photo_peris() {
    let o = ok(&["model", "inspect", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["name"], "james");
    let peris = v["peris"].as_array().unwrap();
    assert!(peris.len() >= 6, "{} PERIs", peris.len());
    let source = |name: &str| {
        let p = peris.iter().find(|p| p["name"] == name).unwrap_or_else(|| panic!("no PERI {name}"));
        (p["source"].as_str().unwrap().to_string(), p["side_source"].as_str().map(str::to_string))
    };
    for name in ["glabella_l", "glabella_r", "canthus_l", "canthus_r"] {
        assert_eq!(source(name), ("photo".to_string(), None), "{name}");
    }
    for name in ["dimple_l", "dimple_r"] {
        assert_eq!(source(name), ("photo".to_string(), Some("synthetic".to_string())), "{name}");
    }
    for name in ["forehead_l", "forehead_r"] {
        assert_eq!(source(name).0, "synthetic", "{name}");
    }
}

/// On every committed face, `model inspect --json` reports FAPU that are the feature points'
/// distances (ISO/IEC 14496-2: IRISD0 = 3.1.y − 3.3.y, ES0 = 3.5.x − 3.6.x, ENS0 = 3.5.y − 9.15.y,
/// MNS0 = 9.15.y − 2.2.y, MW0 = 8.3.x − 8.4.x), and each FAPU is that over 1024.
#[test]
fn fapu_match_the_feature_points_on_every_face() {
    for face in ["james", "mediapipe", "synthetic"] {
        let dir = root().join("assets/faces").join(face);
        let o = ok(&["model", "inspect", "--json", "--model", dir.to_str().unwrap()]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let at = |p: &str, k: usize| v["feature_points"][p]["at"][k].as_f64().unwrap_or_else(|| panic!("{face}: {p}"));
        let want = [
            ("irisd", at("3.1", 1) - at("3.3", 1)),
            ("es", at("3.5", 0) - at("3.6", 0)),
            ("ens", at("3.5", 1) - at("9.15", 1)),
            ("mns", at("9.15", 1) - at("2.2", 1)),
            ("mw", at("8.3", 0) - at("8.4", 0)),
        ];
        for (unit, d) in want {
            let zero = v["fapu"][format!("{unit}0")].as_f64().unwrap();
            let one = v["fapu"][unit].as_f64().unwrap();
            assert!(d > 0.0 && (zero - d).abs() < 1e-4 * d.max(1.0), "{face}: {unit}0 = {zero}, the points give {d}");
            assert!(
                (one * 1024.0 - zero).abs() < 1e-4 * zero,
                "{face}: {unit} = {one}, {unit}0 / 1024 = {}",
                zero / 1024.0
            );
        }
    }
}

/// James's PERIs, copied into the mediapipe face, place themselves there by their anchor feature
/// points: each is reported placed, lands near the same feature on the other texture, and the
/// fixture draws with them.
#[test]
fn peris_place_themselves_on_another_face_by_their_anchors() {
    let dst = temp_dir("placed");
    let from = root().join("assets/faces/james");
    let to = root().join("assets/faces/mediapipe");
    for f in ["face.json", "mesh.obj", "texture.png"] {
        std::fs::copy(to.join(f), dst.join(f)).unwrap();
    }
    std::fs::create_dir_all(dst.join("peris")).unwrap();
    let james: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(from.join("face.json")).unwrap()).unwrap();
    let mut manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dst.join("face.json")).unwrap()).unwrap();
    for p in james["peris"].as_array().unwrap() {
        for key in ["front", "side"] {
            if let Some(path) = p[key].as_str() {
                std::fs::copy(from.join(path), dst.join(path)).unwrap();
            }
        }
    }
    manifest["peris"] = james["peris"].clone();
    std::fs::write(dst.join("face.json"), serde_json::to_string_pretty(&manifest).unwrap()).unwrap();
    let model = dst.to_str().unwrap();
    let o = ok(&["model", "inspect", "--json", "--model", model]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let texture = |p: &str| {
        let t = &v["feature_points"][p]["texture"];
        [t[0].as_f64().unwrap(), t[1].as_f64().unwrap()]
    };
    let eye = {
        let (a, b) = (texture("3.7"), texture("3.11"));
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    };
    let near = [("canthus_l", "3.7"), ("canthus_r", "3.8"), ("dimple_l", "8.3"), ("dimple_r", "8.4")];
    for p in v["peris"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        assert_eq!(p["placed"], true, "{name} was not placed by its anchors");
        if let Some((_, point)) = near.iter().find(|(n, _)| *n == name) {
            let r = &p["rect"];
            let centre = [
                r["x"].as_f64().unwrap() + r["width"].as_f64().unwrap() / 2.0,
                r["y"].as_f64().unwrap() + r["height"].as_f64().unwrap() / 2.0,
            ];
            let at = texture(point);
            let d = ((centre[0] - at[0]).powi(2) + (centre[1] - at[1]).powi(2)).sqrt();
            assert!(d < 1.5 * eye, "{name}: its rectangle's centre {centre:?} is {d:.0} px from {point} at {at:?}");
        }
    }
    let out = temp_dir("placed-render");
    ok(&["render", &fixture(), "--out", out.to_str().unwrap(), "--size", "96", "--model", model, "--compare"]);
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&dst).unwrap();
}

/// A copy of the synthetic face folder (its texture is a PNG) to write into.
fn face_copy(name: &str) -> PathBuf {
    let src = root().join("assets/faces/synthetic");
    let dst = temp_dir(name);
    fn copy(src: &Path, dst: &Path) {
        for e in std::fs::read_dir(src).unwrap() {
            let e = e.unwrap();
            let to = dst.join(e.file_name());
            if e.path().is_dir() {
                std::fs::create_dir_all(&to).unwrap();
                copy(&e.path(), &to);
            } else {
                std::fs::copy(e.path(), &to).unwrap();
            }
        }
    }
    copy(&src, &dst);
    dst
}

#[test]
fn peri_build_adds_a_peri_that_render_uses() {
    let face = face_copy("build");
    let texture = face.join("texture.png");
    let neutral = rgb(&texture);
    let (w, h) = neutral.dimensions();
    // The expressive image: darker stripes across a band of the texture.
    let mut expressive = neutral.clone();
    let (x0, y0, bw, bh) = (w / 4, h / 8, w / 2, h / 8);
    for y in y0..y0 + bh {
        for x in x0..x0 + bw {
            if (y - y0) % 6 < 2 {
                let p = expressive.get_pixel_mut(x, y);
                p.0 = p.0.map(|c| (f32::from(c) * 0.6) as u8);
            }
        }
    }
    let ex = face.join("expressive.png");
    expressive.save(&ex).unwrap();
    let model = face.to_str().unwrap();
    let rect = format!("{},{},{},{}", x0 - 4, y0 - 4, bw + 8, bh + 8);
    let args = [
        "peri",
        "build",
        "--model",
        model,
        "--name",
        "stripes",
        "--neutral",
        texture.to_str().unwrap(),
        "--expressive",
        ex.to_str().unwrap(),
        "--rect",
        &rect,
        "--driving",
        "-31,-32",
        "--fmax",
        "200",
        "--anchors",
        "4.1,4.2,3.5",
        "--source",
        "synthetic",
    ];
    let o = ok(&args);
    assert!(String::from_utf8_lossy(&o.stdout).contains("built stripes"));
    // Twice: refused without --replace.
    fails(&args, "a PERI named 'stripes' exists already");
    let o = ok(&["model", "inspect", "--json", "--model", model]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = v["peris"].as_array().unwrap().iter().find(|p| p["name"] == "stripes").expect("the new PERI is listed");
    assert_eq!(p["driving_faps"][0]["sign"].as_f64(), Some(-1.0));
    assert_eq!(p["source"], "synthetic");
    // The ring of the built ratio image is copied: ratio 1 there.
    let ratio = image::open(face.join("peris/stripes.png")).unwrap().into_luma16();
    assert_eq!(ratio.get_pixel(0, 0).0[0], 32768);
    assert!(ratio.pixels().any(|p| p.0[0] < 32768 - 200), "the stripes darken");

    // A frame that lowers the inner brows shows the stripes; one that raises them does not.
    let fap = face.join("frown.fap");
    let mask = |set: &[usize]| (1..=68).map(|n| if set.contains(&n) { "1" } else { "0" }).collect::<Vec<_>>().join(" ");
    std::fs::write(&fap, format!("2.1 frown 25 2\n{}\n0 -200 -200\n{}\n1 200 200\n", mask(&[31, 32]), mask(&[31, 32])))
        .unwrap();
    let out = face.join("frown");
    ok(&[
        "render",
        fap.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--model",
        model,
        "--size",
        "64",
        "--compare",
    ]);
    let halves_differ =
        |img: &image::RgbImage| (0..64).any(|y| (0..64).any(|x| img.get_pixel(x, y) != img.get_pixel(x + 64, y)));
    assert!(halves_differ(&rgb(&out.join("frame_00000.png"))), "lowered brows show the new PERI");
    std::fs::remove_dir_all(&face).unwrap();
}

#[test]
fn peri_build_refuses_bad_input_in_one_line() {
    let face = face_copy("build-errors");
    let model = face.to_str().unwrap();
    let texture = face.join("texture.png");
    let t = texture.to_str().unwrap();
    let small = face.join("small.png");
    image::RgbImage::new(8, 8).save(&small).unwrap();
    let base = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["peri", "build", "--model", model, "--name", "x", "--neutral", t, "--expressive", t]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let run = |extra: &[&str], expected: &str| {
        let args = base(extra);
        fails(&args.iter().map(String::as_str).collect::<Vec<_>>(), expected);
    };
    run(&["--rect", "0,0,10", "--driving", "31", "--fmax", "100"], "expected X,Y,WIDTH,HEIGHT");
    run(&["--rect", "0,0,10,10", "--driving", "2", "--fmax", "100"], "expected FAP numbers in 3..=68");
    run(&["--rect", "0,0,10000,10", "--driving", "31", "--fmax", "100"], "does not fit the");
    run(&["--rect", "0,0,10,10", "--driving", "31", "--fmax", "0"], "--fmax: expected a positive number");
    let args: Vec<String> = ["peri", "build", "--model", model, "--name", "x", "--neutral", small.to_str().unwrap()]
        .iter()
        .map(|s| s.to_string())
        .chain(
            ["--expressive", t, "--rect", "0,0,4,4", "--driving", "31", "--fmax", "100"].iter().map(|s| s.to_string()),
        )
        .collect();
    fails(&args.iter().map(String::as_str).collect::<Vec<_>>(), "expected the face texture's size");
    std::fs::remove_dir_all(&face).unwrap();
}

/// How two images differ: the share of pixels with a channel off by more than 2, and the mean
/// absolute channel difference.
fn difference(a: &image::RgbImage, b: &image::RgbImage) -> (f64, f64) {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut off, mut sum) = (0usize, 0u64);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d: Vec<u64> = (0..3).map(|k| u64::from(p.0[k].abs_diff(q.0[k]))).collect();
        sum += d.iter().sum::<u64>();
        if d.iter().any(|&v| v > 2) {
            off += 1;
        }
    }
    let n = a.pixels().len();
    (off as f64 / n as f64, sum as f64 / (3 * n) as f64)
}

/// The golden-image tolerance: at most 0.1 % of pixels may have a channel off by more than 2
/// levels, and the mean channel difference may be at most 0.05 levels — room for a last-bit
/// difference in a platform's `sin`/`cos` to flip a few pixels on a triangle's edge, none for a real
/// change (leaving out the PERIs of the smile or the surprise exceeds it; a test below checks).
fn within_tolerance((off, mean): (f64, f64)) -> bool {
    off <= 0.001 && mean <= 0.05
}

fn render_fixture(dir: &Path, extra: &[&str]) {
    let fixture = fixture();
    let mut args = vec!["render", &fixture, "--out", dir.to_str().unwrap(), "--size", "160"];
    args.extend_from_slice(extra);
    ok(&args);
}

/// Golden images: each frame of `tests/fixtures/golden.fap` (neutral, smile, surprise, frown with
/// a head turn, eyes closed with a head tilt) on the embedded face at 160 × 160, with PERIs,
/// against `tests/golden/frame_N.png`, within [`within_tolerance`].
/// `FACECAST_BLESS=1 cargo test --test render golden` rewrites them; look at them before committing.
#[test]
fn golden_images_match() {
    let golden = root().join("tests/golden");
    let dir = temp_dir("golden");
    render_fixture(&dir, &[]);
    let bless = std::env::var_os("FACECAST_BLESS").is_some();
    let mut failures = Vec::new();
    for i in 0..5 {
        let name = format!("frame_{i:05}.png");
        let got = dir.join(&name);
        let want = golden.join(&name);
        if bless {
            std::fs::create_dir_all(&golden).unwrap();
            std::fs::copy(&got, &want).unwrap();
            continue;
        }
        let d = difference(&rgb(&got), &rgb(&want));
        if !within_tolerance(d) {
            failures.push(format!(
                "{name}: {:.3} % of pixels off by more than 2, mean difference {:.3}",
                d.0 * 100.0,
                d.1
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{}\n(look at {} against tests/golden; FACECAST_BLESS=1 rewrites the goldens)",
        failures.join("\n"),
        dir.display()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The tolerance is tight enough to see the PERIs: without them, the smile (frame 1) and the
/// surprise (frame 2) fall outside it.
#[test]
fn the_golden_tolerance_sees_the_peris() {
    let dir = temp_dir("golden-no-peri");
    render_fixture(&dir, &["--no-peri"]);
    for i in [1, 2] {
        let name = format!("frame_{i:05}.png");
        let d = difference(&rgb(&dir.join(&name)), &rgb(&root().join("tests/golden").join(&name)));
        assert!(!within_tolerance(d), "{name} without PERIs is within the golden tolerance: {d:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_linear_blend_differs_from_the_exponent_at_half_strength_only() {
    let dir = temp_dir("blend");
    let mask = (1..=68).map(|n| if (31..=36).contains(&n) { "1" } else { "0" }).collect::<Vec<_>>().join(" ");
    let fap = dir.join("brows.fap");
    // The forehead PERI's Fmax is 150: 75 is half strength, 150 full.
    std::fs::write(&fap, format!("2.1 brows 25 2\n{mask}\n0 75 75 75 75 75 75\n{mask}\n1 150 150 150 150 150 150\n"))
        .unwrap();
    let draw = |blend: &str| {
        let out = dir.join(blend);
        ok(&["render", fap.to_str().unwrap(), "--out", out.to_str().unwrap(), "--size", "96", "--blend", blend]);
        (rgb(&out.join("frame_00000.png")), rgb(&out.join("frame_00001.png")))
    };
    let (exp_half, exp_full) = draw("exponent");
    let (lin_half, lin_full) = draw("linear");
    assert!(exp_half != lin_half, "R^0.5 and 1 + 0.5(R - 1) differ");
    assert!(exp_full == lin_full, "at full strength both are R");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every committed face folder loads, and the fixture draws on each (the engine is tied to no mesh).
#[test]
fn the_fixture_draws_on_every_committed_face() {
    let faces = root().join("assets/faces");
    let mut n = 0;
    for entry in std::fs::read_dir(&faces).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.join("face.json").is_file() {
            continue;
        }
        n += 1;
        let model = dir.to_str().unwrap();
        ok(&["model", "inspect", "--model", model]);
        let out = temp_dir(&format!("face-{}", dir.file_name().unwrap().to_string_lossy()));
        ok(&["render", &fixture(), "--out", out.to_str().unwrap(), "--size", "64", "--model", model, "--compare"]);
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 5, "{model}");
        std::fs::remove_dir_all(&out).unwrap();
    }
    assert!(n >= 3, "expected the james, mediapipe and synthetic faces, found {n}");
}

/// A gaze frame renders as one: on each face (the embedded one, james, and the other two folders),
/// turning the eyeballs (FAP23–26, ±30 000 AU, about 17°) changes pixels in the two eyes only, and
/// the dark of the iris and pupil moves the way the eyes turn (the face's own left is the image's
/// right, down is down).
#[test]
fn a_gaze_frame_moves_the_irises_and_nothing_else() {
    // Looking down tucks the iris under the lower lid (james's opening is 5 mm tall): what shows
    // moves down by a fraction of a pixel at 512 px (0.44 and 2.45 measured).
    gaze_moves_the_irises("james", None, 0.25);
}

#[test]
fn a_gaze_frame_moves_the_irises_on_the_mediapipe_face() {
    // Its eyeballs are tools/eyeballs', as james's; the iris shows 3.7 px lower (measured).
    gaze_moves_the_irises("mediapipe", Some(&root().join("assets/faces/mediapipe")), 1.5);
}

#[test]
fn a_gaze_frame_moves_the_irises_on_the_synthetic_face() {
    // A wide-open eye: the iris shows 10 px lower (measured), 12 px to each side.
    gaze_moves_the_irises("synthetic", Some(&root().join("assets/faces/synthetic")), 4.0);
}

/// Renders a neutral frame and three gazes (left, right, down) of `face` (`model`: its folder, or
/// the embedded face) at 512 px and checks that each changes the two eyes only and moves the
/// iris's dark the right way: at least 2 px sideways, `down_px` down.
fn gaze_moves_the_irises(face: &str, model: Option<&Path>, down_px: f64) {
    let dir = temp_dir(&format!("gaze-{face}"));
    let fap = dir.join("gaze.fap");
    let frames: [&[(u8, i32)]; 4] =
        [&[], &[(23, 30_000), (24, 30_000)], &[(23, -30_000), (24, -30_000)], &[(25, 30_000), (26, 30_000)]];
    let mut text = format!("2.1 gaze 25 {}\n", frames.len());
    for (i, f) in frames.iter().enumerate() {
        let mask: Vec<&str> = (1..=68u8).map(|n| if f.iter().any(|&(m, _)| m == n) { "1" } else { "0" }).collect();
        let values: Vec<String> = f.iter().map(|(_, v)| v.to_string()).collect();
        text += &format!("{}\n{i} {}\n", mask.join(" "), values.join(" "));
    }
    std::fs::write(&fap, text).unwrap();
    let size = 512u32;
    let render = |i: usize| {
        let png = dir.join(format!("gaze{i}.png"));
        let (frame, size) = (i.to_string(), size.to_string());
        let mut args = vec!["render", fap.to_str().unwrap(), "--frame", &frame, "--size", &size];
        args.extend(["--out", png.to_str().unwrap()]);
        if let Some(m) = model {
            args.extend(["--model", m.to_str().unwrap()]);
        }
        let o = ok(&args);
        assert!(!stderr(&o).contains("does not animate"), "{}", stderr(&o));
        rgb(&png)
    };
    let neutral = render(0);
    // The eyes: where any gaze frame differs from the neutral one.
    let gazes: Vec<image::RgbImage> = (1..frames.len()).map(render).collect();
    let mut boxes = [(u32::MAX, u32::MAX, 0u32, 0u32); 2];
    for g in &gazes {
        for (x, y, p) in g.enumerate_pixels() {
            if p != neutral.get_pixel(x, y) {
                let b = &mut boxes[usize::from(x >= size / 2)];
                *b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
            }
        }
    }
    for b in boxes {
        assert!(b.0 <= b.2, "{face}: a gaze frame changes both eyes: {boxes:?}");
        assert!(b.3 < size / 2 && b.1 > size / 5, "{face}: only the eyes change: {b:?}");
        assert!(b.2 - b.0 < size / 4 && b.3 - b.1 < size / 10, "{face}: only the eyes change: {b:?}");
    }
    // Where the iris and pupil went: the centroid of the pixels that became darker, less that of the
    // pixels that became lighter (where the sclera now shows), in each eye's box.
    let luma = |p: &image::Rgb<u8>| (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0;
    let shift = |img: &image::RgbImage, b: (u32, u32, u32, u32)| {
        let mut sums = [(0.0, 0.0, 0.0); 2];
        for y in b.1..=b.3 {
            for x in b.0..=b.2 {
                let d = luma(img.get_pixel(x, y)) - luma(neutral.get_pixel(x, y));
                let s = &mut sums[usize::from(d > 0.0)];
                let w = d.abs();
                *s = (s.0 + w * f64::from(x), s.1 + w * f64::from(y), s.2 + w);
            }
        }
        let [dark, light] = sums.map(|s| (s.0 / s.2, s.1 / s.2));
        (dark.0 - light.0, dark.1 - light.1)
    };
    for b in boxes {
        let (left, right, down) = (shift(&gazes[0], b), shift(&gazes[1], b), shift(&gazes[2], b));
        println!("{face}: eye box {b:?}, iris shift left {left:?}, right {right:?}, down {down:?}");
        assert!(left.0 > 2.0, "{face}: yaw to the face's left moves the iris to the image's right: {left:?}");
        assert!(right.0 < -2.0, "{face}: yaw to the face's right moves it to the image's left: {right:?}");
        assert!(down.1 > down_px, "{face}: a downward pitch moves it down: {down:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
