//! Shared helpers for the integration tests: where the real sample files are.

#![allow(dead_code)]

use std::path::PathBuf;

/// `shared/samples/fap` beside the project, or `None` (with a note on stderr) when it is absent.
pub fn samples_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/samples/fap"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: {} is absent, real-file tests do not run", dir.display());
        None
    }
}

/// Every `.fap` file under the samples folder, sorted.
pub fn sample_files() -> Vec<PathBuf> {
    let Some(dir) = samples_dir() else { return Vec::new() };
    let mut out = Vec::new();
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "fap") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Files of one player's folder (`xface`, `greta`, `vreng`).
pub fn samples_of(player: &str) -> Vec<PathBuf> {
    sample_files().into_iter().filter(|p| p.parent().is_some_and(|d| d.ends_with(player))).collect()
}
