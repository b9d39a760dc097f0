//! The test vectors the browser viewer's decoders are checked on (`clients/web/test/`): stream
//! files the Rust codec writes, with the frames they decode to and the `.fap` text fap-codec
//! writes for those frames (the studio's writer must match it), and a deformation basis with the
//! positions the engine deforms it to. The vectors are committed; this test fails if the codec or
//! the engine now writes anything else (`FACECAST_BLESS=1 cargo test --test web_vectors` rewrites
//! them), so the JavaScript tests always run against what Rust does today. `protocol.json` is
//! written from facecast-protocol's types: the close and error codes, the hellos, the server's
//! messages and data frames read by the crate, for `js/protocol.js` and `js/wire.js`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use facecast_server::{CLIP_FRAMES, Clip, DEMO_PARTICIPANTS};
use fap_codec::text::{FapHeader, ParseOptions, WriteOptions, parse};
use fap_codec::wire::{MAGIC, WireEncoder, WireOptions, is_key_packet, put_varint};
use fap_codec::{Expression, FapFrame, FrameRate, Viseme};

fn vectors_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("clients/web/test/vectors")
}

/// A `.fcs` file of `frames` and the JSON of what each packet decodes to (by the Rust decoder: for
/// lossless vectors that is the frame itself, which is checked; for quantised ones the values as
/// quantised).
fn stream_vector(name: &str, fps: FrameRate, frames: &[FapFrame], options: WireOptions) -> (Vec<u8>, String) {
    let mut enc = WireEncoder::new(fps, options).unwrap();
    let mut dec = fap_codec::wire::WireDecoder::new();
    let mut file = MAGIC.to_vec();
    put_varint(&mut file, name.len() as u64);
    file.extend_from_slice(name.as_bytes());
    let mut lines = Vec::new();
    for frame in frames {
        let packet = enc.encode(frame).unwrap();
        put_varint(&mut file, packet.len() as u64);
        file.extend_from_slice(&packet);
        let decoded = dec.decode(&packet).unwrap();
        if options.quant == 0 {
            let mut f = *frame;
            f.normalize();
            assert_eq!(decoded, f, "{name}: frame {} is lossless", frame.number);
        }
        lines.push(frame_json(&decoded, is_key_packet(&packet)));
    }
    let json =
        format!("{{\"name\":{},\"frames\":[\n{}\n]}}\n", serde_json::to_string(name).unwrap(), lines.join(",\n"));
    (file, json)
}

fn frame_json(f: &FapFrame, key: bool) -> String {
    let mask: Vec<u8> = f.mask.iter().collect();
    let values: Vec<i32> = mask.iter().filter(|&&n| n >= 3).map(|&n| f.values[usize::from(n) - 1]).collect();
    let mut s = format!(
        "{{\"number\":{},\"time_us\":{},\"key\":{key},\"mask\":{},\"values\":{}",
        f.number,
        f.time_us,
        serde_json::to_string(&mask).unwrap(),
        serde_json::to_string(&values).unwrap()
    );
    if f.mask.contains(1) {
        let v = f.viseme;
        write!(s, ",\"viseme\":[{},{},{},{}]", v.select1, v.select2, v.blend, u8::from(v.def)).unwrap();
    }
    if f.mask.contains(2) {
        let e = f.expression;
        let fields = [e.select1, e.intensity1, e.select2, e.intensity2, u8::from(e.init_face), u8::from(e.def)];
        write!(s, ",\"expression\":{}", serde_json::to_string(&fields).unwrap()).unwrap();
    }
    s.push('}');
    s
}

fn fixture(name: &str) -> (FrameRate, Vec<FapFrame>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name);
    let file = parse(&std::fs::read(&path).unwrap(), &ParseOptions::default()).unwrap();
    (file.header.fps, file.frames)
}

