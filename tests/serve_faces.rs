//! `facecast serve --face NAME=DIR`: a second face model beside the default one, served to viewers
//! (`/api/models`) and chosen by a participant's hello; bad `--face` arguments stop the server
//! before it listens, saying what is wrong.

use std::process::{Command, Stdio};

use facecast_client::ParticipantClient;
use facecast_client::http::{create_room, request};
use fap_codec::FrameRate;

mod common;
use common::{Child, served_url};

fn facecast() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facecast"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_face_is_served_and_chosen_by_name() {
    let synthetic = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/faces/synthetic");
    let mut child = Child(
        facecast()
            .args(["serve", "--bind", "127.0.0.1:0", "--no-demo", "--face"])
            .arg(format!("synth={synthetic}"))
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let url = served_url(&mut child).await;

    let (status, body) = request(&url, "GET", "/api/models", "").await.unwrap();
    assert_eq!(status, 200, "{body}");
    let models: Vec<serde_json::Value> = serde_json::from_str(&body).unwrap();
    let names: Vec<&str> = models.iter().map(|m| m["model"].as_str().unwrap()).collect();
    assert_eq!(names, ["default", "synth"]);
    let (status, body) = request(&url, "GET", "/api/models/synth/mesh", "").await.unwrap();
    assert_eq!(status, 200, "{body}");
    // A participant may choose it.
    let room = create_room(&url, Some("two-faces"), false).await.unwrap();
    let fps = FrameRate::per_second(25);
    let client = ParticipantClient::connect(&url, "two-faces", "ada", &room.token, Some("synth"), fps).await.unwrap();
    let (_, rooms) = request(&url, "GET", "/api/rooms", "").await.unwrap();
    assert!(rooms.contains(r#""name":"ada","model":"synth""#), "{rooms}");
    client.close().await;
}

#[test]
fn bad_face_arguments_stop_the_server_with_a_reason() {
    for (arg, says) in [
        ("nodir", "expected NAME=DIR, found 'nodir'"),
        ("a/b=assets", "model name 'a/b': expected 1 to 64 ASCII letters"),
        (
            "x=/no/such/folder",
            "--face x: /no/such/folder: expected a face folder (with face.json), found no such folder",
        ),
        ("default=assets/faces/synthetic", "'default' is the default model; use --model DIR"),
    ] {
        let out = facecast().args(["serve", "--bind", "127.0.0.1:0", "--no-demo", "--face", arg]).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{arg}: the server started");
        assert!(stderr.contains(says), "{arg}: {stderr}");
    }
}
