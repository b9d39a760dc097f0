//! `facecast bridge livelink` and `facecast bridge vmc` end to end on loopback: an in-process
//! server, the bridge binary listening on a free UDP port, packets made from a real Live Link
//! Face take (`shared/samples/arkit/S07-001.csv`), and a viewer checking that what the room
//! relays is the take's faces mapped by `face_capture::arkit::mapping`, exactly, then the gap's
//! easing to neutral. Every wait is bounded.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use face_capture::livelink::packet::{LiveLinkFrame, LiveLinkPacket, encode};
use face_capture::{ArkitPose, Blendshape, GapPolicy, arkit::mapping};
use facecast_client::http::create_room;
use facecast_client::{Event, ViewerClient};
use facecast_server::{Config, Limits, Server};
use fap_codec::{FapFrame, FrameRate};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
use tokio::net::UdpSocket;
use tokio::sync::mpsc;

mod common;
use common::{Child, TestServer, within};

/// Packets go out at 50 Hz: the take's pace, below the bridge's default cap of 60.
const PACE: Duration = Duration::from_millis(20);

impl TestServer {
    async fn bridged(limits: Limits) -> TestServer {
        let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, limits, ..Config::default() };
        TestServer::run(Server::bind(config).await.unwrap())
    }
}

/// The take's first `n` tracked poses, or `None` (SKIPPED) where `shared/` is absent.
fn take_poses(n: usize) -> Option<Vec<ArkitPose>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/samples/arkit/S07-001.csv");
    if !path.is_file() {
        eprintln!("SKIPPED: {} is absent; the bridges are not tested end to end", path.display());
        return None;
    }
    let take = face_capture::livelink::csv::parse(&std::fs::read(&path).unwrap()).unwrap();
    let poses: Vec<ArkitPose> = take.rows.iter().filter_map(|r| r.pose).take(n).collect();
    assert_eq!(poses.len(), n, "{} has {n} tracked rows", path.display());
    Some(poses)
}

fn temp_file(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facecast-bridge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    path
}

/// A running bridge: its UDP address, its stderr read on a thread, its stats file.
struct Bridge {
    child: Child,
    addr: SocketAddr,
    stderr: Option<std::thread::JoinHandle<String>>,
    stats: PathBuf,
}

