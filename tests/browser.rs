//! The browser viewer end to end in headless Chromium: a server with the james face, a sample
//! published by `facecast send`, the room page opened by `clients/web/e2e/drive-viewer.mjs`
//! (DevTools protocol over a pipe; no npm package), and what it measured checked here: the canvas
//! is drawn and moves, toggling PERIs changes the forehead of a raised-brow frame (and nothing
//! below it), the page's deformed vertices equal the engine's for the same frame within 1e-4,
//! the frame-mode fallback shows the server's images, the face leaves when its publisher does,
//! and bad input (a malformed packet, a missing room) shows its error. Screenshots go to
//! `target/browser-artifacts/viewer/`. Without Chromium or node the test says SKIPPED and passes.

mod common;

use std::process::{Command, Stdio};

use common::Child;
use common::browser::{Driver, artifacts, chromium_or_skip, james_server, repo};
use fap_codec::text::{ParseOptions, parse};

const ROOM: &str = "browser";
/// The canvas is 384 × 384; a drawn face covers far more than this.
const MIN_FACE_PIXELS: u64 = 20_000;
/// The PERI check holds a frame of the 300-frame sample whose brows are up (from frame 25 on).
const HOLD: &str = "300:40:280";

fn count(v: &serde_json::Value, key: &str) -> u64 {
    v[key].as_u64().unwrap_or_else(|| panic!("{key} in {v}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_viewer_draws_the_faces_the_engine_deforms() {
    let chromium = match chromium_or_skip() {
        Ok(path) => path,
        Err(skipped) => return println!("{skipped}"),
    };
    let (server, face, token) = james_server(ROOM).await;

    let out = artifacts("viewer");
    let mut driver = Driver::spawn(
        "drive-viewer.mjs",
        &[chromium.as_os_str(), server.url.as_ref(), ROOM.as_ref(), out.as_os_str(), HOLD.as_ref(), "leave".as_ref()],
    );
    let fixture = repo().join("tests/fixtures/raised-brows.fap");
    let send = Child(
        Command::new(env!("CARGO_BIN_EXE_facecast"))
            .args(["send", "--url", &server.url, "--room", ROOM, "--token", &token, "--name", "brows", "--loop"])
            .arg(&fixture)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    // The driver's stdout: a line LEAVE (stop the publisher, then answer on its stdin), then the
    // result.
    let mut line = tokio::task::block_in_place(|| driver.next_line("LEAVE or its result"));
    if line == "LEAVE" {
        drop(send);
        driver.answer("go\n");
        line = tokio::task::block_in_place(|| driver.next_line("its result"));
    }
    let result = tokio::task::block_in_place(|| driver.result(&line));
    println!("screenshots in {}", out.display());
    for key in [
        "nonBlank",
        "changed",
        "periDiff",
        "frameNumber",
        "frameModeNonBlank",
        "streams",
        "badPacketError",
        "noRoomError",
        "leftAfterMs",
        "reconnectedAfterMs",
        "afterContextLoss",
        "orbitDiff",
    ] {
        println!("{key}: {}", result[key]);
    }

    assert_eq!(result["mode"], "fap", "headless Chromium with SwiftShader has WebGL2");
    assert_eq!(result["errors"], serde_json::json!([]), "the page reported errors");
    let stream = &result["streams"][0];
    assert_eq!(stream["name"], "brows");
    // Not blank: the face covers the canvas's middle.
    let drawn = count(&result, "nonBlank");
    assert!(drawn > MIN_FACE_PIXELS, "only {drawn} pixels differ from the background");
    // It moves: 400 ms later the jaw and the lip corners are elsewhere (the lower half), the brows held.
    let changed = &result["changed"];
    assert!(count(changed, "lower") > 200, "the face did not move between two draws: {changed}");
    // PERIs: the same frame drawn with and without them differs on the forehead (the raised brows'
    // wrinkles, in the top half of the canvas) and not below.
    let frame = count(&result, "frameNumber");
    assert_eq!(frame, count(&result, "frameNumberAfter"), "the page held its frame");
    let peri = &result["periDiff"];
    assert!(count(peri, "upper") > 500, "toggling PERIs did not change the forehead: {peri}");
    assert!(count(peri, "lower") * 20 < count(peri, "upper"), "toggling PERIs changed the lower face: {peri}");
    // The orbit camera: dragging across the held face turns it.
    let orbit = &result["orbitDiff"];
    assert!(count(orbit, "upper") + count(orbit, "lower") > 2000, "a drag did not turn the face: {orbit}");
    // Overlay figures: this sample costs well under 5 kbit/s; no drops on loopback.
    let kbps = stream["stats"]["kbps"].as_f64().unwrap();
    assert!(kbps > 0.1 && kbps < 5.0, "{kbps} kbit/s");

    // The vertices the page deformed are the engine's for that frame (the sample loops, numbering on).
    let file = parse(&std::fs::read(&fixture).unwrap(), &ParseOptions::default()).unwrap();
    let shown = file.frames[frame as usize % file.frames.len()];
    assert!(shown.get(31).unwrap() >= 150, "frame {frame} has the brows raised past the forehead PERIs' Fmax");
    // The engine's player deforms the part of the frame the face animates.
    let shown = peri_engine::Player::new(face.clone()).unwrap().animated_part(&shown);
    let mut engine = Vec::new();
    face.basis().unwrap().deform(&face.model.mesh.positions, &shown, &mut engine);
    let page: Vec<f64> = result["vertices"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(page.len(), engine.len() * 3, "one position per mesh position");
    let worst = engine
        .iter()
        .flat_map(|p| [p.x, p.y, p.z])
        .zip(&page)
        .map(|(e, &p)| (f64::from(e) - p).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-4, "the page's vertices differ from the engine's by up to {worst}");
    let moved = engine.iter().zip(&face.model.mesh.positions).filter(|(a, b)| a != b).count();
    assert!(moved > 100, "the frame moves the face ({moved} positions)");

    // Bad input is shown, not swallowed: a malformed packet on its face, a missing room on the page.
    let bad = result["badPacketError"].as_str().unwrap_or_default();
    assert!(bad.contains("stream 1") && bad.contains("expected syntax version 0"), "malformed packet: {bad:?}");
    let missing = result["noRoomError"].as_str().unwrap_or_default();
    assert!(missing.contains("room nowhere is not among the server's public rooms"), "missing room: {missing:?}");

    // A dropped connection comes back (the first back-off is 0.5 s ± 25 %) with the face.
    let back = count(&result, "reconnectedAfterMs");
    assert!(back >= 300, "reconnected after {back} ms: sooner than the back-off");

    // The WebGL2 context lost (as in a GPU reset) and restored: the face is built and drawn again.
    assert_eq!(result["lostContext"], serde_json::json!({"lost": true, "generation": 0}));
    let again = count(&result, "afterContextLoss");
    assert!(again > MIN_FACE_PIXELS, "after the context's restore: only {again} face pixels");
    let errors = result["contextErrors"].as_array().unwrap();
    assert!(
        !errors.iter().any(|e| e.as_str().unwrap().contains("WebGL") || e.as_str().unwrap().contains("context")),
        "{errors:?}"
    );

    // Without WebGL2 (here: ?mode=frame) the server's frames are shown.
    assert_eq!(result["frameModeErrors"], serde_json::json!([]));
    let shown = count(&result, "frameModeNonBlank");
    assert!(shown > MIN_FACE_PIXELS, "frame mode: only {shown} pixels differ from the background");
    // The publisher's socket closed: its face left the page.
    assert!(result["leftAfterMs"].as_u64().is_some(), "the face left after its publisher stopped");
    for png in ["viewer.png", "viewer-no-peris.png", "viewer-split.png", "viewer-frame-mode.png"] {
        assert!(out.join(png).is_file(), "{png} saved");
    }
    server.stop().await;
}
