//! End-to-end tests of the meeting server on loopback: a real server (spawned in-process on port
//! 0, or the `facecast serve` binary), real sockets, and the `facecast send`/`view`/`fap diff`
//! binaries where a user would use them. Every wait is bounded, so a broken server fails a test
//! instead of hanging it.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use facecast_client::http::create_room;
use facecast_client::{ClientError, Event, ParticipantClient, ViewerClient};
use facecast_server::Clip;
use facecast_server::Room;
use facecast_server::{Config, Limits, Server};
use fap_codec::{FapFrame, FrameRate};
use futures_util::StreamExt;

mod common;
use common::{Child, PATIENCE, TestServer, serve_url, within};

const FPS: FrameRate = FrameRate::per_second(25);

impl TestServer {
    async fn start(limits: Limits) -> TestServer {
        let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, limits, ..Config::default() };
        let server = Server::bind(config).await.unwrap();
        TestServer::run(server)
    }

    /// A server whose limits let tests publish faster than real time.
    async fn fast() -> TestServer {
        TestServer::start(Limits { max_fps: 100_000, ..Limits::default() }).await
    }

    fn room(&self, name: &str) -> Arc<Room> {
        self.rooms.get(name).unwrap()
    }
}

/// The next event that is not a frame of another stream than `stream` (`None`: any).
async fn next(client_events: &mut (impl EventSource + ?Sized)) -> Event {
    within("an event", client_events.next_event_boxed()).await.expect("an event before the end")
}

trait EventSource {
    fn next_event_boxed(&mut self) -> std::pin::Pin<Box<dyn Future<Output = Option<Event>> + Send + '_>>;
}

impl EventSource for ViewerClient {
    fn next_event_boxed(&mut self) -> std::pin::Pin<Box<dyn Future<Output = Option<Event>> + Send + '_>> {
        Box::pin(self.next_event())
    }
}

impl EventSource for ParticipantClient {
    fn next_event_boxed(&mut self) -> std::pin::Pin<Box<dyn Future<Output = Option<Event>> + Send + '_>> {
        Box::pin(self.next_event())
    }
}

/// Collects `count` frames of `stream`, failing on anything unexpected but joins and leaves.
async fn frames_of(source: &mut (impl EventSource + ?Sized), stream: u32, count: usize) -> Vec<FapFrame> {
    // Bounded as a whole: other streams' frames must not keep the wait alive.
    within(&format!("{count} frames of stream {stream}"), async {
        let mut out = Vec::new();
        while out.len() < count {
            match next(source).await {
                Event::Frame { stream: s, frame, .. } if s == stream => out.push(frame),
                Event::Frame { .. } | Event::Joined(_) | Event::Left { .. } => {}
                other => panic!("expected frames of stream {stream}, found {other:?}"),
            }
        }
        out
    })
    .await
}

fn own_stream(client: &ParticipantClient) -> u32 {
    match &client.joined {
        Event::Room { you: Some(id), .. } => *id,
        other => panic!("expected the room message with our stream, found {other:?}"),
    }
}

fn clip(clip: Clip, range: std::ops::Range<u32>) -> Vec<FapFrame> {
    range.map(|n| clip.frame(n)).collect()
}

fn facecast() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facecast"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facecast-server-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn samples() -> Vec<PathBuf> {
    let mut files = vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.fap")];
    let xface = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/samples/fap/xface/anger.fap");
    if xface.is_file() {
        files.push(xface);
    } else {
        eprintln!("SKIPPED: {} is absent; the relay is checked on the committed fixtures only", xface.display());
    }
    files
}

