//! `facecast loadtest` against a real server on loopback: a tiny run (1 room × 3 viewers, 2 s)
//! prints the JSON report with exactly its keys, and every frame published reaches every viewer;
//! a run with meetings (participants receiving each other) counts their deliveries too; with
//! several `--url` (here relays to one server, one port each) the sockets go where `--spread`
//! says, and the report has each URL's share.

use std::net::SocketAddr;
use std::path::Path;
use std::process::{Command, Output};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use facecast_server::{Config, Server};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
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

/// A TCP relay to `server` on a port of its own: its URL, and what each connection through it was
/// for (`participant`, `view`, `create` or `delete`, from the request line), so that a test can
/// tell which URL every socket and request used.
async fn relay(server: SocketAddr) -> (String, Arc<Mutex<Vec<String>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = seen.clone();
    tokio::spawn(async move {
        while let Ok((mut client, _)) = listener.accept().await {
            let log = log.clone();
            tokio::spawn(async move {
                let mut line = Vec::new();
                let mut byte = [0u8; 1];
                while line.len() < 1024 && !line.ends_with(b"\n") {
                    if client.read(&mut byte).await.unwrap_or(0) == 0 {
                        return;
                    }
                    line.push(byte[0]);
                }
                let text = String::from_utf8_lossy(&line);
                let mut words = text.split(' ');
                let what = match (words.next(), words.next()) {
                    (Some("GET"), Some(path)) if path.ends_with("/participant") => "participant",
                    (Some("GET"), Some(path)) if path.ends_with("/view") => "view",
                    (Some("POST"), Some("/api/rooms")) => "create",
                    (Some("DELETE"), Some(path)) if path.starts_with("/api/rooms/") => "delete",
                    _ => "other",
                };
                log.lock().unwrap().push(what.to_owned());
                let Ok(mut upstream) = TcpStream::connect(server).await else { return };
                if upstream.write_all(&line).await.is_ok() {
                    let _ = tokio::io::copy_bidirectional(&mut client, &mut upstream).await;
                }
            });
        }
    });
    (url, seen)
}

/// What went through one relay, counted: (`participant`, `view`, `create`, `delete`, other).
fn through(seen: &Mutex<Vec<String>>) -> [usize; 5] {
    let seen = seen.lock().unwrap();
    let count = |what: &str| seen.iter().filter(|s| *s == what).count();
    [count("participant"), count("view"), count("create"), count("delete"), seen.len()]
}

/// `facecast loadtest ARGS`, bounded.
async fn loadtest(args: Vec<String>) -> Output {
    let run = tokio::task::spawn_blocking(move || {
        Command::new(env!("CARGO_BIN_EXE_facecast")).arg("loadtest").args(args).output().unwrap()
    });
    tokio::time::timeout(Duration::from_secs(60), run).await.expect("the load test is bounded").unwrap()
}

