//! The control messages: JSON in text frames, both ways (`docs/protocol.md`, "WebSocket sessions").

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::code::ErrorCode;
use crate::view::{ImageFormat, ViewMode};

/// A stream's id within its room: assigned at join from 1 on, never reused while the room
/// exists, so a late packet can never be taken for another participant's.
pub type StreamId = u32;

/// The most bytes of a room or participant name.
pub const MAX_NAME_BYTES: usize = 64;

/// Whether `name` is a valid room or participant name: 1 to 64 ASCII letters, digits, `-`, `_`
/// or `.`.
pub fn is_valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= MAX_NAME_BYTES
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
}

/// Which endpoint a socket is: `/ws/{room}/participant` or `/ws/{room}/view`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Publishes one stream and receives the others.
    Participant,
    /// Receives every stream.
    Viewer,
}

/// What a client sends in text frames.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMessage {
    /// The first message of every socket.
    Hello(Hello),
    /// A piece of a `.fap` text file, for publishers that script their face (participants only).
    /// Chunks may split lines anywhere; frames are published as their value lines complete.
    FapText {
        /// The text.
        text: String,
    },
}

impl ClientMessage {
    /// The JSON text.
    pub fn to_json(&self) -> String {
        // Serialising these plain structs cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// The first message: who the client is. Participant sockets need `name` and `token`; viewer
/// sockets need `token` only in private rooms (the room's view token) and may name a `mode`.
/// Every field may be absent or `null`, which is the same. `mode` and `format` stay text here so
/// that the server can refuse a value it does not offer naming the field (`bad_mode`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct Hello {
    /// The participant's name in the room (participants).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The join token (participants) or view token (viewers of a private room).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token: Option<String>,
    /// The face model the participant's stream is for (participants; the server's default if absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// How a viewer wants the faces: `fap` (the default), `texture` or `frame`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// `frame` viewers: the images' width and height, pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<u32>,
    /// `frame` viewers: the most images a second per stream (default: the stream's rate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<u32>,
    /// `texture` and `frame` viewers: `jpeg` (the default), `webp` (lossless) or `png`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<String>,
}

impl Hello {
    /// A participant's hello; `model` `None` asks for the server's default face.
    pub fn participant(name: &str, token: &str, model: Option<&str>) -> Hello {
        Hello {
            name: Some(name.to_owned()),
            token: Some(token.to_owned()),
            model: model.map(str::to_owned),
            ..Hello::default()
        }
    }

    /// A viewer's hello: `token` for a private room, the mode and the fields it takes.
    pub fn viewer(
        token: Option<&str>,
        mode: ViewMode,
        size: Option<u32>,
        fps: Option<u32>,
        format: Option<ImageFormat>,
    ) -> Hello {
        Hello {
            token: token.map(str::to_owned),
            mode: Some(mode.as_str().to_owned()),
            size,
            fps,
            format: format.map(|f| f.as_str().to_owned()),
            ..Hello::default()
        }
    }

    /// The first field present that belongs to the other role's hello (a participant's `mode`,
    /// `size`, `fps` or `format`; a viewer's `name` or `model`), which the server refuses with
    /// [`ErrorCode::WrongRole`].
    pub fn other_role_field(&self, role: Role) -> Option<&'static str> {
        let fields: &[(&'static str, bool)] = match role {
            Role::Participant => &[
                ("mode", self.mode.is_some()),
                ("size", self.size.is_some()),
                ("fps", self.fps.is_some()),
                ("format", self.format.is_some()),
            ],
            Role::Viewer => &[("name", self.name.is_some()), ("model", self.model.is_some())],
        };
        fields.iter().find(|(_, present)| *present).map(|(field, _)| *field)
    }

    /// The JSON text of this hello as a client message.
    pub fn to_json(&self) -> String {
        ClientMessage::Hello(self.clone()).to_json()
    }
}

/// One stream as the room announces it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct StreamInfo {
    /// Its tag in data frames.
    pub stream: StreamId,
    /// The participant's name.
    pub name: String,
    /// The face model it animates.
    pub model: String,
}

/// What the server sends in text frames (and, `Error`, in the bodies of HTTP errors).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// The answer to `hello`: the room as it is now. Key packets of every stream follow at once.
    Room {
        /// The room's name.
        room: String,
        /// The participant's own stream id (absent for viewers).
        #[serde(skip_serializing_if = "Option::is_none", default)]
        you: Option<StreamId>,
        /// The streams the socket will receive (a participant's own is not among them).
        streams: Vec<StreamInfo>,
        /// How many view-only watchers the room has.
        viewers: usize,
    },
    /// A participant joined; its stream's packets follow with this tag.
    Joined(StreamInfo),
    /// A participant left; no more packets with this tag.
    Left {
        /// The stream's tag.
        stream: StreamId,
        /// The participant's name.
        name: String,
    },
    /// Something the client sent was refused, or the socket is about to close.
    Error {
        /// The machine-readable code.
        code: ErrorCode,
        /// What happened, naming the room and where.
        message: String,
        /// Whether the publisher must send a key packet before its next delta packet.
        #[serde(skip_serializing_if = "std::ops::Not::not", default)]
        need_key: bool,
    },
}