/// `send` a file and `view --out` it through a real server: `fap diff` finds them identical.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn send_then_view_out_is_lossless() {
    let server = TestServer::fast().await;
    let dir = temp_dir("lossless");
    let talker = dir.join("talker.fap");
    let header = fap_codec::text::FapHeader::new("talker", FPS, 120);
    let text = fap_codec::text::write(&header, &clip(Clip::Talker, 0..120), &Default::default()).unwrap();
    std::fs::write(&talker, text).unwrap();
    let mut files = samples();
    files.push(talker);
    for (i, file) in files.iter().enumerate() {
        let room = create_room(&server.url, Some(&format!("relay{i}")), false).await.unwrap();
        let out = dir.join(format!("out{i}.fap"));
        let view = facecast()
            .args(["view", "--url", &server.url, "--room", &room.room, "--stream", "sender", "--wait", "20"])
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let watched = server.room(&room.room);
        within("the viewer joins", async {
            while watched.summary().viewers == 0 {
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        })
        .await;
        let send = facecast()
            .args(["send", "--url", &server.url, "--room", &room.room, "--token", &room.token])
            .args(["--name", "sender", "--fps", "250"])
            .arg(file)
            .output()
            .unwrap();
        assert!(send.status.success(), "{}", String::from_utf8_lossy(&send.stderr));
        let viewed = tokio::task::spawn_blocking(move || view.wait_with_output()).await.unwrap().unwrap();
        assert!(viewed.status.success(), "view of {}", file.display());
        let diff = facecast().args(["fap", "diff"]).arg(file).arg(&out).output().unwrap();
        assert_eq!(
            diff.status.code(),
            Some(0),
            "{} relayed with differences:\n{}",
            file.display(),
            String::from_utf8_lossy(&diff.stdout)
        );
    }
    server.stop().await;
}

/// A viewer joining mid-stream gets at once a key frame of the current state, then follows on.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_late_joiner_starts_with_a_key_frame_of_the_current_state() {
    let server = TestServer::fast().await;
    let room = create_room(&server.url, Some("late"), false).await.unwrap();
    let mut early = ViewerClient::connect(&server.url, "late", None).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "late", "ada", &room.token, None, FPS).await.unwrap();
    let ada_id = own_stream(&ada);
    let frames = clip(Clip::Smiler, 0..40);
    for f in &frames[..30] {
        ada.send_frame(f).await.unwrap();
    }
    // Once the early viewer has frame 29, the server's state is frame 29.
    assert_eq!(frames_of(&mut early, ada_id, 30).await, frames[..30]);
    let mut late = ViewerClient::connect(&server.url, "late", None).await.unwrap();
    match next(&mut late).await {
        Event::Frame { stream, frame, key, .. } => {
            assert_eq!(stream, ada_id);
            assert!(key, "the late joiner's first packet is a key packet");
            assert_eq!(frame, frames[29], "made from the current state");
        }
        other => panic!("expected a frame at once, found {other:?}"),
    }
    for f in &frames[30..] {
        ada.send_frame(f).await.unwrap();
    }
    assert_eq!(frames_of(&mut late, ada_id, 10).await, frames[30..]);
    assert_eq!(frames_of(&mut early, ada_id, 10).await, frames[30..]);
    server.stop().await;
}

/// Four participants: each receives the other three streams exactly, and never its own.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn four_participants_each_receive_the_other_three_losslessly() {
    let server = TestServer::fast().await;
    let room = create_room(&server.url, Some("meeting"), false).await.unwrap();
    let names = ["ada", "ben", "cleo", "dan"];
    let clips = [Clip::Talker, Clip::Smiler, Clip::Nodder, Clip::Talker];
    let mut clients = Vec::new();
    for name in names {
        clients.push(ParticipantClient::connect(&server.url, "meeting", name, &room.token, None, FPS).await.unwrap());
    }
    let ids: Vec<u32> = clients.iter().map(own_stream).collect();
    // Everyone is in before anyone speaks; the fourth clip starts elsewhere so no two are alike.
    let sent: Vec<Vec<FapFrame>> =
        clips.iter().enumerate().map(|(i, c)| clip(*c, (i as u32 * 50)..(i as u32 * 50 + 60))).collect();
    let mut tasks = Vec::new();
    for (i, mut client) in clients.into_iter().enumerate() {
        let sent = sent.clone();
        let ids = ids.clone();
        tasks.push(tokio::spawn(async move {
            for f in &sent[i] {
                client.send_frame(f).await.unwrap();
            }
            let mut got: Vec<Vec<FapFrame>> = vec![Vec::new(); 4];
            while got.iter().enumerate().any(|(j, g)| j != i && g.len() < sent[j].len()) {
                match next(&mut client).await {
                    Event::Frame { stream, frame, .. } => {
                        let j = ids.iter().position(|&id| id == stream).expect("a known stream");
                        assert_ne!(j, i, "{} received its own stream", names[i]);
                        got[j].push(frame);
                    }
                    Event::Joined(_) => {}
                    other => panic!("{}: unexpected {other:?}", names[i]),
                }
            }
            for j in (0..4).filter(|&j| j != i) {
                assert_eq!(got[j], sent[j], "{} received {}'s stream", names[i], names[j]);
            }
            client
        }));
    }
    let mut clients = Vec::new();
    for t in tasks {
        clients.push(within("a participant finishes", t).await.unwrap());
    }
    for c in clients {
        c.close().await;
    }
    server.stop().await;
}