impl Bridge {
    /// Starts `facecast bridge KIND` on a free loopback port and reads its first line.
    async fn start(kind: &str, url: &str, room: &str, token: &str, extra: &[&str]) -> Bridge {
        use std::io::{BufRead, Read};
        let stats = temp_file(&format!("{kind}-{room}.json"));
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_facecast"));
        cmd.args(["bridge", kind, "--listen", "127.0.0.1:0", "--url", url, "--room", room, "--token", token]);
        cmd.arg("--stats-json").arg(&stats).args(extra);
        let mut child = Child(cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap());
        let stdout = child.0.stdout.take().unwrap();
        let mut err = child.0.stderr.take().unwrap();
        let stderr = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = err.read_to_string(&mut text);
            text
        });
        let (tx, rx) = tokio::sync::oneshot::channel();
        std::thread::spawn(move || {
            let mut lines = std::io::BufReader::new(stdout).lines();
            let _ = tx.send(lines.next());
            for _ in lines {}
        });
        let line = within("the bridge's first line", rx).await.unwrap().expect("the bridge prints a line").unwrap();
        assert!(line.starts_with("bridge listening on udp://"), "{line}");
        assert!(line.ends_with(&format!("publishing to room {room} as {kind}")), "{line}");
        let addr = line.split_whitespace().find_map(|w| w.strip_prefix("udp://")).unwrap().parse().unwrap();
        Bridge { child, addr, stderr: Some(stderr), stats }
    }

    /// SIGTERM, as a service manager stops it.
    fn terminate(&self) {
        let pid = self.child.0.id().to_string();
        assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    }

    /// Waits for the exit; returns the status, stderr and the stats JSON.
    async fn exit(&mut self) -> (ExitStatus, String, serde_json::Value) {
        let child = &mut self.child.0;
        let status = within("the bridge exits", async {
            loop {
                if let Some(status) = child.try_wait().unwrap() {
                    return status;
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        })
        .await;
        let stderr = self.stderr.take().unwrap().join().unwrap();
        let stats = std::fs::read_to_string(&self.stats).unwrap_or_else(|e| panic!("stats JSON: {e}\n{stderr}"));
        (status, stderr, serde_json::from_str(&stats).unwrap())
    }
}

/// Every frame the viewer gets, with when it came.
fn collect(mut viewer: ViewerClient) -> mpsc::UnboundedReceiver<(Instant, FapFrame)> {
    let (tx, rx) = mpsc::unbounded_channel();
    tokio::spawn(async move {
        while let Some(event) = viewer.next_event().await {
            match event {
                Event::Frame { frame, .. } if tx.send((Instant::now(), frame)).is_err() => return,
                Event::Closed { .. } => return,
                _ => {}
            }
        }
    });
    rx
}

/// Frames until one satisfies `done` (included).
async fn frames_until(
    rx: &mut mpsc::UnboundedReceiver<(Instant, FapFrame)>,
    what: &str,
    done: impl Fn(&FapFrame) -> bool,
) -> Vec<(Instant, FapFrame)> {
    within(what, async {
        let mut out = Vec::new();
        while let Some(item) = rx.recv().await {
            let stop = done(&item.1);
            out.push(item);
            if stop {
                return out;
            }
        }
        panic!("the viewer closed before {what}");
    })
    .await
}

/// The same face (frame number and time aside).
fn same(a: &FapFrame, b: &FapFrame) -> bool {
    (a.mask, a.values, a.viseme, a.expression) == (b.mask, b.values, b.viseme, b.expression)
}

/// Every mapped FAP at 0, and FAP1/FAP2 (where sent) at weight 0.
fn is_neutral(f: &FapFrame) -> bool {
    mapping::mapped_faps().iter().all(|n| f.get(n) == Some(0))
        && (!f.mask.contains(1) || f.viseme.blend == 0)
        && (!f.mask.contains(2) || (f.expression.intensity1, f.expression.intensity2) == (0, 0))
}

/// Matches `received` in order against `expected`: returns how many matched and the frames
/// after the last match (which must be the gap's).
fn match_in_order<'a>(
    received: &'a [(Instant, FapFrame)],
    expected: &[FapFrame],
) -> (usize, &'a [(Instant, FapFrame)]) {
    let mut cursor = 0;
    let mut matched = 0;
    for (i, (_, frame)) in received.iter().enumerate() {
        match expected[cursor..].iter().position(|e| same(e, frame)) {
            Some(k) => {
                cursor += k;
                matched += 1;
            }
            None => return (matched, &received[i..]),
        }
    }
    (matched, &[])
}

/// Easing frames move each FAP from `last`'s value toward 0, never past it, never back.
fn check_easing(last: &FapFrame, easing: &[(Instant, FapFrame)]) {
    let mut previous = *last;
    for (_, f) in easing {
        assert_eq!(f.mask, last.mask);
        for n in f.mask.iter().filter(|&n| n >= 3) {
            let (from, was, now) = (last.get(n).unwrap(), previous.get(n).unwrap(), f.get(n).unwrap());
            assert!(now.signum() * from.signum() >= 0 || now.abs() <= 1, "FAP{n}: {from} eased to {now}");
            assert!(now.abs() <= was.abs() + 1, "FAP{n}: {was} then {now}, away from neutral");
        }
        previous = *f;
    }
    assert!(is_neutral(&previous), "the gap ends at neutral: {previous:?}");
}

fn live_link(subject: &str, number: i32, pose: Option<ArkitPose>) -> Vec<u8> {
    encode(&LiveLinkPacket {
        device_id: "A1B2C3D4-test".into(),
        subject: subject.into(),
        frame: Some(LiveLinkFrame { number, subframe: 0.0, rate: FrameRate::per_second(60), pose }),
    })
}

