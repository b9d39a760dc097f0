//! The client's errors.

use std::fmt;

use facecast_protocol::ErrorCode;

/// What went wrong talking to a server.
#[derive(Debug)]
pub enum ClientError {
    /// The URL is not one the client can use.
    Url {
        /// The URL given.
        url: String,
        /// What was expected.
        expected: &'static str,
    },
    /// The connection or the WebSocket handshake failed.
    Connect {
        /// The address tried.
        url: String,
        /// Why.
        error: String,
    },
    /// The server refused: an error message and/or a close frame.
    Refused {
        /// The room.
        room: String,
        /// The error code (`bad_token`, `name_taken`, …; one this client does not know is
        /// [`ErrorCode::Other`]).
        code: ErrorCode,
        /// The server's words.
        message: String,
    },
    /// The socket closed or broke before the job was done.
    Closed {
        /// The room.
        room: String,
        /// The close code, if a close frame came.
        code: Option<u16>,
        /// Its reason.
        reason: String,
    },
    /// The server sent something the protocol does not allow.
    Protocol {
        /// The room.
        room: String,
        /// What.
        message: String,
    },
    /// The room has several streams and none was named.
    Ambiguous {
        /// The room.
        room: String,
        /// The participants' names.
        streams: Vec<String>,
    },
    /// Frames could not be encoded for sending.
    Encode(String),
    /// An HTTP call failed.
    Http {
        /// The URL.
        url: String,
        /// Why.
        error: String,
    },
}

impl fmt::Display for ClientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClientError::Url { url, expected } => write!(f, "URL '{url}': expected {expected}"),
            ClientError::Connect { url, error } => write!(f, "{url}: cannot connect: {error}"),
            ClientError::Refused { room, code, message } => write!(f, "room {room}: refused ({code}): {message}"),
            ClientError::Closed { room, code: Some(code), reason } => {
                write!(
                    f,
                    "room {room}: the server closed the socket ({code}{}{reason})",
                    if reason.is_empty() { "" } else { ": " }
                )
            }
            ClientError::Closed { room, code: None, reason } => {
                write!(f, "room {room}: the connection ended: {reason}")
            }
            ClientError::Protocol { room, message } => {
                write!(f, "room {room}: the server broke the protocol: {message}")
            }
            ClientError::Ambiguous { room, streams } => write!(
                f,
                "room {room} has {} streams ({}); choose one with --stream",
                streams.len(),
                streams.join(", ")
            ),
            ClientError::Encode(e) => write!(f, "cannot encode the frames: {e}"),
            ClientError::Http { url, error } => write!(f, "{url}: {error}"),
        }
    }
}

impl std::error::Error for ClientError {}
