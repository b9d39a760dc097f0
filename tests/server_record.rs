//! Recording and replay, end to end on loopback: a publish session recorded by an in-process
//! server is the stream that was sent; the `facecast serve` binary killed with SIGKILL while
//! recording leaves a file that reads up to its last flush, and replaying that file into a room
//! reaches a viewer; replay file names cannot leave the record folder. Every wait is bounded.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use facecast_client::http::{create_room, request_with_token, start_replay};
use facecast_client::{Event, ParticipantClient, ViewerClient};
use facecast_server::Clip;
use facecast_server::read_recording;
use facecast_server::{Config, Limits, Server};
use fap_codec::wire::{WireOptions, decode_file, encode_file};
use fap_codec::{FapFrame, FrameRate};

mod common;
use common::{Child, TestServer, served_url, within};

const FPS: FrameRate = FrameRate::per_second(25);

impl TestServer {
    async fn start(record_dir: Option<&Path>, admin_token: Option<&str>) -> TestServer {
        TestServer::with_limits(record_dir, admin_token, Limits { max_fps: 100_000, ..Limits::default() }).await
    }

    async fn with_limits(record_dir: Option<&Path>, admin_token: Option<&str>, limits: Limits) -> TestServer {
        let config = Config {
            bind: "127.0.0.1:0".parse().unwrap(),
            demo: false,
            record_dir: record_dir.map(Path::to_owned),
            admin_token: admin_token.map(str::to_owned),
            limits,
            ..Config::default()
        };
        let server = Server::bind(config).await.unwrap();
        TestServer::run(server)
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facecast-record-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn facecast() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facecast"))
}

/// The `.fcs` files in `dir`.
fn recordings(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "fcs"))
        .collect();
    files.sort();
    files
}

fn talker(range: std::ops::Range<u32>) -> Vec<FapFrame> {
    range.map(|n| Clip::Talker.frame(n)).collect()
}

/// Collects `count` frames of the stream called `name`.
async fn frames_named(viewer: &mut ViewerClient, name: &str, count: usize) -> Vec<FapFrame> {
    // The room message came with the connection; later joiners come as events.
    let mut stream = match &viewer.joined {
        Event::Room { streams, .. } => streams.iter().find(|s| s.name == name).map(|s| s.stream),
        _ => None,
    };
    // Bounded as a whole: other streams' frames must not keep the wait alive.
    within(&format!("{count} frames of {name}"), async {
        let mut out = Vec::new();
        while out.len() < count {
            match viewer.next_event().await.expect("events until the frames came") {
                Event::Room { streams, .. } => {
                    stream = streams.iter().find(|s| s.name == name).map(|s| s.stream).or(stream);
                }
                Event::Joined(info) if info.name == name => stream = Some(info.stream),
                Event::Frame { stream: s, frame, .. } if Some(s) == stream => out.push(frame),
                Event::Frame { .. } | Event::Joined(_) | Event::Left { .. } => {}
                other => panic!("expected frames of {name}, found {other:?}"),
            }
        }
        out
    })
    .await
}

