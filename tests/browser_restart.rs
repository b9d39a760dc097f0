//! The browser viewer across a server restart, in headless Chromium: `facecast serve` with its
//! demo room, the room page opened by `clients/web/e2e/drive-restart.mjs`, the server stopped with
//! SIGTERM and a new one started on the same address 2 s later. The page must say why it lost the
//! connection (the server's close reason, a line that goes once it is back), keep trying with
//! back-off while nothing listens, come back by itself, and draw the new server's three faces,
//! moving. Screenshots go to `target/browser-artifacts/restart/`. Without Chromium or node the test
//! says SKIPPED and passes.

mod common;

use std::io::{BufRead, BufReader, Lines};
use std::process::{ChildStdout, Command, Stdio};

use common::browser::{Driver, artifacts, chromium_or_skip};
use common::{Child, serve_url};

/// How long no server listens between the old one's exit and the new one's start.
const DOWN_FOR: std::time::Duration = std::time::Duration::from_millis(2000);

/// `facecast serve --bind ADDR` with its demo room, and its printed URL once it listens.
fn serve(bind: &str) -> (Child, String, Lines<BufReader<ChildStdout>>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["serve", "--bind", bind])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().expect("serve prints its URL").unwrap();
    let url = serve_url(&first);
    (Child(child), url, lines)
}

#[test]
fn the_viewer_comes_back_by_itself_after_a_server_restart() {
    let chromium = match chromium_or_skip() {
        Ok(path) => path,
        Err(skipped) => return println!("{skipped}"),
    };
    let (mut first, url, _lines) = serve("127.0.0.1:0");
    let addr = url.trim_start_matches("http://").to_owned();
    let out = artifacts("restart");
    let driver = Driver::spawn("drive-restart.mjs", &[chromium.as_os_str(), url.as_ref(), out.as_os_str()]);
    let line = driver.next_line("RESTART");
    assert_eq!(line, "RESTART", "the driver did not see the demo's faces: {line}");
    // A graceful stop: every socket gets the close frame "server shutting down".
    let status = Command::new("kill").args(["-TERM", &first.0.id().to_string()]).status().unwrap();
    assert!(status.success());
    assert!(first.0.wait().unwrap().success(), "serve exits 0 on SIGTERM");
    // Down for a while, as a real restart is: the page's first tries fail and it backs off.
    std::thread::sleep(DOWN_FOR);
    let (_second, again, _lines) = serve(&addr);
    assert_eq!(again, url, "the new server listens where the old one did");

    let line = driver.next_line("its result");
    let result = driver.result(&line);
    println!("screenshots in {}", out.display());
    for key in ["before", "after", "statuses", "errors", "shownErrors", "down", "back"] {
        println!("{key}: {}", result[key]);
    }
    let demo = serde_json::json!(["ada", "ben", "cleo"]);
    assert_eq!(result["before"], demo);
    assert_eq!(result["after"], demo, "the new server's faces, drawn");
    let statuses: Vec<&str> = result["statuses"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    assert!(
        statuses.iter().any(|s| s.starts_with("disconnected: server shutting down; reconnecting in")),
        "the page says why it lost the connection: {statuses:?}"
    );
    // While nothing listens, tries fail and the wait grows (0.5 s, 1 s, 2 s… ± 25 %).
    let failed: Vec<&&str> =
        statuses.iter().filter(|s| s.starts_with("disconnected (the connection failed); reconnecting in")).collect();
    assert!(!failed.is_empty(), "tries while the server was down: {statuses:?}");
    assert!(failed[0].ends_with("(attempt 2)"), "{failed:?}");
    assert!(statuses.last().unwrap().starts_with("room demo: 3 face(s)"), "{statuses:?}");
    let errors = result["errors"].as_array().unwrap();
    assert!(
        errors.iter().any(|e| e == "the server closed the connection: server shutting down"),
        "the close reason is shown: {errors:?}"
    );
    assert!(errors.iter().all(|e| e.as_str().unwrap().contains("server shutting down")), "{errors:?}");
    assert_eq!(result["shownErrors"], "", "the lost connection's line goes when the room is back");
    let outage = result["back"].as_u64().unwrap() - result["down"].as_u64().unwrap();
    // At least the time nothing listened; and the back-off doubling from 0.5 s, a 2 s outage is
    // over within a few tries.
    assert!((DOWN_FOR.as_millis() as u64..30_000).contains(&outage), "back after {outage} ms");
    assert!(out.join("after.png").is_file());
}
