//! Several `facecast serve` nodes joined by a real `nats-server` (JetStream on, a loopback port
//! of its own): rooms, tokens, rosters and streams cluster-wide, late joiners on another node,
//! a node killed with SIGKILL, NATS restarted. The nodes are child processes; every wait is
//! bounded. Without `nats-server` (and not under CI) each test says SKIPPED.

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use facecast_client::http::{create_room, request, request_with_token};
use facecast_client::{ClientError, Event, ParticipantClient, ViewSettings, ViewerClient};
use facecast_protocol::ViewMode;
use facecast_server::Clip;
use fap_codec::{FapFrame, FrameRate};

mod common;
use common::nats::{Nats, Node, nats_or_skip, start_node, start_node_with};
use common::within;

const FPS: FrameRate = FrameRate::per_second(25);

/// Fast heartbeats, so that a dead node is noticed in about a second.
const CONFIG: &str = r#"{"cluster": {"nats": [], "heartbeat_ms": 200, "node_timeout_ms": 1000}}"#;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facecast-cluster-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn facecast() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facecast"))
}

fn config_with(limits: &str) -> String {
    CONFIG.replacen('{', &format!("{{\"limits\": {limits}, "), 1)
}

/// Waits until `node` lists `room` (the bucket's watch reached it).
async fn until_listed(node: &Node, room: &str) {
    within(&format!("{} lists room {room}", node.name), async {
        loop {
            if let Ok((200, body)) = request(&node.url, "GET", "/api/rooms", "").await
                && body.contains(&format!("\"room\":\"{room}\""))
            {
                return;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
}

fn own_stream(client: &ParticipantClient) -> u32 {
    match &client.joined {
        Event::Room { you: Some(id), .. } => *id,
        other => panic!("expected the room message with our stream, found {other:?}"),
    }
}

/// The next frame of `stream`, passing over other events (`None`: the socket ended).
async fn next_frame(viewer: &mut ViewerClient, stream: u32) -> Option<(FapFrame, bool)> {
    loop {
        match viewer.next_event().await? {
            Event::Frame { stream: s, frame, key, .. } if s == stream => return Some((frame, key)),
            _ => {}
        }
    }
}

/// `send` into node A, `view --out` from node B: `fap diff` finds them identical, and only A
/// records the stream; a wrong token is refused on both; names and `max_participants_per_room`
/// hold across nodes.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stream_sent_to_one_node_is_viewed_identically_on_another() {
    let Some(binary) = nats_or_skip("cluster") else { return };
    let dir = temp_dir("relay");
    let nats = Nats::start(binary, &dir).await;
    let config = config_with(r#"{"max_fps": 100000, "max_participants_per_room": 2}"#);
    let recorded = |node: &str| {
        let folder = dir.join(format!("rec-{node}"));
        std::fs::create_dir_all(&folder).unwrap();
        let field = serde_json::to_string(&folder).unwrap();
        (config.replacen('{', &format!("{{\"record_dir\": {field}, "), 1), folder)
    };
    let ((config_a, rec_a), (config_b, rec_b)) = (recorded("a"), recorded("b"));
    let a = start_node(&nats, "a", &dir, &config_a).await;
    let b = start_node(&nats, "b", &dir, &config_b).await;
    let room = create_room(&a.url, Some("relay.1"), false).await.unwrap();
    until_listed(&b, "relay.1").await;

    for node in [&a, &b] {
        let wrong = ParticipantClient::connect(&node.url, "relay.1", "eve", &"0".repeat(32), None, FPS).await;
        assert!(matches!(&wrong, Err(ClientError::Refused { code, .. }) if code == "bad_token"), "{wrong:?}");
    }
    // A token issued by node A is accepted by node B.
    let ben = ParticipantClient::connect(&b.url, "relay.1", "ben", &room.token, None, FPS).await.unwrap();
    let twin = ParticipantClient::connect(&a.url, "relay.1", "ben", &room.token, None, FPS).await;
    assert!(matches!(&twin, Err(ClientError::Refused { code, .. }) if code == "name_taken"), "{twin:?}");

    let source = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.fap");
    let out = dir.join("out.fap");
    let view = facecast()
        .args(["view", "--url", &b.url, "--room", "relay.1", "--stream", "sender", "--wait", "20", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // The viewer on B counts on A once B's heartbeat has told it.
    within("A sees B's viewer", async {
        while !matches!(request(&a.url, "GET", "/api/rooms", "").await, Ok((_, body)) if body.contains("\"viewers\":1"))
        {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    let send = facecast()
        .args(["send", "--url", &a.url, "--room", "relay.1", "--token", &room.token, "--name", "sender"])
        .args(["--fps", "250"])
        .arg(&source)
        .output()
        .unwrap();
    assert!(send.status.success(), "{}", String::from_utf8_lossy(&send.stderr));
    let viewed = tokio::task::spawn_blocking(move || view.wait_with_output()).await.unwrap().unwrap();
    assert!(viewed.status.success(), "{}", String::from_utf8_lossy(&viewed.stdout));
    let diff = facecast().args(["fap", "diff"]).arg(&source).arg(&out).output().unwrap();
    assert_eq!(diff.status.code(), Some(0), "relayed with differences:\n{}", String::from_utf8_lossy(&diff.stdout));
    // The stream is recorded by the node it was published on, and by no other.
    let sender_files = |folder: &PathBuf| {
        let names = std::fs::read_dir(folder).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap());
        names.filter(|n| n.contains("--sender--")).count()
    };
    within("A's recording of sender", async {
        while sender_files(&rec_a) == 0 {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    assert_eq!((sender_files(&rec_a), sender_files(&rec_b)), (1, 0));

    // Two participants is the room's limit, counted over both nodes.
    let cleo = ParticipantClient::connect(&a.url, "relay.1", "cleo", &room.token, None, FPS).await.unwrap();
    let dan = ParticipantClient::connect(&b.url, "relay.1", "dan", &room.token, None, FPS).await;
    assert!(matches!(&dan, Err(ClientError::Refused { code, .. }) if code == "room_full"), "{dan:?}");
    cleo.close().await;
    ben.close().await;
}

/// A viewer joining node B while a participant publishes on node A gets a key packet of the
/// current state at once, then follows the stream; a `frame` viewer on B gets B's drawings of
/// it; deleting the room on B closes A's sockets.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_late_viewer_on_another_node_starts_at_a_key_packet_and_deletes_reach_every_node() {
    let Some(binary) = nats_or_skip("cluster") else { return };
    let dir = temp_dir("late");
    let nats = Nats::start(binary, &dir).await;
    let a = start_node(&nats, "a", &dir, CONFIG).await;
    let b = start_node(&nats, "b", &dir, CONFIG).await;
    let room = create_room(&b.url, Some("late"), false).await.unwrap();
    until_listed(&a, "late").await;
    let mut ada = ParticipantClient::connect(&a.url, "late", "ada", &room.token, None, FPS).await.unwrap();
    let ada_id = own_stream(&ada);
    let frames: Vec<FapFrame> = (0..400).map(|n| Clip::Smiler.frame(n)).collect();
    let sent = frames.clone();
    let publisher = tokio::spawn(async move {
        for f in &sent {
            if ada.send_frame(f).await.is_err() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        ada
    });
    tokio::time::sleep(Duration::from_millis(600)).await;
    let mut late = ViewerClient::connect(&b.url, "late", None).await.unwrap();
    let (first, key) = within("the late viewer's first frame", next_frame(&mut late, ada_id)).await.unwrap();
    assert!(key, "the late viewer starts at a key packet");
    assert!(first.number >= 10, "made from the current state, not from the start: frame {}", first.number);
    assert_eq!(first, frames[first.number as usize]);
    // It follows on: the frames it decodes are the ones sent, in order, without a gap once it
    // has followed on from the origin's next key packet (asked for at once).
    let mut last = first.number;
    for _ in 0..40 {
        let (frame, _) = within("the stream goes on", next_frame(&mut late, ada_id)).await.unwrap();
        assert!(frame.number > last, "frame {} after {last}", frame.number);
        assert_eq!(frame, frames[frame.number as usize], "frame {} relayed wrong", frame.number);
        last = frame.number;
    }
    // The rendered modes draw remote streams too, on the viewer's own node.
    let settings = ViewSettings { mode: ViewMode::Frame, size: Some(64), ..ViewSettings::default() };
    let mut drawn = ViewerClient::connect_with(&b.url, "late", None, &settings).await.unwrap();
    let image = within("B draws ada's frames", async {
        loop {
            match drawn.next_event().await {
                Some(Event::Image(image)) if image.stream == ada_id => return image,
                Some(_) => {}
                None => panic!("the frame viewer ended"),
            }
        }
    })
    .await;
    assert!(image.frame > first.number && image.rect == [0, 0, 64, 64], "{:?}", (image.frame, image.rect));
    let (status, body) = request_with_token(&b.url, "DELETE", "/api/rooms/late", "", Some(&room.token)).await.unwrap();
    assert_eq!(status, 204, "{body}");
    let mut ada = within("the publisher stops", publisher).await.unwrap();
    // Node A closed its participant: the socket ends.
    within("A closes the deleted room's socket", async { while ada.next_event().await.is_some() {} }).await;
    let (status, _) = request(&a.url, "GET", "/api/rooms/late", "").await.unwrap();
    assert_ne!(status, 200);
}

/// The chaos test: three nodes under load; node C is killed with SIGKILL, then NATS restarts.
/// Viewers on the other nodes keep every other stream without a gap over 200 ms and see C's
/// participant leave; after NATS is back, the streams resume from key packets within 5 s, and
/// nothing wrong is ever decoded.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_node_leaves_and_a_restarted_nats_resumes_every_stream() {
    let Some(binary) = nats_or_skip("cluster") else { return };
    let dir = temp_dir("chaos");
    let mut nats = Nats::start(binary, &dir).await;
    let a = start_node(&nats, "a", &dir, CONFIG).await;
    let b = start_node(&nats, "b", &dir, CONFIG).await;
    let mut c = start_node(&nats, "c", &dir, CONFIG).await;
    let room = create_room(&a.url, Some("chaos"), false).await.unwrap();
    until_listed(&b, "chaos").await;
    until_listed(&c, "chaos").await;

    // ada publishes on A, cleo on C; viewers on A and B.
    let mut viewers = Vec::new();
    for node in [&a, &b] {
        viewers.push(ViewerClient::connect(&node.url, "chaos", None).await.unwrap());
    }
    let ada = ParticipantClient::connect(&a.url, "chaos", "ada", &room.token, None, FPS).await.unwrap();
    let cleo = ParticipantClient::connect(&c.url, "chaos", "cleo", &room.token, None, FPS).await.unwrap();
    let (ada_id, cleo_id) = (own_stream(&ada), own_stream(&cleo));
    let publish = |mut client: ParticipantClient, clip: Clip| {
        tokio::spawn(async move {
            for n in 0.. {
                if client.send_frame(&clip.frame(n)).await.is_err() {
                    return;
                }
                tokio::time::sleep(Duration::from_millis(40)).await;
            }
        })
    };
    let ada_task = publish(ada, Clip::Talker);
    let cleo_task = publish(cleo, Clip::Nodder);

    // Every viewer reads on its own task: each frame is checked against the clip as it comes.
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<(usize, Event, Instant)>();
    for (i, mut viewer) in viewers.into_iter().enumerate() {
        let tx = tx.clone();
        tokio::spawn(async move {
            while let Some(event) = viewer.next_event().await {
                if tx.send((i, event, Instant::now())).is_err() {
                    return;
                }
            }
        });
    }
    let mut seen = Seen {
        clips: HashMap::from([(ada_id, Clip::Talker), (cleo_id, Clip::Nodder)]),
        ada: ada_id,
        cleo: cleo_id,
        last_ada: [None, None],
        longest_gap: [Duration::ZERO; 2],
        cleo_left: [false; 2],
        wrong: Vec::new(),
    };

    // Both streams flow to both viewers.
    let warm = Instant::now() + Duration::from_secs(2);
    while Instant::now() < warm {
        if let Ok(Some(e)) = tokio::time::timeout(Duration::from_millis(100), rx.recv()).await {
            seen.take(e, false);
        }
    }
    assert!(seen.last_ada.iter().all(Option::is_some), "both viewers get ada's frames");

    // Node C dies: ada's stream goes on without a gap over 200 ms; cleo leaves within 5 s.
    c.child.0.kill().unwrap();
    let killed = Instant::now();
    while Instant::now() < killed + Duration::from_secs(5) && !seen.cleo_left.iter().all(|l| *l) {
        if let Ok(Some(e)) = tokio::time::timeout(Duration::from_millis(100), rx.recv()).await {
            seen.take(e, true);
        }
    }
    let _ = cleo_task.await;
    assert!(seen.cleo_left.iter().all(|l| *l), "the dead node's participant leaves on A and B: {:?}", seen.cleo_left);
    eprintln!(
        "cleo left within {:?} of the kill; longest gaps of ada's frames {:?}",
        killed.elapsed(),
        seen.longest_gap
    );
    for gap in seen.longest_gap {
        assert!(gap <= Duration::from_millis(200), "a gap of {gap:?} in ada's frames while node C died");
    }

    // NATS restarts: A's viewer never lost ada (it is local there); B's resumes within 5 s.
    nats.kill();
    tokio::time::sleep(Duration::from_millis(500)).await;
    nats.restart().await;
    let back = Instant::now();
    let resumed_at = within("ada's frames reach B again", async {
        loop {
            let Some(e) = rx.recv().await else { panic!("viewers ended") };
            let at = e.2;
            let fresh = e.0 == 1 && matches!(e.1, Event::Frame { stream, .. } if stream == ada_id) && at > back;
            seen.take(e, false);
            if fresh {
                return at;
            }
        }
    })
    .await;
    eprintln!("B's viewer got ada's frames again {:?} after NATS was back", resumed_at - back);
    assert!(resumed_at - back <= Duration::from_secs(5), "resumed after {:?}", resumed_at - back);
    // And keeps getting them, right.
    let settle = Instant::now() + Duration::from_secs(1);
    while Instant::now() < settle {
        if let Ok(Some(e)) = tokio::time::timeout(Duration::from_millis(100), rx.recv()).await {
            seen.take(e, false);
        }
    }
    assert!(seen.wrong.is_empty(), "{:?}", seen.wrong);
    ada_task.abort();
    drop(c);
}

/// What the chaos test's viewers have seen.
struct Seen {
    clips: HashMap<u32, Clip>,
    ada: u32,
    cleo: u32,
    last_ada: [Option<Instant>; 2],
    longest_gap: [Duration; 2],
    cleo_left: [bool; 2],
    wrong: Vec<String>,
}

impl Seen {
    /// One viewer's event; `gaps`: measure the gaps between ada's frames.
    fn take(&mut self, (i, event, at): (usize, Event, Instant), gaps: bool) {
        match event {
            Event::Frame { stream, frame, .. } => {
                if !self.clips[&stream].frame(frame.number).same_content(&frame) {
                    self.wrong.push(format!("viewer {i}: stream {stream} frame {} decoded wrong", frame.number));
                }
                if stream == self.ada {
                    if gaps && let Some(before) = self.last_ada[i] {
                        self.longest_gap[i] = self.longest_gap[i].max(at - before);
                    }
                    self.last_ada[i] = Some(at);
                }
            }
            Event::Left { stream, .. } if stream == self.cleo => self.cleo_left[i] = true,
            _ => {}
        }
    }
}

/// A node's NATS traffic is what it needs and no more. It keeps one consumer of the rooms
/// bucket, its watch: a consumer kept unread goes on taking the server's heartbeats, and the
/// node's memory grows with them (the soak found that, 0.4 MB a minute). And NATS does not echo
/// its own packets back to it, though it has receivers in their room.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_node_takes_from_nats_only_what_it_needs() {
    let Some(binary) = nats_or_skip("cluster") else { return };
    let dir = temp_dir("needs");
    let nats = Nats::start(binary, &dir).await;
    let a = start_node(&nats, "a", &dir, CONFIG).await;
    // One thread is enough for a node (`--threads`, for nodes that share a machine).
    let b = start_node_with(&nats, "b", &dir, CONFIG, &["--no-demo", "--threads", "1"]).await;
    let room = create_room(&a.url, Some("watched"), false).await.unwrap();
    // Both nodes are watching now: B lists A's room.
    until_listed(&b, "watched").await;
    for node in ["a", "b"] {
        let subjects = nats.subscriptions(&format!("facecast {node}")).await;
        // JetStream's replies come to one wildcard inbox; each consumer to a plain one.
        let consumers = subjects.iter().filter(|s| s.starts_with("_INBOX.") && !s.ends_with(".*")).count();
        assert_eq!(consumers, 1, "node {node}: one consumer (the watch), nothing left over: {subjects:?}");
    }
    // Ada publishes on A, with a viewer on each node.
    let mut ada = ParticipantClient::connect(&a.url, "watched", "ada", &room.token, None, FPS).await.unwrap();
    let ada_id = own_stream(&ada);
    let mut on_a = ViewerClient::connect(&a.url, "watched", None).await.unwrap();
    let mut on_b = ViewerClient::connect(&b.url, "watched", None).await.unwrap();
    let frames: Vec<FapFrame> = (0..30).map(|n| Clip::Smiler.frame(n)).collect();
    for f in &frames {
        ada.send_frame(f).await.unwrap();
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    for viewer in [&mut on_a, &mut on_b] {
        within("the last frame", async {
            while next_frame(viewer, ada_id).await.expect("the viewer goes on").0.number < 29 {}
        })
        .await;
    }
    let heard = |metrics: &str| -> u64 {
        let line = metrics.lines().find(|l| l.starts_with("facecast_cluster_messages_in_total "));
        line.and_then(|l| l.rsplit(' ').next()?.parse().ok()).expect("the counter")
    };
    let (_, metrics_a) = request(&a.url, "GET", "/metrics", "").await.unwrap();
    let (_, metrics_b) = request(&b.url, "GET", "/metrics", "").await.unwrap();
    assert!(heard(&metrics_b) >= 1, "B hears ada's packets from NATS");
    assert_eq!(heard(&metrics_a), 0, "A hears none of its own");
}

/// The demo room of a cluster: the first node plays its three participants. When that node is
/// killed, they leave, and another node takes them over: a viewer there sees them join again
/// and play.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_node_takes_the_demo_over_from_a_dead_one() {
    let Some(binary) = nats_or_skip("cluster") else { return };
    let dir = temp_dir("demo");
    let nats = Nats::start(binary, &dir).await;
    let mut a = start_node_with(&nats, "a", &dir, CONFIG, &[]).await;
    let b = start_node_with(&nats, "b", &dir, CONFIG, &[]).await;
    until_listed(&b, "demo").await;
    let mut viewer = ViewerClient::connect(&b.url, "demo", None).await.unwrap();
    let Event::Room { streams, .. } = &viewer.joined else { panic!("{:?}", viewer.joined) };
    let mut names: Vec<&str> = streams.iter().map(|s| s.name.as_str()).collect();
    names.sort_unstable();
    assert_eq!(names, ["ada", "ben", "cleo"], "A plays all three, B none");
    let first: Vec<u32> = streams.iter().map(|s| s.stream).collect();
    a.child.0.kill().unwrap();
    // They leave, join again from B, and play there.
    let mut left = 0;
    let mut again: HashMap<u32, String> = HashMap::new();
    let mut playing: HashMap<u32, u32> = HashMap::new();
    within("the demo plays again on B", async {
        while left < 3 || again.len() < 3 || playing.len() < 3 || playing.values().any(|n| *n < 5) {
            match viewer.next_event().await.expect("B's viewer goes on") {
                Event::Left { stream, .. } if first.contains(&stream) => left += 1,
                Event::Joined(info) => {
                    again.insert(info.stream, info.name);
                }
                Event::Frame { stream, .. } if again.contains_key(&stream) => *playing.entry(stream).or_default() += 1,
                _ => {}
            }
        }
    })
    .await;
    let mut names: Vec<&str> = again.values().map(String::as_str).collect();
    names.sort_unstable();
    assert_eq!(names, ["ada", "ben", "cleo"]);
}
