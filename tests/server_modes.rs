//! End-to-end tests of the rendered viewer modes (`texture`, `frame`) on loopback: a real server
//! in-process with the synthetic test face, a participant publishing through `facecast-client`,
//! and viewers on raw WebSockets reading the image data frames of `docs/protocol.md`. Images are
//! decoded with `image`. Every wait is bounded; sizes are small so that the unoptimised test
//! build draws fast.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use facecast_client::http::{create_room, request};
use facecast_client::{Event, ParticipantClient, ViewerClient};
use facecast_protocol::{DataFrame, DataFrameError, ImageFormat, ImageHeader, ImageKind, parse_data_frame};

/// An image data frame's header and image; `None` for a packet's.
fn split_image_frame(frame: &[u8]) -> Result<Option<(ImageHeader, &[u8])>, DataFrameError> {
    Ok(match parse_data_frame(frame)? {
        DataFrame::Image { header, image } => Some((header, image)),
        DataFrame::Packet { .. } => None,
    })
}
use facecast_server::{Config, Faces, Limits, Server};
use fap_codec::{FapFrame, FrameRate};
use futures_util::{SinkExt, StreamExt};
use peri_engine::Face;
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

mod common;
use common::TestServer;

const FPS: FrameRate = FrameRate::per_second(25);
const PATIENCE: Duration = Duration::from_secs(30);

/// `f`, or a panic naming `what` after this file's [`PATIENCE`] (renders are slow in debug builds).
async fn within<T>(what: &str, f: impl Future<Output = T>) -> T {
    tokio::time::timeout(PATIENCE, f).await.unwrap_or_else(|_| panic!("timed out: {what}"))
}

fn synthetic_face() -> Arc<Face> {
    Arc::new(Face::load_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/faces/synthetic")).unwrap())
}

impl TestServer {
    async fn start() -> TestServer {
        let limits = Limits { max_fps: 100_000, ..Limits::default() };
        let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, limits, ..Config::default() };
        let server = Server::bind_with_faces(config, Faces::single("default", synthetic_face())).await.unwrap();
        TestServer::run(server)
    }

    fn rendered(&self) -> u64 {
        self.metrics.frames_rendered.load(Ordering::Relaxed)
    }

    fn composed(&self) -> u64 {
        self.metrics.textures_composed.load(Ordering::Relaxed)
    }

    fn renderers(&self) -> u64 {
        self.metrics.renderers.load(Ordering::Relaxed)
    }
}

