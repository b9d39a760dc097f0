//! The browser viewer's JavaScript unit tests (`node --test clients/web/test/`: the stream decoder
//! and the deformation on the vectors tests/web_vectors.rs checks), run by `cargo test`. Without
//! node the test says SKIPPED and passes.

use std::process::Command;

#[test]
fn the_javascript_unit_tests_pass() {
    let root = env!("CARGO_MANIFEST_DIR");
    let Ok(version) = Command::new("node").arg("--version").output() else {
        println!("SKIPPED: node not found (install nodejs 20 or later to run clients/web/test)");
        return;
    };
    let version = String::from_utf8_lossy(&version.stdout).trim().to_owned();
    let out = Command::new("node").args(["--test", "clients/web/test/"]).current_dir(root).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "node {version} --test clients/web/test/ failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The runner found the tests (an empty folder would pass).
    let passed = stdout.lines().find_map(|l| l.strip_prefix("# pass ")).and_then(|n| n.trim().parse::<u32>().ok());
    assert!(passed.is_some_and(|n| n >= 15), "node ran too few tests:\n{stdout}");
}