/// `facecast view` collecting the bridge's stream into a `.fap` file until it leaves.
fn view_to_file(url: &str, room: &str, stream: &str, out: &Path) -> Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_facecast"));
    cmd.args(["view", "--url", url, "--room", room, "--stream", stream, "--out"]).arg(out);
    Child(cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap())
}

/// Live Link Face packets of the take become exactly the mapped frames, for a viewer of the
/// library and for `facecast view` alike; another subject's packets and garbage are counted and
/// dropped; SIGTERM leaves with a summary.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_link_packets_become_the_mapped_frames() {
    let Some(poses) = take_poses(150) else { return };
    let server = TestServer::bridged(Limits::default()).await;
    let room = create_room(&server.url, Some("phone"), false).await.unwrap();
    let mut frames = collect(ViewerClient::connect(&server.url, "phone", None).await.unwrap());
    let mut bridge = Bridge::start("livelink", &server.url, "phone", &room.token, &[]).await;
    let viewed = temp_file("livelink-viewed.fap");
    let mut view = view_to_file(&server.url, "phone", "livelink", &viewed);
    // `view` has joined once the room lists a second viewer.
    within("facecast view joins", async {
        loop {
            let (_, rooms) = facecast_client::http::request(&server.url, "GET", "/api/rooms", "").await.unwrap();
            let rooms: serde_json::Value = serde_json::from_str(&rooms).unwrap();
            if rooms.as_array().unwrap().iter().any(|r| r["room"] == "phone" && r["viewers"] == 2) {
                return;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    let started = Instant::now();
    let udp = UdpSocket::bind("127.0.0.1:0").await.unwrap();

    let mut intruder = ArkitPose::NEUTRAL;
    intruder.set(Blendshape::JawOpen, 1.0);
    intruder.set(Blendshape::MouthSmileLeft, 1.0);
    let good = live_link("iPhone", 0, Some(poses[0]));
    let mut nan = good.clone();
    let at = nan.len() - 4;
    nan[at..].copy_from_slice(&f32::NAN.to_be_bytes());
    let garbage: [&[u8]; 5] = [&[], b"hello, bridge", &good[..good.len() - 7], &good[..20], &nan];
    let mut tick = tokio::time::interval(PACE);
    for (i, pose) in poses.iter().enumerate() {
        tick.tick().await;
        udp.send_to(&live_link("iPhone", i as i32, Some(*pose)), bridge.addr).await.unwrap();
        if i % 10 == 5 {
            udp.send_to(&live_link("iPad", i as i32, Some(intruder)), bridge.addr).await.unwrap();
        }
        if let Some(bytes) = garbage.get(i.wrapping_sub(120)) {
            udp.send_to(bytes, bridge.addr).await.unwrap();
        }
    }
    let received = frames_until(&mut frames, "the gap's neutral frame", is_neutral).await;

    let expected: Vec<FapFrame> = poses.iter().map(|p| mapping::frame(p, 0, 0)).collect();
    let (matched, gap) = match_in_order(&received, &expected);
    assert!(matched >= 120, "{matched} of 150 faces arrived as mapped (at least 120 expected)");
    let intruder_frame = mapping::frame(&intruder, 0, 0);
    assert!(received.iter().all(|(_, f)| !same(f, &intruder_frame)), "another subject's face was published");
    assert!(!gap.is_empty());
    let last_face = received[received.len() - gap.len() - 1].1;
    check_easing(&last_face, gap);
    let numbers: Vec<u32> = received.iter().map(|(_, f)| f.number).collect();
    assert!(numbers.windows(2).all(|w| w[0] < w[1]), "frame numbers rise: {numbers:?}");

    bridge.terminate();
    let ran = started.elapsed();
    let (status, stderr, stats) = bridge.exit().await;
    assert!(status.success(), "{status}\n{stderr}");
    assert_eq!(stats["datagrams"], 150 + 15 + 5, "{stats}");
    assert_eq!(stats["faces"], 150);
    assert_eq!(stats["dropped"]["other_subject"], 15);
    assert_eq!(stats["dropped"]["short"], 3);
    assert_eq!(stats["dropped"]["other_version"], 1);
    assert_eq!(stats["dropped"]["malformed"], 1);
    assert_eq!(stats["subject"], "iPhone");
    assert_eq!(stats["notices"]["refused"], 0);
    let published = stats["published"].as_u64().unwrap();
    assert_eq!(published + stats["superseded"].as_u64().unwrap(), 150, "{stats}");
    assert_eq!(published as usize, received.len() - gap.len(), "{stats}");
    assert_eq!(stats["easing"].as_u64().unwrap() as usize, gap.len(), "{stats}");
    assert_eq!(stats["latency_ms"]["count"].as_u64(), Some(published));
    // At most one line per kind every 5 s, however many came; then the summary.
    let most = 1 + (ran.as_secs() / 5) as usize;
    for what in ["packets of another subject dropped", "short datagrams dropped", "malformed packets dropped"] {
        let lines = stderr.matches(what).count();
        assert!((1..=most).contains(&lines), "{lines} lines '{what}' in {ran:?}:\n{stderr}");
    }
    assert!(stderr.contains("following subject \"iPhone\""), "{stderr}");
    let summary = stderr.lines().last().unwrap();
    assert!(summary.contains("170 datagrams") && summary.contains("latency p50"), "{summary}");

    // `facecast view` wrote the same faces, in order, when the bridge left.
    let status = within("facecast view exits", async {
        loop {
            if let Some(status) = view.0.try_wait().unwrap() {
                return status;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    assert!(status.success(), "facecast view: {status}");
    let file = fap_codec::text::parse(&std::fs::read(&viewed).unwrap(), &Default::default()).unwrap();
    assert_eq!(file.frames.len(), received.len(), "facecast view got every frame");
    for (got, (_, want)) in file.frames.iter().zip(&received) {
        assert!(same(got, want), "facecast view's frame {} differs", got.number);
    }
    server.stop().await;
}

fn blend(name: &str, value: f32) -> OscPacket {
    OscPacket::Message(OscMessage {
        addr: "/VMC/Ext/Blend/Val".into(),
        args: vec![OscType::String(name.into()), OscType::Float(value)],
    })
}

fn bundle(mut content: Vec<OscPacket>, apply: bool) -> Vec<u8> {
    if apply {
        content.push(OscPacket::Message(OscMessage { addr: "/VMC/Ext/Blend/Apply".into(), args: vec![] }));
    }
    let b = OscPacket::Bundle(OscBundle { timetag: OscTime { seconds: 0, fractional: 1 }, content });
    rosc::encoder::encode(&b).unwrap()
}

/// VMC bundles of the take's 52 ARKit values become the mapped frames; VRM presets give FAP1
/// and FAP2; a server that goes away ends the bridge with exit code 1.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn vmc_bundles_become_the_mapped_frames() {
    let Some(poses) = take_poses(100) else { return };
    // VMC carries the weights here, no bones: the poses without their rotations.
    let poses: Vec<ArkitPose> = poses.iter().map(|p| ArkitPose { weights: p.weights, ..ArkitPose::NEUTRAL }).collect();
    let server = TestServer::bridged(Limits::default()).await;
    let room = create_room(&server.url, Some("vtuber"), false).await.unwrap();
    let mut frames = collect(ViewerClient::connect(&server.url, "vtuber", None).await.unwrap());
    let mut bridge = Bridge::start("vmc", &server.url, "vtuber", &room.token, &[]).await;
    let udp = UdpSocket::bind("127.0.0.1:0").await.unwrap();

    let bad_args = rosc::encoder::encode(&OscPacket::Message(OscMessage {
        addr: "/VMC/Ext/Blend/Val".into(),
        args: vec![OscType::Int(3)],
    }))
    .unwrap();
    let unknown = bundle(vec![blend("Fancy", 1.0)], false);
    let garbage: [&[u8]; 3] = [b"not osc at all", &bad_args, &unknown];
    let mut tick = tokio::time::interval(PACE);
    for (i, pose) in poses.iter().enumerate() {
        tick.tick().await;
        let values = Blendshape::ALL.iter().map(|&b| blend(b.arkit_name(), pose.weight(b))).collect();
        udp.send_to(&bundle(values, true), bridge.addr).await.unwrap();
        if let Some(bytes) = garbage.get(i.wrapping_sub(30)) {
            udp.send_to(bytes, bridge.addr).await.unwrap();
        }
    }
    tick.tick().await;
    let presets = vec![blend("A", 1.0), blend("Joy", 1.0), blend("Blink", 1.0)];
    udp.send_to(&bundle(presets, true), bridge.addr).await.unwrap();

    let high_level = |f: &FapFrame| f.mask.contains(1);
    let received = frames_until(&mut frames, "the VRM presets' frame", high_level).await;
    let expected: Vec<FapFrame> = poses.iter().map(|p| mapping::frame(p, 0, 0)).collect();
    let (matched, rest) = match_in_order(&received, &expected);
    assert!(matched >= 80, "{matched} of 100 faces arrived as mapped (at least 80 expected)");
    assert_eq!(rest.len(), 1, "only the presets' frame is not one of the take's");
    let preset_frame = rest[0].1;
    let mut blinking = poses[99];
    blinking.set(Blendshape::EyeBlinkLeft, 1.0);
    blinking.set(Blendshape::EyeBlinkRight, 1.0);
    let low = mapping::frame(&blinking, 0, 0);
    assert!(low.mask.iter().all(|n| preset_frame.get(n) == low.get(n)), "{preset_frame:?}");
    let (v, e) = (preset_frame.viseme, preset_frame.expression);
    assert_eq!((v.select1, v.blend), (10, 63), "A is viseme 10 (A), fully");
    assert_eq!((e.select1, e.intensity1), (1, 63), "Joy is expression 1 (joy), fully");
    // The gap eases the presets out too.
    let gap = frames_until(&mut frames, "the gap's neutral frame", is_neutral).await;
    let last = gap.last().unwrap().1;
    assert_eq!((last.viseme.blend, last.expression.intensity1), (0, 0));

    // The server goes away: the bridge says so and exits 1, with its summary.
    server.stop().await;
    let (status, stderr, stats) = bridge.exit().await;
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("bridge: lost the connection to http://"), "{stderr}");
    assert_eq!(stats["datagrams"], 100 + 3 + 1, "{stats}");
    assert_eq!(stats["faces"], 101);
    assert_eq!(stats["dropped"]["not_osc"], 1);
    assert_eq!(stats["dropped"]["bad_message"], 1);
    assert_eq!(stats["notices"]["unknown_name"], 1);
    assert!(stderr.contains("\"Fancy\""), "{stderr}");
}

/// A lost face is held for `hold_us`, eased to neutral over `ease_us`, and then nothing is sent
/// until it is back; a bridge idle for several of the server's idle timeouts stays in the room.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_gap_holds_eases_to_neutral_and_stops() {
    let Some(poses) = take_poses(20) else { return };
    let limits = Limits { ping_interval_ms: 100, idle_timeout_ms: 400, ..Limits::default() };
    let server = TestServer::bridged(limits).await;
    let room = create_room(&server.url, Some("gap"), false).await.unwrap();
    let mut frames = collect(ViewerClient::connect(&server.url, "gap", None).await.unwrap());
    let mut bridge = Bridge::start("livelink", &server.url, "gap", &room.token, &["--subject", "iPhone"]).await;
    let udp = UdpSocket::bind("127.0.0.1:0").await.unwrap();

    // A wide-open mouth and a turned head, so that the easing has far to go.
    let mut face = poses[19];
    face.set(Blendshape::JawOpen, 0.9);
    face.head = Some(face_capture::Rotation { yaw: 0.3, pitch: -0.1, roll: 0.05 });
    let mut tick = tokio::time::interval(PACE);
    for i in 0..10 {
        tick.tick().await;
        udp.send_to(&live_link("iPhone", i, Some(face)), bridge.addr).await.unwrap();
    }
    // The app goes on sending no-face packets while the face is lost.
    let sender = {
        let (udp, to) = (udp, bridge.addr);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(PACE);
            for i in 10..85 {
                tick.tick().await;
                udp.send_to(&live_link("iPhone", i, None), to).await.unwrap();
            }
            udp
        })
    };
    let received = frames_until(&mut frames, "the gap's neutral frame", is_neutral).await;
    let face_frame = mapping::frame(&face, 0, 0);
    let last_face = received.iter().rposition(|(_, f)| same(f, &face_frame)).expect("the face arrived");
    let (face_at, gap) = (received[last_face].0, &received[last_face + 1..]);
    check_easing(&face_frame, gap);
    let policy = GapPolicy::STANDARD;
    let (hold, ease) = (Duration::from_micros(policy.hold_us), Duration::from_micros(policy.ease_us));
    let first = gap[0].0 - face_at;
    let settled = gap.last().unwrap().0 - face_at;
    assert!(first >= hold - Duration::from_millis(60), "the face is held {hold:?}, easing began after {first:?}");
    assert!(settled <= hold + ease + Duration::from_millis(400), "neutral after {settled:?}");
    assert!((5..=20).contains(&gap.len()), "{} easing frames over {ease:?}", gap.len());

    // Nothing more while the face stays lost, for longer than the server's idle timeout.
    let udp = within("the no-face packets", sender).await.unwrap();
    tokio::time::sleep(Duration::from_millis(900)).await;
    assert!(frames.try_recv().is_err(), "nothing is published once the gap has settled");
    udp.send_to(&live_link("iPhone", 200, Some(poses[0])), bridge.addr).await.unwrap();
    let back = frames_until(&mut frames, "the face back", |_| true).await;
    assert!(same(&back[0].1, &mapping::frame(&poses[0], 0, 0)), "the face shows at once when back");

    bridge.terminate();
    let (status, stderr, stats) = bridge.exit().await;
    assert!(status.success(), "{status}\n{stderr}");
    assert_eq!(stats["no_face"], 75, "{stats}");
    assert_eq!(stats["easing"].as_u64().unwrap() as usize, gap.len(), "{stats}");
}

/// The benchmark of `docs/benchmarks.md` ("Bridges"): `facecast serve`, the bridge and a viewer,
/// the take's packets at 60 Hz for `FACECAST_BRIDGE_BENCH_SECS` (20) seconds; prints the bridge's
/// summary (its added latency: datagram received → frame written to the socket).
/// `cargo test --release --test bridge -- --ignored --nocapture --test-threads 1`
async fn bench(kind: &str) {
    let Some(poses) = take_poses(1000) else { return };
    let secs: u64 = std::env::var("FACECAST_BRIDGE_BENCH_SECS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let mut serve = Child(
        Command::new(env!("CARGO_BIN_EXE_facecast"))
            .args(["serve", "--bind", "127.0.0.1:0", "--no-demo"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let url = common::served_url(&mut serve).await;
    let room = create_room(&url, Some("bench"), false).await.unwrap();
    let mut frames = collect(ViewerClient::connect(&url, "bench", None).await.unwrap());
    let mut bridge = Bridge::start(kind, &url, "bench", &room.token, &[]).await;
    let udp = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let mut tick = tokio::time::interval(Duration::from_micros(16_667));
    let count = (secs * 60) as usize;
    for i in 0..count {
        tick.tick().await;
        let pose = poses[i % poses.len()];
        let datagram = if kind == "vmc" {
            let values = Blendshape::ALL.iter().map(|&b| blend(b.arkit_name(), pose.weight(b))).collect();
            bundle(values, true)
        } else {
            live_link("iPhone", i as i32, Some(pose))
        };
        udp.send_to(&datagram, bridge.addr).await.unwrap();
    }
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let mut viewed = 0;
    while frames.try_recv().is_ok() {
        viewed += 1;
    }
    bridge.terminate();
    let (status, stderr, stats) = bridge.exit().await;
    assert!(status.success(), "{stderr}");
    println!("{kind}: {count} datagrams sent at 60 Hz, {viewed} frames viewed\n{stderr}{stats}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a 20 s benchmark: run with --release --ignored"]
async fn bench_live_link_latency() {
    bench("livelink").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a 20 s benchmark: run with --release --ignored"]
async fn bench_vmc_latency() {
    bench("vmc").await;
}
