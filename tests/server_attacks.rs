//! The defects an outside attack run found (issue 14), each kept from coming back: absurd frame
//! rates refused at ingest and at replay, a hello far above the size limit closing with 1009,
//! replays scoped to their room, `bad_recording` answers naming only the file given, the flush
//! interval the help states, recording files made only for sessions that publish, capped in
//! number, frames the server's encoder cannot put in a delta relayed exactly, and rendered viewers
//! sharing renderers and capped per address, and slow HTTP (silent or trickling heads, unfinished
//! bodies, idle keep-alives) cut at its limits from several addresses while `/healthz` answers.
//! Every wait is bounded.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use facecast_client::http::request_with_token;
use facecast_client::{Event, ParticipantClient, ViewerClient};
use facecast_server::Clip;
use facecast_server::read_recording;
use facecast_server::{Config, Faces, Limits, Server};
use fap_codec::wire::{WireEncoder, WireOptions, encode_file};
use fap_codec::{FapFrame, FrameRate};
use futures_util::{SinkExt, StreamExt};
use peri_engine::Face;
use tokio_tungstenite::tungstenite::Message;

mod common;
use common::{TestServer, within};

const FPS: FrameRate = FrameRate::per_second(25);
const ADMIN: &str = "admin-secret";

async fn server(record_dir: Option<&Path>, limits: Limits) -> TestServer {
    let config = Config {
        bind: "127.0.0.1:0".parse().unwrap(),
        demo: false,
        record_dir: record_dir.map(Path::to_owned),
        admin_token: Some(ADMIN.to_owned()),
        limits,
        ..Config::default()
    };
    TestServer::run(Server::bind(config).await.unwrap())
}

/// Like [`server`], with the synthetic face to render with.
async fn rendering_server(limits: Limits) -> TestServer {
    let config = Config {
        bind: "127.0.0.1:0".parse().unwrap(),
        demo: false,
        admin_token: Some(ADMIN.to_owned()),
        limits,
        ..Config::default()
    };
    let face = Face::load_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/faces/synthetic")).unwrap();
    TestServer::run(Server::bind_with_faces(config, Faces::single("default", Arc::new(face))).await.unwrap())
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facecast-attacks-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The `.fcs` files in `dir`, by name.
fn recordings(dir: &Path) -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".fcs"))
        .collect();
    files.sort();
    files
}

fn talker(range: std::ops::Range<u32>) -> Vec<FapFrame> {
    range.map(|n| Clip::Talker.frame(n)).collect()
}

/// Creates room `name` (private or not) with the admin token; returns its join token.
async fn create_room(url: &str, name: &str, private: bool) -> String {
    let body = serde_json::json!({"room": name, "private": private}).to_string();
    let (status, answer) = request_with_token(url, "POST", "/api/rooms", &body, Some(ADMIN)).await.unwrap();
    assert_eq!(status, 201, "{answer}");
    let created: serde_json::Value = serde_json::from_str(&answer).unwrap();
    created["token"].as_str().unwrap().to_owned()
}

/// `POST /api/rooms/{room}/replay` of `file` with `token`: the status and the answer's JSON.
async fn replay(url: &str, room: &str, token: &str, file: &str, name: &str) -> (u16, serde_json::Value) {
    let body = serde_json::json!({"file": file, "name": name}).to_string();
    let path = format!("/api/rooms/{room}/replay");
    let (status, answer) = request_with_token(url, "POST", &path, &body, Some(token)).await.unwrap();
    (status, serde_json::from_str(&answer).unwrap_or_else(|_| panic!("JSON: {answer}")))
}

/// The value of the metric `name` in `GET /metrics`.
async fn metric(url: &str, name: &str) -> u64 {
    let (status, text) = request_with_token(url, "GET", "/metrics", "", None).await.unwrap();
    assert_eq!(status, 200);
    let prefix = format!("facecast_{name} ");
    let line = text.lines().find(|l| l.starts_with(&prefix)).unwrap_or_else(|| panic!("no {name} in {text}"));
    line[prefix.len()..].parse().unwrap()
}

