//! A room's life, end to end on loopback: its owner deletes it (every socket closes with 1001,
//! and it is gone), removes a participant (the socket closes, the others are told) or stops a
//! looping replay; a room made through the API that nobody is in expires. Every wait is bounded.

use std::path::{Path, PathBuf};
use std::time::Duration;

use facecast_client::http::{create_room, request, request_with_token, start_replay};
use facecast_client::{Event, ParticipantClient, ViewerClient};
use facecast_server::Clip;
use facecast_server::{Config, Limits, Server};
use fap_codec::wire::{WireOptions, encode_file};
use fap_codec::{FapFrame, FrameRate};

mod common;
use common::{TestServer, within};

const FPS: FrameRate = FrameRate::per_second(25);

async fn server(limits: Limits, record_dir: Option<&Path>) -> TestServer {
    let config = Config {
        bind: "127.0.0.1:0".parse().unwrap(),
        demo: false,
        record_dir: record_dir.map(Path::to_owned),
        limits,
        ..Config::default()
    };
    TestServer::run(Server::bind(config).await.unwrap())
}

/// The next event that is not a frame, within `PATIENCE` however many frames come meanwhile (a
/// looping replay's frames would otherwise keep a wait for a control event alive for ever).
async fn next_control(events: &mut (impl NextEvent + Send)) -> Event {
    within("an event that is not a frame", async {
        loop {
            match events.next().await.expect("the socket is open") {
                Event::Frame { .. } => {}
                other => return other,
            }
        }
    })
    .await
}

trait NextEvent {
    async fn next(&mut self) -> Option<Event>;
}

impl NextEvent for ViewerClient {
    async fn next(&mut self) -> Option<Event> {
        self.next_event().await
    }
}

impl NextEvent for ParticipantClient {
    async fn next(&mut self) -> Option<Event> {
        self.next_event().await
    }
}