/// Several `--url`, here three relays to one server (a stand-in for the nodes of a cluster, where a
/// room made on one exists on all): the rooms are made and deleted through the first; by default
/// each meeting is spread over every URL, `--spread participants=0,viewers=1` puts the publisher on
/// the first and the viewers on the second; delivery stays complete, and the report adds each
/// URL's share. A bad spread, and a remote second URL, are refused before anything connects.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_loadtest_spreads_its_sockets_over_several_urls() {
    let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, ..Config::default() };
    let server = Server::bind(config).await.unwrap();
    let addr = server.local_addr();
    let (stop, stopped) = oneshot::channel::<()>();
    let task = tokio::spawn(server.run(async move {
        let _ = stopped.await;
    }));
    let relays = [relay(addr).await, relay(addr).await, relay(addr).await];
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.fap");
    let args = |urls: usize, extra: &[&str]| {
        let mut args = Vec::new();
        for (url, _) in &relays[..urls] {
            args.extend(["--url".to_owned(), url.clone()]);
        }
        args.extend(["--publish".to_owned(), fixture.display().to_string(), "--duration".into(), "1s".into()]);
        args.extend(["--json"].iter().chain(extra).map(|a| a.to_string()));
        args
    };
    let report = |out: &Output| -> serde_json::Value {
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_str(&stdout).unwrap()
    };

    // The publisher on URL 0, its 4 viewers on URL 1: 25 frames to each viewer.
    let out = loadtest(args(2, &["--viewers-per-room", "4", "--spread", "participants=0,viewers=1"])).await;
    let r = report(&out);
    assert_eq!(through(&relays[0].1), [1, 0, 1, 1, 3]);
    assert_eq!(through(&relays[1].1), [0, 4, 0, 0, 4]);
    assert_eq!((&r["expected"], &r["delivered"], &r["dropped"]), (&100.into(), &100.into(), &0.into()), "{r}");
    assert_eq!(r["errors"], serde_json::json!([]), "{r}");
    let node = |n: &serde_json::Value| {
        let keys = ["participants", "viewers", "failed", "delivered", "expected", "dropped"];
        keys.map(|k| n[k].as_u64().unwrap_or_else(|| panic!("{k} in {n}")))
    };
    let nodes = r["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 2, "{r}");
    assert_eq!((&nodes[0]["url"], &nodes[1]["url"]), (&relays[0].0.clone().into(), &relays[1].0.clone().into()));
    assert_eq!(node(&nodes[0]), [1, 0, 0, 0, 0, 0], "{r}");
    assert_eq!(node(&nodes[1]), [0, 4, 0, 100, 100, 0], "{r}");
    let p99 = nodes[1]["p99_ms"].as_f64().unwrap();
    assert!(p99 > 0.0 && p99 <= nodes[1]["max_ms"].as_f64().unwrap(), "{r}");
    assert_eq!(nodes[0]["p99_ms"], 0.0, "{r}");

    // Round-robin (the default), 2 meetings of 3 and a viewer over 3 URLs: in room r participant i
    // is on URL (r + i) mod 3 and the viewer on (r + 3) mod 3. Each participant gets the other two
    // streams' 25 frames, each viewer all three's.
    for (_, seen) in &relays {
        seen.lock().unwrap().clear();
    }
    let out = loadtest(args(3, &["--rooms", "2", "--participants-per-room", "3", "--viewers-per-room", "1"])).await;
    let r = report(&out);
    assert_eq!(through(&relays[0].1), [2, 1, 2, 2, 7]);
    assert_eq!(through(&relays[1].1), [2, 1, 0, 0, 3]);
    assert_eq!(through(&relays[2].1), [2, 0, 0, 0, 2]);
    assert_eq!((&r["expected"], &r["delivered"]), (&450.into(), &450.into()), "{r}");
    let nodes = r["nodes"].as_array().unwrap();
    let shares: Vec<_> = nodes.iter().map(node).collect();
    assert_eq!(shares, [[2, 1, 0, 175, 175, 0], [2, 1, 0, 175, 175, 0], [2, 0, 0, 100, 100, 0]], "{r}");

    // Refused before connecting: an index beyond the URLs, a spread that does not parse, and a
    // second URL that is not on loopback.
    let out = loadtest(args(1, &["--spread", "viewers=1"])).await;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("--spread viewers=1: there is no URL index 1 (1 --url is given, index 0)"), "{stderr}");
    let out = loadtest(args(1, &["--spread", "publishers=0"])).await;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("unknown role 'publishers'"), "{stderr}");
    let mut remote = args(1, &[]);
    remote.extend(["--url".into(), "http://192.0.2.1:80".into()]);
    let out = loadtest(remote).await;
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("192.0.2.1:80 is not a loopback address"), "{stderr}");
    assert_eq!(through(&relays[0].1), [2, 1, 2, 2, 7], "nothing more went through");

    let _ = stop.send(());
    tokio::time::timeout(Duration::from_secs(20), task).await.unwrap().unwrap().unwrap();
}