/// The first error event (skipping frames and joins); panics on a close.
async fn next_error(client: &mut ParticipantClient) -> (facecast_client::ErrorCode, String, bool) {
    within("an error", async {
        loop {
            match client.next_event().await.expect("events") {
                Event::Error { code, message, need_key } => return (code, message, need_key),
                Event::Closed { code, reason } => panic!("closed {code:?} {reason:?} before an error"),
                _ => {}
            }
        }
    })
    .await
}

/// A key packet declaring a rate above `limits.max_fps` or below one frame an hour is refused
/// (`bad_rate`, a key packet asked for), as is `.fap` text whose header does; rates within the
/// bounds, the slowest included, are published.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_publisher_declaring_an_absurd_frame_rate_is_refused() {
    let server = server(None, Limits::default()).await;
    let token = create_room(&server.url, "rates", false).await;
    let absurd = [
        FrameRate { numerator: u32::MAX, denominator: 1 },
        FrameRate::per_second(101),
        FrameRate { numerator: 1, denominator: 3601 },
    ];
    for (i, fps) in absurd.into_iter().enumerate() {
        let name = format!("p{i}");
        let mut p = ParticipantClient::connect(&server.url, "rates", &name, &token, None, fps).await.unwrap();
        p.send_frame(&talker(0..1)[0]).await.unwrap();
        let (code, message, need_key) = next_error(&mut p).await;
        assert_eq!((code.as_str(), need_key), ("bad_rate", true), "{fps:?}: {message}");
        let expected = format!("frame rate {}/{}", fps.numerator, fps.denominator);
        assert!(message.contains(&expected) && message.contains("1/3600 to 100/1"), "{message}");
        p.close().await;
    }
    assert_eq!(server.metrics.frames_published.load(Ordering::Relaxed), 0);

    let mut text = ParticipantClient::connect(&server.url, "rates", "text", &token, None, FPS).await.unwrap();
    let mask = format!("0 0 1{}", " 0".repeat(65));
    text.send_fap_text(&format!("2.1 t 1000 1\n{mask}\n0 120\n")).await.unwrap();
    let (code, message, _) = next_error(&mut text).await;
    assert_eq!(code, "bad_rate", "{message}");
    text.close().await;

    let slowest = FrameRate { numerator: 1, denominator: 3600 };
    let mut viewer = ViewerClient::connect(&server.url, "rates", None).await.unwrap();
    let mut ok = ParticipantClient::connect(&server.url, "rates", "slow", &token, None, slowest).await.unwrap();
    ok.send_frame(&talker(0..1)[0]).await.unwrap();
    within("the slow stream's frame", async {
        loop {
            if let Event::Frame { .. } = viewer.next_event().await.expect("events") {
                break;
            }
        }
    })
    .await;
    assert!(ok.close().await.is_empty());
    viewer.close().await;
    server.stop().await;
}

/// A recording whose rate is absurd (4294967295/1, as a crafted or old file may declare) is
/// refused before the answer, as `bad_recording`; nothing plays and the server goes on.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recording_at_an_absurd_rate_is_refused_before_answering() {
    let dir = temp_dir("rate");
    let server = server(Some(&dir), Limits::default()).await;
    let token = create_room(&server.url, "r", false).await;
    for fps in [FrameRate { numerator: u32::MAX, denominator: 1 }, FrameRate { numerator: 1, denominator: 7200 }] {
        let file = format!("r--x--20260101T000000Z--{:016x}.fcs", fps.numerator);
        std::fs::write(dir.join(&file), encode_file("r/x", fps, &talker(0..5), WireOptions::default()).unwrap())
            .unwrap();
        let (status, answer) = replay(&server.url, "r", &token, &file, "ghost").await;
        assert_eq!((status, answer["code"].as_str()), (400, Some("bad_recording")), "{answer}");
        let message = answer["message"].as_str().unwrap();
        let rate = format!("frame rate {}/{}", fps.numerator, fps.denominator);
        assert!(message.starts_with(&format!("room r: file '{file}': ")) && message.contains(&rate), "{message}");
    }
    assert_eq!(server.metrics.replays_running.load(Ordering::Relaxed), 0);
    assert!(server.room_summary_streams("r").is_empty(), "nothing joined");
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

impl TestServer {
    fn room_summary_streams(&self, room: &str) -> Vec<String> {
        self.rooms.get(room).unwrap().summary().streams.into_iter().map(|s| s.name).collect()
    }
}

