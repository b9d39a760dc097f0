//! The committed table is what the tool derives from anny 0.6.2, byte for byte, and it says what the
//! blendshapes plainly do. Both need the anny package (`FACECAST_ANNY_DIR`, else Python's
//! `find_spec`); without it they say SKIPPED and pass.

use arkit_map::{ANNY_VERSION, BLENDSHAPES, Input, Measurement, TABLE_PATH, find_anny, measure, workspace_root};
use std::sync::OnceLock;

fn measured() -> Option<&'static (Input, Measurement)> {
    static CELL: OnceLock<Option<(Input, Measurement)>> = OnceLock::new();
    CELL.get_or_init(|| {
        let dir = find_anny(None)?;
        let input = Input::load(&dir).expect("anny's data loads");
        let m = measure(&input).expect("the measurement succeeds");
        Some((input, m))
    })
    .as_ref()
}

fn skipped() -> bool {
    if measured().is_none() {
        println!("SKIPPED: anny {ANNY_VERSION} not installed (pip install --no-deps anny=={ANNY_VERSION})");
        return true;
    }
    false
}

fn value(m: &Measurement, blendshape: &str, fap: u8) -> f64 {
    let b = BLENDSHAPES.iter().position(|n| *n == blendshape).expect("a blendshape");
    m.entries.iter().find(|e| e.0 == b && e.1 == fap).map_or(0.0, |e| e.2)
}

#[test]
fn committed_table_is_the_derived_one() {
    if skipped() {
        return;
    }
    let (_, m) = measured().expect("present");
    let committed = std::fs::read_to_string(workspace_root().join(TABLE_PATH)).expect("the committed table");
    let derived = arkit_map::render_table(m);
    assert!(committed == derived, "{TABLE_PATH} is stale: run `cargo run -p arkit-map`");
}

#[test]
fn docs_carry_the_derived_markdown() {
    if skipped() {
        return;
    }
    let (input, m) = measured().expect("present");
    let docs = std::fs::read_to_string(workspace_root().join("docs/capture.md")).expect("docs/capture.md");
    let fragment = arkit_map::render_markdown(m, &input.mesh);
    assert!(
        docs.contains(&fragment),
        "docs/capture.md lacks the current table: `cargo run -p arkit-map -- --markdown FILE`"
    );
}

#[test]
fn the_table_says_what_the_blendshapes_plainly_do() {
    if skipped() {
        return;
    }
    let (_, m) = measured().expect("present");
    assert!(value(m, "JawOpen", 3) > 500.0, "jawOpen opens the jaw");
    assert!(value(m, "EyeBlinkLeft", 19) > 500.0, "eyeBlinkLeft lowers the upper left lid");
    assert_eq!(value(m, "EyeBlinkLeft", 20), 0.0, "eyeBlinkLeft leaves the right lid");
    assert!(value(m, "EyeBlinkRight", 20) > 500.0);
    assert!(value(m, "MouthSmileLeft", 12) > 100.0 && value(m, "MouthSmileLeft", 59) > 100.0, "the left corner rises");
    assert!(value(m, "MouthSmileLeft", 6) > 20.0 && value(m, "MouthSmileLeft", 53) > 20.0, "the left corner stretches");
    assert!(value(m, "BrowInnerUp", 31) > 20.0 && value(m, "BrowInnerUp", 32) > 20.0, "the inner brows rise");
    assert!(value(m, "EyeLookOutLeft", 23) > 0.0 && value(m, "EyeLookInLeft", 23) < 0.0, "yaw to the face's left is +");
    assert!(value(m, "EyeLookDownRight", 26) > 0.0 && value(m, "EyeLookUpRight", 26) < 0.0, "pitch down is +");
    assert!(value(m, "TongueOut", 45) > 100.0, "the tongue tip comes forward");
}

#[test]
fn the_jaw_carries_the_lower_lip_and_chin() {
    if skipped() {
        return;
    }
    let (input, m) = measured().expect("present");
    // The hinge is the rig's jaw bone head, and jawOpen's lower teeth turn about an axis near it.
    assert_eq!(m.jaw.cube, "joint-mouth");
    let h = m.jaw.hinge;
    let chin_point = fap_codec::FeaturePoint::parse("2.1").expect("a point");
    let chin = m.landmarks.position(&input.mesh, chin_point).expect("2.1 located");
    assert!(h[0].abs() < 1e-9 && h[1] > chin[1] && h[2] < chin[2], "the hinge is above and behind the chin: {h:?}");
    let fit = m.jaw.teeth_fit.expect("jawOpen turns the lower teeth");
    let off = (fit.centre[0] - h[1]).hypot(fit.centre[1] - h[2]);
    assert!(off < 0.1 && fit.residual < 0.01, "the teeth turn about the hinge (within 1 cm): {fit:?}, {off}");
    let jaw_open = BLENDSHAPES.iter().position(|n| *n == "JawOpen").expect("JawOpen");
    let turn = m.jaw.turns.iter().find(|t| t.0 == jaw_open).expect("jawOpen turns the jaw").1;
    assert!((turn - fit.angle).abs() < 2f64.to_radians(), "open_jaw turns the jaw as far as the teeth turn");
    // Relative to the jaw, jawOpen leaves the lower lip and the chin nearly where the jaw takes them.
    let open = value(m, "JawOpen", 3);
    assert!(open > 1000.0, "{open}");
    for fap in [5, 52, 10, 11, 57, 58, 14, 16, 18, 44, 45] {
        let v = value(m, "JawOpen", fap);
        assert!(v.abs() < 0.35 * open, "jawOpen FAP{fap} = {v} is not small beside open_jaw {open}");
    }
    // The lip corners are not carried: they stay absolute and drop.
    assert!(value(m, "JawOpen", 12) < -0.3 * open && value(m, "JawOpen", 13) < -0.3 * open);
}

#[test]
fn blendshape_names_match_face_capture() {
    // The tool does not depend on face-capture (it writes a file of it); it reads its enum's text.
    let path = workspace_root().join("crates/face-capture/src/arkit/blendshape.rs");
    let Ok(text) = std::fs::read_to_string(&path) else {
        println!("SKIPPED: {} not found", path.display());
        return;
    };
    let variants: Vec<(String, String)> = text
        .lines()
        .filter_map(|l| {
            let (variant, name) = l.trim().strip_suffix("\",")?.split_once(" = \"")?;
            Some((variant.to_string(), name.to_string()))
        })
        .collect();
    let ours: Vec<(String, String)> = BLENDSHAPES.iter().map(|v| (v.to_string(), arkit_map::arkit_name(v))).collect();
    assert_eq!(variants, ours);
}
