//! The server spoken to in raw bytes: HTTP requests written by hand, WebSocket messages built
//! byte by byte, and assertions on exactly what comes back.

use std::time::Duration;

use facecast_server::{Config, Limits, Server};
use futures_util::{SinkExt, StreamExt};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;

async fn start(limits: Limits) -> (String, tokio::sync::oneshot::Sender<()>, tokio::task::JoinHandle<()>) {
    let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, limits, ..Config::default() };
    let server = Server::bind(config).await.unwrap();
    let addr = server.local_addr().to_string();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        server
            .run(async move {
                let _ = stopped.await;
            })
            .await
            .unwrap();
    });
    (addr, stop, task)
}

async fn http(addr: &str, request: &str) -> String {
    let mut s = TcpStream::connect(addr).await.unwrap();
    s.write_all(request.as_bytes()).await.unwrap();
    let mut out = Vec::new();
    let read = tokio::time::timeout(Duration::from_secs(5), s.read_to_end(&mut out)).await;
    let text = String::from_utf8(out).unwrap();
    read.unwrap_or_else(|_| panic!("no end of response to {request:?}; got {text:?}")).unwrap();
    text
}

fn body(response: &str) -> &str {
    response.split_once("\r\n\r\n").unwrap().1
}

#[tokio::test]
async fn health_rooms_and_a_relayed_packet() {
    let (addr, stop, task) = start(Limits::default()).await;
    let health = http(&addr, "GET /healthz HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n").await;
    assert!(health.starts_with("HTTP/1.1 200 OK\r\n"), "{health}");
    assert_eq!(body(&health), "ok\n");

    let post =
        "POST /api/rooms HTTP/1.1\r\nhost: x\r\ncontent-length: 16\r\nconnection: close\r\n\r\n{\"room\":\"stand\"}";
    let created = http(&addr, post).await;
    assert!(created.starts_with("HTTP/1.1 201 Created\r\n"), "{created}");
    let json: serde_json::Value = serde_json::from_str(body(&created)).unwrap();
    assert_eq!(json["room"], "stand");
    let token = json["token"].as_str().unwrap().to_owned();
    assert_eq!(token.len(), 32);
    let again = http(&addr, post).await;
    assert!(again.starts_with("HTTP/1.1 409 Conflict\r\n"), "{again}");

    let (mut viewer, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws/stand/view")).await.unwrap();
    viewer.send(Message::text(r#"{"type":"hello"}"#)).await.unwrap();
    let room = viewer.next().await.unwrap().unwrap();
    assert_eq!(room, Message::text(r#"{"type":"room","room":"stand","streams":[],"viewers":1}"#));

    let (mut ada, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws/stand/participant")).await.unwrap();
    ada.send(Message::text(format!(r#"{{"type":"hello","name":"ada","token":"{token}"}}"#))).await.unwrap();
    let joined = ada.next().await.unwrap().unwrap();
    assert_eq!(joined, Message::text(r#"{"type":"room","room":"stand","you":1,"streams":[],"viewers":1}"#));
    assert_eq!(
        viewer.next().await.unwrap().unwrap(),
        Message::text(r#"{"type":"joined","stream":1,"name":"ada","model":"default"}"#)
    );
    // The worked example of docs/wire-format.md: the server re-encodes it to the same bytes.
    let key = [0xfc, 0x07, 0x99, 0xd4, 0xfa, 0x00, 0x00, 0x1b, 0x63, 0x76, 0xa8, 0x47, 0x7d, 0xba, 0xb5];
    ada.send(Message::binary(key.to_vec())).await.unwrap();
    ada.send(Message::binary(vec![0x10, 0x8c, 0x72])).await.unwrap();
    let mut tagged = vec![0x01];
    tagged.extend_from_slice(&key);
    assert_eq!(viewer.next().await.unwrap().unwrap(), Message::binary(tagged));
    assert_eq!(viewer.next().await.unwrap().unwrap(), Message::binary(vec![0x01, 0x10, 0x8c, 0x72]));

    let metrics = http(&addr, "GET /metrics HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n").await;
    assert!(body(&metrics).contains("\nfacecast_frames_published_total 2\n"), "{metrics}");
    assert!(body(&metrics).contains("\nfacecast_rooms 1\n"), "{metrics}");

    stop.send(()).unwrap();
    for socket in [&mut viewer, &mut ada] {
        let closed = tokio::time::timeout(Duration::from_secs(5), socket.next()).await.unwrap();
        match closed {
            Some(Ok(Message::Close(Some(frame)))) => {
                assert_eq!(u16::from(frame.code), 1001);
                assert_eq!(frame.reason.as_str(), "server shutting down");
            }
            other => panic!("expected a close frame, found {other:?}"),
        }
    }
    drop((viewer, ada));
    tokio::time::timeout(Duration::from_secs(5), task).await.unwrap().unwrap();
}

#[tokio::test]
async fn refusals_name_their_reason() {
    let (addr, stop, _task) = start(Limits { max_connections_per_ip: 3, ..Limits::default() }).await;
    let missing = http(&addr, "GET /ws/nowhere/view HTTP/1.1\r\nhost: x\r\nconnection: upgrade\r\nupgrade: websocket\r\nsec-websocket-version: 13\r\nsec-websocket-key: dGhlIHNhbXBsZSBub25jZQ==\r\nconnection: close\r\n\r\n").await;
    assert!(missing.starts_with("HTTP/1.1 404 Not Found\r\n"), "{missing}");
    assert_eq!(body(&missing), r#"{"type":"error","code":"no_room","message":"room nowhere does not exist"}"#);
    let foreign = http(&addr, "GET /ws/nowhere/view HTTP/1.1\r\nhost: 127.0.0.1\r\norigin: https://evil.example\r\nconnection: upgrade\r\nupgrade: websocket\r\nsec-websocket-version: 13\r\nsec-websocket-key: dGhlIHNhbXBsZSBub25jZQ==\r\nconnection: close\r\n\r\n").await;
    assert!(foreign.starts_with("HTTP/1.1 403 Forbidden\r\n"), "{foreign}");

    // Three connections from one address are held; the fourth is refused before any HTTP.
    let held: Vec<TcpStream> = futures_util::future::join_all((0..3).map(|_| TcpStream::connect(&addr)))
        .await
        .into_iter()
        .map(Result::unwrap)
        .collect();
    tokio::time::sleep(Duration::from_millis(100)).await;
    let refused = http(&addr, "GET /healthz HTTP/1.1\r\nhost: x\r\n\r\n").await;
    assert!(refused.starts_with("HTTP/1.1 503 Service Unavailable\r\n"), "{refused}");
    assert_eq!(body(&refused), "too many connections from your address\n");
    drop(held);
    tokio::time::sleep(Duration::from_millis(100)).await;
    let fine = http(&addr, "GET /healthz HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n").await;
    assert!(fine.starts_with("HTTP/1.1 200 OK\r\n"), "{fine}");
    stop.send(()).unwrap();
}

#[tokio::test]
async fn the_total_cap_holds_new_connections_until_one_closes() {
    let (addr, stop, _task) = start(Limits { max_connections: 2, ..Limits::default() }).await;
    let held = [TcpStream::connect(&addr).await.unwrap(), TcpStream::connect(&addr).await.unwrap()];
    tokio::time::sleep(Duration::from_millis(100)).await;
    let waiting = tokio::spawn({
        let addr = addr.clone();
        async move { http(&addr, "GET /healthz HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n").await }
    });
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert!(!waiting.is_finished(), "a third connection was served while two were open");
    drop(held);
    let answer = tokio::time::timeout(Duration::from_secs(5), waiting).await.unwrap().unwrap();
    assert!(answer.starts_with("HTTP/1.1 200 OK\r\n"), "{answer}");
    stop.send(()).unwrap();
}

#[tokio::test]
async fn a_full_room_refuses_with_1013_and_an_oversized_hello_with_1009() {
    let limits = Limits { max_viewers_per_room: 1, max_message_bytes: 1024, ..Limits::default() };
    let (addr, stop, _task) = start(limits).await;
    let post =
        "POST /api/rooms HTTP/1.1\r\nhost: x\r\ncontent-length: 15\r\nconnection: close\r\n\r\n{\"room\":\"tiny\"}";
    assert!(http(&addr, post).await.starts_with("HTTP/1.1 201"));
    let url = format!("ws://{addr}/ws/tiny/view");
    let (mut first, _) = tokio_tungstenite::connect_async(&url).await.unwrap();
    first.send(Message::text(r#"{"type":"hello"}"#)).await.unwrap();
    assert!(matches!(first.next().await, Some(Ok(Message::Text(_)))));
    let (mut second, _) = tokio_tungstenite::connect_async(&url).await.unwrap();
    second.send(Message::text(r#"{"type":"hello"}"#)).await.unwrap();
    assert_eq!(
        second.next().await.unwrap().unwrap(),
        Message::text(r#"{"type":"error","code":"room_full","message":"room tiny: full (1 viewers)"}"#)
    );
    match second.next().await {
        Some(Ok(Message::Close(Some(frame)))) => assert_eq!(u16::from(frame.code), 1013),
        other => panic!("expected a close frame, found {other:?}"),
    }
    let (mut big, _) = tokio_tungstenite::connect_async(&url).await.unwrap();
    big.send(Message::text(format!(r#"{{"type":"hello","token":"{}"}}"#, "x".repeat(2000)))).await.unwrap();
    let error = big.next().await.unwrap().unwrap();
    assert_eq!(
        error,
        Message::text(
            r#"{"type":"error","code":"too_big","message":"room tiny: message of 2027 bytes is above the limit of 1024"}"#
        )
    );
    match big.next().await {
        // The one reason of every too-big close, before or after the hello.
        Some(Ok(Message::Close(Some(frame)))) => {
            assert_eq!((u16::from(frame.code), frame.reason.as_str()), (1009, "message above the limit of 1024 bytes"))
        }
        other => panic!("expected a close frame, found {other:?}"),
    }
    stop.send(()).unwrap();
}

/// `null` is the same as an absent field in a room-creation body, for `private` as for `room`.
#[tokio::test]
async fn a_null_private_is_an_absent_one() {
    let (addr, stop, _task) = start(Limits::default()).await;
    let post = |body: &str| {
        format!(
            "POST /api/rooms HTTP/1.1\r\nhost: x\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
            body.len()
        )
    };
    for body in [r#"{"room":"nul","private":null}"#, r#"{"room":null,"private":null}"#] {
        let created = http(&addr, &post(body)).await;
        assert!(created.starts_with("HTTP/1.1 201 Created\r\n"), "{body}: {created}");
        assert!(!self::body(&created).contains("view_token"), "{body}: a public room");
    }
    let typed = http(&addr, &post(r#"{"private":"yes"}"#)).await;
    assert!(typed.starts_with("HTTP/1.1 400 Bad Request\r\n") && typed.contains(r#""code":"bad_request""#), "{typed}");
    stop.send(()).unwrap();
}

/// A hello with a field of the other role is refused with `wrong_role` naming it, close 1008.
#[tokio::test]
async fn a_hello_with_the_other_roles_fields_is_refused() {
    let (addr, stop, _task) = start(Limits::default()).await;
    let post =
        "POST /api/rooms HTTP/1.1\r\nhost: x\r\ncontent-length: 15\r\nconnection: close\r\n\r\n{\"room\":\"role\"}";
    let created = http(&addr, post).await;
    let token =
        serde_json::from_str::<serde_json::Value>(body(&created)).unwrap()["token"].as_str().unwrap().to_owned();
    let participant = format!(r#"{{"type":"hello","name":"ada","token":"{token}","mode":"frame"}}"#);
    for (endpoint, hello, field) in [
        ("participant", participant.as_str(), "mode"),
        ("view", r#"{"type":"hello","mode":"frame","model":"default"}"#, "model"),
        ("view", r#"{"type":"hello","name":"ada"}"#, "name"),
    ] {
        let (mut socket, _) =
            tokio_tungstenite::connect_async(format!("ws://{addr}/ws/role/{endpoint}")).await.unwrap();
        socket.send(Message::text(hello)).await.unwrap();
        let error = tokio::time::timeout(Duration::from_secs(5), socket.next()).await.unwrap().unwrap().unwrap();
        let error: serde_json::Value = serde_json::from_str(error.to_text().unwrap()).unwrap();
        assert_eq!(error["code"], "wrong_role", "{hello}");
        let message = error["message"].as_str().unwrap();
        assert!(message.starts_with(&format!("room role: hello field '{field}': ")), "{message}");
        match tokio::time::timeout(Duration::from_secs(5), socket.next()).await.unwrap() {
            Some(Ok(Message::Close(Some(frame)))) => assert_eq!(u16::from(frame.code), 1008, "{hello}"),
            other => panic!("expected a close frame, found {other:?}"),
        }
    }
    stop.send(()).unwrap();
}

/// The viewer's pages and files (`web.rs`): the room list, any room's page, the modules with
/// their types and a policy that allows only this server; `404` for files it does not have.
#[tokio::test]
async fn the_viewer_pages_are_served() {
    let (addr, stop, _task) = start(Limits::default()).await;
    let get = |path: &str| format!("GET {path} HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n");
    let index = http(&addr, &get("/")).await;
    assert!(index.starts_with("HTTP/1.1 200 OK\r\n"), "{index}");
    assert!(index.contains("content-type: text/html; charset=utf-8\r\n"), "{index}");
    assert!(index.contains("content-security-policy: default-src 'none'; script-src 'self';"), "{index}");
    assert!(body(&index).contains("/web/js/rooms.js"), "{index}");
    let room = http(&addr, &get("/rooms/demo")).await;
    assert!(room.starts_with("HTTP/1.1 200 OK\r\n") && body(&room).contains("/web/js/viewer.js"), "{room}");
    let studio = http(&addr, &get("/studio")).await;
    assert!(studio.starts_with("HTTP/1.1 200 OK\r\n") && body(&studio).contains("/web/js/studio.js"), "{studio}");
    let module = http(&addr, &get("/web/js/wire.js")).await;
    assert!(module.contains("content-type: text/javascript; charset=utf-8\r\n"), "{module}");
    assert!(module.contains("cache-control: no-cache\r\n") && module.contains("etag: \""), "{module}");
    assert!(body(&module).contains("export class WireDecoder"));
    for missing in ["/web/js/absent.js", "/web/../Cargo.toml", "/web/"] {
        let answer = http(&addr, &get(missing)).await;
        assert!(answer.starts_with("HTTP/1.1 404 Not Found\r\n"), "{missing}: {answer}");
    }
    stop.send(()).unwrap();
}