/// Every FAP group, masks that change every few frames, visemes and expressions that change,
/// frame numbers that jump and times off the frame clock: what the demo clips do not exercise.
fn every_group() -> Vec<FapFrame> {
    (0..120u32)
        .map(|k| {
            let mut f = FapFrame {
                number: k * 3 + u32::from(k % 17 == 5),
                time_us: u64::from(k) * 80_000 + u64::from(k % 11 == 3) * 1234,
                ..FapFrame::default()
            };
            let phase = k / 7;
            for n in 3..=68u8 {
                if ((u32::from(n) * 31 + phase * 17) ^ phase) % 3 != 0 {
                    let wave = (f64::from(k) * 0.3 + f64::from(n)).sin();
                    let limit = f64::from(fap_codec::fap_info(n).map_or(100, |i| i.quant_step) * 40);
                    f.set(n, (wave * limit).round() as i32);
                }
            }
            if phase % 2 == 0 {
                f.mask.set(1, true);
                f.viseme = Viseme {
                    select1: (k % 15) as u8,
                    select2: (phase % 15) as u8,
                    blend: (k % 64) as u8,
                    def: k % 2 == 0,
                };
            }
            if phase % 3 != 1 {
                f.mask.set(2, true);
                f.expression = Expression {
                    select1: (phase % 7) as u8,
                    intensity1: (k * 5 % 64) as u8,
                    select2: (k % 7) as u8,
                    intensity2: 63 - (k % 64) as u8,
                    init_face: k % 3 == 0,
                    def: k % 5 == 0,
                };
            }
            f
        })
        .collect()
}

/// The stream vectors: name → (.fcs bytes, expected frames as JSON).
fn stream_vectors() -> Vec<(String, Vec<u8>, String)> {
    let fps25 = FrameRate::per_second(25);
    let keyed = WireOptions { quant: 0, key_interval: 64 };
    let mut out = Vec::new();
    let mut push = |name: &str, (bytes, json): (Vec<u8>, String)| out.push((name.to_owned(), bytes, json));
    // docs/wire-format.md §5.
    let mut a = FapFrame::default();
    a.set(3, 120);
    a.set(6, -40);
    a.set(7, -40);
    let mut b = FapFrame { number: 1, time_us: 40_000, ..FapFrame::default() };
    b.set(3, 124);
    b.set(6, -44);
    b.set(7, -44);
    push("worked-example", stream_vector("worked-example", fps25, &[a, b], WireOptions::default()));
    for (name, clip) in DEMO_PARTICIPANTS {
        let frames: Vec<FapFrame> = (0..CLIP_FRAMES).map(|n| clip_frame(clip, n)).collect();
        push(&format!("demo-{name}"), stream_vector(&format!("demo/{name}"), fps25, &frames, keyed));
    }
    let (fps, frames) = fixture("golden.fap");
    push("golden-q4", stream_vector("golden", fps, &frames, WireOptions { quant: 4, key_interval: 3 }));
    let (fps, frames) = fixture("raised-brows.fap");
    push("raised-brows", stream_vector("raised-brows", fps, &frames[..100], keyed));
    let groups = every_group();
    push("every-group", stream_vector("every-group", fps25, &groups, WireOptions { quant: 0, key_interval: 40 }));
    push("every-group-q2", stream_vector("every-group", fps25, &groups, WireOptions { quant: 2, key_interval: 50 }));
    out
}

fn clip_frame(clip: Clip, n: u32) -> FapFrame {
    let mut f = clip.frame(n);
    f.normalize();
    f
}

