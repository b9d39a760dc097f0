//! A room of more faces than a browser keeps WebGL contexts (Chromium keeps 16): the page draws
//! every face with one shared context, so all of them show. Twenty participants each publish a
//! different jaw opening; `clients/web/e2e/drive-many.mjs` opens the room page in headless
//! Chromium and counts the face pixels on every face's own canvas. Screenshot:
//! `target/browser-artifacts/many/many.png`. Without Chromium or node the test says SKIPPED.

mod common;

use common::browser::{Driver, artifacts, chromium_or_skip, james_server};
use facecast_client::ParticipantClient;
use fap_codec::{FapFrame, FrameRate};

const ROOM: &str = "many";
const FACES: u32 = 20;
/// A face drawn on a 384² canvas covers far more than this.
const MIN_FACE_PIXELS: u64 = 20_000;
/// And leaves more than this of the canvas's 147 456 pixels the background colour (a canvas
/// whose context was lost is transparent black: none).
const MIN_BACKGROUND_PIXELS: u64 = 40_000;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn twenty_faces_all_show() {
    let chromium = match chromium_or_skip() {
        Ok(path) => path,
        Err(skipped) => return println!("{skipped}"),
    };
    let (server, _, token) = james_server(ROOM).await;
    let mut participants = Vec::new();
    for i in 0..FACES {
        let name = format!("p{i:02}");
        let mut p = ParticipantClient::connect(&server.url, ROOM, &name, &token, None, FrameRate::per_second(25))
            .await
            .unwrap();
        let mut frame = FapFrame::default();
        frame.set(3, 20 * i as i32);
        p.send_frame(&frame).await.unwrap();
        participants.push(p);
    }

    let out = artifacts("many");
    let count = FACES.to_string();
    let driver = Driver::spawn(
        "drive-many.mjs",
        &[chromium.as_os_str(), server.url.as_ref(), ROOM.as_ref(), count.as_ref(), out.as_os_str()],
    );
    let line = tokio::task::block_in_place(|| driver.next_line("its result"));
    let result = tokio::task::block_in_place(move || driver.result(&line));
    println!("screenshot in {}", out.display());
    println!("shown: {}", result["shown"]);
    assert_eq!(result["errors"], serde_json::json!([]), "the page reported errors");
    let streams = result["streams"].as_array().unwrap();
    assert_eq!(streams.len(), FACES as usize, "{streams:?}");
    assert!(streams.iter().all(|s| s["drawn"] == true), "{streams:?}");
    let shown = result["shown"].as_array().unwrap();
    assert_eq!(shown.len(), FACES as usize);
    for s in shown {
        let (face, background) = (s["face"].as_u64().unwrap(), s["background"].as_u64().unwrap());
        assert!(
            face > MIN_FACE_PIXELS && background > MIN_BACKGROUND_PIXELS,
            "{} shows {face} face and {background} background pixels on its canvas",
            s["name"]
        );
    }
    for p in participants {
        p.close().await;
    }
    server.stop().await;
}
