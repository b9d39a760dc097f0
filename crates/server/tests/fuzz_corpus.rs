//! Replays the committed fuzz corpus (`fuzz/corpus/cluster_message/`) and the crashes fuzzers
//! found (`fuzz/regressions/cluster_message/`, named for the bug) through the same check the
//! fuzz target runs, so every case a fuzzer once found stays fixed.

use facecast_server::fuzz_checks;

#[path = "../../../fuzz/replay.rs"]
mod replay;
use replay::replay;

#[test]
fn cluster_message_corpus() {
    replay("cluster_message", fuzz_checks::cluster_message);
}
