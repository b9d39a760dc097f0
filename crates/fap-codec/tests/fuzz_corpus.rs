//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`, minimised with `cargo fuzz cmin`) and
//! the crashes fuzzers found (`fuzz/regressions/<target>/`, named for the bug) through the same
//! checks the fuzz targets run, so every case a fuzzer once found stays fixed.

use std::path::PathBuf;

use fap_codec::fuzz_checks;

fn replay(target: &str, check: fn(&[u8])) {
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

#[test]
fn text_round_trip_corpus() {
    replay("text_round_trip", fuzz_checks::text_round_trip);
}

#[test]
fn text_chunking_corpus() {
    replay("text_chunking", fuzz_checks::text_chunking);
}

#[test]
fn wire_round_trip_corpus() {
    replay("wire_round_trip", fuzz_checks::wire_round_trip);
}

#[test]
fn wire_chunking_corpus() {
    replay("wire_chunking", fuzz_checks::wire_chunking);
}

#[test]
fn wire_header_corpus() {
    replay("wire_header", fuzz_checks::wire_header);
}

#[test]
fn fba_round_trip_corpus() {
    replay("fba_round_trip", fuzz_checks::fba_round_trip);
}

#[test]
fn fba_chunking_corpus() {
    replay("fba_chunking", fuzz_checks::fba_chunking);
}
