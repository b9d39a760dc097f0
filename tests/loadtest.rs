//! `facecast loadtest` against a real server on loopback: a tiny run (1 room × 3 viewers, 2 s)
//! prints the JSON report with exactly its keys, and every frame published reaches every viewer;
//! a run with meetings (participants receiving each other) counts their deliveries too.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use facecast_server::{Config, Server};
use tokio::sync::oneshot;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tiny_loadtest_delivers_every_frame_and_reports_its_keys() {
    let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, ..Config::default() };
    let server = Server::bind(config).await.unwrap();
    let url = format!("http://{}", server.local_addr());
    let (stop, stopped) = oneshot::channel::<()>();
    let task = tokio::spawn(server.run(async move {
        let _ = stopped.await;
    }));
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.fap");
    let args = ["--rooms", "1", "--viewers-per-room", "3", "--duration", "2s", "--json"];
    let run = {
        let (url, fixture) = (url.clone(), fixture.clone());
        tokio::task::spawn_blocking(move || {
            Command::new(env!("CARGO_BIN_EXE_facecast"))
                .args(["loadtest", "--url", &url, "--publish"])
                .arg(&fixture)
                .args(args)
                .output()
                .unwrap()
        })
    };
    let out = tokio::time::timeout(Duration::from_secs(60), run).await.expect("the load test is bounded").unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let mut keys: Vec<&str> = report.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    let mut want =
        ["p50_ms", "p95_ms", "p99_ms", "max_ms", "delivered", "expected", "dropped", "kbps_per_viewer", "errors"];
    want.sort_unstable();
    assert_eq!(keys, want);
    // 2 s at the fixture's 25 fps is 50 frames, to each of 3 viewers.
    assert_eq!(report["expected"], 150, "{stdout}");
    assert_eq!(report["delivered"], report["expected"], "{stdout}");
    assert_eq!(report["dropped"], 0);
    assert_eq!(report["errors"], serde_json::json!([]));
    let p50 = report["p50_ms"].as_f64().unwrap();
    let max = report["max_ms"].as_f64().unwrap();
    assert!(p50 > 0.0 && p50 <= max && max < 1000.0, "{stdout}");
    assert!(report["kbps_per_viewer"].as_f64().unwrap() > 0.0);

    // Meetings: 2 rooms of 2 participants and a viewer, 1 s: in each room the viewer gets both
    // streams' 25 frames and each participant the other's 25, 100 a room; every receiver decodes
    // every FAP (the default reads packet headers only).
    let meeting = {
        let (url, fixture) = (url.clone(), fixture.clone());
        tokio::task::spawn_blocking(move || {
            Command::new(env!("CARGO_BIN_EXE_facecast"))
                .args(["loadtest", "--url", &url, "--publish"])
                .arg(&fixture)
                .args(["--rooms", "2", "--participants-per-room", "2", "--viewers-per-room", "1"])
                .args(["--duration", "1s", "--decode", "frames", "--json"])
                .output()
                .unwrap()
        })
    };
    let out = tokio::time::timeout(Duration::from_secs(60), meeting).await.expect("bounded").unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!((&report["expected"], &report["delivered"]), (&200.into(), &200.into()), "{stdout}");

    let remote = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["loadtest", "--url", "http://192.0.2.1:80", "--duration", "1s", "--publish"])
        .arg(&fixture)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&remote.stderr);
    assert!(!remote.status.success() && stderr.contains("needs --allow-remote"), "{stderr}");
    let _ = stop.send(());
    tokio::time::timeout(Duration::from_secs(20), task).await.unwrap().unwrap().unwrap();
}

/// In `frame` mode every image counts as a delivery of the frame it shows, and only the rate the
/// viewers asked for is expected: 2 s at 25 fps watched at 10 fps by 2 viewers is 40 images.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_frame_mode_loadtest_times_the_rendered_images() {
    let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, ..Config::default() };
    let face =
        peri_engine::Face::load_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/synthetic")).unwrap();
    let faces = facecast_server::Faces::single("default", std::sync::Arc::new(face));
    let server = Server::bind_with_faces(config, faces).await.unwrap();
    let url = format!("http://{}", server.local_addr());
    let (stop, stopped) = oneshot::channel::<()>();
    let task = tokio::spawn(server.run(async move {
        let _ = stopped.await;
    }));
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.fap");
    let run = tokio::task::spawn_blocking(move || {
        Command::new(env!("CARGO_BIN_EXE_facecast"))
            .args(["loadtest", "--url", &url, "--publish"])
            .arg(&fixture)
            .args(["--rooms", "1", "--viewers-per-room", "2", "--duration", "2s", "--json"])
            .args(["--mode", "frame", "--size", "32", "--fps", "10"])
            .output()
            .unwrap()
    });
    let out = tokio::time::timeout(Duration::from_secs(60), run).await.expect("the load test is bounded").unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let report: serde_json::Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("{e}: {stdout}\n{}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(report["expected"], 40, "{stdout}");
    let delivered = report["delivered"].as_u64().unwrap();
    assert!(delivered > 0 && delivered <= 44, "{stdout}");
    assert_eq!(report["errors"], serde_json::json!([]), "{stdout}");
    assert!(report["p50_ms"].as_f64().unwrap() > 0.0, "{stdout}");
    let _ = stop.send(());
    tokio::time::timeout(Duration::from_secs(20), task).await.unwrap().unwrap().unwrap();
}
