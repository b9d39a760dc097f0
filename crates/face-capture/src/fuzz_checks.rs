//! The properties the fuzz targets check (`fuzz/fuzz_targets/livelink_*.rs`, `vmc_datagram.rs`),
//! kept in the library so that `fuzz/` and the corpus replay test (`tests/fuzz_corpus.rs`) run
//! exactly the same code. Each function takes arbitrary bytes and panics only when a property is
//! broken — which is a bug in this crate.

use crate::gap::GapPolicy;
use crate::livelink::{csv, packet};
use crate::vmc::VmcReceiver;

/// A take that parses has rising row numbers, and [`csv::LiveLinkTake::frames`] writes every
/// row's frame or counts it as skipped, numbers and times rising, and no more frames than numbers.
pub fn livelink_csv(data: &[u8]) {
    let Ok(take) = csv::parse(data) else { return };
    assert!(!take.rows.is_empty());
    assert!(take.rows.windows(2).all(|w| w[0].number < w[1].number), "row numbers rise");
    assert!(take.fps.numerator > 0 && take.fps.denominator > 0);
    let made = take.frames(&GapPolicy::STANDARD);
    let last = take.rows.last().map_or(0, |r| r.number);
    assert!(made.frames.windows(2).all(|w| w[0].number < w[1].number), "frame numbers rise");
    assert!(made.frames.windows(2).all(|w| w[0].time_us <= w[1].time_us), "frame times do not go back");
    assert!(made.frames.last().is_some_and(|f| f.number <= last));
    assert_eq!(made.frames.len() + made.skipped, take.rows.len() + made.dropped, "every number written or skipped");
    assert_eq!(made.dropped, last as usize + 1 - take.rows.len());
    assert_eq!(made.lost, take.lost_rows());
    for row in take.rows.iter().filter(|r| r.pose.is_some()) {
        assert!(made.frames.binary_search_by_key(&row.number, |f| f.number).is_ok(), "a tracked row has its frame");
    }
}

/// A datagram that parses re-encodes to one that parses to the same packet (parse refuses
/// non-finite values, so equality is exact); no datagram panics the parser.
pub fn livelink_packet(data: &[u8]) {
    let Ok(parsed) = packet::parse(data) else { return };
    let again = packet::parse(&packet::encode(&parsed)).expect("an encoded packet parses");
    assert_eq!(again, parsed);
}

/// No datagram panics the VMC receiver, alone or after another (the receiver keeps values
/// between datagrams); every face it applies makes a frame within the codec's value range.
pub fn vmc_datagram(data: &[u8]) {
    let mut rx = VmcReceiver::new();
    // The first byte splits the input into two datagrams, so that state carried from one to the
    // next is exercised too.
    let (first, second) = match data.split_first() {
        Some((&cut, rest)) => rest.split_at(usize::from(cut).min(rest.len())),
        None => (data, data),
    };
    for datagram in [first, second, data] {
        let Ok(update) = rx.datagram(datagram) else { continue };
        for face in &update.applied {
            let frame = face.frame(1, 40_000);
            let limit = fap_codec::MAX_FAP_VALUE;
            assert!(frame.values.iter().all(|v| v.abs() <= limit), "{frame:?}");
            assert!(frame.viseme.blend <= 63 && frame.expression.intensity1 <= 63 && frame.expression.intensity2 <= 63);
        }
    }
}
