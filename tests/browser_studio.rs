//! The FAP studio end to end in headless Chromium: a server with the james face, a room with one
//! other participant ("peer", publishing through `facecast-client`), the studio page joined to it
//! by `clients/web/e2e/drive-studio.mjs` (DevTools protocol over a pipe). The driver moves the
//! brow sliders and picks an expression as a person would; a second viewer — this test's own
//! socket — sees the studio's stream change to exactly those values; the studio shows the peer;
//! its recording downloads as a `.fap` file that parses and holds the change; a wrong token is
//! refused on the page. Screenshots go to `target/browser-artifacts/studio/`. A second test turns
//! the eyes of the other committed faces in the studio (`drive-gaze.mjs`). Without Chromium or
//! node the tests say SKIPPED and pass.

mod common;

use std::time::Duration;

use common::browser::{Driver, artifacts, chromium_or_skip, face_server, james_server};
use common::within;
use facecast_client::{Event, ParticipantClient, ViewerClient};
use facecast_server::Clip;
use fap_codec::text::{ParseOptions, parse};
use fap_codec::{FapFrame, FrameRate};

const ROOM: &str = "studio-test";
const RAISED: i32 = 600;

/// Whether `frame` has the brows the driver raised and the expression it picked.
fn shows_the_change(frame: &FapFrame) -> bool {
    (31..=36).all(|n| frame.get(n) == Some(RAISED))
        && frame.mask.contains(2)
        && (frame.expression.select1, frame.expression.intensity1) == (1, 40)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_studio_publishes_what_its_sliders_show() {
    let chromium = match chromium_or_skip() {
        Ok(path) => path,
        Err(skipped) => return println!("{skipped}"),
    };
    let (server, _, token) = james_server(ROOM).await;

    // The other participant publishes a talking clip for as long as the test runs.
    let fps = FrameRate::per_second(25);
    let mut peer = ParticipantClient::connect(&server.url, ROOM, "peer", &token, None, fps).await.unwrap();
    let peer_task = tokio::spawn(async move {
        for n in 0.. {
            if peer.send_frame(&Clip::Talker.frame(n)).await.is_err() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(40)).await;
        }
    });
    let mut viewer = ViewerClient::connect(&server.url, ROOM, None).await.unwrap();

    let out = artifacts("studio");
    let driver = Driver::spawn(
        "drive-studio.mjs",
        &[chromium.as_os_str(), server.url.as_ref(), ROOM.as_ref(), token.as_ref(), out.as_os_str()],
    );
    let mut line = tokio::task::block_in_place(|| driver.next_line("MOVED or its result"));

    // The second viewer: the studio's stream, once it joined, comes to show the sliders' values.
    let mut studio_stream = None;
    let mut seen = None;
    if line == "MOVED" {
        seen = Some(
            within("the studio's change at a second viewer", async {
                loop {
                    match viewer.next_event().await.expect("the viewer's socket stays open") {
                        Event::Joined(info) if info.name == "studio" => studio_stream = Some(info.stream),
                        Event::Frame { stream, frame, .. }
                            if Some(stream) == studio_stream && shows_the_change(&frame) =>
                        {
                            return frame;
                        }
                        _ => {}
                    }
                }
            })
            .await,
        );
        line = tokio::task::block_in_place(|| driver.next_line("its result"));
    }
    let result = tokio::task::block_in_place(|| driver.result(&line));
    println!("screenshots in {}", out.display());
    for key in ["sliders", "others", "ownPixels", "raisedPixels", "published", "downloadLabel", "refusal"] {
        println!("{key}: {}", result[key]);
    }
    assert_eq!(result["errors"], serde_json::json!([]), "the page reported errors");
    let seen = seen.expect("the driver moved the controls");
    assert!(shows_the_change(&seen), "{seen:?}");

    // Sliders for every low-level FAP, and the studio's own face drawn.
    assert_eq!(result["sliders"], 66);
    // A gaze frame turns the eyes in the browser as in the engine (tests/render.rs).
    assert_the_eyes_turn("james", &result["gaze"]);
    assert!(result["ownPixels"].as_u64().unwrap() > 20_000, "the studio's face: {}", result["ownPixels"]);
    assert_eq!(
        result["slid"],
        serde_json::json!([RAISED, RAISED, RAISED, RAISED, RAISED, RAISED]),
        "the sliders took the values"
    );
    // The other participant is shown.
    let others = result["others"].as_array().unwrap();
    assert!(others.iter().any(|o| o["name"] == "peer" && o["frame"].is_u64()), "{others:?}");

    // The recording downloads as a .fap file that parses, its frames rising, the change in it.
    let text = result["recorded"].as_str().unwrap();
    let file = parse(text.as_bytes(), &ParseOptions::default()).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(file.header.fps, fps);
    assert!(file.frames.len() >= 2, "{} frames recorded", file.frames.len());
    assert!(file.frames.windows(2).all(|w| w[0].number < w[1].number));
    assert!(file.frames.iter().any(shows_the_change), "the recording holds the change");
    assert!(!shows_the_change(&file.frames[0]), "the recording starts before it");
    let label = result["downloadLabel"].as_str().unwrap();
    assert_eq!(label, format!("download .fap ({} frames)", file.frames.len()));

    // A wrong token: the server's refusal, shown on the page.
    let refusal = result["refusal"].as_str().unwrap();
    assert!(refusal.contains("join token is missing or wrong"), "{refusal}");
    assert!(out.join("studio.png").is_file());

    peer_task.abort();
    viewer.close().await;
    server.stop().await;
}

/// What `gaze.mjs` measured shows a gaze: the face's own left is the image's right; each eye
/// changes, and nothing much else.
fn assert_the_eyes_turn(face: &str, gaze: &serde_json::Value) {
    println!("{face}: gaze {gaze}");
    for (look, sign) in [("left", 1.0), ("right", -1.0)] {
        for eye in gaze[look].as_array().unwrap() {
            let changed = eye["changed"].as_u64().unwrap();
            assert!(changed > 20 && changed < gaze["pixels"].as_u64().unwrap() / 50, "{face}: {look}: {eye}");
            assert!(sign * eye["shift"].as_f64().unwrap() > 1.0, "{face}: looking {look}, the iris moves: {eye}");
        }
    }
}

/// The other committed faces' eyeballs turn in the browser too (`drive-gaze.mjs`: the studio's own
/// face, FAP23/24 at ±30 000), each served as the default face. Screenshots go to
/// `target/browser-artifacts/gaze-NAME/`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_studio_turns_the_eyes_of_every_face() {
    let chromium = match chromium_or_skip() {
        Ok(path) => path,
        Err(skipped) => return println!("{skipped}"),
    };
    for face in ["mediapipe", "synthetic"] {
        let room = format!("gaze-{face}");
        let (server, _, token) = face_server(face, &room).await;
        let out = artifacts(&format!("gaze-{face}"));
        let driver = Driver::spawn(
            "drive-gaze.mjs",
            &[chromium.as_os_str(), server.url.as_ref(), room.as_ref(), token.as_ref(), out.as_os_str()],
        );
        let line = tokio::task::block_in_place(|| driver.next_line("its result"));
        let result = tokio::task::block_in_place(|| driver.result(&line));
        assert_eq!(result["errors"], serde_json::json!([]), "{face}: the page reported errors");
        assert!(result["ownPixels"].as_u64().unwrap() > 20_000, "{face}: the studio's face: {}", result["ownPixels"]);
        assert_the_eyes_turn(face, &result["gaze"]);
        assert!(out.join("gaze.png").is_file());
        server.stop().await;
    }
}
