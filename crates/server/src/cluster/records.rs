//! What nodes write to each other: the room records and rosters of the key-value bucket (JSON),
//! heartbeats and key requests (JSON), and the relay payload of a stream packet (binary).
//!
//! Everything read from NATS is checked as untrusted input: a record that does not parse, or a
//! payload that is too short, is refused with a message naming the subject or key, and the node
//! goes on.

use std::collections::BTreeMap;
use std::fmt;

use bytes::{BufMut, Bytes, BytesMut};
use facecast_protocol::StreamId;
use serde::{Deserialize, Serialize};

use crate::auth::TokenHash;

/// Bytes before the data frame in a relay payload: the packet's number in its stream (u64,
/// big-endian), counted from 0 by the publishing node.
pub const SEQ_BYTES: usize = 8;

/// The largest JSON record or message a node reads from NATS.
pub const MAX_RECORD_BYTES: usize = 1 << 20;

/// A room, as every node of the cluster knows it (`room.<hex>` in the bucket).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomRecord {
    /// The room's name.
    pub name: String,
    /// Whether viewers need a token.
    pub private: bool,
    /// SHA-256 of the join token, hex.
    pub join_sha256: String,
    /// SHA-256 of the view token (private rooms), hex.
    pub view_sha256: Option<String>,
    /// Whether it goes once it has been empty for `empty_room_ttl_ms`.
    pub expires: bool,
    /// The node it was created on (for the operator).
    pub created_by: String,
}

impl RoomRecord {
    /// The token hashes; `None` if a hash is malformed.
    pub fn hashes(&self) -> Option<(TokenHash, Option<TokenHash>)> {
        let join = TokenHash::from_hex(&self.join_sha256)?;
        let view = match &self.view_sha256 {
            Some(hex) => Some(TokenHash::from_hex(hex)?),
            None => None,
        };
        (view.is_some() == self.private).then_some((join, view))
    }
}

/// One participant in a roster.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Member {
    /// Its stream id, unique in the room for the room's life.
    pub stream: StreamId,
    /// Its name, unique in the room.
    pub name: String,
    /// Its face model.
    pub model: String,
    /// The node it is connected to (that publishes its packets).
    pub node: String,
    /// That node's boot id: a node that restarts under the same name has a new one, so its
    /// members from before are known to be gone.
    pub boot: String,
}

/// A room's participants on every node (`roster.<hex>` in the bucket), changed only by
/// compare-and-set on its revision, so that names, ids and `max_participants_per_room` hold
/// cluster-wide.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roster {
    /// The next stream id to give out (from 1).
    pub next_stream: u64,
    /// The participants, by join order.
    pub members: Vec<Member>,
}

/// A node's "I am alive" (on [`HEARTBEAT_SUBJECT`](super::names::HEARTBEAT_SUBJECT)).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heartbeat {
    /// The node.
    pub node: String,
    /// Its boot id.
    pub boot: String,
    /// Its viewers in each room that has any.
    pub viewers: BTreeMap<String, usize>,
    /// Set in the last heartbeat of a node shutting down: it is gone at once.
    #[serde(default)]
    pub leaving: bool,
}

/// A request for a key packet of one stream, sent to the stream's node.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyRequest {
    /// The room.
    pub room: String,
    /// The stream.
    pub stream: StreamId,
}

/// A record or message from NATS that could not be used.
#[derive(Debug)]
pub struct RecordError {
    /// The subject or key it came on.
    pub at: String,
    /// What is wrong.
    pub what: String,
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cluster: {}: {}", self.at, self.what)
    }
}

impl std::error::Error for RecordError {}

/// Parses a JSON record or message that came on `at`.
pub fn parse<T: for<'de> Deserialize<'de>>(at: &str, bytes: &[u8]) -> Result<T, RecordError> {
    if bytes.len() > MAX_RECORD_BYTES {
        let what = format!("{} bytes, above the {MAX_RECORD_BYTES} a record may have", bytes.len());
        return Err(RecordError { at: at.to_owned(), what });
    }
    serde_json::from_slice(bytes).map_err(|e| RecordError { at: at.to_owned(), what: e.to_string() })
}

/// As JSON bytes.
pub fn to_bytes<T: Serialize>(value: &T) -> Bytes {
    // Plain structs of strings and numbers always serialise.
    Bytes::from(serde_json::to_vec(value).unwrap_or_default())
}

/// A stream packet as it travels between nodes: its number, then the data frame (stream tag and
/// packet) exactly as receivers get it.
pub fn relay_payload(seq: u64, data: &[u8]) -> Bytes {
    let mut out = BytesMut::with_capacity(SEQ_BYTES + data.len());
    out.put_u64(seq);
    out.put_slice(data);
    out.freeze()
}

/// The last message of a stream on its subject: its number alone, no data frame. It comes after
/// every packet of the stream (one subject, one publisher: NATS keeps the order), so a node that
/// sees it knows nothing of the stream is still on the way.
pub fn end_payload(seq: u64) -> Bytes {
    Bytes::copy_from_slice(&seq.to_be_bytes())
}

/// What came on a stream's subject.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RelayPayload {
    /// A packet: its number and its data frame (sharing the payload's bytes).
    Packet(u64, Bytes),
    /// The stream ended after this many packets.
    End(u64),
}

/// A relay payload read; `None` if shorter than its number.
pub fn split_relay_payload(payload: &Bytes) -> Option<RelayPayload> {
    let head: [u8; SEQ_BYTES] = payload.get(..SEQ_BYTES)?.try_into().ok()?;
    let seq = u64::from_be_bytes(head);
    Some(if payload.len() == SEQ_BYTES {
        RelayPayload::End(seq)
    } else {
        RelayPayload::Packet(seq, payload.slice(SEQ_BYTES..))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relay_payloads_round_trip_and_short_ones_are_refused() {
        let p = relay_payload(0x0102_0304_0506_0708, &[7, 0xAA, 0xBB]);
        assert_eq!(&p[..], &[1, 2, 3, 4, 5, 6, 7, 8, 7, 0xAA, 0xBB]);
        let packet = RelayPayload::Packet(0x0102_0304_0506_0708, Bytes::from_static(&[7, 0xAA, 0xBB]));
        assert_eq!(split_relay_payload(&p), Some(packet));
        assert_eq!(split_relay_payload(&end_payload(9)), Some(RelayPayload::End(9)), "no data frame: the end");
        assert_eq!(split_relay_payload(&Bytes::from_static(&[0; 3])), None);
    }

    #[test]
    fn records_refuse_unknown_fields_bad_hashes_and_huge_input() {
        let t = crate::auth::Token::random().unwrap();
        let record = RoomRecord {
            name: "a".into(),
            private: false,
            join_sha256: t.hash().to_hex(),
            view_sha256: None,
            expires: true,
            created_by: "n1".into(),
        };
        let back: RoomRecord = parse("room.61", &to_bytes(&record)).unwrap();
        assert_eq!(back, record);
        assert_eq!(back.hashes().unwrap().0, t.hash());
        let private_without_view = RoomRecord { private: true, ..record.clone() };
        assert!(private_without_view.hashes().is_none());
        let e = parse::<Roster>("roster.61", br#"{"next_stream":1,"members":[],"x":1}"#).unwrap_err();
        assert!(e.to_string().starts_with("cluster: roster.61: unknown field `x`"), "{e}");
        let huge = vec![b' '; MAX_RECORD_BYTES + 1];
        let e = parse::<Roster>("roster.61", &huge).unwrap_err();
        assert!(e.to_string().contains("above the"), "{e}");
    }
}