/// A `bad_recording` answer names the file as the client gave it, never the record folder's path.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_recording_answers_do_not_reveal_the_record_path() {
    let dir = temp_dir("leak");
    let limits = Limits { max_replay_file_bytes: 1000, ..Limits::default() };
    let server = server(Some(&dir), limits).await;
    let token = create_room(&server.url, "r", false).await;
    std::fs::write(dir.join("r--junk.fcs"), b"not a stream file").unwrap();
    std::fs::write(dir.join("r--big.fcs"), vec![0u8; 2000]).unwrap();
    let real = dir.canonicalize().unwrap();
    for file in ["r--junk.fcs", "r--big.fcs"] {
        let (status, answer) = replay(&server.url, "r", &token, file, "ghost").await;
        assert_eq!((status, answer["code"].as_str()), (400, Some("bad_recording")), "{answer}");
        let message = answer["message"].as_str().unwrap();
        assert!(message.starts_with(&format!("room r: file '{file}': ")), "{message}");
        for path in [dir.to_str().unwrap(), real.to_str().unwrap()] {
            assert!(!message.contains(path), "{message}");
        }
    }
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

/// A hello (or any first message) more than twice the limit closes with 1009 `too_big`, as one
/// just above the limit does, for participants and viewers.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hello_far_above_the_limit_closes_with_1009() {
    let server = server(None, Limits { max_message_bytes: 4096, ..Limits::default() }).await;
    create_room(&server.url, "big", false).await;
    for (role, size) in [("participant", 4097), ("participant", 3 * 4096), ("view", 3 * 4096), ("view", 100_000)] {
        let url = format!("{}/ws/big/{role}", server.url.replace("http", "ws"));
        let (mut socket, _) = tokio_tungstenite::connect_async(url).await.unwrap();
        let hello = format!(r#"{{"type":"hello","name":"{}"}}"#, "x".repeat(size));
        socket.send(Message::text(hello)).await.unwrap();
        let close = within("the close", async {
            let mut close = None;
            while let Some(Ok(m)) = socket.next().await {
                if let Message::Close(frame) = m {
                    close = frame;
                }
            }
            close
        })
        .await
        .unwrap_or_else(|| panic!("{role}, {size} bytes: a close frame"));
        assert_eq!(u16::from(close.code), 1009, "{role}, {size} bytes: {close:?}");
    }
    server.stop().await;
}

/// Whether `name` is `ROOM--NAME--YYYYMMDDTHHMMSSZ--` and 16 lowercase hex digits `.fcs`.
fn is_recording_name(name: &str, room: &str, stream: &str) -> bool {
    let Some(rest) = name.strip_prefix(&format!("{room}--{stream}--")) else { return false };
    let Some(rest) = rest.strip_suffix(".fcs") else { return false };
    let Some((stamp, random)) = rest.split_once("--") else { return false };
    let b = stamp.as_bytes();
    stamp.len() == 16
        && b[8] == b'T'
        && b[15] == b'Z'
        && b[..8].iter().chain(&b[9..15]).all(u8::is_ascii_digit)
        && random.len() == 16
        && random.bytes().all(|c| c.is_ascii_digit() || (b'a'..=b'f').contains(&c))
}