/// A participant that leaves is announced; its name is free again, with the token.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_participant_that_leaves_is_announced_and_can_rejoin() {
    let server = TestServer::fast().await;
    let room = create_room(&server.url, Some("door"), false).await.unwrap();
    let ada = ParticipantClient::connect(&server.url, "door", "ada", &room.token, None, FPS).await.unwrap();
    let ada_id = own_stream(&ada);
    let mut ben = ParticipantClient::connect(&server.url, "door", "ben", &room.token, None, FPS).await.unwrap();
    let twin = ParticipantClient::connect(&server.url, "door", "ada", &room.token, None, FPS).await;
    match twin {
        Err(ClientError::Refused { code, message, .. }) => {
            assert_eq!(code, "name_taken");
            assert!(message.contains("room door") && message.contains("'ada'"), "{message}");
        }
        other => panic!("expected name_taken, found {other:?}"),
    }
    ada.close().await;
    assert_eq!(next(&mut ben).await, Event::Left { stream: ada_id, name: "ada".into() });
    let again = ParticipantClient::connect(&server.url, "door", "ada", &room.token, None, FPS).await.unwrap();
    match next(&mut ben).await {
        Event::Joined(info) => {
            assert_eq!(info.name, "ada");
            assert_eq!(info.stream, own_stream(&again));
            assert_ne!(info.stream, ada_id, "a new stream id");
        }
        other => panic!("expected ada to join again, found {other:?}"),
    }
    server.stop().await;
}

/// A wrong or missing token is refused with a reason; private rooms need the view token.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wrong_tokens_are_refused() {
    let server = TestServer::fast().await;
    let room = create_room(&server.url, Some("locked"), true).await.unwrap();
    let wrong =
        ParticipantClient::connect(&server.url, "locked", "eve", "0123456789abcdef0123456789abcdef", None, FPS).await;
    assert!(matches!(&wrong, Err(ClientError::Refused { code, .. }) if code == "bad_token"), "{wrong:?}");
    let peek = ViewerClient::connect(&server.url, "locked", None).await;
    assert!(matches!(&peek, Err(ClientError::Refused { code, .. }) if code == "bad_token"), "{peek:?}");
    let view = room.view_token.as_deref().unwrap();
    ViewerClient::connect(&server.url, "locked", Some(view)).await.unwrap().close().await;
    ParticipantClient::connect(&server.url, "locked", "ada", &room.token, None, FPS).await.unwrap().close().await;
    server.stop().await;
}

/// A message above the limit closes the socket with 1009.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_oversized_message_closes_with_1009() {
    let server = TestServer::start(Limits { max_message_bytes: 4096, ..Limits::default() }).await;
    let room = create_room(&server.url, Some("big"), false).await.unwrap();
    for size in [4097, 9000] {
        let mut ada = ParticipantClient::connect(&server.url, "big", "ada", &room.token, None, FPS).await.unwrap();
        ada.send_raw(vec![0; size]).await.unwrap();
        loop {
            match next(&mut ada).await {
                Event::Closed { code, reason } => {
                    assert_eq!(code, Some(1009), "a message of {size} bytes");
                    assert_eq!(reason, "message above the limit of 4096 bytes", "one reason on every path");
                    break;
                }
                Event::Error { code, .. } => assert_eq!(code, "too_big"),
                other => panic!("expected the close, found {other:?}"),
            }
        }
        // The name is free again once the server has let go of the socket.
        within("ada leaves", async {
            while !server.room("big").summary().streams.is_empty() {
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        })
        .await;
    }
    server.stop().await;
}