/// The deformation vector: the synthetic face's basis, its rest positions, frames that reach
/// every stage of docs/basis-format.md §4, and the positions `deform()` gives for each.
fn deform_vector() -> (Vec<u8>, String) {
    let (model, rig) = peri_engine::model::synthetic::flat_face(8);
    let basis = peri_engine::DeformationBasis::new(&model, &Default::default(), &rig).unwrap();
    let rest = &model.mesh.positions;
    let mut frames = Vec::new();
    let mut smile = FapFrame::default();
    // 4 and 51, 12 and 59 share the lips; 53 has no partner here, and 54's partner 7 is carried at 0.
    for (n, v) in [(4u8, -80), (5, 60), (12, 150), (13, 140), (31, 200), (32, 180), (51, -60), (53, 90), (59, 120)] {
        smile.set(n, v);
    }
    for (n, v) in [(7u8, 0), (54, 70)] {
        smile.set(n, v);
    }
    frames.push(smile);
    let mut rig_frame = FapFrame::default();
    for (n, v) in [(3u8, 400), (23, 20_000), (24, -15_000), (25, 8000), (26, -9000), (29, 300), (30, -200)] {
        rig_frame.set(n, v);
    }
    for (n, v) in [(43u8, 100), (44, 80), (45, -60), (46, 50), (47, 30_000), (48, 12_000), (49, -20_000), (50, 7000)] {
        rig_frame.set(n, v);
    }
    frames.push(rig_frame);
    let mut high = FapFrame::default();
    high.mask.set(1, true);
    high.viseme = Viseme { select1: 10, select2: 14, blend: 21, def: false };
    high.mask.set(2, true);
    high.expression = Expression { select1: 6, intensity1: 40, select2: 1, intensity2: 50, ..Expression::default() };
    high.set(3, 20);
    high.set(31, -30);
    frames.push(high);
    let floats = |ps: &[glam::Vec3]| {
        let list: Vec<String> = ps.iter().flat_map(|p| [p.x, p.y, p.z]).map(|c| format!("{c:?}")).collect();
        format!("[{}]", list.join(","))
    };
    let mut json = format!("{{\"rest\":{},\"frames\":[\n", floats(rest));
    let mut out = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        basis.deform(rest, f, &mut out);
        let sep = if i + 1 == frames.len() { "" } else { "," };
        writeln!(json, "{{\"frame\":{},\"positions\":{}}}{sep}", frame_json(f, true), floats(&out)).unwrap();
    }
    json.push_str("]}\n");
    (basis.to_bytes(), json)
}

/// The james face's ratio PNGs (16-bit grey, every PNG row filter) with checksums of the logs the
/// engine reads from them: the JavaScript PNG decoder must read the same.
fn ratio_png_vector() -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/james/peris");
    let mut names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    let entries: Vec<String> = names
        .iter()
        .filter(|n| n.ends_with(".png"))
        .map(|name| {
            let ratio = peri_engine::face::ratio_png::decode(&std::fs::read(dir.join(name)).unwrap()).unwrap();
            let logs = ratio.logs();
            let sum: i64 = logs.iter().map(|&l| i64::from(l)).sum();
            let weighted: i64 = logs.iter().enumerate().map(|(i, &l)| (i as i64 % 9973) * i64::from(l)).sum();
            format!(
                "{{\"file\":\"assets/faces/james/peris/{name}\",\"width\":{},\"height\":{},\"sum\":{sum},\"weighted\":{weighted},\"min\":{},\"max\":{}}}",
                ratio.width(),
                ratio.height(),
                logs.iter().min().unwrap(),
                logs.iter().max().unwrap()
            )
        })
        .collect();
    format!("[\n{}\n]\n", entries.join(",\n"))
}

