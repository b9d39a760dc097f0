//! The JSON bodies of `POST /api/rooms` (`docs/protocol.md`, "HTTP"). Error answers are
//! [`crate::ServerMessage::Error`] bodies with the code's [`crate::ErrorCode::http_status`].

use serde::{Deserialize, Deserializer, Serialize};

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
        let created = CreatedRoom { room: "stand".into(), token: "t".into(), view_token: None };
        assert_eq!(serde_json::to_string(&created).unwrap(), r#"{"room":"stand","token":"t"}"#);
    }
}
