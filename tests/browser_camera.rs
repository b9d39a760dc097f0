//! The studio's camera end to end in headless Chromium: Chromium's fake camera plays
//! `tests/fixtures/camera/single_face.mjpeg` (py-feat's `single_face.mp4`, a neutral hold then a
//! broad smile; its README says how it was made), the studio at
//! `/studio?room=…&token=…&name=cam&camera=1` joins, tracks it with the vendored MediaPipe face
//! mesh, calibrates on the clip's still second and publishes FAPs, which this test's own viewer
//! receives. Against the clip's own landmarks (`single_face.reference.json`, from PyPI mediapipe
//! by `reference.py` there): the published stream is aligned to the looping clip by the lag that
//! best matches the smile, then the smile FAPs (outer lip corners' stretch 53+54 and raise 59+60)
//! must correlate with the clip's mouth width and corner height (r ≥ 0.6), the upper lids with
//! its eye opening (r ≤ −0.35) and the head's pitch, yaw and roll with its own (r ≥ 0.3); the smile
//! must read higher than the neutral hold, and the neutral hold as neutral. The rate is not
//! asserted here (it is the benchmark's: docs/benchmarks.md). Without Chromium or node the test
//! says SKIPPED and passes; CI installs both.

mod common;

use std::time::{Duration, Instant};

use common::browser::{Driver, artifacts, chromium_or_skip, james_server, repo};
use facecast_client::{Event, ViewerClient};

const ROOM: &str = "camera-test";
/// The fake camera's rate for an MJPEG file (Chromium's file capture device).
const CLIP_FPS: f64 = 30.0;
/// The frames the test watches after calibration, or as many as come in `MAX_SECONDS` (on a slow
/// machine the tracker makes a few a second; 30 are the least asserted).
const FRAMES: usize = 80;
const MAX_SECONDS: u64 = 45;