/// face-capture's ARKit mapping on poses that reach every part of it: each blendshape alone at
/// full weight, weights out of range, pseudo-random blends, with and without head and eye
/// angles. The table is what `GET /api/arkit` serves; `clients/web/js/arkit.js` must map each
/// pose to exactly these values.
fn arkit_vector() -> String {
    use face_capture::arkit::mapping;
    use face_capture::{ArkitPose, Blendshape, Rotation};
    let mut poses = Vec::new();
    for shape in Blendshape::ALL {
        let mut pose = ArkitPose::NEUTRAL;
        pose.set(shape, 1.0);
        poses.push(pose);
    }
    let mut over = ArkitPose::NEUTRAL;
    over.set(Blendshape::JawOpen, 1.5);
    over.set(Blendshape::MouthSmileLeft, -0.25);
    poses.push(over);
    // A small xorshift: the same poses on every machine.
    let mut state = 0x9e37_79b9_u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state >> 8) as f32 / (1 << 24) as f32
    };
    for i in 0..24 {
        let mut pose = ArkitPose::NEUTRAL;
        for shape in Blendshape::ALL {
            let w = next();
            pose.set(shape, if w < 0.5 { 0.0 } else { (w - 0.5) * 2.0 });
        }
        let mut angle = || Rotation { yaw: next() - 0.5, pitch: (next() - 0.5) * 0.6, roll: (next() - 0.5) * 0.3 };
        if i % 2 == 0 {
            pose.head = Some(angle());
        }
        if i % 3 == 0 {
            pose.left_eye = Some(angle());
            pose.right_eye = Some(angle());
        }
        poses.push(pose);
    }
    let rotation = |r: Option<Rotation>| match r {
        Some(r) => serde_json::json!({"yaw": r.yaw, "pitch": r.pitch, "roll": r.roll}),
        None => serde_json::Value::Null,
    };
    let cases: Vec<String> = poses
        .iter()
        .map(|pose| {
            let frame = mapping::frame(pose, 0, 0);
            let mask: Vec<u8> = frame.mask.iter().collect();
            let values: Vec<i32> = mask.iter().map(|&n| frame.values[usize::from(n) - 1]).collect();
            let pose_json = serde_json::json!({
                "weights": pose.weights.to_vec(),
                "head": rotation(pose.head),
                "leftEye": rotation(pose.left_eye),
                "rightEye": rotation(pose.right_eye),
            });
            serde_json::json!({"pose": pose_json, "mask": mask, "values": values}).to_string()
        })
        .collect();
    format!("{{\"table\":{},\n\"cases\":[\n{}\n]}}\n", facecast_server::arkit_table_json(), cases.join(",\n"))
}

