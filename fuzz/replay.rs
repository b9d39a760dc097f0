//! The corpus replay every crate's `tests/fuzz_corpus.rs` runs (included there with `#[path]`,
//! so the crates share this one copy): each file of `fuzz/corpus/<target>/` and of
//! `fuzz/regressions/<target>/` (the crashes fuzzers found, named for the bug) through the check
//! its fuzz target runs, so every case a fuzzer once found stays fixed.

use std::path::PathBuf;

/// Replays `target`'s corpus and regressions through `check`; fails on the first case that
/// breaks a property, and when the corpus is empty.
pub fn replay(target: &str, check: fn(&[u8])) {
    let fuzz = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz"));
    let corpus = fuzz.join("corpus").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&corpus)
        .unwrap_or_else(|e| panic!("{}: {e}", corpus.display()))
        .map(|e| e.unwrap().path())
        .collect();
    assert!(!files.is_empty(), "{} holds no corpus", corpus.display());
    if let Ok(found) = std::fs::read_dir(fuzz.join("regressions").join(target)) {
        files.extend(found.map(|e| e.unwrap().path()));
    }
    files.sort();
    for f in files {
        let data = std::fs::read(&f).unwrap();
        let result = std::panic::catch_unwind(|| check(&data));
        assert!(result.is_ok(), "corpus case {} broke a property", f.display());
    }
}