/// A malformed frame gets an error (and a key request); the stream goes on for every viewer.
/// Bad frames again and again close the publisher with 1008.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_malformed_frame_is_refused_and_viewers_are_unaffected() {
    let server = TestServer::start(Limits { max_fps: 100_000, max_bad_frames: 3, ..Limits::default() }).await;
    let room = create_room(&server.url, Some("noisy"), false).await.unwrap();
    let mut viewers = vec![
        ViewerClient::connect(&server.url, "noisy", None).await.unwrap(),
        ViewerClient::connect(&server.url, "noisy", None).await.unwrap(),
    ];
    let mut ada = ParticipantClient::connect(&server.url, "noisy", "ada", &room.token, None, FPS).await.unwrap();
    let id = own_stream(&ada);
    let frames = clip(Clip::Nodder, 0..20);
    for f in &frames[..10] {
        ada.send_frame(f).await.unwrap();
    }
    ada.send_raw(vec![0x55; 16 * 1024 + 1]).await.unwrap();
    match next(&mut ada).await {
        Event::Error { code, message, need_key } => {
            assert_eq!(code, "bad_frame");
            assert!(need_key);
            assert!(message.starts_with("room noisy, stream ada: message 10: "), "{message}");
        }
        other => panic!("expected an error, found {other:?}"),
    }
    for f in &frames[10..] {
        ada.send_frame(f).await.unwrap();
    }
    for v in &mut viewers {
        assert_eq!(frames_of(v, id, 20).await, frames);
    }
    for _ in 0..3 {
        ada.send_raw(vec![0x55; 16 * 1024 + 1]).await.unwrap();
    }
    loop {
        match next(&mut ada).await {
            Event::Error { code, .. } => assert_eq!(code, "bad_frame"),
            Event::Closed { code, reason } => {
                assert_eq!((code, reason.as_str()), (Some(1008), "too many bad frames"));
                break;
            }
            other => panic!("expected errors then the close, found {other:?}"),
        }
    }
    server.stop().await;
}

/// A frame whose values are outside the FAP table's ranges is refused with the FAP named.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn out_of_range_values_are_refused_with_the_fap_named() {
    let server = TestServer::fast().await;
    let room = create_room(&server.url, Some("range"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "range", "ada", &room.token, None, FPS).await.unwrap();
    let mut f = FapFrame::default();
    f.set(3, 9000);
    ada.send_frame(&f).await.unwrap();
    match next(&mut ada).await {
        Event::Error { code, message, .. } => {
            assert_eq!(code, "out_of_range");
            assert_eq!(message, "room range, stream ada: frame 0: FAP3 (open_jaw) = 9000 is outside -7440..=7440");
        }
        other => panic!("expected an error, found {other:?}"),
    }
    server.stop().await;
}