/// A replay plays only recordings of the room it is asked in, unless the admin token asks: room
/// b's join token cannot play room a's (private) recording, by its name or by a copy named as
/// b's; the admin token can, and so can room a's token. Recording names carry 64 random bits.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replays_play_only_their_own_rooms_recordings() {
    let dir = temp_dir("scope");
    let server = server(Some(&dir), Limits { max_fps: 100_000, ..Limits::default() }).await;
    let a = create_room(&server.url, "a", true).await;
    let b = create_room(&server.url, "b", false).await;
    let mut ada = ParticipantClient::connect(&server.url, "a", "ada", &a, None, FPS).await.unwrap();
    for f in &talker(0..10) {
        ada.send_frame(f).await.unwrap();
    }
    assert!(ada.close().await.is_empty());
    within("the recording closes", async {
        while server.metrics.recordings_open.load(Ordering::Relaxed) > 0 || recordings(&dir).is_empty() {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    let files = recordings(&dir);
    assert_eq!(files.len(), 1, "{files:?}");
    let file = &files[0];
    assert!(is_recording_name(file, "a", "ada"), "{file}");

    let (status, answer) = replay(&server.url, "b", &b, file, "ghost").await;
    assert_eq!((status, answer["code"].as_str()), (403, Some("other_room")), "{answer}");
    let message = answer["message"].as_str().unwrap();
    assert_eq!(
        message,
        format!("room b: file '{file}': not a recording of this room (only the admin token replays another room's)")
    );
    // A copy renamed as if it were b's is still a's recording (its header says so).
    let disguised = file.replacen("a--", "b--", 1);
    std::fs::copy(dir.join(file), dir.join(&disguised)).unwrap();
    let (status, answer) = replay(&server.url, "b", &b, &disguised, "ghost").await;
    assert_eq!((status, answer["code"].as_str()), (403, Some("other_room")), "{answer}");
    // A file that does not exist gives the same answer when its name is another room's.
    let (status, answer) = replay(&server.url, "b", &b, "a--ada--absent.fcs", "ghost").await;
    assert_eq!((status, answer["code"].as_str()), (403, Some("other_room")), "{answer}");

    let (status, answer) = replay(&server.url, "b", ADMIN, file, "ghost").await;
    assert_eq!(status, 202, "the admin token replays any room's recording: {answer}");
    let (status, answer) = replay(&server.url, "a", &a, file, "ghost").await;
    assert_eq!(status, 202, "a room's token replays its own recordings: {answer}");
    assert_eq!(answer["frames"], 10);
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

/// `serve --help` states the flush interval the writer uses (and protocol.md).
#[test]
fn serve_help_states_the_flush_interval() {
    let ms = facecast_server::RECORD_FLUSH_INTERVAL.as_millis();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facecast")).args(["serve", "--help"]).output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap().split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(help.contains(&format!("at least every {ms} ms")), "{help}");
    let protocol = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/protocol.md")).unwrap();
    assert!(protocol.contains(&format!("at least every {ms} ms")));
}

/// Sessions that publish nothing leave no file; `limits.max_recordings` caps the recordings open
/// at once: a publisher beyond it goes unrecorded (counted in `recordings_refused_total`), and
/// its place is free again once a recording ends.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recordings_begin_at_the_first_packet_and_are_capped() {
    let dir = temp_dir("cap");
    let limits = Limits { max_fps: 100_000, max_recordings: 1, ..Limits::default() };
    let server = server(Some(&dir), limits).await;
    let token = create_room(&server.url, "r", false).await;
    for i in 0..5 {
        let idle = ParticipantClient::connect(&server.url, "r", &format!("idle{i}"), &token, None, FPS).await.unwrap();
        assert!(idle.close().await.is_empty());
    }
    let mut ada = ParticipantClient::connect(&server.url, "r", "ada", &token, None, FPS).await.unwrap();
    assert!(recordings(&dir).is_empty(), "no file before a packet: {:?}", recordings(&dir));
    for f in &talker(0..10) {
        ada.send_frame(f).await.unwrap();
    }
    within("ada's recording", async {
        while server.metrics.recordings_open.load(Ordering::Relaxed) == 0 || recordings(&dir).is_empty() {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    let mut ben = ParticipantClient::connect(&server.url, "r", "ben", &token, None, FPS).await.unwrap();
    for f in &talker(0..10) {
        ben.send_frame(f).await.unwrap();
    }
    within("ben refused", async {
        while metric(&server.url, "recordings_refused_total").await == 0 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    assert_eq!(server.metrics.recordings_open.load(Ordering::Relaxed), 1);
    let files = recordings(&dir);
    assert!(files.len() == 1 && files[0].starts_with("r--ada--"), "{files:?}");
    assert!(ben.close().await.is_empty());
    assert!(ada.close().await.is_empty());
    within("ada's recording closes", async {
        while server.metrics.recordings_open.load(Ordering::Relaxed) > 0 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    let mut cy = ParticipantClient::connect(&server.url, "r", "cy", &token, None, FPS).await.unwrap();
    for f in &talker(0..10) {
        cy.send_frame(f).await.unwrap();
    }
    assert!(cy.close().await.is_empty());
    within("cy's recording", async {
        while recordings(&dir).len() < 2 || server.metrics.recordings_open.load(Ordering::Relaxed) > 0 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    let files = recordings(&dir);
    assert_eq!(files.len(), 2, "{files:?}");
    assert_eq!(metric(&server.url, "recordings_refused_total").await, 1);
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

/// What the server's own encoder cannot carry in a delta packet as it is — a time more than 2^61
/// µs past the one it predicts, a time far back, a number jump that at one frame an hour predicts
/// a time past 2^62 µs — it sends as a key packet: every frame the ingest accepts is relayed
/// exactly (number and time), the viewer decodes every packet, and the recording reads back whole.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_a_delta_cannot_carry_are_relayed_exactly() {
    let dir = temp_dir("reach");
    let server = server(Some(&dir), Limits::default()).await;
    let token = create_room(&server.url, "reach", false).await;
    let mut viewer = ViewerClient::connect(&server.url, "reach", None).await.unwrap();
    let hourly = FrameRate { numerator: 1, denominator: 3600 };
    let mut ada = ParticipantClient::connect(&server.url, "reach", "ada", &token, None, hourly).await.unwrap();
    let hour = 3_600_000_000;
    let last_time = (1u64 << 62) - 1;
    let sent: Vec<(u32, u64)> = vec![
        (0, 0),
        (1, last_time),
        (2, 5),
        (3, 3 * hour),
        (4_000_000_000, 0),
        (4_000_000_001, hour),
        (4_000_000_002, last_time),
        (4_000_000_003, 2),
    ];
    // The publisher's packets are all key packets, which carry any number and time.
    let mut encoder = WireEncoder::new(hourly, WireOptions::default()).unwrap();
    for (i, &(number, time_us)) in sent.iter().enumerate() {
        let frame = FapFrame { number, time_us, ..Clip::Talker.frame(i as u32) };
        encoder.request_key();
        ada.send_raw(encoder.encode(&frame).unwrap()).await.unwrap();
    }
    let relayed = within("every frame relayed", async {
        let mut relayed = Vec::new();
        while relayed.len() < sent.len() {
            match viewer.next_event().await.expect("events") {
                Event::Frame { frame, .. } => relayed.push((frame.number, frame.time_us)),
                Event::Undecodable { error, .. } => panic!("a relayed packet does not decode: {error}"),
                Event::Error { code, message, .. } => panic!("{code}: {message}"),
                Event::Closed { code, reason } => panic!("closed {code:?} {reason:?}"),
                _ => {}
            }
        }
        relayed
    })
    .await;
    assert_eq!(relayed, sent);
    assert!(ada.close().await.is_empty());
    viewer.close().await;
    within("the recording closes", async {
        while recordings(&dir).is_empty() || server.metrics.recordings_open.load(Ordering::Relaxed) > 0 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    let files = recordings(&dir);
    assert_eq!(files.len(), 1, "{files:?}");
    let recording = read_recording(&dir.join(&files[0]), u64::MAX).unwrap();
    assert!(!recording.truncated);
    let recorded: Vec<(u32, u64)> = recording.frames.iter().map(|f| (f.number, f.time_us)).collect();
    assert_eq!(recorded, sent);
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

/// `frame` viewers asking for many sizes share renderers: a size snaps up to the next of the
/// documented sizes (the image header's width and height say which), so 64 viewers of one
/// stream asking 64 sizes make at most 13 renderers; and one address may hold at most
/// `limits.max_rendered_viewers_per_ip` rendered viewers (the others are refused, close 1013).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rendered_viewers_share_renderers_and_are_capped_per_address() {
    let frame_mode = |size: u32| facecast_client::ViewSettings {
        mode: facecast_client::ViewMode::Frame,
        size: Some(size),
        fps: Some(1),
        format: Some(facecast_client::ImageFormat::Png),
    };
    let limits = Limits { max_rendered_viewers_per_ip: 64, ..Limits::default() };
    let shared = rendering_server(limits).await;
    let token = create_room(&shared.url, "sizes", false).await;
    let mut ada = ParticipantClient::connect(&shared.url, "sizes", "ada", &token, None, FPS).await.unwrap();
    ada.send_frame(&talker(0..1)[0]).await.unwrap();
    let mut viewers = Vec::new();
    for i in 1..=64u32 {
        let viewer = ViewerClient::connect_with(&shared.url, "sizes", None, &frame_mode(16 * i)).await.unwrap();
        viewers.push(viewer);
    }
    within("the renderers start", async {
        while shared.metrics.viewers.load(Ordering::Relaxed) < 64
            || shared.metrics.renderers.load(Ordering::Relaxed) < 12
        {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let renderers = shared.metrics.renderers.load(Ordering::Relaxed);
    assert!(renderers <= 13, "{renderers} renderers for 64 viewers of one stream");
    // Asked 80 (viewer 5), it gets 96; asked 112 (viewer 7), 128.
    for (i, expected) in [(4, 96), (6, 128)] {
        let image = within("an image", async {
            loop {
                match viewers[i].next_event().await.expect("events") {
                    Event::Image(image) => return image,
                    Event::Closed { code, reason } => panic!("closed {code:?} {reason:?}"),
                    _ => {}
                }
            }
        })
        .await;
        assert_eq!(image.rect, [0, 0, expected, expected]);
    }
    for viewer in viewers {
        viewer.close().await;
    }
    drop(ada);
    shared.stop().await;

    // The default cap: 8 rendered viewers an address; a `fap` viewer is not one of them.
    let server = rendering_server(Limits::default()).await;
    let token = create_room(&server.url, "capped", false).await;
    let _ada = ParticipantClient::connect(&server.url, "capped", "ada", &token, None, FPS).await.unwrap();
    let mut kept = Vec::new();
    for i in 1..=8u32 {
        kept.push(ViewerClient::connect_with(&server.url, "capped", None, &frame_mode(16 * i)).await.unwrap());
    }
    let refusal = ViewerClient::connect_with(&server.url, "capped", None, &frame_mode(512)).await.err();
    let Some(facecast_client::ClientError::Refused { code, message, .. }) = refusal else {
        panic!("the ninth rendered viewer is admitted: {refusal:?}");
    };
    assert_eq!(code, "render_limit", "{message}");
    assert!(message.contains("max_rendered_viewers_per_ip") && message.contains('8'), "{message}");
    ViewerClient::connect(&server.url, "capped", None).await.expect("a fap viewer is no rendered viewer").close().await;
    // A place freed is free again.
    kept.pop().unwrap().close().await;
    let again = within("a place again", async {
        loop {
            match ViewerClient::connect_with(&server.url, "capped", None, &frame_mode(512)).await {
                Ok(v) => return v,
                Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
            }
        }
    })
    .await;
    again.close().await;
    for viewer in kept {
        viewer.close().await;
    }
    server.stop().await;
}

/// Limits small enough to watch the slow-HTTP bounds work (issue 14).
fn slow_http_limits() -> Limits {
    Limits {
        max_connections: 6,
        max_connections_per_ip: 2,
        request_head_timeout_ms: 300,
        request_body_timeout_ms: 400,
        keep_alive_idle_ms: 500,
        ..Limits::default()
    }
}

/// A TCP connection to `url`'s server from the loopback address `from`.
async fn connect_from(url: &str, from: [u8; 4]) -> tokio::net::TcpStream {
    let addr: std::net::SocketAddr = url.trim_start_matches("http://").parse().unwrap();
    let socket = tokio::net::TcpSocket::new_v4().unwrap();
    socket.bind(std::net::SocketAddr::from((from, 0))).unwrap();
    within("connect", socket.connect(addr)).await.unwrap()
}

/// Reads until the server closes the connection (EOF or reset); returns what it sent.
async fn until_closed(stream: &mut tokio::net::TcpStream) -> Vec<u8> {
    use tokio::io::AsyncReadExt;
    let mut got = Vec::new();
    let mut buf = [0u8; 1024];
    loop {
        match stream.read(&mut buf).await {
            Ok(0) | Err(_) => return got,
            Ok(n) => got.extend_from_slice(&buf[..n]),
        }
    }
}

/// How long the server takes to close `stream`, while `trickle` (if any) is written a byte every
/// 100 ms; bounded.
async fn time_to_close(mut stream: tokio::net::TcpStream, trickle: Option<&'static [u8]>) -> Duration {
    use tokio::io::AsyncWriteExt;
    let start = tokio::time::Instant::now();
    let (mut read, mut write) = stream.split();
    let writer = async {
        if let Some(bytes) = trickle {
            for b in bytes {
                if write.write_all(std::slice::from_ref(b)).await.is_err() {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
        std::future::pending::<()>().await;
    };
    let reader = async {
        let mut buf = [0u8; 256];
        loop {
            match tokio::io::AsyncReadExt::read(&mut read, &mut buf).await {
                Ok(0) | Err(_) => break,
                Ok(_) => {}
            }
        }
    };
    within("the server closing a slow connection", async {
        tokio::select! {
            _ = writer => {}
            _ = reader => {}
        }
    })
    .await;
    start.elapsed()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_and_trickling_connections_are_cut_and_healthz_keeps_answering() {
    let server = server(None, slow_http_limits()).await;
    let url = server.url.clone();
    const TRICKLE: &[u8] = b"GET /healthz HTTP/1.1\r\nhost: x\r\nuser-agent: slowloris-slowloris\r\n\r\n";
    // Three attacking addresses, each with a silent and a trickling socket: every slot taken.
    let mut attackers = Vec::new();
    for last in 2..5u8 {
        let silent = connect_from(&url, [127, 0, 0, last]).await;
        let trickler = connect_from(&url, [127, 0, 0, last]).await;
        attackers.push(tokio::spawn(time_to_close(silent, None)));
        attackers.push(tokio::spawn(time_to_close(trickler, Some(TRICKLE))));
    }
    // A healthy client waits for a slot no longer than the head limit (and some slack).
    let start = tokio::time::Instant::now();
    let (status, body) =
        within("healthz during the attack", request_with_token(&url, "GET", "/healthz", "", None)).await.unwrap();
    assert_eq!((status, body.as_str()), (200, "ok\n"));
    assert!(start.elapsed() < Duration::from_millis(1500), "healthz took {:?}", start.elapsed());
    for attacker in attackers {
        let took = attacker.await.unwrap();
        assert!(
            took >= Duration::from_millis(250) && took < Duration::from_millis(1300),
            "a slow connection lasted {took:?}"
        );
    }
    // A second wave from the same addresses is cut the same way, and healthz still answers.
    let again = connect_from(&url, [127, 0, 0, 2]).await;
    let took = time_to_close(again, Some(TRICKLE)).await;
    assert!(took < Duration::from_millis(1300), "{took:?}");
    let (status, _) = within("healthz after", request_with_token(&url, "GET", "/healthz", "", None)).await.unwrap();
    assert_eq!(status, 200);
    assert!(metric(&url, "http_timeouts_total").await >= 7);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unfinished_body_and_an_idle_keep_alive_are_cut() {
    use tokio::io::AsyncWriteExt;
    let server = server(None, slow_http_limits()).await;
    let url = server.url.clone();

    // A body promised but never finished: answered 408 and closed after the body limit.
    let mut stream = connect_from(&url, [127, 0, 0, 5]).await;
    let start = tokio::time::Instant::now();
    let head = format!(
        "POST /api/rooms HTTP/1.1\r\nhost: x\r\nauthorization: Bearer {ADMIN}\r\ncontent-type: application/json\r\ncontent-length: 100\r\n\r\n{{\"room\":"
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    let answer = within("the unfinished body", until_closed(&mut stream)).await;
    let took = start.elapsed();
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(took >= Duration::from_millis(350) && took < Duration::from_millis(1400), "{took:?}");

    // A keep-alive connection that goes quiet after one request is closed after its limit.
    let mut stream = connect_from(&url, [127, 0, 0, 6]).await;
    stream.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n\r\n").await.unwrap();
    let mut first = [0u8; 12];
    within("the first answer", tokio::io::AsyncReadExt::read_exact(&mut stream, &mut first)).await.unwrap();
    assert_eq!(&first, b"HTTP/1.1 200");
    let start = tokio::time::Instant::now();
    within("the idle keep-alive closing", until_closed(&mut stream)).await;
    let took = start.elapsed();
    assert!(took >= Duration::from_millis(400) && took < Duration::from_millis(1500), "{took:?}");
    assert!(metric(&url, "http_timeouts_total").await >= 2);
    server.stop().await;
}
