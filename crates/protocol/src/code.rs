//! The error codes: one enum for every code the server sends (`docs/protocol.md`, "Errors",
//! "Refusals" and the HTTP answers), each with its wire name, its HTTP status where it answers a
//! request and its close code where it refuses or closes a socket.

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::close::{CLOSE_GOING_AWAY, CLOSE_POLICY, CLOSE_TOO_BIG, CLOSE_TRY_AGAIN_LATER};

/// A machine-readable error code, as `error` messages and HTTP error bodies carry it.
///
/// A client keeps a code it does not know as [`ErrorCode::Other`]: another server (or a newer
/// one) may send codes this crate has never heard of.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// The first message is not a hello, or none came in time.
    NoHello,
    /// A text frame that is not a known message, or a second hello.
    BadMessage,
    /// A wrong or missing join, view or admin token.
    BadToken,
    /// A room or participant name that is not allowed.
    BadName,
    /// A hello's `model` is not one of the server's.
    BadModel,
    /// A viewer hello's `mode`, `size`, `fps` or `format` (named in the message).
    BadMode,
    /// A hello field of the other role: `mode`, `size`, `fps` or `format` on a participant
    /// socket, `name` or `model` on a viewer socket.
    WrongRole,
    /// Another participant of the room has that name.
    NameTaken,
    /// `max_participants_per_room` or `max_viewers_per_room` reached.
    RoomFull,
    /// The room has given out every stream id (2^32 joins): it takes no more participants.
    RoomExhausted,
    /// No such room (or it was deleted).
    NoRoom,
    /// A packet that does not decode, or a frame number that does not increase.
    BadFrame,
    /// `.fap` text that does not parse.
    BadText,
    /// A FAP value outside its range.
    OutOfRange,
    /// A frame rate above `max_fps` or below one frame an hour.
    BadRate,
    /// Frames above `max_fps`, dropped.
    RateLimited,
    /// A viewer sent data.
    NotAllowed,
    /// A message above `max_message_bytes`.
    TooBig,
    /// A `texture` or `frame` viewer's stream cannot be drawn on the server.
    RenderUnavailable,
    /// Drawing or encoding a stream failed.
    RenderFailed,
    /// The address has `max_rendered_viewers_per_ip` rendered viewers open.
    RenderLimit,
    /// The WebSocket upgrade's `Origin` is not allowed.
    BadOrigin,
    /// `POST /api/rooms`: the name is taken.
    RoomExists,
    /// A request body that is not what the endpoint takes.
    BadRequest,
    /// `max_rooms` reached.
    TooManyRooms,
    /// No such face model.
    NoModel,
    /// No such model asset or PERI image.
    NoAsset,
    /// No participant of that name in the room.
    NoParticipant,
    /// Replay asked of a server started without `--record-dir`.
    ReplayOff,
    /// A replay's `file` that is not a plain file name in the record folder.
    BadFile,
    /// No such recording.
    NoFile,
    /// A recording of another room, asked with a room's join token.
    OtherRoom,
    /// A recording that does not decode, has no frames or a rate out of bounds.
    BadRecording,
    /// `max_replays` are playing.
    TooManyReplays,
    /// Something failed inside the server.
    Internal,
    /// A clustered node cannot reach the cluster (NATS) to create, join or delete a room; try
    /// again later.
    ClusterUnavailable,
    /// A code this crate does not know, kept as it came.
    Other(String),
}

