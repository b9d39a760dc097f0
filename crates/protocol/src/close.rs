//! WebSocket close codes (RFC 6455 §7.4.1) and the reasons the server gives with them
//! (`docs/protocol.md`, "Close codes").

/// The session ended normally.
pub const CLOSE_NORMAL: u16 = 1000;
/// The server is shutting down, the peer went quiet, or the room was deleted.
pub const CLOSE_GOING_AWAY: u16 = 1001;
/// The peer broke a rule: bad token, repeated bad frames, a taken name, no hello.
pub const CLOSE_POLICY: u16 = 1008;
/// A message above the size limit.
pub const CLOSE_TOO_BIG: u16 = 1009;
/// Something failed inside the server.
pub const CLOSE_INTERNAL: u16 = 1011;
/// A capacity limit: the room is full, too many rendered viewers.
pub const CLOSE_TRY_AGAIN_LATER: u16 = 1013;

/// SIGINT or SIGTERM to the server (1001).
pub const REASON_SHUTDOWN: &str = "server shutting down";
/// Nothing heard for `idle_timeout_ms` (1001).
pub const REASON_IDLE: &str = "idle timeout";
/// The room was deleted (1001).
pub const REASON_ROOM_CLOSED: &str = "room closed";
/// More than `max_bad_frames` bad messages from a participant (1008).
pub const REASON_TOO_MANY_BAD_FRAMES: &str = "too many bad frames";
/// More than `max_bad_frames` bad messages from a viewer (1008).
pub const REASON_TOO_MANY_BAD_MESSAGES: &str = "too many bad messages";
/// A receiver whose control messages piled up unsent (1008).
pub const REASON_SLOW_RECEIVER: &str = "receiver too slow";
/// `DELETE /api/rooms/{room}/participants/{name}` (1008).
pub const REASON_REMOVED: &str = "removed by the room's owner";

/// The most bytes of a close reason: RFC 6455 leaves 123 of a control frame's 125 to it.
pub const MAX_REASON_BYTES: usize = 123;

/// The one close reason of every message above the size limit (1009), before or after the hello;
/// the `too_big` error before the close names the message's size where it is known.
pub fn too_big_reason(limit: usize) -> String {
    format!("message above the limit of {limit} bytes")
}

/// `reason` cut to [`MAX_REASON_BYTES`], at the character boundary at or before byte 123.
pub fn close_reason(reason: &str) -> &str {
    let mut end = reason.len().min(MAX_REASON_BYTES);
    while !reason.is_char_boundary(end) {
        end -= 1;
    }
    &reason[..end]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_are_cut_at_a_character_boundary_within_123_bytes() {
        assert_eq!(close_reason("short"), "short");
        let long = format!("room stand: name '{}'", "é".repeat(80));
        let cut = close_reason(&long);
        assert_eq!(cut.len(), 122, "the 53rd é would be bytes 123-124");
        assert!(long.starts_with(cut));
        assert_eq!(close_reason(&"a".repeat(200)).len(), 123);
        assert_eq!(too_big_reason(1024), "message above the limit of 1024 bytes");
    }
}