async fn room_names(url: &str) -> Vec<String> {
    let (status, body) = request(url, "GET", "/api/rooms", "").await.unwrap();
    assert_eq!(status, 200, "{body}");
    let rooms: Vec<serde_json::Value> = serde_json::from_str(&body).unwrap();
    rooms.iter().map(|r| r["room"].as_str().unwrap().to_owned()).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deleted_room_closes_its_sockets_and_is_gone() {
    let server = server(Limits::default(), None).await;
    let room = create_room(&server.url, Some("standup"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "standup", "ada", &room.token, None, FPS).await.unwrap();
    let mut viewer = ViewerClient::connect(&server.url, "standup", None).await.unwrap();

    let (status, body) =
        request_with_token(&server.url, "DELETE", "/api/rooms/standup", "", Some("wrong")).await.unwrap();
    assert_eq!((status, body.contains("bad_token")), (401, true), "{body}");
    assert!(body.contains("deleting it needs the room's join token"), "{body}");

    let (status, body) =
        request_with_token(&server.url, "DELETE", "/api/rooms/standup", "", Some(&room.token)).await.unwrap();
    assert_eq!(status, 204, "{body}");
    for closed in [next_control(&mut viewer).await, next_control(&mut ada).await] {
        match closed {
            Event::Closed { code, reason } => assert_eq!((code, reason.as_str()), (Some(1001), "room closed")),
            other => panic!("expected the close, found {other:?}"),
        }
    }
    assert!(room_names(&server.url).await.is_empty());
    let (status, body) =
        request_with_token(&server.url, "DELETE", "/api/rooms/standup", "", Some(&room.token)).await.unwrap();
    assert_eq!((status, body.contains("no_room")), (404, true), "{body}");
    let refused = ViewerClient::connect(&server.url, "standup", None).await;
    assert!(refused.is_err(), "a deleted room takes nobody");
    // The name is free again.
    create_room(&server.url, Some("standup"), false).await.unwrap();
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_owner_removes_a_participant_and_the_others_are_told() {
    let server = server(Limits::default(), None).await;
    let room = create_room(&server.url, Some("panel"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "panel", "ada", &room.token, None, FPS).await.unwrap();
    let mut ben = ParticipantClient::connect(&server.url, "panel", "ben", &room.token, None, FPS).await.unwrap();
    assert!(matches!(next_control(&mut ada).await, Event::Joined(info) if info.name == "ben"));

    let path = "/api/rooms/panel/participants/ben";
    let (status, body) = request_with_token(&server.url, "DELETE", path, "", Some("wrong")).await.unwrap();
    assert_eq!(status, 401, "{body}");
    let (status, body) = request_with_token(&server.url, "DELETE", path, "", Some(&room.token)).await.unwrap();
    assert_eq!(status, 204, "{body}");
    match next_control(&mut ben).await {
        Event::Closed { code, reason } => {
            assert_eq!((code, reason.as_str()), (Some(1008), "removed by the room's owner"))
        }
        other => panic!("expected ben's close, found {other:?}"),
    }
    assert!(matches!(next_control(&mut ada).await, Event::Left { name, .. } if name == "ben"));
    let (status, body) = request_with_token(&server.url, "DELETE", path, "", Some(&room.token)).await.unwrap();
    assert_eq!((status, body.contains("no_participant")), (404, true), "{body}");
    ada.close().await;
    server.stop().await;
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facecast-rooms-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_looping_replay_stops_when_its_participant_is_removed() {
    let dir = temp_dir("replay");
    let frames: Vec<FapFrame> = (0..10).map(|n| Clip::Talker.frame(n)).collect();
    // A recording of room `show` (named and headed as the server names its own): a room's token
    // replays only that room's recordings.
    let file = encode_file("show/talk", FPS, &frames, WireOptions::default()).unwrap();
    std::fs::write(dir.join("show--talk.fcs"), file).unwrap();
    let server = server(Limits::default(), Some(&dir)).await;
    let room = create_room(&server.url, Some("show"), false).await.unwrap();
    let mut viewer = ViewerClient::connect(&server.url, "show", None).await.unwrap();
    start_replay(&server.url, "show", &room.token, "show--talk.fcs", Some("ghost"), true).await.unwrap();
    assert!(matches!(next_control(&mut viewer).await, Event::Joined(info) if info.name == "ghost"));
    let running = || server.metrics.replays_running.load(std::sync::atomic::Ordering::Relaxed);
    assert_eq!(running(), 1);

    let path = "/api/rooms/show/participants/ghost";
    let (status, body) = request_with_token(&server.url, "DELETE", path, "", Some(&room.token)).await.unwrap();
    assert_eq!(status, 204, "{body}");
    assert!(matches!(next_control(&mut viewer).await, Event::Left { name, .. } if name == "ghost"));
    within("the replay's end", async {
        while running() != 0 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    viewer.close().await;
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_room_nobody_is_in_expires_and_one_in_use_stays() {
    // Long enough that the "used" room is joined before it could expire, on a busy machine too.
    let ttl = Duration::from_millis(1000);
    let server = server(Limits { empty_room_ttl_ms: ttl.as_millis() as u64, ..Limits::default() }, None).await;
    create_room(&server.url, Some("unused"), false).await.unwrap();
    create_room(&server.url, Some("used"), false).await.unwrap();
    let kept = server.rooms.insert("kept", facecast_server::Token::from_secret("t"), None).unwrap();
    let viewer = ViewerClient::connect(&server.url, "used", None).await.unwrap();
    within("the unused room's expiry", async {
        while room_names(&server.url).await.contains(&"unused".to_owned()) {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
    tokio::time::sleep(ttl * 2).await;
    assert_eq!(room_names(&server.url).await, ["kept", "used"], "a room in use, and an inserted one, stay");
    viewer.close().await;
    within("the used room's expiry once empty", async {
        while room_names(&server.url).await.contains(&"used".to_owned()) {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
    assert_eq!(room_names(&server.url).await, ["kept"]);
    drop(kept);
    server.stop().await;
}
