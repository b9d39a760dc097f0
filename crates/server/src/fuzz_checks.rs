//! The properties the fuzz target checks (`fuzz/fuzz_targets/cluster_message.rs`), kept in the
//! library so that `fuzz/` and the corpus replay test (`tests/fuzz_corpus.rs`) run exactly the
//! same code. It takes arbitrary bytes, as another node or anything else on NATS could send
//! them, and panics only when a property is broken — which is a bug in this crate.

use bytes::Bytes;

use crate::cluster::names::{
    BucketKey, parse_bucket_key, room_from_token, room_key, room_token, roster_key, stream_of_subject,
};
use crate::cluster::records::{
    Heartbeat, KeyRequest, RelayPayload, RoomRecord, Roster, end_payload, parse, relay_payload, split_relay_payload,
    to_bytes,
};

/// Whatever comes from NATS, as a payload and as a subject or a bucket key:
/// - a stream's payload reads as a packet or an end, and writes back to the same bytes;
/// - a record or message that parses (room, roster, heartbeat, key request) writes back to
///   JSON that parses to the same value, and a room's token hashes read or are refused;
/// - a subject's stream id and a key's room read back from what the node would write for them.
pub fn cluster_message(data: &[u8]) {
    let payload = Bytes::copy_from_slice(data);
    match split_relay_payload(&payload) {
        Some(RelayPayload::Packet(seq, frame)) => assert_eq!(relay_payload(seq, &frame), payload),
        Some(RelayPayload::End(seq)) => assert_eq!(end_payload(seq), payload),
        None => assert!(data.len() < 8, "{} bytes hold a packet number", data.len()),
    }
    if let Ok(room) = parse::<RoomRecord>("fuzz", data) {
        let _ = room.hashes();
        round_trip(&room);
    }
    if let Ok(roster) = parse::<Roster>("fuzz", data) {
        round_trip(&roster);
    }
    if let Ok(beat) = parse::<Heartbeat>("fuzz", data) {
        round_trip(&beat);
    }
    if let Ok(request) = parse::<KeyRequest>("fuzz", data) {
        round_trip(&request);
    }
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Some(stream) = stream_of_subject(text) {
        assert!(text.ends_with(&format!(".{stream}")), "stream {stream} of {text}");
    }
    if let Some(room) = room_from_token(text) {
        assert!(facecast_protocol::is_valid_name(&room), "{room:?}");
        assert!(room_token(&room).eq_ignore_ascii_case(text));
    }
    match parse_bucket_key(text) {
        Some(BucketKey::Room(room)) => assert!(room_key(&room).eq_ignore_ascii_case(text)),
        Some(BucketKey::Roster(room)) => assert!(roster_key(&room).eq_ignore_ascii_case(text)),
        None => {}
    }
}

fn round_trip<T>(value: &T)
where
    T: serde::Serialize + for<'de> serde::Deserialize<'de> + PartialEq + std::fmt::Debug,
{
    let again: T = parse("fuzz", &to_bytes(value)).expect("a written record parses");
    assert_eq!(&again, value);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_a_node_writes_hold_the_properties() {
        let packet = relay_payload(7, &[1, 0xAA]);
        cluster_message(&packet);
        cluster_message(&end_payload(3));
        cluster_message(br#"{"room":"a","stream":4}"#);
        cluster_message(br#"{"node":"n1","boot":"00ff","viewers":{"a":2},"leaving":true}"#);
        cluster_message(br#"{"next_stream":2,"members":[]}"#);
        cluster_message(room_key("stand.up").as_bytes());
        cluster_message(b"facecast.v1.room.61.stream.12");
        cluster_message(b"ROSTER.6A");
    }
}