/// The protocol vector: what facecast-protocol declares and how it reads data frames.
fn protocol_vector() -> String {
    use facecast_protocol::{
        CLOSE_GOING_AWAY, CLOSE_INTERNAL, CLOSE_NORMAL, CLOSE_POLICY, CLOSE_TOO_BIG, CLOSE_TRY_AGAIN_LATER,
        ClientMessage, DataFrame, ErrorCode, Hello, ImageFormat, ImageHeader, ImageKind, ServerMessage, StreamInfo,
        ViewMode, data_frame, image_frame, parse_data_frame,
    };
    use serde_json::json;
    let close = json!({
        "NORMAL": CLOSE_NORMAL, "GOING_AWAY": CLOSE_GOING_AWAY, "POLICY": CLOSE_POLICY,
        "TOO_BIG": CLOSE_TOO_BIG, "INTERNAL": CLOSE_INTERNAL, "TRY_AGAIN_LATER": CLOSE_TRY_AGAIN_LATER,
    });
    let errors: Vec<_> = ErrorCode::ALL
        .iter()
        .map(|c| json!({"code": c.as_str(), "http": c.http_status(), "close": c.close_code()}))
        .collect();
    let formats: Vec<_> = ImageFormat::ALL
        .iter()
        .map(|f| json!({"name": f.as_str(), "code": f.code(), "type": f.media_type()}))
        .collect();
    let participant = |name: &str, token: &str, model: Option<&str>| {
        let json = Hello::participant(name, token, model).to_json();
        json!({"role": "participant", "args": {"name": name, "token": token, "model": model}, "json": json})
    };
    let viewer =
        |token: Option<&str>, mode: ViewMode, size: Option<u32>, fps: Option<u32>, format: Option<ImageFormat>| {
            let json = Hello::viewer(token, mode, size, fps, format).to_json();
            let args = json!({"token": token, "mode": mode.as_str(), "size": size, "fps": fps,
                          "format": format.map(ImageFormat::as_str)});
            json!({"role": "viewer", "args": args, "json": json})
        };
    let hellos = vec![
        participant("ada", "3f0c9a", None),
        participant("ben", "t", Some("default")),
        viewer(None, ViewMode::Fap, None, None, None),
        viewer(Some("9d1e"), ViewMode::Texture, None, None, Some(ImageFormat::Webp)),
        viewer(None, ViewMode::Frame, Some(512), Some(25), Some(ImageFormat::Png)),
    ];
    let fap_text: Vec<_> = ["2.1 scripted 25 2\n", "0 12\n\"quoted\" é"]
        .iter()
        .map(|t| json!({"text": t, "json": ClientMessage::FapText { text: (*t).to_owned() }.to_json()}))
        .collect();
    let ada = StreamInfo { stream: 1, name: "ada".into(), model: "default".into() };
    let server_messages: Vec<String> = [
        ServerMessage::Room { room: "stand".into(), you: Some(2), streams: vec![ada.clone()], viewers: 1 },
        ServerMessage::Joined(ada),
        ServerMessage::Left { stream: 1, name: "ada".into() },
        ServerMessage::Error { code: ErrorCode::BadFrame, message: "room stand, stream ada: x".into(), need_key: true },
        ServerMessage::error(ErrorCode::RenderUnavailable, "room stand: no face"),
    ]
    .iter()
    .map(ServerMessage::to_json)
    .collect();
    let key = [0xfc, 0x07, 0x99, 0xd4, 0xfa, 0, 0, 0x1b, 0x63, 0x76, 0xa8, 0x47, 0x7d, 0xba, 0xb5];
    let mut frames = vec![
        data_frame(1, &key),
        data_frame(1, &[0x10, 0x8c, 0x72]),
        data_frame(300, &[0x10]),
        data_frame(16_384, &[]),
        data_frame(u32::MAX, &[0x10, 0x8c, 0x72]),
        vec![0x81, 0x00, 0x10],
        vec![0xff, 0xff, 0xff, 0xff, 0x1f, 0x10],
        vec![0x80, 0x80, 0x80, 0x80, 0x80, 0x01],
        vec![0x80],
        vec![],
    ];
    for (i, kind) in ImageKind::ALL.into_iter().enumerate() {
        for format in ImageFormat::ALL {
            let header = ImageHeader { stream: 1 + 200 * i as u32, kind, format, frame: 300, rect: [10, 20, 64, 32] };
            frames.push(image_frame(&header, &[0x89, 0x50, i as u8]));
        }
    }
    let image = image_frame(
        &ImageHeader { stream: 1, kind: ImageKind::Frame, format: ImageFormat::Jpeg, frame: 7, rect: [0, 0, 16, 16] },
        &[],
    );
    frames.push(image[..10].to_vec());
    let mut bad_kind = image.clone();
    bad_kind[2] = 9;
    let mut bad_format = image.clone();
    bad_format[3] = 4;
    frames.extend([bad_kind, bad_format, vec![0, 0x80]]);
    let data_frames: Vec<_> = frames
        .iter()
        .map(|bytes| match parse_data_frame(bytes) {
            Ok(DataFrame::Packet { stream, packet }) => json!({"bytes": bytes, "stream": stream, "packet": packet}),
            Ok(DataFrame::Image { header, image }) => {
                let image = json!({"stream": header.stream, "kind": header.kind.as_str(), "format": header.format.code(),
                                   "frame": header.frame, "rect": header.rect, "image": image});
                json!({"bytes": bytes, "image": image})
            }
            Err(e) => json!({"bytes": bytes, "error": e.to_string()}),
        })
        .collect();
    let line = |v: &serde_json::Value| serde_json::to_string(v).unwrap();
    let list = |items: &[serde_json::Value]| items.iter().map(line).collect::<Vec<_>>().join(",\n");
    let modes: Vec<&str> = ViewMode::ALL.iter().map(|m| m.as_str()).collect();
    format!(
        "{{\"close\":{},\n\"errors\":[\n{}\n],\n\"view_modes\":{},\n\"image_formats\":{},\n\"hellos\":[\n{}\n],\n\
         \"fap_text\":[\n{}\n],\n\"server_messages\":{},\n\"data_frames\":[\n{}\n]}}\n",
        line(&close),
        list(&errors),
        line(&json!(modes)),
        line(&json!(formats)),
        list(&hellos),
        list(&fap_text),
        serde_json::to_string_pretty(&server_messages).unwrap(),
        list(&data_frames),
    )
}

