//! What the server's end-to-end test files share: a real server on a loopback port, run in this
//! process until the test stops it, and bounded waits. Each file uses what it needs.
#![allow(dead_code)]

pub mod browser;
pub mod nats;

use std::sync::Arc;
use std::time::Duration;

use facecast_server::Server;
use tokio::sync::oneshot;

/// The most any single wait in these tests may take.
pub const PATIENCE: Duration = Duration::from_secs(20);

/// A bound server running on its own task.
pub struct TestServer {
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    pub rooms: Arc<facecast_server::Rooms>,
    pub metrics: Arc<facecast_server::Metrics>,
    stop: Option<oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

impl TestServer {
    /// Runs `server` until [`TestServer::stop`].
    pub fn run(server: Server) -> TestServer {
        let url = format!("http://{}", server.local_addr());
        let (rooms, metrics) = (server.rooms(), server.metrics());
        let (stop, stopped) = oneshot::channel::<()>();
        let task = tokio::spawn(async move {
            server
                .run(async move {
                    let _ = stopped.await;
                })
                .await
                .unwrap();
        });
        TestServer { url, rooms, metrics, stop: Some(stop), task }
    }

    /// Shuts the server down gracefully and waits for it.
    pub async fn stop(mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        tokio::time::timeout(PATIENCE, self.task).await.expect("server stops").unwrap();
    }
}

/// A child process killed when dropped, so that a failing test leaves no server or publisher
/// behind.
pub struct Child(pub std::process::Child);

impl Drop for Child {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The URL `facecast serve` (`child`, its stdout piped) prints first, once it listens. Its stdout
/// is read on to the end on a thread of its own: a closed pipe would end the server at its next
/// line of output.
pub async fn served_url(child: &mut Child) -> String {
    use std::io::BufRead;
    let stdout = child.0.stdout.take().expect("serve's stdout is piped");
    let (first_tx, first_rx) = oneshot::channel();
    std::thread::spawn(move || {
        let mut lines = std::io::BufReader::new(stdout).lines();
        let _ = first_tx.send(lines.next());
        for _ in lines {}
    });
    let line = within("the server's first line", first_rx).await.unwrap().expect("serve prints a line").unwrap();
    serve_url(&line)
}

/// The URL in `facecast serve`'s first line (`facecast serving on http://ADDR/ …`), without its
/// trailing slash.
pub fn serve_url(line: &str) -> String {
    line.split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("expected the server's URL, found '{line}'"))
        .trim_end_matches('/')
        .to_owned()
}

/// `f`, or a panic naming `what` after [`PATIENCE`].
pub async fn within<T>(what: &str, f: impl Future<Output = T>) -> T {
    tokio::time::timeout(PATIENCE, f).await.unwrap_or_else(|_| panic!("timed out: {what}"))
}
