//! Shared helpers for the integration tests: where the real sample files are.
//!
//! The samples folder (`shared/samples/fap` beside the project) may be absent, since a plain clone
//! lacks it: the tests that need it then skip, and say so on the real stderr so the note shows
//! under cargo's output capture too. When the folder is there, it must yield files: a folder that
//! exists but holds no `.fap` file (or none for the player asked for) is a path or filter mistake,
//! and the test fails rather than pass on nothing.

#![allow(dead_code)]

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Where the samples are expected.
fn samples_path() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/samples/fap"))
}

/// The samples folder, or `None` (with a `SKIPPED` line naming the test) when it is absent.
///
/// Panics when the path exists but is not a folder or cannot be read: that is a mistake, not an
/// absent folder.
pub fn samples_dir() -> Option<PathBuf> {
    let dir = samples_path();
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => Some(dir),
        Ok(_) => panic!("{}: exists but is not a folder", dir.display()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let test = std::thread::current().name().unwrap_or("a test").to_string();
            // Straight to the process's stderr: `eprintln!` would be captured and never shown.
            let _ = writeln!(
                std::io::stderr().lock(),
                "SKIPPED {test}: {} is absent, so the real-file checks did not run",
                dir.display()
            );
            None
        }
        Err(e) => panic!("{}: cannot read: {e}", dir.display()),
    }
}

/// Every `.fap` file under `dir`, at any depth, sorted. Panics when there is none, listing what
/// the folder holds, and on any read error.
pub fn fap_files_in(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut seen = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: cannot list: {e}", d.display()));
        for entry in entries {
            let p = entry.unwrap_or_else(|e| panic!("{}: cannot list: {e}", d.display())).path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "fap") {
                out.push(p);
            } else {
                seen.push(p.strip_prefix(dir).unwrap_or(&p).display().to_string());
            }
        }
    }
    seen.sort();
    assert!(
        !out.is_empty(),
        "{}: the folder exists but holds no .fap file (a path or filter mistake); it holds: [{}]",
        dir.display(),
        seen.join(", ")
    );
    out.sort();
    out
}

/// Every `.fap` file under the samples folder, sorted; `None` when the folder is absent.
pub fn sample_files() -> Option<Vec<PathBuf>> {
    samples_dir().map(|d| fap_files_in(&d))
}

/// The `.fap` files of one player's folder (`xface`, `greta`, `vreng`); `None` when the samples
/// folder is absent. Panics when the folder is there but holds no file of that player.
pub fn samples_of(player: &str) -> Option<Vec<PathBuf>> {
    samples_dir().map(|d| fap_files_of(&d, player))
}

/// The `.fap` files under `dir` whose folder is named `player`. Panics when there is none, listing
/// the player folders there are.
pub fn fap_files_of(dir: &Path, player: &str) -> Vec<PathBuf> {
    let all = fap_files_in(dir);
    let folder = |p: &Path| p.parent().and_then(Path::file_name).map(|n| n.to_string_lossy().into_owned());
    let mine: Vec<PathBuf> = all.iter().filter(|p| folder(p).as_deref() == Some(player)).cloned().collect();
    if mine.is_empty() {
        let mut players: Vec<String> = all.iter().filter_map(|p| folder(p)).collect();
        players.dedup();
        panic!("{}: no .fap file of player '{player}'; the players there: [{}]", dir.display(), players.join(", "));
    }
    mine
}