/// The `.fap` text fap-codec writes for the frames a stream file decodes to (what the studio's
/// `fap-text.js` must write for the same frames).
fn fap_text(fcs: &[u8]) -> String {
    let file = fap_codec::wire::decode_file(fcs).unwrap();
    let header = FapHeader::new(&file.name, file.fps, file.frames.len() as u64);
    fap_codec::text::write(&header, &file.frames, &WriteOptions::default()).unwrap()
}

/// Compares `bytes` with the committed file (or writes it when blessing); the names that differ.
fn check(name: &str, bytes: &[u8], bless: bool) -> Option<String> {
    let path = vectors_dir().join(name);
    if bless {
        std::fs::create_dir_all(vectors_dir()).unwrap();
        std::fs::write(&path, bytes).unwrap();
        return None;
    }
    match std::fs::read(&path) {
        Ok(old) if old == bytes => None,
        Ok(_) => Some(format!("{name} differs")),
        Err(e) => Some(format!("{name}: {e}")),
    }
}

#[test]
fn the_committed_vectors_are_what_rust_writes_now() {
    let bless = std::env::var_os("FACECAST_BLESS").is_some();
    let mut wrong = Vec::new();
    let mut names = Vec::new();
    for (name, fcs, json) in stream_vectors() {
        wrong.extend(check(&format!("{name}.fcs"), &fcs, bless));
        wrong.extend(check(&format!("{name}.json"), json.as_bytes(), bless));
        wrong.extend(check(&format!("{name}.fap"), fap_text(&fcs).as_bytes(), bless));
        names.push(name);
    }
    let (basis, json) = deform_vector();
    wrong.extend(check("deform-synthetic.basis", &basis, bless));
    wrong.extend(check("deform-synthetic.json", json.as_bytes(), bless));
    wrong.extend(check("ratio-pngs.json", ratio_png_vector().as_bytes(), bless));
    wrong.extend(check("arkit.json", arkit_vector().as_bytes(), bless));
    wrong.extend(check("protocol.json", protocol_vector().as_bytes(), bless));
    assert!(
        wrong.is_empty(),
        "clients/web/test/vectors is not what the codec and engine write now: {}\n\
         (FACECAST_BLESS=1 cargo test --test web_vectors rewrites them; then run node --test clients/web/test/)",
        wrong.join(", ")
    );
    // Every stream vector is listed for the JavaScript tests.
    let list = serde_json::to_string(&names).unwrap() + "\n";
    assert_eq!(check("streams.json", list.as_bytes(), bless), None, "streams.json lists the vectors");
}

#[test]
fn the_vectors_reach_every_fap_group_key_and_delta_packets() {
    let vectors = stream_vectors();
    let (_, _, json) = vectors.iter().find(|(n, ..)| n == "every-group").unwrap();
    let doc: serde_json::Value = serde_json::from_str(json).unwrap();
    let frames = doc["frames"].as_array().unwrap();
    let mut seen = [false; 69];
    let mut masks = std::collections::BTreeSet::new();
    for f in frames {
        let mask: Vec<u64> = f["mask"].as_array().unwrap().iter().map(|n| n.as_u64().unwrap()).collect();
        mask.iter().for_each(|&n| seen[n as usize] = true);
        masks.insert(mask);
    }
    assert!(seen[1..].iter().all(|&s| s), "every FAP 1..=68 is in some mask");
    assert!(masks.len() > 10, "the mask changes");
    let keys = frames.iter().filter(|f| f["key"] == true).count();
    assert!(keys >= 3 && keys < frames.len() / 10, "{keys} key packets among deltas");
}
