//! # facecast-protocol
//!
//! The socket protocol of `docs/protocol.md`, declared once for the server (`crates/server`), the
//! Rust clients (`clients/rust`) and, through the vectors `tests/web_vectors.rs` writes from
//! these types, the browser's modules (`clients/web/js/protocol.js`, `wire.js`).
//!
//! - control messages, JSON in text frames: [`ClientMessage`] (the [`Hello`]s and `fap_text`)
//!   and [`ServerMessage`] (`room`, `joined`, `left`, `error`), with [`StreamInfo`];
//! - [`ErrorCode`]: every code the server sends, its wire name, HTTP status and close code;
//! - the close codes (`CLOSE_*`) and the fixed close reasons (`REASON_*`), [`close_reason`];
//! - the viewer modes: [`ViewMode`], [`ImageFormat`], the [`FRAME_SIZES`] a size snaps to;
//! - the bodies of `POST /api/rooms`: [`RoomRequest`], [`CreatedRoom`]; and of
//!   `POST /api/rooms/{room}/replay`: [`ReplayRequest`], [`ReplayStarted`];
//! - data frames, binary: a stream tag (LEB128) and a packet ([`data_frame`],
//!   [`split_data_frame`]), or tag 0 and an image ([`ImageHeader`], [`image_frame`],
//!   [`parse_data_frame`]).
//! - [`fuzz_checks`], the one public module: the properties the `protocol_*` fuzz targets check.
//!
//! **Invariant:** no I/O and no tokio: values in, bytes or text out, like `fap-codec`.
//!
//! ```
//! use facecast_protocol::{ErrorCode, ServerMessage, parse_server_message};
//!
//! let text = r#"{"type":"error","code":"room_full","message":"room stand: full (32 participants)"}"#;
//! let Ok(ServerMessage::Error { code, .. }) = parse_server_message(text) else { panic!() };
//! assert_eq!((code.close_code(), code.http_status()), (Some(1013), Some(503)));
//! assert_eq!(ErrorCode::parse("from_another_server"), ErrorCode::Other("from_another_server".into()));
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod close;
mod code;
mod control;
mod data;
mod http;
mod view;

pub mod fuzz_checks;

pub use close::{
    CLOSE_GOING_AWAY, CLOSE_INTERNAL, CLOSE_NORMAL, CLOSE_POLICY, CLOSE_TOO_BIG, CLOSE_TRY_AGAIN_LATER,
    MAX_REASON_BYTES, REASON_IDLE, REASON_REMOVED, REASON_ROOM_CLOSED, REASON_SHUTDOWN, REASON_SLOW_RECEIVER,
    REASON_TOO_MANY_BAD_FRAMES, REASON_TOO_MANY_BAD_MESSAGES, close_reason, too_big_reason,
};
pub use code::ErrorCode;
pub use control::{
    ClientMessage, Hello, MAX_NAME_BYTES, ParseError, Role, ServerMessage, StreamId, StreamInfo, is_valid_name,
    parse_client_message, parse_server_message,
};
pub use data::{
    DataFrame, DataFrameError, IMAGE_TAG, ImageFrameError, ImageHeader, ImageKind, MAX_TAG_BYTES, TagError, data_frame,
    image_frame, parse_data_frame, split_data_frame, write_data_frame,
};
pub use http::{CreatedRoom, ReplayRequest, ReplayStarted, RoomRequest, null_is_default};
pub use view::{FRAME_SIZES, ImageFormat, MIN_FRAME_SIZE, ViewMode, frame_size};