impl ServerMessage {
    /// An error message.
    pub fn error(code: ErrorCode, message: impl Into<String>) -> Self {
        ServerMessage::Error { code, message: message.into(), need_key: false }
    }

    /// The JSON text.
    pub fn to_json(&self) -> String {
        // Serialising these plain structs cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// A text message that is not a control message of the protocol.
#[derive(Debug)]
pub struct ParseError {
    expected: &'static str,
    cause: serde_json::Error,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "expected {}, found: {}", self.expected, self.cause)
    }
}

impl std::error::Error for ParseError {}

/// Parses a client's text message.
pub fn parse_client_message(text: &str) -> Result<ClientMessage, ParseError> {
    serde_json::from_str(text)
        .map_err(|cause| ParseError { expected: "a JSON control message (hello or fap_text)", cause })
}

/// Parses a server's text message.
pub fn parse_server_message(text: &str) -> Result<ServerMessage, ParseError> {
    serde_json::from_str(text)
        .map_err(|cause| ParseError { expected: "a JSON control message (room, joined, left or error)", cause })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_have_the_documented_json() {
        let m = parse_client_message(r#"{"type":"hello","name":"ada","token":"t"}"#).unwrap();
        assert_eq!(m, ClientMessage::Hello(Hello::participant("ada", "t", None)));
        assert_eq!(Hello::participant("ada", "t", None).to_json(), r#"{"type":"hello","name":"ada","token":"t"}"#);
        let viewer = Hello::viewer(None, ViewMode::Frame, Some(128), None, Some(ImageFormat::Png));
        assert_eq!(viewer.to_json(), r#"{"type":"hello","mode":"frame","size":128,"format":"png"}"#);
        assert!(parse_client_message(r#"{"type":"hello","nmae":"ada"}"#).is_err());
        assert!(parse_client_message(r#"{"type":"hello","size":"512"}"#).is_err());
        let nulls = parse_client_message(r#"{"type":"hello","token":null,"mode":null,"size":null}"#).unwrap();
        assert_eq!(nulls, ClientMessage::Hello(Hello::default()));
        let text = ClientMessage::FapText { text: "0 12".into() };
        assert_eq!(text.to_json(), r#"{"type":"fap_text","text":"0 12"}"#);
        let joined = ServerMessage::Joined(StreamInfo { stream: 3, name: "ben".into(), model: "default".into() });
        assert_eq!(joined.to_json(), r#"{"type":"joined","stream":3,"name":"ben","model":"default"}"#);
        let room = ServerMessage::Room { room: "demo".into(), you: None, streams: vec![], viewers: 2 };
        assert_eq!(room.to_json(), r#"{"type":"room","room":"demo","streams":[],"viewers":2}"#);
        let e = ServerMessage::error(ErrorCode::BadToken, "room demo: wrong token");
        assert_eq!(e.to_json(), r#"{"type":"error","code":"bad_token","message":"room demo: wrong token"}"#);
        for m in [joined, room, e] {
            assert_eq!(parse_server_message(&m.to_json()).unwrap(), m);
        }
        let keyed = r#"{"type":"error","code":"bad_frame","message":"x","need_key":true}"#;
        assert!(matches!(parse_server_message(keyed), Ok(ServerMessage::Error { need_key: true, .. })));
    }

    #[test]
    fn fields_of_the_other_role_are_named() {
        let hello = |json: &str| match parse_client_message(json) {
            Ok(ClientMessage::Hello(h)) => h,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            hello(r#"{"type":"hello","name":"a","token":"t","size":64}"#).other_role_field(Role::Participant),
            Some("size")
        );
        assert_eq!(
            hello(r#"{"type":"hello","name":"a","mode":"fap"}"#).other_role_field(Role::Participant),
            Some("mode")
        );
        assert_eq!(
            hello(r#"{"type":"hello","mode":"frame","model":"m"}"#).other_role_field(Role::Viewer),
            Some("model")
        );
        assert_eq!(hello(r#"{"type":"hello","name":null,"mode":"frame"}"#).other_role_field(Role::Viewer), None);
        assert_eq!(Hello::participant("a", "t", Some("m")).other_role_field(Role::Participant), None);
    }

    #[test]
    fn names_are_1_to_64_plain_characters() {
        assert!(is_valid_name("stand-up_2.0"));
        assert!(is_valid_name(&"a".repeat(64)));
        for bad in ["", "a/b", "a b", "é", &"a".repeat(65)] {
            assert!(!is_valid_name(bad), "{bad}");
        }
    }
}
