//! The JSON bodies of `POST /api/rooms` and `POST /api/rooms/{room}/replay` (`docs/protocol.md`,
//! "HTTP"). Error answers are
//! [`crate::ServerMessage::Error`] bodies with the code's [`crate::ErrorCode::http_status`].

use serde::{Deserialize, Deserializer, Serialize};

use crate::StreamId;

/// `POST /api/rooms`: every field optional, and `null` is the same as absent (as in hellos).
/// An empty body is `{}`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct RoomRequest {
    /// The room's name; `None`: the server picks `room-` and 10 hex digits.
    #[serde(default)]
    pub room: Option<String>,
    /// Whether viewers need the view token (and the room is not listed).
    #[serde(default, deserialize_with = "null_is_default")]
    pub private: bool,
}

/// The answer to `POST /api/rooms` (`201`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct CreatedRoom {
    /// Its name.
    pub room: String,
    /// Its join token.
    pub token: String,
    /// Its view token, if private.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view_token: Option<String>,
}

/// `POST /api/rooms/{room}/replay`: a recording to play into the room. `null` is the same as
/// absent for `name` and `loop`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct ReplayRequest {
    /// The recording, a file name in the server's record folder.
    pub file: String,
    /// The participant name it plays under (default: `replay-` and the file's stem, cut to 64).
    #[serde(default)]
    pub name: Option<String>,
    /// Start again after the last frame, until the server stops.
    #[serde(default, rename = "loop", deserialize_with = "null_is_default")]
    pub looping: bool,
}

/// The answer to `POST /api/rooms/{room}/replay` (`202`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct ReplayStarted {
    /// The room.
    pub room: String,
    /// The participant name the replay plays under.
    pub name: String,
    /// Its stream's tag.
    pub stream: StreamId,
    /// Frames in one pass.
    pub frames: usize,
    /// The rate it is paced at, as `NUM/DEN`.
    pub fps: String,
    /// Whether it loops.
    #[serde(rename = "loop")]
    pub looping: bool,
}

/// Reads a value that may be `null`, which is its default: for optional fields of request bodies.
pub fn null_is_default<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Default,
{
    Option::<T>::deserialize(deserializer).map(Option::unwrap_or_default)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_is_absent_in_a_room_request() {
        let read = |json: &str| serde_json::from_str::<RoomRequest>(json);
        let nameless = RoomRequest::default();
        for json in ["{}", r#"{"room":null}"#, r#"{"private":null}"#, r#"{"room":null,"private":null}"#] {
            assert_eq!(read(json).unwrap(), nameless, "{json}");
        }
        assert!(read(r#"{"room":"a","private":true}"#).unwrap().private);
        for bad in ["null", r#"{"private":"yes"}"#, r#"{"room":5}"#, r#"{"rooms":"a"}"#] {
            assert!(read(bad).is_err(), "{bad}");
        }
        let sent = serde_json::to_string(&RoomRequest::default()).unwrap();
        assert_eq!(sent, r#"{"room":null,"private":false}"#, "what the Rust client sends");
        let replay = |json: &str| serde_json::from_str::<ReplayRequest>(json);
        let plain = ReplayRequest { file: "a.fcs".into(), name: None, looping: false };
        for json in [r#"{"file":"a.fcs"}"#, r#"{"file":"a.fcs","name":null,"loop":null}"#] {
            assert_eq!(replay(json).unwrap(), plain, "{json}");
        }
        for bad in [r#"{}"#, r#"{"file":null}"#, r#"{"file":"a.fcs","looping":true}"#] {
            assert!(replay(bad).is_err(), "{bad}");
        }
        let started = ReplayStarted {
            room: "r".into(),
            name: "n".into(),
            stream: 3,
            frames: 10,
            fps: "25/1".into(),
            looping: true,
        };
        let json = r#"{"room":"r","name":"n","stream":3,"frames":10,"fps":"25/1","loop":true}"#;
        assert_eq!(serde_json::to_string(&started).unwrap(), json);
        let created = CreatedRoom { room: "stand".into(), token: "t".into(), view_token: None };
        assert_eq!(serde_json::to_string(&created).unwrap(), r#"{"room":"stand","token":"t"}"#);
    }
}
