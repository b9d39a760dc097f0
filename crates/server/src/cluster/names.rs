//! The cluster's names on NATS: subjects, the key-value bucket and its keys, and node names.
//!
//! Room names may hold `.`, which separates subject tokens, so every subject and key carries a
//! room as the hex digits of its bytes (`demo` → `64656d6f`): unambiguous, and always a valid
//! token. All subjects begin with [`PREFIX`], so one NATS account can carry other traffic too.

use facecast_protocol::StreamId;

/// The first tokens of every subject (the version names this layout).
pub const PREFIX: &str = "facecast.v1";

/// The key-value bucket of rooms and rosters.
pub const ROOMS_BUCKET: &str = "facecast_rooms";

/// Where every node says it is alive, about once per `heartbeat_ms`.
pub const HEARTBEAT_SUBJECT: &str = "facecast.v1.heartbeat";

/// A room name as one subject token: the hex digits of its bytes.
pub fn room_token(room: &str) -> String {
    crate::hex::encode(room.as_bytes())
}

/// The room name a [`room_token`] came from, if it is one.
pub fn room_from_token(token: &str) -> Option<String> {
    let name = String::from_utf8(crate::hex::decode(token)?).ok()?;
    facecast_protocol::is_valid_name(&name).then_some(name)
}

/// What the subject of each of a room's streams starts with; the stream's id follows.
pub fn stream_prefix(room: &str) -> String {
    format!("{PREFIX}.room.{}.stream.", room_token(room))
}

/// The subjects of every stream of a room (one subscription per room).
pub fn room_streams(room: &str) -> String {
    format!("{}*", stream_prefix(room))
}

/// The stream of a subject made by [`stream_prefix`] and an id.
pub fn stream_of_subject(subject: &str) -> Option<StreamId> {
    let (_, last) = subject.rsplit_once('.')?;
    if last.starts_with('0') || last.starts_with('+') {
        return None;
    }
    last.parse().ok().filter(|&id| id != 0)
}

/// The subject a node takes key-packet requests on.
pub fn key_subject(node: &str) -> String {
    format!("{PREFIX}.node.{node}.key")
}

/// The key of a room's record in [`ROOMS_BUCKET`].
pub fn room_key(room: &str) -> String {
    format!("room.{}", room_token(room))
}

/// The key of a room's roster (its participants on every node) in [`ROOMS_BUCKET`].
pub fn roster_key(room: &str) -> String {
    format!("roster.{}", room_token(room))
}

/// What a key of [`ROOMS_BUCKET`] is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BucketKey {
    /// A room's record.
    Room(String),
    /// A room's roster.
    Roster(String),
}

/// A key of [`ROOMS_BUCKET`], read; `None` for one facecast does not write.
pub fn parse_bucket_key(key: &str) -> Option<BucketKey> {
    let (kind, token) = key.split_once('.')?;
    let room = room_from_token(token)?;
    match kind {
        "room" => Some(BucketKey::Room(room)),
        "roster" => Some(BucketKey::Roster(room)),
        _ => None,
    }
}

/// Whether `name` may name a node: 1 to 64 ASCII letters, digits, `-` or `_` (one subject token).
pub fn is_valid_node_name(name: &str) -> bool {
    (1..=64).contains(&name.len()) && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn room_names_become_valid_tokens_and_come_back() {
        for room in ["demo", "a.b", "x_y-z", "..", "Z9"] {
            let token = room_token(room);
            assert!(token.bytes().all(|b| b.is_ascii_hexdigit()), "{token}");
            assert_eq!(room_from_token(&token).as_deref(), Some(room));
        }
        assert_eq!(room_token("a.b"), "612e62");
        assert_eq!(room_from_token("612"), None, "odd length");
        assert_eq!(room_from_token("zz"), None, "not hex");
        assert_eq!(room_from_token("2f"), None, "'/' is no room name");
        assert_eq!(room_from_token(""), None);
    }

    #[test]
    fn subjects_and_keys_parse_back() {
        assert_eq!(stream_prefix("a.b") + "7", "facecast.v1.room.612e62.stream.7");
        assert_eq!(room_streams("a.b"), "facecast.v1.room.612e62.stream.*");
        assert_eq!(stream_of_subject(&(stream_prefix("a.b") + "4000000000")), Some(4_000_000_000));
        for bad in ["facecast.v1.room.61.stream.0", "x.07", "x.+7", "x.-1", "x.4294967296", "x.", "x"] {
            assert_eq!(stream_of_subject(bad), None, "{bad}");
        }
        assert_eq!(key_subject("node-a"), "facecast.v1.node.node-a.key");
        assert_eq!(parse_bucket_key(&room_key("a.b")), Some(BucketKey::Room("a.b".into())));
        assert_eq!(parse_bucket_key(&roster_key("demo")), Some(BucketKey::Roster("demo".into())));
        assert_eq!(parse_bucket_key("other.64656d6f"), None);
        assert_eq!(parse_bucket_key("room.zz"), None);
    }

    #[test]
    fn node_names_are_single_tokens() {
        assert!(is_valid_node_name("node-a_1"));
        for bad in ["", "a.b", "a*", "a>", "a b", &"n".repeat(65)] {
            assert!(!is_valid_node_name(bad), "{bad}");
        }
    }
}
