//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`, minimised with `cargo fuzz cmin`) and
//! the crashes fuzzers found (`fuzz/regressions/<target>/`, named for the bug) through the same
//! checks the fuzz targets run, so every case a fuzzer once found stays fixed.

use fap_codec::fuzz_checks;

#[path = "../../../fuzz/replay.rs"]
mod replay;
use replay::replay;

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