/// A session recorded by the server is the stream that was sent: the file begins with a key
/// packet (it decodes from its start), its frames equal the sent ones, and `facecast fap diff`
/// finds it identical to the sent frames written as a file.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_publish_session_is_recorded_as_it_was_sent() {
    let dir = temp_dir("session");
    let server = TestServer::start(Some(&dir), None).await;
    let room = create_room(&server.url, Some("standup"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "standup", "ada", &room.token, None, FPS).await.unwrap();
    let sent = talker(0..120);
    for f in &sent {
        ada.send_frame(f).await.unwrap();
    }
    let errors = ada.close().await;
    assert!(errors.is_empty(), "{errors:?}");
    within("the recording closes", async {
        while server.metrics.recordings_open.load(std::sync::atomic::Ordering::Relaxed) > 0
            || recordings(&dir).is_empty()
        {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    let files = recordings(&dir);
    assert_eq!(files.len(), 1, "{files:?}");
    let file_name = files[0].file_name().unwrap().to_str().unwrap().to_owned();
    // `standup--ada--YYYYMMDDTHHMMSSZ--` and 64 random bits in hex.
    let random = file_name.strip_suffix(".fcs").and_then(|n| n.rsplit_once("Z--")).map(|(_, r)| r);
    assert!(file_name.starts_with("standup--ada--"), "{file_name}");
    assert!(random.is_some_and(|r| r.len() == 16 && r.bytes().all(|c| c.is_ascii_hexdigit())), "{file_name}");
    let recorded = decode_file(&std::fs::read(&files[0]).unwrap()).unwrap();
    assert_eq!(recorded.name, "standup/ada");
    assert_eq!(recorded.fps, FPS);
    assert_eq!(recorded.frames, sent);
    let sent_file = dir.join("sent.fcs");
    std::fs::write(&sent_file, encode_file("ada", FPS, &sent, WireOptions::default()).unwrap()).unwrap();
    let diff = facecast().args(["fap", "diff"]).arg(&sent_file).arg(&files[0]).output().unwrap();
    assert!(diff.status.success(), "fap diff: {}", String::from_utf8_lossy(&diff.stdout));
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

/// `max_recording_bytes` ends the recording, not the session: the file stays within the limit and
/// decodes (whole packets), viewers go on receiving.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recording_stops_at_its_size_limit_and_the_session_goes_on() {
    let dir = temp_dir("limit");
    let limits = Limits { max_fps: 100_000, max_recording_bytes: 300, ..Limits::default() };
    let server = TestServer::with_limits(Some(&dir), None, limits).await;
    let room = create_room(&server.url, Some("big"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "big", "ada", &room.token, None, FPS).await.unwrap();
    let mut viewer = ViewerClient::connect(&server.url, "big", None).await.unwrap();
    let sent = talker(0..200);
    for f in &sent {
        ada.send_frame(f).await.unwrap();
    }
    assert_eq!(frames_named(&mut viewer, "ada", sent.len()).await, sent);
    within("the recording closes", async {
        while server.metrics.recordings_open.load(std::sync::atomic::Ordering::Relaxed) > 0 {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    let files = recordings(&dir);
    let bytes = std::fs::read(&files[0]).unwrap();
    assert!(bytes.len() <= 300, "{} bytes", bytes.len());
    let recorded = decode_file(&bytes).unwrap().frames;
    assert!(!recorded.is_empty() && recorded.len() < sent.len(), "{} frames", recorded.len());
    assert_eq!(recorded[..], sent[..recorded.len()]);
    assert!(ada.close().await.is_empty());
    viewer.close().await;
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

/// Graceful shutdown with a participant still publishing: once the server has stopped, its
/// recording holds every frame the server relayed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graceful_shutdown_writes_the_whole_recording() {
    let dir = temp_dir("shutdown");
    let server = TestServer::start(Some(&dir), None).await;
    let room = create_room(&server.url, Some("late"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "late", "ada", &room.token, None, FPS).await.unwrap();
    let sent = talker(0..30);
    for f in &sent {
        ada.send_frame(f).await.unwrap();
    }
    within("the server relays every frame", async {
        while server.metrics.frames_published.load(std::sync::atomic::Ordering::Relaxed) < 30 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    server.stop().await;
    let files = recordings(&dir);
    assert_eq!(files.len(), 1, "{files:?}");
    assert_eq!(decode_file(&std::fs::read(&files[0]).unwrap()).unwrap().frames, sent);
    drop(ada);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `facecast serve --record-dir` killed with SIGKILL after publishing for more than a second: the
/// recording decodes (strictly, and with `facecast fap inspect`), holds a prefix of what was sent
/// reaching at least to the frames sent a second before the kill; replayed
/// into a room, it reaches a viewer frame for frame, and a looping replay goes on past its end.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_while_recording_leaves_a_readable_recording_that_replays() {
    let dir = temp_dir("sigkill");
    let mut child = Child(
        facecast()
            .args(["serve", "--bind", "127.0.0.1:0", "--no-demo", "--record-dir"])
            .arg(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let url = served_url(&mut child).await;
    let room = create_room(&url, Some("kill"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&url, "kill", "ada", &room.token, None, FPS).await.unwrap();
    let sent = talker(0..55);
    let start = Instant::now();
    let mut sent_at = Vec::new();
    for (i, f) in sent.iter().enumerate() {
        tokio::time::sleep_until((start + Duration::from_millis(40) * i as u32).into()).await;
        ada.send_frame(f).await.unwrap();
        sent_at.push(Instant::now());
    }
    child.0.kill().unwrap();
    let killed = Instant::now();
    child.0.wait().unwrap();
    drop(ada);

    let files = recordings(&dir);
    assert_eq!(files.len(), 1, "{files:?}");
    let recording = read_recording(&files[0], u64::MAX).unwrap();
    assert!(!recording.truncated, "whole packets only");
    let got = recording.frames;
    assert_eq!(got[..], sent[..got.len()], "the recording is a prefix of what was sent");
    // The promise is a write at least once a second (the writer's interval is 500 ms, so half a
    // second is left for a loaded machine): frames sent more than a second before the kill are in.
    let flushed_by = killed - Duration::from_millis(1000);
    let must_have = sent_at.iter().filter(|&&t| t < flushed_by).count();
    assert!(must_have >= 10, "the publish lasted long enough to test ({must_have})");
    assert!(got.len() >= must_have, "{} frames recorded, expected at least {must_have}", got.len());
    let inspect = facecast().args(["fap", "inspect"]).arg(&files[0]).output().unwrap();
    assert!(inspect.status.success(), "fap inspect: {}", String::from_utf8_lossy(&inspect.stderr));

    // Replay it into the same room of a fresh (in-process) server that records into the same
    // folder (a room's token replays only that room's recordings).
    let server = TestServer::start(Some(&dir), None).await;
    let room = create_room(&server.url, Some("kill"), false).await.unwrap();
    let mut viewer = ViewerClient::connect(&server.url, "kill", None).await.unwrap();
    let file = files[0].file_name().unwrap().to_str().unwrap();
    let answer = start_replay(&server.url, "kill", &room.token, file, Some("ghost"), false).await.unwrap();
    assert_eq!((answer.frames, answer.fps.as_str(), answer.looping), (got.len(), "25/1", false));
    let replayed = frames_named(&mut viewer, "ghost", got.len()).await;
    assert_eq!(replayed, got);

    let answer = start_replay(&server.url, "kill", &room.token, file, Some("loop"), true).await.unwrap();
    assert!(answer.looping);
    let looped = frames_named(&mut viewer, "loop", got.len() + 3).await;
    assert_eq!(looped[..got.len()], got[..]);
    let span = got.last().unwrap().number + 1;
    for (k, f) in looped[got.len()..].iter().enumerate() {
        assert!(f.same_content(&got[k]), "pass 2 repeats pass 1's faces");
        assert_eq!(f.number, got[k].number + span, "numbers go on rising");
    }
    viewer.close().await;
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

/// Replay refuses file names that leave the record folder (`..`, absolute paths, links out), a
/// wrong token, and a server without a record folder, each with its code and a clear message.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replay_file_names_cannot_escape_the_record_folder() {
    let base = temp_dir("escape");
    let dir = base.join("rec");
    std::fs::create_dir_all(&dir).unwrap();
    let clip = encode_file("x", FPS, &talker(0..5), WireOptions::default()).unwrap();
    std::fs::write(base.join("outside.fcs"), &clip).unwrap();
    std::fs::write(dir.join("inside.fcs"), &clip).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(base.join("outside.fcs"), dir.join("r--link.fcs")).unwrap();
    let server = TestServer::start(Some(&dir), Some("admin-secret")).await;
    let room = create_room_as_admin(&server.url, "r").await;
    let post = |file: &str, token: &str| {
        let body = serde_json::json!({"file": file}).to_string();
        let (url, token) = (server.url.clone(), token.to_owned());
        async move { request_with_token(&url, "POST", "/api/rooms/r/replay", &body, Some(&token)).await.unwrap() }
    };
    let mut cases = vec![
        ("../outside.fcs", "expected a file name in the record folder, not a path"),
        ("/etc/passwd", "expected a file name in the record folder, not a path"),
        ("..", "expected a file name not starting with '.'"),
        ("sub/../../outside.fcs", "expected a file name in the record folder, not a path"),
    ];
    if cfg!(unix) {
        cases.push(("r--link.fcs", "it links to a file outside the record folder"));
    }
    for (file, why) in cases {
        let (status, body) = post(file, &room).await;
        assert_eq!(status, 400, "{file}: {body}");
        let answer: serde_json::Value = serde_json::from_str(&body).unwrap();
        assert_eq!(answer["code"], "bad_file", "{file}: {body}");
        assert_eq!(answer["message"], format!("room r: file '{file}': {why}"), "{file}");
    }
    let (status, body) = post("r--absent.fcs", &room).await;
    assert_eq!((status, body.contains("no_file")), (404, true), "{body}");
    let (status, body) = post("inside.fcs", "wrong").await;
    assert_eq!((status, body.contains("bad_token")), (401, true), "{body}");
    let (status, body) = post("inside.fcs", "admin-secret").await;
    assert_eq!(status, 202, "the admin token may replay too: {body}");
    server.stop().await;

    let off = TestServer::start(None, None).await;
    let room = create_room(&off.url, Some("r"), false).await.unwrap();
    let body = serde_json::json!({"file": "inside.fcs"}).to_string();
    let (status, answer) =
        request_with_token(&off.url, "POST", "/api/rooms/r/replay", &body, Some(&room.token)).await.unwrap();
    assert_eq!((status, answer.contains("replay_off")), (403, true), "{answer}");
    off.stop().await;
    let _ = std::fs::remove_dir_all(&base);
}

/// Creates room `name` on a server with an admin token; returns its join token.
async fn create_room_as_admin(url: &str, name: &str) -> String {
    let body = serde_json::json!({"room": name}).to_string();
    let (status, answer) = request_with_token(url, "POST", "/api/rooms", &body, Some("admin-secret")).await.unwrap();
    assert_eq!(status, 201, "{answer}");
    let created: serde_json::Value = serde_json::from_str(&answer).unwrap();
    created["token"].as_str().unwrap().to_owned()
}