/// Pearson's correlation of two equally long series.
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt().max(1e-12)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_studio_camera_publishes_the_clips_smile() {
    let chromium = match chromium_or_skip() {
        Ok(path) => path,
        Err(skipped) => return println!("{skipped}"),
    };
    let fixtures = repo().join("tests/fixtures/camera");
    let reference: serde_json::Value =
        serde_json::from_slice(&std::fs::read(fixtures.join("single_face.reference.json")).unwrap()).unwrap();
    let frames = reference["frames"].as_array().unwrap();
    let series = |key: &str| -> Vec<f64> { frames.iter().map(|f| f[key].as_f64().unwrap_or(f64::NAN)).collect() };
    let (smile, corners, eyes) = (series("smile"), series("corners"), series("eyes"));
    let period = frames.len();

    let (server, _, token) = james_server(ROOM).await;
    let mut viewer = ViewerClient::connect(&server.url, ROOM, None).await.unwrap();
    let out = artifacts("camera");
    let clip = fixtures.join("single_face.mjpeg");
    let driver = Driver::spawn(
        "drive-camera.mjs",
        &[
            chromium.as_os_str(),
            server.url.as_ref(),
            ROOM.as_ref(),
            token.as_ref(),
            out.as_os_str(),
            clip.as_os_str(),
            FRAMES.to_string().as_ref(),
            MAX_SECONDS.to_string().as_ref(),
        ],
    );
    let mut line = tokio::task::block_in_place(|| driver.next_line("CALIBRATED or its result"));
    // The studio's frames from calibration on: (time in s by their numbers, FAP values).
    let mut received: Vec<(f64, [i32; 69])> = Vec::new();
    if line == "CALIBRATED" {
        let mut stream = None;
        let started = Instant::now();
        // Bounded by itself: each wait is at most 2 s, the whole at most MAX_SECONDS.
        async {
            while received.len() < FRAMES && started.elapsed() < Duration::from_secs(MAX_SECONDS) {
                let Ok(event) = tokio::time::timeout(Duration::from_secs(2), viewer.next_event()).await else {
                    continue;
                };
                match event.expect("the viewer's socket stays open") {
                    Event::Joined(info) if info.name == "cam" => stream = Some(info.stream),
                    Event::Frame { stream: s, frame, .. } if Some(s) == stream => {
                        let mut v = [0; 69];
                        for (n, slot) in v.iter_mut().enumerate().skip(3) {
                            *slot = frame.get(n as u8).unwrap_or(0);
                        }
                        received.push((f64::from(frame.number) / 25.0, v));
                    }
                    _ => {}
                }
            }
        }
        .await;
        line = tokio::task::block_in_place(|| driver.next_line("its result"));
    }
    let result = tokio::task::block_in_place(|| driver.result(&line));
    for key in ["startedMs", "calibratedMs", "fapu0", "publishedPerSecond", "trackedPerSecond", "trackMs"] {
        println!("{key}: {}", result[key]);
    }
    assert_eq!(result["errors"], serde_json::json!([]), "the page reported errors");
    // The rate is the benchmark's business (docs/benchmarks.md); the test needs frames enough to
    // correlate, which a software-rendered 2-core machine gives at a few per second.
    assert!(received.len() >= 30, "{} frames received", received.len());

    // Align: the lag (in clip frames) at which the published stretch best matches the mouth width.
    let at = |lag: usize, t: f64| ((t * CLIP_FPS).round() as usize + lag) % period;
    let fap = |a: usize, b: usize| -> Vec<f64> { received.iter().map(|(_, v)| f64::from(v[a] + v[b])).collect() };
    let (stretch, raise, lids) = (fap(53, 54), fap(59, 60), fap(19, 20));
    let aligned =
        |reference: &[f64], lag: usize| -> Vec<f64> { received.iter().map(|(t, _)| reference[at(lag, *t)]).collect() };
    let (lag, r_stretch) = (0..period)
        .map(|lag| (lag, correlation(&stretch, &aligned(&smile, lag))))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let r_raise = correlation(&raise, &aligned(&corners, lag));
    let r_lids = correlation(&lids, &aligned(&eyes, lag));
    let head = |n: usize, key: &str| {
        let values: Vec<f64> = received.iter().map(|(_, v)| f64::from(v[n])).collect();
        correlation(&values, &aligned(&series(key), lag))
    };
    let (r_pitch, r_yaw, r_roll) = (head(48, "pitch"), head(49, "yaw"), head(50, "roll"));
    println!(
        "lag {lag} frames: r(stretch, width) {r_stretch:.3}, r(raise, corners) {r_raise:.3}, \
         r(lids, opening) {r_lids:.3}, r(head pitch, yaw, roll) {r_pitch:.3} {r_yaw:.3} {r_roll:.3}"
    );
    assert!(r_stretch >= 0.6 && r_raise >= 0.6, "the smile FAPs follow the clip's smile");
    // The upper lids' FAPs close them: against the clip's eye opening, negatively. The clip's
    // eyes and head move little (a squint with the smile, a nod), so with a few dozen frames on a
    // loaded machine their r is lower than the smile's (−0.49 and 0.48 seen): the bounds say
    // "follows", not "matches".
    assert!(r_lids <= -0.35, "the eyelid FAPs follow the clip's eyes");
    assert!(r_pitch >= 0.3 && r_yaw >= 0.3 && r_roll >= 0.3, "the head FAPs follow the clip's head");
    // Phases: the smile (the clip's widest mouth) against the neutral hold.
    let widest = smile.iter().cloned().fold(f64::MIN, f64::max);
    let narrow = smile.iter().cloned().fold(f64::MAX, f64::min);
    let mid = (widest + narrow) / 2.0;
    let phase = |smiling: bool| -> f64 {
        let vals: Vec<f64> = received
            .iter()
            .zip(&stretch)
            .filter(|((t, _), _)| (smile[at(lag, *t)] > mid) == smiling)
            .map(|(_, s)| *s)
            .collect();
        vals.iter().sum::<f64>() / vals.len().max(1) as f64
    };
    assert!(phase(true) > phase(false) + 100.0, "smile {} against neutral {}", phase(true), phase(false));
    // Calibrated on the clip's neutral hold (not on its still smile): neutral reads as neutral.
    assert!(phase(false).abs() < 100.0, "the neutral phase's stretch is {}", phase(false));
    // The eyelids and the head move.
    let range = |n: usize| {
        let v = received.iter().map(|(_, f)| f[n]);
        v.clone().max().unwrap() - v.min().unwrap()
    };
    assert!(range(19) > 30 && range(20) > 30, "eyelids {} {}", range(19), range(20));
    assert!(range(48) + range(49) + range(50) > 300, "head {} {} {}", range(48), range(49), range(50));
    assert!(out.join("studio-camera.png").is_file());
    assert!(result["overlayPixels"].as_u64().unwrap() > 10_000);

    viewer.close().await;
    server.stop().await;
}
