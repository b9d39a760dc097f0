//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) and the crashes fuzzers found
//! (`fuzz/regressions/<target>/`, named for the bug) through the same checks the fuzz targets run,
//! so every case a fuzzer once found stays fixed.

use std::path::PathBuf;

use face_capture::fuzz_checks;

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
fn livelink_csv_corpus() {
    replay("livelink_csv", fuzz_checks::livelink_csv);
}

#[test]
fn livelink_packet_corpus() {
    replay("livelink_packet", fuzz_checks::livelink_packet);
}

#[test]
fn vmc_datagram_corpus() {
    replay("vmc_datagram", fuzz_checks::vmc_datagram);
}