/// A viewer that stops reading: the others get every frame without waiting for it, and its
/// queue never holds more than its limit (it drops to the next key packet instead).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_viewer_that_stops_reading_delays_nobody_and_stays_bounded() {
    const QUEUE: usize = 64;
    // Small kernel buffers on both ends, so that the queue, not the kernel, takes the backlog soon.
    let limits = Limits {
        max_fps: 1_000_000,
        receiver_queue_packets: QUEUE,
        socket_send_buffer_bytes: Some(16 * 1024),
        ..Limits::default()
    };
    let server = TestServer::start(limits).await;
    let room = create_room(&server.url, Some("stall"), false).await.unwrap();
    let addr = server.url.trim_start_matches("http://").to_owned();
    // The stalled viewer: a raw socket with a small receive buffer that reads nothing after hello.
    let socket = tokio::net::TcpSocket::new_v4().unwrap();
    socket.set_recv_buffer_size(4096).unwrap();
    let tcp = socket.connect(addr.parse().unwrap()).await.unwrap();
    let (mut stalled, _) = tokio_tungstenite::client_async(format!("ws://{addr}/ws/stall/view"), tcp).await.unwrap();
    futures_util::SinkExt::send(&mut stalled, tokio_tungstenite::tungstenite::Message::text(r#"{"type":"hello"}"#))
        .await
        .unwrap();
    let mut fast = ViewerClient::connect(&server.url, "stall", None).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "stall", "ada", &room.token, None, FPS).await.unwrap();
    let id = own_stream(&ada);
    // Frames that change every FAP every time (about 170 bytes a packet), to fill buffers soon.
    let frame = |n: u32| {
        let mut f = FapFrame { number: n, time_us: u64::from(n) * 40_000, ..FapFrame::default() };
        for fap in 3..=68u8 {
            let limit = facecast_server::fap_limit(fap).unwrap().min(1000);
            let x = (n.wrapping_mul(2_654_435_761) ^ u32::from(fap).wrapping_mul(40_503)) % (2 * limit as u32);
            f.set(fap, x as i32 - limit);
        }
        f
    };
    let started = Instant::now();
    let mut n = 0u32;
    let mut worst_batch = Duration::ZERO;
    let mut after_drops = None;
    // Batches of 32 (half the queue), each waited for by the fast viewer, until the stalled
    // viewer has dropped packets, and 50 batches more.
    while after_drops.is_none_or(|left| left > 0) {
        let batch: Vec<FapFrame> = (n..n + 32).map(frame).collect();
        let t = Instant::now();
        for f in &batch {
            ada.send_frame(f).await.unwrap();
        }
        assert_eq!(frames_of(&mut fast, id, 32).await, batch, "the fast viewer gets every frame");
        worst_batch = worst_batch.max(t.elapsed());
        n += 32;
        let dropped = server.metrics.packets_dropped.load(std::sync::atomic::Ordering::Relaxed);
        after_drops = match after_drops {
            None if dropped > 0 => Some(50),
            None => None,
            Some(left) => Some(left - 1),
        };
        assert!(n < 200_000, "the stalled viewer never overflowed");
        assert!(started.elapsed() < PATIENCE, "publishing took too long");
    }
    let (high_water, dropped) = server.room("stall").queue_stats();
    assert!(high_water <= QUEUE, "a queue grew to {high_water}");
    assert!(dropped > 0);
    eprintln!(
        "{n} frames; the stalled viewer dropped {dropped}; the fast viewer's slowest batch of 32 took {worst_batch:?}"
    );
    drop(stalled);
    server.stop().await;
}