impl ErrorCode {
    /// Every code the server sends (all but [`ErrorCode::Other`]).
    pub const ALL: [ErrorCode; 36] = [
        ErrorCode::NoHello,
        ErrorCode::BadMessage,
        ErrorCode::BadToken,
        ErrorCode::BadName,
        ErrorCode::BadModel,
        ErrorCode::BadMode,
        ErrorCode::WrongRole,
        ErrorCode::NameTaken,
        ErrorCode::RoomFull,
        ErrorCode::RoomExhausted,
        ErrorCode::NoRoom,
        ErrorCode::BadFrame,
        ErrorCode::BadText,
        ErrorCode::OutOfRange,
        ErrorCode::BadRate,
        ErrorCode::RateLimited,
        ErrorCode::NotAllowed,
        ErrorCode::TooBig,
        ErrorCode::RenderUnavailable,
        ErrorCode::RenderFailed,
        ErrorCode::RenderLimit,
        ErrorCode::BadOrigin,
        ErrorCode::RoomExists,
        ErrorCode::BadRequest,
        ErrorCode::TooManyRooms,
        ErrorCode::NoModel,
        ErrorCode::NoAsset,
        ErrorCode::NoParticipant,
        ErrorCode::ReplayOff,
        ErrorCode::BadFile,
        ErrorCode::NoFile,
        ErrorCode::OtherRoom,
        ErrorCode::BadRecording,
        ErrorCode::TooManyReplays,
        ErrorCode::Internal,
        ErrorCode::ClusterUnavailable,
    ];

    /// Its name on the wire.
    pub fn as_str(&self) -> &str {
        match self {
            ErrorCode::NoHello => "no_hello",
            ErrorCode::BadMessage => "bad_message",
            ErrorCode::BadToken => "bad_token",
            ErrorCode::BadName => "bad_name",
            ErrorCode::BadModel => "bad_model",
            ErrorCode::BadMode => "bad_mode",
            ErrorCode::WrongRole => "wrong_role",
            ErrorCode::NameTaken => "name_taken",
            ErrorCode::RoomFull => "room_full",
            ErrorCode::RoomExhausted => "room_exhausted",
            ErrorCode::NoRoom => "no_room",
            ErrorCode::BadFrame => "bad_frame",
            ErrorCode::BadText => "bad_text",
            ErrorCode::OutOfRange => "out_of_range",
            ErrorCode::BadRate => "bad_rate",
            ErrorCode::RateLimited => "rate_limited",
            ErrorCode::NotAllowed => "not_allowed",
            ErrorCode::TooBig => "too_big",
            ErrorCode::RenderUnavailable => "render_unavailable",
            ErrorCode::RenderFailed => "render_failed",
            ErrorCode::RenderLimit => "render_limit",
            ErrorCode::BadOrigin => "bad_origin",
            ErrorCode::RoomExists => "room_exists",
            ErrorCode::BadRequest => "bad_request",
            ErrorCode::TooManyRooms => "too_many_rooms",
            ErrorCode::NoModel => "no_model",
            ErrorCode::NoAsset => "no_asset",
            ErrorCode::NoParticipant => "no_participant",
            ErrorCode::ReplayOff => "replay_off",
            ErrorCode::BadFile => "bad_file",
            ErrorCode::NoFile => "no_file",
            ErrorCode::OtherRoom => "other_room",
            ErrorCode::BadRecording => "bad_recording",
            ErrorCode::TooManyReplays => "too_many_replays",
            ErrorCode::Internal => "internal",
            ErrorCode::ClusterUnavailable => "cluster_unavailable",
            ErrorCode::Other(code) => code,
        }
    }

    /// The code of a wire name; one it does not know is [`ErrorCode::Other`].
    pub fn parse(name: &str) -> ErrorCode {
        ErrorCode::ALL.into_iter().find(|c| c.as_str() == name).unwrap_or_else(|| ErrorCode::Other(name.to_owned()))
    }

    /// The HTTP status it answers a request with; `None` for codes only sockets get.
    pub fn http_status(&self) -> Option<u16> {
        Some(match self {
            ErrorCode::BadRequest | ErrorCode::BadName | ErrorCode::BadFile | ErrorCode::BadRecording => 400,
            ErrorCode::BadToken => 401,
            ErrorCode::BadOrigin | ErrorCode::ReplayOff | ErrorCode::OtherRoom => 403,
            ErrorCode::NoRoom | ErrorCode::NoModel | ErrorCode::NoAsset | ErrorCode::NoParticipant => 404,
            ErrorCode::NoFile => 404,
            ErrorCode::RoomExists | ErrorCode::NameTaken => 409,
            ErrorCode::Internal => 500,
            ErrorCode::TooManyRooms | ErrorCode::TooManyReplays | ErrorCode::RoomFull => 503,
            ErrorCode::RoomExhausted | ErrorCode::ClusterUnavailable => 503,
            _ => return None,
        })
    }