async fn until(what: &str, mut done: impl FnMut() -> bool) {
    within(what, async {
        while !done() {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    })
    .await;
}

/// A viewer on a raw socket, to read image data frames.
struct RawViewer {
    ws: WebSocketStream<MaybeTlsStream<TcpStream>>,
    /// Packet data frames seen (tag other than 0).
    packets: usize,
}

#[derive(Debug)]
struct Image {
    header: ImageHeader,
    bytes: Vec<u8>,
}

impl Image {
    fn decode(&self) -> image::RgbImage {
        let format = match self.header.format {
            ImageFormat::Jpeg => image::ImageFormat::Jpeg,
            ImageFormat::Webp => image::ImageFormat::WebP,
            ImageFormat::Png => image::ImageFormat::Png,
        };
        image::load_from_memory_with_format(&self.bytes, format).expect("the image decodes").to_rgb8()
    }
}

impl RawViewer {
    async fn connect(url: &str, room: &str, hello: &str) -> RawViewer {
        let socket = format!("{}/ws/{room}/view", url.replace("http", "ws"));
        let (mut ws, _) = within("connect", tokio_tungstenite::connect_async(socket)).await.unwrap();
        ws.send(Message::text(hello)).await.unwrap();
        let mut viewer = RawViewer { ws, packets: 0 };
        match viewer.next().await {
            Message::Text(t) => assert!(t.starts_with(r#"{"type":"room""#), "expected the room, found {t}"),
            other => panic!("expected the room message, found {other:?}"),
        }
        viewer
    }

    /// The next message that is not a ping or pong. The server pings every 15 s, within
    /// `common::PATIENCE`: counting pings as messages would let a wait for an image that never comes
    /// run forever.
    async fn next(&mut self) -> Message {
        within("a message", async {
            loop {
                match self.ws.next().await.expect("the socket is open").unwrap() {
                    Message::Ping(_) | Message::Pong(_) => {}
                    other => return other,
                }
            }
        })
        .await
    }

    /// The next image, counting the packets and skipping control messages on the way.
    async fn image(&mut self) -> Image {
        loop {
            match self.next().await {
                Message::Binary(b) => match split_image_frame(&b).unwrap() {
                    Some((header, bytes)) => return Image { header, bytes: bytes.to_vec() },
                    None => self.packets += 1,
                },
                Message::Text(t) => assert!(!t.contains(r#""type":"error""#), "{t}"),
                Message::Close(c) => panic!("closed: {c:?}"),
                _ => {}
            }
        }
    }

    /// Images until one of frame `number` (or later), which it returns.
    async fn image_of(&mut self, number: u32) -> Image {
        loop {
            let image = self.image().await;
            if image.header.frame >= number {
                return image;
            }
        }
    }

    async fn close(mut self) {
        let _ = self.ws.close(None).await;
        let _ = tokio::time::timeout(Duration::from_secs(2), async { while self.ws.next().await.is_some() {} }).await;
    }
}

fn own_stream(client: &ParticipantClient) -> u32 {
    match &client.joined {
        Event::Room { you: Some(id), .. } => *id,
        other => panic!("expected the room message with our stream, found {other:?}"),
    }
}

fn neutral(n: u32) -> FapFrame {
    FapFrame { number: n, time_us: u64::from(n) * 40_000, ..FapFrame::default() }
}

/// Frame `n` of a smile growing with `step` (lip corners, cheeks: the mouth moves and the
/// dimple PERIs show).
fn smile(n: u32, step: i32) -> FapFrame {
    let mut f = neutral(n);
    for (fap, v) in [(41, 80), (42, 80), (53, 60), (54, 60), (59, 110), (60, 110)] {
        f.set(fap, v * step / 4);
    }
    f
}

/// Frame `n` of a frown growing with `step` 1..=5 (brows down and together: the glabella PERI
/// shows). Step 5 reaches the glabella's Fmax (80), so every step is a new strength and a new
/// patch: a frame past Fmax would change nothing, and a wait for its patch would never end.
fn frown(n: u32, step: i32) -> FapFrame {
    let mut f = neutral(n);
    for (fap, v) in [(31, -80), (32, -80), (37, 80), (38, 80)] {
        f.set(fap, v * step / 5);
    }
    f
}

fn mean_difference(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| f64::from(x.abs_diff(*y))).sum::<f64>() / a.len() as f64
}

/// Two `frame` viewers with the same settings share one renderer and get identical bytes; the
/// images decode at the asked size and change as the FAPs do; another size is another renderer.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frame_viewers_share_rendered_images_that_follow_the_faps() {
    let server = TestServer::start().await;
    let room = create_room(&server.url, Some("frames"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "frames", "ada", &room.token, None, FPS).await.unwrap();
    let ada_id = own_stream(&ada);
    let hello = r#"{"type":"hello","mode":"frame","size":64}"#;
    let mut a = RawViewer::connect(&server.url, "frames", hello).await;
    let mut b = RawViewer::connect(&server.url, "frames", hello).await;
    for n in 0..5 {
        ada.send_frame(&neutral(n)).await.unwrap();
    }
    let (a4, b4) = (a.image_of(4).await, b.image_of(4).await);
    assert_eq!(a4.header.frame, 4, "the last frame sent is always drawn");
    assert_eq!((a4.header.stream, a4.header.kind, a4.header.format), (ada_id, ImageKind::Frame, ImageFormat::Jpeg));
    assert_eq!(a4.header.rect, [0, 0, 64, 64]);
    assert_eq!(a4.bytes, b4.bytes, "rendered once: the same bytes for both");
    assert_eq!(server.renderers(), 1, "one renderer for one stream and setting");
    let still = a4.decode();
    assert_eq!(still.dimensions(), (64, 64));
    for (n, step) in (5..10).zip(1..) {
        ada.send_frame(&smile(n, step)).await.unwrap();
    }
    let (a9, b9) = (a.image_of(9).await, b.image_of(9).await);
    assert_eq!((a9.header.frame, b9.header.frame), (9, 9));
    assert_eq!(a9.bytes, b9.bytes);
    let smiling = a9.decode();
    let moved = mean_difference(still.as_raw(), smiling.as_raw());
    assert!(moved > 0.5, "the smile shows in the frame (mean difference {moved:.2})");
    // Nine frames and two joins, drawn once for both viewers: never one draw per viewer and frame.
    assert!(server.rendered() <= 12, "{} frames drawn", server.rendered());
    // Another setting is another renderer; WebP decodes too.
    let mut c =
        RawViewer::connect(&server.url, "frames", r#"{"type":"hello","mode":"frame","size":32,"format":"webp"}"#).await;
    let c9 = c.image_of(9).await;
    assert_eq!((c9.header.format, c9.decode().dimensions()), (ImageFormat::Webp, (32, 32)));
    assert_eq!(server.renderers(), 2);
    for v in [a, b, c] {
        v.close().await;
    }
    ada.close().await;
    until("the renderers stop", || server.renderers() == 0).await;
    server.stop().await;
}

/// A `texture` viewer gets the stream's packets, the whole composed texture once, then only the
/// rectangles that change, at their places; applying them changes the texture where the PERI is.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_texture_viewer_gets_the_texture_then_changed_rectangles() {
    let server = TestServer::start().await;
    let room = create_room(&server.url, Some("textures"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "textures", "ada", &room.token, None, FPS).await.unwrap();
    let ada_id = own_stream(&ada);
    let mut v =
        RawViewer::connect(&server.url, "textures", r#"{"type":"hello","mode":"texture","format":"png"}"#).await;
    for n in 0..5 {
        ada.send_frame(&neutral(n)).await.unwrap();
    }
    let key = v.image().await;
    assert_eq!((key.header.stream, key.header.kind), (ada_id, ImageKind::TextureKey));
    let mut texture = key.decode();
    let (w, h) = texture.dimensions();
    assert_eq!(key.header.rect, [0, 0, w as u16, h as u16]);
    let before = texture.clone();
    for (n, step) in (5..10).zip(1..) {
        ada.send_frame(&frown(n, step)).await.unwrap();
    }
    let mut patched = 0;
    within("the patches up to frame 9", async {
        loop {
            let patch = v.image().await;
            assert_eq!(patch.header.kind, ImageKind::TexturePatch, "{:?}", patch.header);
            assert!(patch.header.frame >= 5, "a neutral frame changes nothing: {:?}", patch.header);
            let [x, y, pw, ph] = patch.header.rect.map(u32::from);
            assert!(x + pw <= w && y + ph <= h, "{:?} inside {w}x{h}", patch.header.rect);
            let pixels = patch.decode();
            assert_eq!(pixels.dimensions(), (pw, ph));
            image::imageops::replace(&mut texture, &pixels, i64::from(x), i64::from(y));
            patched += 1;
            if patch.header.frame == 9 {
                break;
            }
        }
    })
    .await;
    let changed = mean_difference(before.as_raw(), texture.as_raw());
    assert!(changed > 0.0, "the frown's PERI changed the texture ({patched} patches)");
    assert!(v.packets >= 1, "the stream's packets come beside the images, for geometry");
    assert!(server.composed() >= 2);
    v.close().await;
    ada.close().await;
    server.stop().await;
}

async fn metric(url: &str, name: &str) -> u64 {
    let (status, text) = request(url, "GET", "/metrics", "").await.unwrap();
    assert_eq!(status, 200);
    let line = text.lines().find(|l| l.split(' ').next() == Some(name)).unwrap_or_else(|| panic!("{name} in {text}"));
    line.rsplit(' ').next().unwrap().parse().unwrap()
}

async fn relay(ada: &mut ParticipantClient, fap: &mut ViewerClient, frames: std::ops::Range<u32>) {
    let last = frames.end - 1;
    for n in frames {
        ada.send_frame(&smile(n, (n % 5) as i32)).await.unwrap();
    }
    within("the fap viewer has them", async {
        loop {
            if let Some(Event::Frame { frame, .. }) = fap.next_event().await
                && frame.number == last
            {
                break;
            }
        }
    })
    .await;
}

/// Nothing is drawn while nobody watches a rendered mode, and drawing stops when the last
/// rendered viewer leaves (`facecast_frames_rendered_total` in `/metrics`).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nothing_renders_while_nobody_watches() {
    let server = TestServer::start().await;
    let room = create_room(&server.url, Some("idle"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "idle", "ada", &room.token, None, FPS).await.unwrap();
    let mut fap = ViewerClient::connect(&server.url, "idle", None).await.unwrap();
    relay(&mut ada, &mut fap, 0..10).await;
    assert_eq!(metric(&server.url, "facecast_frames_rendered_total").await, 0);
    assert_eq!(metric(&server.url, "facecast_textures_composed_total").await, 0);
    assert_eq!(metric(&server.url, "facecast_renderers").await, 0);
    let mut watcher = RawViewer::connect(&server.url, "idle", r#"{"type":"hello","mode":"frame","size":32}"#).await;
    assert_eq!(watcher.image().await.header.frame, 9, "a new viewer sees the current state at once");
    assert!(metric(&server.url, "facecast_frames_rendered_total").await >= 1);
    watcher.close().await;
    until("the renderer stops", || server.renderers() == 0).await;
    let drawn = server.rendered();
    relay(&mut ada, &mut fap, 10..30).await;
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(metric(&server.url, "facecast_frames_rendered_total").await, drawn, "nobody watches: no drawing");
    ada.close().await;
    fap.close().await;
    server.stop().await;
}

/// A `frame` viewer that stops reading, at a size that draws slowly, delays neither the
/// publisher nor a `fap` viewer: every frame reaches the fap viewer promptly, the renderer skips
/// to the latest frame instead of queueing, and the stalled viewer's queue stays bounded.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_frame_viewer_delays_no_fap_viewer() {
    let server = TestServer::start().await;
    let room = create_room(&server.url, Some("slow"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "slow", "ada", &room.token, None, FPS).await.unwrap();
    let mut fap = ViewerClient::connect(&server.url, "slow", None).await.unwrap();
    // Asks for 512² at 30 fps, then never reads again.
    let stalled =
        RawViewer::connect(&server.url, "slow", r#"{"type":"hello","mode":"frame","size":512,"fps":30}"#).await;
    ada.send_frame(&neutral(0)).await.unwrap();
    until("the renderer draws", || server.rendered() >= 1).await;
    let count = 100u32;
    let mut delays = Vec::new();
    for n in 1..=count {
        let sent = Instant::now();
        ada.send_frame(&smile(n, (n % 5) as i32)).await.unwrap();
        loop {
            match within("the fap viewer's frame", fap.next_event()).await {
                Some(Event::Frame { frame, .. }) if frame.number == n => break,
                Some(Event::Frame { .. }) => {}
                Some(Event::Error { message, .. }) => panic!("{message}"),
                _ => {}
            }
        }
        delays.push(sent.elapsed());
    }
    delays.sort();
    let (median, worst) = (delays[delays.len() / 2], delays[delays.len() - 1]);
    let drawn = server.rendered();
    eprintln!("fap viewer: median {median:?}, worst {worst:?} for {count} frames; the renderer drew {drawn}");
    // Behind the renderer, every frame would wait for a 512² draw (tens of ms in a debug build):
    // the median shows it. The worst is bounded loosely, for a busy machine's scheduling stalls.
    assert!(median < Duration::from_millis(100), "the median fap frame took {median:?}");
    assert!(worst < Duration::from_secs(3), "a fap frame took {worst:?}");
    assert!(drawn < u64::from(count), "the renderer skips to the latest frame ({drawn} drawn)");
    stalled.close().await;
    ada.close().await;
    fap.close().await;
    server.stop().await;
}

/// A viewer asking for what the server does not offer is told which field, and closed with 1008.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_mode_or_size_is_refused_naming_the_field() {
    let server = TestServer::start().await;
    create_room(&server.url, Some("strict"), false).await.unwrap();
    for (hello, field) in [
        (r#"{"type":"hello","mode":"movie"}"#, "'mode'"),
        (r#"{"type":"hello","mode":"frame","size":100000}"#, "'size'"),
        (r#"{"type":"hello","mode":"frame","fps":1000}"#, "'fps'"),
        (r#"{"type":"hello","mode":"texture","format":"bmp"}"#, "'format'"),
    ] {
        let socket = format!("{}/ws/strict/view", server.url.replace("http", "ws"));
        let (mut ws, _) = tokio_tungstenite::connect_async(socket).await.unwrap();
        ws.send(Message::text(hello)).await.unwrap();
        let Some(Ok(Message::Text(error))) = within("the error", ws.next()).await else { panic!("an error first") };
        assert!(error.contains(r#""code":"bad_mode""#) && error.contains(field), "{hello}: {error}");
        match within("the close", ws.next()).await {
            Some(Ok(Message::Close(Some(frame)))) => assert_eq!(u16::from(frame.code), 1008, "{hello}"),
            other => panic!("{hello}: expected a close, found {other:?}"),
        }
    }
    server.stop().await;
}

/// A plain HTTP GET: the status and the body's bytes.
async fn get_bytes(url: &str, path: &str) -> (u16, Vec<u8>) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let addr = url.trim_start_matches("http://");
    let mut tcp = TcpStream::connect(addr).await.unwrap();
    let head = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    tcp.write_all(head.as_bytes()).await.unwrap();
    let mut raw = Vec::new();
    within("the response", tcp.read_to_end(&mut raw)).await.unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").expect("a header");
    let status_line = String::from_utf8_lossy(&raw[..split]).lines().next().unwrap().to_owned();
    let status = status_line.split(' ').nth(1).unwrap().parse().unwrap();
    let head = String::from_utf8_lossy(&raw[..split]).to_ascii_lowercase();
    assert!(!head.contains("transfer-encoding: chunked"), "a sized body: {head}");
    (status, raw[split + 4..].to_vec())
}

/// The face models' assets: a summary, the deformation basis as `docs/basis-format.md` bytes
/// (the very basis the engine makes), the mesh, and the texture as a JPEG of its size.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_model_assets_are_served_in_binary() {
    let server = TestServer::start().await;
    let face = synthetic_face();
    let (status, list) = request(&server.url, "GET", "/api/models", "").await.unwrap();
    assert_eq!(status, 200);
    let list: serde_json::Value = serde_json::from_str(&list).unwrap();
    assert_eq!(list[0]["model"], "default");
    assert_eq!(list[0]["positions"], face.model.mesh.positions.len());
    assert_eq!(list[0]["peris"].as_array().unwrap().len(), face.peris.len());
    let animates: Vec<u8> = face.animates.iter().filter(|&n| n >= 3).collect();
    assert_eq!(list[0]["animates"], serde_json::json!(animates), "the FAPs the face animates");
    assert_eq!(list[0]["assets"]["basis"], "/api/models/default/basis");
    // The engine's camera, so that a browser frames the face as `facecast render` does.
    let camera = peri_engine::Player::framing(&face);
    let sent = &list[0]["camera"];
    let close = |v: &serde_json::Value, x: f32| (v.as_f64().unwrap() as f32 - x).abs() < 1e-5;
    for (k, c) in camera.target.to_array().into_iter().enumerate() {
        assert!(close(&sent["centre"][k], c), "centre {k}: {sent}");
    }
    assert!(close(&sent["distance"], camera.eye.distance(camera.target)), "{sent}");
    assert!(close(&sent["fov"], camera.fov_y), "{sent}");
    let (status, basis) = get_bytes(&server.url, "/api/models/default/basis").await;
    assert_eq!(status, 200);
    assert_eq!(peri_engine::DeformationBasis::from_bytes(&basis).unwrap(), face.basis().unwrap());
    let (status, mesh) = get_bytes(&server.url, "/api/models/default/mesh").await;
    assert_eq!(status, 200);
    assert_eq!(&mesh[..6], b"FCMS\x01\x00");
    let positions = u32::from_le_bytes(mesh[8..12].try_into().unwrap()) as usize;
    assert_eq!(positions, face.model.mesh.positions.len());
    let m = &face.model.mesh;
    assert_eq!(mesh.len(), 8 + 12 + 12 * (m.positions.len() + m.vertices.len() + m.triangles.len()));
    let (status, texture) = get_bytes(&server.url, "/api/models/default/texture").await;
    assert_eq!(status, 200);
    let decoded = image::load_from_memory_with_format(&texture, image::ImageFormat::Jpeg).unwrap();
    assert_eq!((decoded.width(), decoded.height()), (face.texture.width(), face.texture.height()));
    // Each PERI's ratio images, as the face folder stores them (16-bit grey PNG of log ratios).
    for (i, p) in face.peris.iter().enumerate() {
        let listed = &list[0]["peris"][i];
        assert_eq!(listed["name"], p.peri.name.as_str());
        let (status, png) = get_bytes(&server.url, listed["front"].as_str().unwrap()).await;
        assert_eq!(status, 200);
        assert_eq!(peri_engine::face::ratio_png::decode(&png).unwrap(), p.peri.front);
        assert_eq!(listed["side"].is_string(), p.peri.side.is_some());
    }
    for path in [
        "/api/models/nobody",
        "/api/models/nobody/basis",
        "/api/models/default/hair",
        "/api/models/default/peris/nothing/front",
        "/api/models/default/peris/glabella/top",
    ] {
        assert_eq!(get_bytes(&server.url, path).await.0, 404, "{path}");
    }
    server.stop().await;
}

/// A `frame` viewer's `fps` paces the renderer: a 25 fps stream watched at 5 fps is drawn about
/// five times a second, each time its newest frame.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_frame_viewer_gets_the_rate_it_asked_for() {
    let server = TestServer::start().await;
    let room = create_room(&server.url, Some("paced"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "paced", "ada", &room.token, None, FPS).await.unwrap();
    let mut v = RawViewer::connect(&server.url, "paced", r#"{"type":"hello","mode":"frame","size":32,"fps":5}"#).await;
    ada.send_frame(&neutral(0)).await.unwrap();
    assert_eq!(v.image().await.header.frame, 0);
    let start = Instant::now();
    let frames = 25u32;
    for n in 1..=frames {
        ada.send_frame(&smile(n, (n % 5) as i32)).await.unwrap();
        tokio::time::sleep_until((start + Duration::from_millis(40) * n).into()).await;
    }
    let mut numbers = Vec::new();
    while numbers.last() != Some(&frames) {
        numbers.push(v.image().await.header.frame);
    }
    let seconds = start.elapsed().as_secs_f64();
    // 5 a second over about a second, give or take the first and last and a busy machine's
    // stalls; far fewer than the 25 frames sent.
    assert!((2..=12).contains(&numbers.len()), "{} images in {seconds:.2} s: {numbers:?}", numbers.len());
    assert!(numbers.windows(2).all(|w| w[1] > w[0]), "rising, skipping: {numbers:?}");
    v.close().await;
    ada.close().await;
    server.stop().await;
}

/// `facecast view --mode frame|texture --out DIR` writes the images it received, which decode,
/// and the texture mode's frames beside them.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn facecast_view_writes_the_rendered_images() {
    let server = TestServer::start().await;
    let room = create_room(&server.url, Some("cli"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "cli", "ada", &room.token, None, FPS).await.unwrap();
    // Publish a changing smile in real time until the views are done.
    let (done_tx, mut done_rx) = tokio::sync::oneshot::channel::<()>();
    let publisher = tokio::spawn(async move {
        let mut n = 0u32;
        loop {
            ada.send_frame(&smile(n, (n % 8) as i32)).await.unwrap();
            n += 1;
            tokio::select! {
                _ = tokio::time::sleep(Duration::from_millis(40)) => {}
                _ = &mut done_rx => break,
            }
        }
        ada.close().await;
    });
    let view = |mode: &'static str, frames: &'static str, dir: PathBuf, url: String| {
        tokio::task::spawn_blocking(move || {
            std::process::Command::new(env!("CARGO_BIN_EXE_facecast"))
                .args(["view", "--url", &url, "--room", "cli", "--stream", "ada", "--mode", mode, "--size", "48"])
                .args(["--frames", frames, "--wait", "20", "--out", dir.to_str().unwrap()])
                .output()
                .unwrap()
        })
    };
    let base = std::env::temp_dir().join(format!("facecast-modes-{}", std::process::id()));
    let (frames_dir, texture_dir) = (base.join("frames"), base.join("texture"));
    let _ = std::fs::remove_dir_all(&base);
    let out = within("view --mode frame", view("frame", "3", frames_dir.clone(), server.url.clone())).await.unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut names: Vec<String> = std::fs::read_dir(&frames_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 3, "{names:?}");
    for name in &names {
        assert!(name.ends_with("-frame.jpg"), "{name}");
        let image = image::load_from_memory(&std::fs::read(frames_dir.join(name)).unwrap()).unwrap();
        assert_eq!((image.width(), image.height()), (48, 48), "{name}");
    }
    // Texture mode: size does not apply there, and is refused naming the field.
    let refused = within("view --mode texture --size", view("texture", "5", texture_dir.clone(), server.url.clone()))
        .await
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("size"), "{}", String::from_utf8_lossy(&refused.stderr));
    let url = server.url.clone();
    let dir = texture_dir.clone();
    let out = within(
        "view --mode texture",
        tokio::task::spawn_blocking(move || {
            std::process::Command::new(env!("CARGO_BIN_EXE_facecast"))
                .args(["view", "--url", &url, "--room", "cli", "--stream", "ada", "--mode", "texture"])
                .args(["--frames", "10", "--wait", "20", "--out", dir.to_str().unwrap()])
                .output()
                .unwrap()
        }),
    )
    .await
    .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let names: Vec<String> = std::fs::read_dir(&texture_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let key = names.iter().find(|n| n.ends_with("-key.jpg")).unwrap_or_else(|| panic!("no key image in {names:?}"));
    let texture = image::load_from_memory(&std::fs::read(texture_dir.join(key)).unwrap()).unwrap();
    let face = synthetic_face();
    assert_eq!((texture.width(), texture.height()), (face.texture.width(), face.texture.height()));
    let fap = std::fs::read_to_string(texture_dir.join("stream.fap")).unwrap();
    // At least the 10 frames asked for: more if the whole texture came later than the tenth.
    let header = fap.lines().next().unwrap_or_default();
    let count: usize = header.strip_prefix("2.1 ada 25 ").and_then(|n| n.trim().parse().ok()).unwrap_or(0);
    assert!(count >= 10, "{}", &fap[..fap.len().min(80)]);
    let _ = done_tx.send(());
    publisher.await.unwrap();
    let _ = std::fs::remove_dir_all(&base);
    server.stop().await;
}

/// At `max_renderers` a stream is refused with `render_unavailable`, once; when a renderer ends
/// the refused stream is tried again, and its images come.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stream_refused_at_the_renderer_cap_is_rendered_once_one_ends() {
    let limits = Limits { max_fps: 100_000, max_renderers: 1, ..Limits::default() };
    let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, limits, ..Config::default() };
    let server = Server::bind_with_faces(config, Faces::single("default", synthetic_face())).await.unwrap();
    let server = TestServer::run(server);
    let room = create_room(&server.url, Some("capped"), false).await.unwrap();
    let mut ada = ParticipantClient::connect(&server.url, "capped", "ada", &room.token, None, FPS).await.unwrap();
    let mut ben = ParticipantClient::connect(&server.url, "capped", "ben", &room.token, None, FPS).await.unwrap();
    for n in 0..3 {
        ada.send_frame(&neutral(n)).await.unwrap();
        ben.send_frame(&neutral(n)).await.unwrap();
    }
    let mut viewer = RawViewer::connect(&server.url, "capped", r#"{"type":"hello","mode":"frame","size":32}"#).await;
    // Stream 1 (ada) gets the one renderer; stream 2 (ben) is refused.
    let mut refusals = 0;
    let mut seen = Vec::new();
    while refusals == 0 || seen.is_empty() {
        match viewer.next().await {
            Message::Text(t) if t.contains("render_unavailable") => {
                assert!(t.contains("stream ben") && t.contains("most renderers (1)"), "{t}");
                refusals += 1;
            }
            Message::Binary(b) => seen.push(split_image_frame(&b).unwrap().expect("an image").0.stream),
            _ => {}
        }
    }
    assert!(seen.iter().all(|&s| s == 1), "only ada is drawn: {seen:?}");
    ada.close().await;
    // Ada's renderer ends; ben's stream is tried again and drawn, without a second refusal.
    ben.send_frame(&neutral(3)).await.unwrap();
    loop {
        match viewer.next().await {
            Message::Text(t) => assert!(!t.contains("render_unavailable"), "refused again: {t}"),
            Message::Binary(b) if split_image_frame(&b).unwrap().expect("an image").0.stream == 2 => break,
            _ => {}
        }
    }
    ben.close().await;
    server.stop().await;
}
