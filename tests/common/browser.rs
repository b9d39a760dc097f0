//! What the browser tests share: finding Chromium and node (or saying why they are skipped), and a
//! DevTools-protocol driver (`clients/web/e2e/*.mjs`) run as a child whose stdout lines the test
//! reads with a bound and whose last line is the JSON of what it measured.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, mpsc};
use std::time::Duration;

use facecast_server::{Config, Faces, Server};
use peri_engine::Face;

use super::TestServer;

/// How long a driver may take to print its next line.
const DRIVER_PATIENCE: Duration = Duration::from_secs(240);

/// The repository (the root package's folder).
pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Why the browser tests cannot run here, or `None` with the Chromium they use
/// (`$FACECAST_CHROMIUM`, else `/usr/bin/chromium`).
pub fn chromium_or_skip() -> Result<PathBuf, &'static str> {
    let path = std::env::var_os("FACECAST_CHROMIUM").map_or_else(|| PathBuf::from("/usr/bin/chromium"), PathBuf::from);
    if !path.is_file() {
        return Err("SKIPPED: chromium not found at /usr/bin/chromium or $FACECAST_CHROMIUM (install chromium)");
    }
    if !Command::new("node").arg("--version").output().is_ok_and(|o| o.status.success()) {
        return Err("SKIPPED: node not found (install nodejs to run the browser test)");
    }
    Ok(path)
}

/// A server on a loopback port with the committed james face (what the browser draws, loaded from
/// the repository), no demo room, and a public room `room`: the server, the face and the room's
/// join token.
pub async fn james_server(room: &str) -> (TestServer, Arc<Face>, String) {
    face_server("james", room).await
}

/// [`james_server`] with the committed face folder `assets/faces/NAME` as the default face.
pub async fn face_server(name: &str, room: &str) -> (TestServer, Arc<Face>, String) {
    let face = Arc::new(Face::load_dir(repo().join("assets/faces").join(name)).unwrap());
    let config = Config { bind: "127.0.0.1:0".parse().unwrap(), demo: false, ..Config::default() };
    let server =
        TestServer::run(Server::bind_with_faces(config, Faces::single("default", face.clone())).await.unwrap());
    let token = server.rooms.create(Some(room), false).unwrap().token.expose().to_owned();
    (server, face, token)
}

/// Where a browser test leaves its screenshots: `target/browser-artifacts/NAME`.
pub fn artifacts(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).parent().unwrap().join("browser-artifacts").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A running driver script; killed on drop unless its result was taken, so that a failing test
/// leaves no node or Chromium behind.
pub struct Driver {
    child: Option<std::process::Child>,
    lines: mpsc::Receiver<String>,
}

impl Drop for Driver {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Driver {
    /// Runs `node clients/web/e2e/SCRIPT ARGS…`, its stdin piped for answers.
    pub fn spawn(script: &str, args: &[&std::ffi::OsStr]) -> Driver {
        let mut child = Command::new("node")
            .arg(repo().join("clients/web/e2e").join(script))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("node runs");
        let (tx, lines) = mpsc::channel();
        let stdout = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Driver { child: Some(child), lines }
    }

    /// The next line it prints (a blocking wait: call it from `block_in_place`).
    pub fn next_line(&self, what: &str) -> String {
        self.lines.recv_timeout(DRIVER_PATIENCE).unwrap_or_else(|_| panic!("the driver did not print {what}"))
    }

    /// Answers on its stdin.
    pub fn answer(&mut self, text: &str) {
        use std::io::Write;
        let child = self.child.as_mut().expect("running");
        child.stdin.take().expect("answered once").write_all(text.as_bytes()).unwrap();
    }

    /// Waits for it to end; `line` is its result, which must be JSON without a `failure`.
    pub fn result(mut self, line: &str) -> serde_json::Value {
        let output = self.child.take().expect("running").wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        let result: serde_json::Value = serde_json::from_str(line.trim())
            .unwrap_or_else(|e| panic!("the driver's output is not JSON ({e}):\n{line}\n{stderr}"));
        assert!(result.get("failure").is_none(), "the driver failed: {}\n{stderr}", result["failure"]);
        result
    }
}
