//! The socket protocol without any I/O (`docs/protocol.md` is its specification): JSON control
//! messages in text frames, and data in binary frames. Server → client data is a stream tag (the
//! stream id as LEB128) followed by one packet of `docs/wire-format.md`; client → server data is a
//! bare packet, since a participant publishes exactly one stream.

use bytes::{BufMut, Bytes, BytesMut};
use serde::{Deserialize, Serialize};

/// A stream's id within its room: assigned at join, never reused while the room exists, so a
/// late packet can never be taken for another participant's.
pub type StreamId = u32;

/// WebSocket close codes the server uses (RFC 6455 §7.4.1).
pub mod close {
    /// The session ended normally.
    pub const NORMAL: u16 = 1000;
    /// The server is shutting down, or the peer went quiet.
    pub const GOING_AWAY: u16 = 1001;
    /// The peer broke a rule: bad token, repeated bad frames, a taken name, no hello.
    pub const POLICY: u16 = 1008;
    /// A message above the size limit.
    pub const TOO_BIG: u16 = 1009;
    /// Something failed inside the server.
    pub const INTERNAL: u16 = 1011;
    /// A capacity limit: the room is full.
    pub const TRY_AGAIN_LATER: u16 = 1013;
}

/// What a client sends in text frames.
#[derive(Clone, Debug, Deserialize, PartialEq, Eq)]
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

/// The first message: who the client is. Participant sockets need `name` and `token`; viewer
/// sockets need `token` only in private rooms (the room's view token) and may name a `mode`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct Hello {
    /// The participant's name in the room (participants).
    #[serde(default)]
    pub name: Option<String>,
    /// The join token (participants) or view token (viewers of a private room).
    #[serde(default)]
    pub token: Option<String>,
    /// The face model the participant's stream is for (participants; the server's default if absent).
    #[serde(default)]
    pub model: Option<String>,
    /// How a viewer wants the faces: `fap` (the default), `texture` or `frame`.
    #[serde(default)]
    pub mode: Option<String>,
    /// `frame` viewers: the images' width and height, pixels.
    #[serde(default)]
    pub size: Option<u32>,
    /// `frame` viewers: the most images a second per stream (default: the stream's rate).
    #[serde(default)]
    pub fps: Option<u32>,
    /// `texture` and `frame` viewers: `jpeg` (the default), `webp` (lossless) or `png`.
    #[serde(default)]
    pub format: Option<String>,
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

/// What the server sends in text frames.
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
        /// A stable machine-readable code (see `docs/protocol.md`).
        code: String,
        /// What happened, naming the room and where.
        message: String,
        /// Whether the publisher must send a key packet before its next delta packet.
        #[serde(skip_serializing_if = "std::ops::Not::not", default)]
        need_key: bool,
    },
}

impl ServerMessage {
    /// An error message.
    pub fn error(code: &str, message: impl Into<String>) -> Self {
        ServerMessage::Error { code: code.to_owned(), message: message.into(), need_key: false }
    }

    /// The JSON text (as bytes, ready to be shared between sockets).
    pub fn to_json(&self) -> Bytes {
        // Serialising these plain structs cannot fail.
        Bytes::from(serde_json::to_vec(self).unwrap_or_default())
    }
}

/// Why a client's text message was refused.
#[derive(Debug)]
pub struct ParseError(serde_json::Error);

impl std::fmt::Display for ParseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "expected a JSON control message (hello or fap_text), found: {}", self.0)
    }
}

impl std::error::Error for ParseError {}

/// Parses a client's text message.
pub fn parse_client_message(text: &str) -> Result<ClientMessage, ParseError> {
    serde_json::from_str(text).map_err(ParseError)
}

/// A server → client data frame: the tag then the packet, built once and shared by every receiver.
pub fn data_frame(stream: StreamId, packet: &[u8]) -> Bytes {
    let mut out = BytesMut::with_capacity(packet.len() + 5);
    let mut v = stream;
    loop {
        let byte = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.put_u8(byte);
            break;
        }
        out.put_u8(byte | 0x80);
    }
    out.put_slice(packet);
    out.freeze()
}

/// A data frame that does not start with a valid tag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TagError {
    /// The byte offset at which the tag broke off or overflowed.
    pub offset: usize,
}

impl std::fmt::Display for TagError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "byte {}: expected a stream tag (LEB128, at most 5 bytes), found the end or an overflow", self.offset)
    }
}

impl std::error::Error for TagError {}

/// Splits a server → client data frame into its stream tag and packet.
pub fn split_data_frame(frame: &[u8]) -> Result<(StreamId, &[u8]), TagError> {
    let mut value: u64 = 0;
    for (i, &b) in frame.iter().enumerate().take(5) {
        value |= u64::from(b & 0x7f) << (7 * i);
        if b & 0x80 == 0 {
            let id = StreamId::try_from(value).map_err(|_| TagError { offset: i })?;
            return Ok((id, &frame[i + 1..]));
        }
    }
    Err(TagError { offset: frame.len().min(5) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_frames_round_trip_their_tag() {
        for id in [0, 1, 127, 128, 300, 16_383, 16_384, u32::MAX] {
            let f = data_frame(id, &[9, 8, 7]);
            assert_eq!(split_data_frame(&f), Ok((id, &[9u8, 8, 7][..])), "{id}");
        }
        assert_eq!(&data_frame(1, &[0xfc])[..], &[0x01, 0xfc]);
        assert_eq!(&data_frame(300, &[])[..], &[0xac, 0x02]);
        assert_eq!(split_data_frame(&[0x80, 0x80]), Err(TagError { offset: 2 }));
        assert_eq!(split_data_frame(&[0xff, 0xff, 0xff, 0xff, 0x7f]), Err(TagError { offset: 4 }));
    }

    #[test]
    fn messages_have_the_documented_json() {
        let m = parse_client_message(r#"{"type":"hello","name":"ada","token":"t"}"#).unwrap();
        assert_eq!(
            m,
            ClientMessage::Hello(Hello { name: Some("ada".into()), token: Some("t".into()), ..Hello::default() })
        );
        assert!(parse_client_message(r#"{"type":"hello","nmae":"ada"}"#).is_err());
        let joined = ServerMessage::Joined(StreamInfo { stream: 3, name: "ben".into(), model: "default".into() });
        assert_eq!(&joined.to_json()[..], br#"{"type":"joined","stream":3,"name":"ben","model":"default"}"#);
        let room = ServerMessage::Room { room: "demo".into(), you: None, streams: vec![], viewers: 2 };
        assert_eq!(&room.to_json()[..], br#"{"type":"room","room":"demo","streams":[],"viewers":2}"#);
        let e = ServerMessage::error("bad_token", "room demo: wrong token");
        assert_eq!(&e.to_json()[..], br#"{"type":"error","code":"bad_token","message":"room demo: wrong token"}"#);
    }
}
