//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) and the crashes fuzzers found
//! (`fuzz/regressions/<target>/`, named for the bug) through the same checks the fuzz targets run,
//! so every case a fuzzer once found stays fixed.

use face_capture::fuzz_checks;

#[path = "../../../fuzz/replay.rs"]
mod replay;
use replay::replay;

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
