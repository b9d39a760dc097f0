//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/`) and the crashes fuzzers found
//! (`fuzz/regressions/<target>/`, named for the bug) through the same checks the fuzz targets run,
//! so every case a fuzzer once found stays fixed.

use facecast_protocol::fuzz_checks;

#[path = "../../../fuzz/replay.rs"]
mod replay;
use replay::replay;

#[test]
fn protocol_control_corpus() {
    replay("protocol_control", fuzz_checks::control_message);
}

#[test]
fn protocol_data_frame_corpus() {
    replay("protocol_data_frame", fuzz_checks::data_frame_parse);
}