/// SIGTERM to `facecast serve`: every socket gets a close frame (1001), and the server exits 0.
#[cfg(unix)]
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graceful_shutdown_closes_every_socket_with_a_close_frame() {
    use std::io::BufRead;
    // Killed on drop, should an assertion fail before the SIGTERM.
    let mut serve = Child(
        facecast()
            .args(["serve", "--bind", "127.0.0.1:0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut lines = std::io::BufReader::new(serve.0.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let url = serve_url(&first);
    let token_line = lines.next().unwrap().unwrap();
    let token = token_line.rsplit(' ').next().unwrap().to_owned();
    // The pages to open: the demo room's viewer, and the studio already holding the token.
    let pages = lines.next().unwrap().unwrap();
    assert_eq!(pages, format!("watch it at {url}/rooms/demo, join it at {url}/studio?room=demo&token={token}"));
    // The demo's built-in participants are there and moving; view needs --stream among three.
    let ben = facecast()
        .args(["view", "--url", &url, "--room", "demo", "--stream", "ben", "--frames", "3", "--wait", "20"])
        .output()
        .unwrap();
    assert!(ben.status.success(), "{}", String::from_utf8_lossy(&ben.stderr));
    assert!(String::from_utf8_lossy(&ben.stdout).ends_with("3 frames of ben\n"));
    let which = facecast().args(["view", "--url", &url, "--room", "demo"]).output().unwrap();
    assert_eq!(which.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&which.stderr);
    assert_eq!(stderr, format!("{url}: room demo has 3 streams (ada, ben, cleo); choose one with --stream\n"));
    let mut viewers = Vec::new();
    for _ in 0..3 {
        viewers.push(ViewerClient::connect(&url, "demo", None).await.unwrap());
    }
    let mut eve = ParticipantClient::connect(&url, "demo", "eve", &token, None, FPS).await.unwrap();
    let mut raw =
        tokio_tungstenite::connect_async(format!("{}/ws/demo/view", url.replace("http", "ws"))).await.unwrap().0;
    futures_util::SinkExt::send(&mut raw, tokio_tungstenite::tungstenite::Message::text(r#"{"type":"hello"}"#))
        .await
        .unwrap();
    let status = Command::new("kill").args(["-TERM", &serve.0.id().to_string()]).status().unwrap();
    assert!(status.success());
    // Bounded as a whole: the demo's frames keep coming until the close.
    within("every socket's close", async {
        for v in &mut viewers {
            loop {
                match next(v).await {
                    Event::Closed { code, reason } => {
                        assert_eq!((code, reason.as_str()), (Some(1001), "server shutting down"));
                        break;
                    }
                    Event::Frame { .. } | Event::Joined(_) | Event::Left { .. } => {}
                    other => panic!("expected the close, found {other:?}"),
                }
            }
        }
        loop {
            if let Event::Closed { code, .. } = next(&mut eve).await {
                assert_eq!(code, Some(1001));
                break;
            }
        }
    })
    .await;
    // Raw bytes: the last message is the close frame itself.
    let mut last = None;
    while let Some(Ok(m)) = within("the raw socket ends", raw.next()).await {
        last = Some(m);
    }
    match last {
        Some(tokio_tungstenite::tungstenite::Message::Close(Some(frame))) => assert_eq!(u16::from(frame.code), 1001),
        other => panic!("expected a close frame last, found {other:?}"),
    }
    let exit = within("serve exits", tokio::task::spawn_blocking(move || serve.0.wait())).await.unwrap().unwrap();
    assert!(exit.success(), "{exit:?}");
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    assert_eq!(rest, ["facecast stopped"]);
}

/// `.fap` text sent in small chunks is published frame by frame, exactly.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fap_text_in_chunks_is_published() {
    let server = TestServer::fast().await;
    let room = create_room(&server.url, Some("script"), false).await.unwrap();
    let mut viewer = ViewerClient::connect(&server.url, "script", None).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "script", "ada", &room.token, None, FPS).await.unwrap();
    let id = own_stream(&ada);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.fap");
    let text = std::fs::read_to_string(&path).unwrap();
    let expected = fap_codec::text::parse(text.as_bytes(), &Default::default()).unwrap().frames;
    for chunk in text.as_bytes().chunks(7) {
        ada.send_fap_text(std::str::from_utf8(chunk).unwrap()).await.unwrap();
    }
    assert_eq!(frames_of(&mut viewer, id, expected.len()).await, expected);
    server.stop().await;
}

/// Frames above `max_fps` are dropped with one `rate_limited` error; the rest go through.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_above_the_rate_cap_are_dropped() {
    let server = TestServer::start(Limits { max_fps: 10, ..Limits::default() }).await;
    let room = create_room(&server.url, Some("capped"), false).await.unwrap();
    let mut viewer = ViewerClient::connect(&server.url, "capped", None).await.unwrap();
    // A stream declaring 10 frames a second (a declared rate above `max_fps` is refused) that
    // sends them far faster.
    let fps = FrameRate::per_second(10);
    let mut ada = ParticipantClient::connect(&server.url, "capped", "ada", &room.token, None, fps).await.unwrap();
    let id = own_stream(&ada);
    let frames = clip(Clip::Talker, 0..40);
    for f in &frames {
        ada.send_frame(f).await.unwrap();
    }
    match next(&mut ada).await {
        Event::Error { code, message, .. } => {
            assert_eq!(code, "rate_limited");
            assert!(message.contains("above 10 frames per second"), "{message}");
        }
        other => panic!("expected rate_limited, found {other:?}"),
    }
    // A burst of half a second (5 frames) passes at once; the next 35 come far faster than 10/s.
    let got = frames_of(&mut viewer, id, 5).await;
    assert_eq!(got, frames[..5]);
    // The server may still be taking the last of them in.
    within("the dropped frames counted", async {
        while server.metrics.rate_limited_frames.load(std::sync::atomic::Ordering::Relaxed) < 30 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    server.stop().await;
}

/// A socket that answers no pings is closed as idle (1001); one that reads stays.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_socket_is_closed_as_idle_and_a_live_one_stays() {
    // An idle timeout long enough that a busy machine's stall does not close the live socket too.
    let limits = Limits { ping_interval_ms: 100, idle_timeout_ms: 1000, ..Limits::default() };
    let server = TestServer::start(limits).await;
    create_room(&server.url, Some("quiet"), false).await.unwrap();
    let url = format!("{}/ws/quiet/view", server.url.replace("http", "ws"));
    let (mut silent, _) = tokio_tungstenite::connect_async(url).await.unwrap();
    futures_util::SinkExt::send(&mut silent, tokio_tungstenite::tungstenite::Message::text(r#"{"type":"hello"}"#))
        .await
        .unwrap();
    let mut live = ViewerClient::connect(&server.url, "quiet", None).await.unwrap();
    // The silent socket reads nothing (so answers no ping) for 2.5 s.
    tokio::time::sleep(Duration::from_millis(2500)).await;
    let mut close = None;
    while let Some(Ok(m)) = within("the silent socket ends", silent.next()).await {
        if let tokio_tungstenite::tungstenite::Message::Close(frame) = m {
            close = frame;
        }
    }
    let close = close.expect("a close frame");
    assert_eq!((u16::from(close.code), close.reason.as_str()), (1001, "idle timeout"));
    // The live one answered every ping (its reader does) and is still in the room; the silent
    // one's place goes just after its socket.
    within("the silent viewer gone", async {
        while server.room("quiet").summary().viewers != 1 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await;
    assert!(tokio::time::timeout(Duration::from_millis(100), live.next_event()).await.is_err(), "nothing came");
    server.stop().await;
}

/// `publish` with looping: the passes follow each other with rising numbers and times.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_looping_publish_keeps_numbers_rising() {
    let server = TestServer::fast().await;
    let room = create_room(&server.url, Some("loop"), false).await.unwrap();
    let mut viewer = ViewerClient::connect(&server.url, "loop", None).await.unwrap();
    let frames = clip(Clip::Nodder, 0..10);
    let options = facecast_client::PublishOptions {
        name: "ada".into(),
        token: room.token.clone(),
        model: None,
        fps: Some(FrameRate::per_second(500)),
        looping: true,
        max_loops: Some(3),
    };
    let report = facecast_client::publish(&server.url, "loop", &frames, FPS, &options).await.unwrap();
    assert_eq!(report, facecast_client::PublishReport { frames_sent: 30, errors: vec![] });
    let id = match next(&mut viewer).await {
        Event::Joined(info) => info.stream,
        other => panic!("expected ada to join, found {other:?}"),
    };
    let got = frames_of(&mut viewer, id, 30).await;
    for (i, f) in got.iter().enumerate() {
        let source = &frames[i % 10];
        assert_eq!(f.number, i as u32);
        assert_eq!(f.time_us, source.time_us + (i as u64 / 10) * 400_000);
        assert!(f.same_content(source));
    }
    server.stop().await;
}

/// `serve --config` names the file and the field when the configuration is wrong; `--threads 0`
/// is refused too.
#[test]
fn serve_refuses_a_bad_configuration_naming_the_file() {
    let dir = temp_dir("config");
    let path = dir.join("server.json");
    std::fs::write(&path, r#"{"limits": {"max_fsp": 30}}"#).unwrap();
    let o = facecast().args(["serve", "--config"]).arg(&path).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.starts_with(&format!("{}: unknown field `max_fsp`", path.display())), "{stderr}");
    let o = facecast().args(["serve", "--threads", "0"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("invalid value '0' for '--threads <N>'"), "{stderr}");
}