    /// The close code a socket refused (or closed) with it gets; `None` for the codes after
    /// which a socket stays open (a bad frame is counted, a render error ends only images).
    pub fn close_code(&self) -> Option<u16> {
        Some(match self {
            ErrorCode::NoHello
            | ErrorCode::BadMessage
            | ErrorCode::BadToken
            | ErrorCode::BadName
            | ErrorCode::BadModel
            | ErrorCode::BadMode
            | ErrorCode::WrongRole
            | ErrorCode::NameTaken
            | ErrorCode::RoomExhausted => CLOSE_POLICY,
            ErrorCode::RoomFull | ErrorCode::RenderLimit | ErrorCode::ClusterUnavailable => CLOSE_TRY_AGAIN_LATER,
            ErrorCode::NoRoom => CLOSE_GOING_AWAY,
            ErrorCode::TooBig => CLOSE_TOO_BIG,
            _ => return None,
        })
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialEq<str> for ErrorCode {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for ErrorCode {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

impl Serialize for ErrorCode {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for ErrorCode {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = std::borrow::Cow::<'de, str>::deserialize(deserializer)?;
        Ok(ErrorCode::parse(&name))
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use super::*;

    #[test]
    fn wire_names_are_unique_and_round_trip() {
        let names: HashSet<&str> = ErrorCode::ALL.iter().map(ErrorCode::as_str).collect();
        assert_eq!(names.len(), ErrorCode::ALL.len(), "no two codes share a wire name");
        for code in ErrorCode::ALL {
            assert_eq!(ErrorCode::parse(code.as_str()), code);
            let json = serde_json::to_string(&code).unwrap();
            assert_eq!(json, format!("\"{code}\""));
            assert_eq!(serde_json::from_str::<ErrorCode>(&json).unwrap(), code);
            let name = code.as_str();
            assert!(!name.is_empty() && name.bytes().all(|b| b.is_ascii_lowercase() || b == b'_'), "{name}");
            assert!(
                code.http_status().is_some()
                    || code.close_code().is_some()
                    || code.as_str().contains("render")
                    || matches!(
                        code,
                        ErrorCode::BadFrame
                            | ErrorCode::BadText
                            | ErrorCode::OutOfRange
                            | ErrorCode::BadRate
                            | ErrorCode::RateLimited
                            | ErrorCode::NotAllowed
                    ),
                "{name} is sent somewhere"
            );
        }
    }

    #[test]
    fn unknown_codes_are_kept() {
        let other: ErrorCode = serde_json::from_str("\"quota_exceeded\"").unwrap();
        assert_eq!(other, ErrorCode::Other("quota_exceeded".into()));
        assert_eq!(other.as_str(), "quota_exceeded");
        assert_eq!((other.http_status(), other.close_code()), (None, None));
        assert_eq!(serde_json::to_string(&other).unwrap(), "\"quota_exceeded\"");
        assert!(ErrorCode::TooBig == "too_big");
    }

    #[test]
    fn statuses_and_close_codes_are_the_documented_ones() {
        assert_eq!(ErrorCode::BadToken.http_status(), Some(401));
        assert_eq!(ErrorCode::BadToken.close_code(), Some(1008));
        assert_eq!(ErrorCode::NoRoom.close_code(), Some(1001));
        assert_eq!(ErrorCode::RoomFull.close_code(), Some(1013));
        assert_eq!(ErrorCode::TooBig.close_code(), Some(1009));
        assert_eq!(ErrorCode::BadFrame.close_code(), None);
        assert_eq!(ErrorCode::RoomExists.http_status(), Some(409));
    }
}
