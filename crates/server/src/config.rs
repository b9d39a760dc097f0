//! What an operator can set: the address to bind, which rooms exist at start, who may connect and
//! every limit that guards the server against untrusted peers. Read from a JSON file (`--config`);
//! every field has a default, and unknown fields are refused so that a typo is not silently ignored.

use std::fmt;
use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use serde::Deserialize;

/// The whole configuration.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Where to listen. Loopback by default: serving on a network belongs behind a TLS proxy.
    pub bind: SocketAddr,
    /// Whether to open the public room `demo` with three built-in participants.
    pub demo: bool,
    /// Browser origins allowed to open WebSockets besides the server's own (`"*"` allows any).
    /// Requests without an `Origin` header (non-browser clients) are always allowed.
    pub allowed_origins: Vec<String>,
    /// When set, `POST /api/rooms` needs `Authorization: Bearer <admin_token>`.
    pub admin_token: Option<String>,
    /// The face models participants may choose, by name; the first is the default.
    pub models: Vec<String>,
    /// Where publish sessions are recorded as `.fcs` files, and the only folder replays read
    /// from (`--record-dir`). `None`: nothing is recorded and replay is off.
    pub record_dir: Option<std::path::PathBuf>,
    /// The limits.
    pub limits: Limits,
    /// Set to join a cluster of nodes over NATS (`--nats`, `docs/cluster.md`); `None` runs alone.
    pub cluster: Option<ClusterConfig>,
}

/// How a node joins its cluster: the NATS servers, its name, its credentials and TLS.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClusterConfig {
    /// The NATS servers, `nats://HOST:PORT` (or `tls://`); the client picks one and fails over.
    pub nats: Vec<String>,
    /// This node's name in the cluster: 1 to 64 ASCII letters, digits, `-` or `_`, unique among
    /// the nodes (`None`: `node-` and 8 random hex digits).
    pub node: Option<String>,
    /// A NATS `.creds` file (JWT and NKey seed).
    pub credentials_file: Option<std::path::PathBuf>,
    /// A NATS user name (with `password`).
    pub user: Option<String>,
    /// The user's password.
    pub password: Option<String>,
    /// A NATS authentication token.
    pub token: Option<String>,
    /// Refuse a NATS server that does not speak TLS.
    pub tls_required: bool,
    /// PEM certificates to trust for the NATS servers (besides the system's).
    pub tls_ca_file: Option<std::path::PathBuf>,
    /// A PEM client certificate for mutual TLS (with `tls_key_file`).
    pub tls_cert_file: Option<std::path::PathBuf>,
    /// The client certificate's PEM key.
    pub tls_key_file: Option<std::path::PathBuf>,
    /// How often the node says it is alive (and how many viewers it has in each room).
    pub heartbeat_ms: u64,
    /// A node not heard from for this long is dead: its participants leave on every other node.
    pub node_timeout_ms: u64,
    /// Packets waiting to be written to NATS; beyond it they are dropped (and counted), and the
    /// other nodes resume from the next key packet.
    pub outbox_packets: usize,
    /// How long one key-value operation (room, roster) may take before the node answers
    /// `cluster_unavailable`.
    pub kv_timeout_ms: u64,
}

impl Default for ClusterConfig {
    fn default() -> Self {
        ClusterConfig {
            nats: Vec::new(),
            node: None,
            credentials_file: None,
            user: None,
            password: None,
            token: None,
            tls_required: false,
            tls_ca_file: None,
            tls_cert_file: None,
            tls_key_file: None,
            heartbeat_ms: 500,
            node_timeout_ms: 3_000,
            outbox_packets: 65_536,
            kv_timeout_ms: 2_000,
        }
    }
}

impl ClusterConfig {
    /// `heartbeat_ms` as a duration.
    pub fn heartbeat(&self) -> Duration {
        Duration::from_millis(self.heartbeat_ms.max(1))
    }
    /// `node_timeout_ms` as a duration.
    pub fn node_timeout(&self) -> Duration {
        Duration::from_millis(self.node_timeout_ms.max(1))
    }
    /// `kv_timeout_ms` as a duration.
    pub fn kv_timeout(&self) -> Duration {
        Duration::from_millis(self.kv_timeout_ms.max(1))
    }

    fn check(&self) -> Result<(), ConfigError> {
        if self.nats.is_empty() {
            return Err(ConfigError::Invalid { field: "cluster.nats", expected: "at least one nats:// URL" });
        }
        if let Some(node) = &self.node
            && !crate::cluster::is_valid_node_name(node)
        {
            return Err(ConfigError::Invalid {
                field: "cluster.node",
                expected: "1 to 64 ASCII letters, digits, '-' or '_'",
            });
        }
        if self.heartbeat_ms == 0 || self.node_timeout_ms < 2 * self.heartbeat_ms {
            return Err(ConfigError::Invalid {
                field: "cluster.node_timeout_ms",
                expected: "at least twice cluster.heartbeat_ms, which is above 0",
            });
        }
        if self.outbox_packets == 0 || self.kv_timeout_ms == 0 {
            return Err(ConfigError::Invalid {
                field: "cluster.outbox_packets",
                expected: "outbox_packets and kv_timeout_ms above 0",
            });
        }
        if self.tls_cert_file.is_some() != self.tls_key_file.is_some() {
            return Err(ConfigError::Invalid {
                field: "cluster.tls_cert_file",
                expected: "tls_cert_file and tls_key_file together",
            });
        }
        if self.user.is_some() != self.password.is_some() {
            return Err(ConfigError::Invalid { field: "cluster.user", expected: "user and password together" });
        }
        Ok(())
    }
}

impl Default for Config {
    fn default() -> Self {
        Config {
            bind: SocketAddr::from(([127, 0, 0, 1], 8080)),
            demo: true,
            allowed_origins: Vec::new(),
            admin_token: None,
            models: vec!["default".to_owned()],
            record_dir: None,
            limits: Limits::default(),
            cluster: None,
        }
    }
}

/// Every bound the server enforces. Durations are in milliseconds in the file.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Open TCP connections, all peers together.
    pub max_connections: usize,
    /// Open TCP connections from one IP address.
    pub max_connections_per_ip: usize,
    /// Rooms that may exist at once.
    pub max_rooms: usize,
    /// Participants (publishers) in one room.
    pub max_participants_per_room: usize,
    /// View-only watchers in one room.
    pub max_viewers_per_room: usize,
    /// The largest WebSocket message a peer may send; bigger ones close the socket with 1009.
    pub max_message_bytes: usize,
    /// Frames per second one stream may publish; frames beyond it are dropped (and counted).
    pub max_fps: u32,
    /// Bad frames tolerated within `bad_frame_window_ms`; one more closes the socket with 1008.
    pub max_bad_frames: u32,
    /// The window over which bad frames are counted.
    pub bad_frame_window_ms: u64,
    /// Data packets one receiver may have queued; beyond it the queue skips to the next key packet.
    pub receiver_queue_packets: usize,
    /// Control messages one receiver may have queued; beyond it the receiver is closed as too slow.
    pub receiver_queue_control: usize,
    /// A key packet forced for receivers that lost packets comes at most this often per stream.
    pub key_refresh_min_interval_ms: u64,
    /// How often the server pings each socket.
    pub ping_interval_ms: u64,
    /// A socket from which nothing (not even a pong) arrives for this long is closed.
    pub idle_timeout_ms: u64,
    /// How long a new socket has to send its `hello`.
    pub hello_timeout_ms: u64,
    /// How long the server waits for the peer's close frame after sending its own.
    pub close_linger_ms: u64,
    /// How long graceful shutdown waits for sockets to finish before giving up on them.
    pub shutdown_grace_ms: u64,
    /// The kernel send buffer of every accepted socket (`SO_SNDBUF`). `None` leaves it to the
    /// kernel's autotuning, which may grow to megabytes for a viewer that stops reading; a fixed
    /// size bounds that memory (FAP streams need little: a few kbit/s each).
    pub socket_send_buffer_bytes: Option<u32>,
    /// How long a connection has, from its start or from the first byte after an idle keep-alive,
    /// to send a whole request head; a slower or silent one is closed.
    pub request_head_timeout_ms: u64,
    /// How long a request's body may take to arrive, from its head; a slower one is answered
    /// `408` and the connection closed.
    pub request_body_timeout_ms: u64,
    /// How long a keep-alive connection may sit idle between requests before it is closed.
    pub keep_alive_idle_ms: u64,

    // The rendered viewer modes (`texture`, `frame`; `crate::render`).
    /// The largest `size` a `frame` viewer may ask for (pixels, square).
    pub max_render_size: u32,
    /// The `size` of a `frame` viewer that names none.
    pub default_render_size: u32,
    /// The highest `fps` a `frame` viewer may ask for; also caps the stream's own rate.
    pub max_render_fps: u32,
    /// Renderers (one per stream and setting being watched) that may run at once, all rooms.
    pub max_renderers: usize,
    /// `texture` and `frame` viewers one address may have open at once (all rooms); the next is
    /// refused (`render_limit`, close 1013). With `size` snapping to a few sizes
    /// (`facecast_protocol::FRAME_SIZES`) this bounds the renderers one client makes per stream.
    pub max_rendered_viewers_per_ip: usize,
    /// Images one `frame` viewer may have queued; beyond it older ones are dropped.
    pub render_queue_images: usize,
    /// JPEG quality, 1 to 100.
    pub jpeg_quality: u8,
    /// A recording stops (the session goes on) when its file would pass this size.
    pub max_recording_bytes: u64,
    /// A recording stops (the session goes on) after this many seconds.
    pub max_recording_secs: u64,
    /// Recordings being written at once, all rooms together; a publisher beyond it goes
    /// unrecorded (a recording is open from its first packet to the session's end).
    pub max_recordings: usize,
    /// Recordings larger than this are not replayed (a replay reads its file into memory).
    pub max_replay_file_bytes: u64,
    /// Replays playing at once, all rooms together.
    pub max_replays: usize,
    /// A room made through `POST /api/rooms` is deleted once nobody has been in it for this long
    /// (0: never). The demo room stays.
    pub empty_room_ttl_ms: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_connections: 10_000,
            max_connections_per_ip: 256,
            max_rooms: 1_000,
            max_participants_per_room: 32,
            max_viewers_per_room: 10_000,
            max_message_bytes: 64 * 1024,
            max_fps: 100,
            max_bad_frames: 10,
            bad_frame_window_ms: 10_000,
            receiver_queue_packets: 512,
            receiver_queue_control: 256,
            key_refresh_min_interval_ms: 1_000,
            ping_interval_ms: 15_000,
            idle_timeout_ms: 45_000,
            hello_timeout_ms: 10_000,
            close_linger_ms: 2_000,
            shutdown_grace_ms: 5_000,
            socket_send_buffer_bytes: None,
            request_head_timeout_ms: 10_000,
            request_body_timeout_ms: 30_000,
            keep_alive_idle_ms: 30_000,
            max_render_size: 1024,
            default_render_size: 256,
            max_render_fps: 30,
            max_renderers: 64,
            max_rendered_viewers_per_ip: 8,
            render_queue_images: 8,
            jpeg_quality: 85,
            max_recording_bytes: 256 * 1024 * 1024,
            max_recording_secs: 4 * 3600,
            max_recordings: 64,
            max_replay_file_bytes: 64 * 1024 * 1024,
            max_replays: 16,
            empty_room_ttl_ms: 600_000,
        }
    }
}

impl Limits {
    /// `bad_frame_window_ms` as a duration.
    pub fn bad_frame_window(&self) -> Duration {
        Duration::from_millis(self.bad_frame_window_ms)
    }
    /// `key_refresh_min_interval_ms` as a duration.
    pub fn key_refresh_min_interval(&self) -> Duration {
        Duration::from_millis(self.key_refresh_min_interval_ms)
    }
    /// `ping_interval_ms` as a duration.
    pub fn ping_interval(&self) -> Duration {
        Duration::from_millis(self.ping_interval_ms.max(1))
    }
    /// `empty_room_ttl_ms` as a duration; `None` when rooms never expire.
    pub fn empty_room_ttl(&self) -> Option<Duration> {
        (self.empty_room_ttl_ms > 0).then(|| Duration::from_millis(self.empty_room_ttl_ms))
    }

    /// `idle_timeout_ms` as a duration.
    pub fn idle_timeout(&self) -> Duration {
        Duration::from_millis(self.idle_timeout_ms.max(1))
    }
    /// `hello_timeout_ms` as a duration.
    pub fn hello_timeout(&self) -> Duration {
        Duration::from_millis(self.hello_timeout_ms.max(1))
    }
    /// `close_linger_ms` as a duration.
    pub fn close_linger(&self) -> Duration {
        Duration::from_millis(self.close_linger_ms)
    }
    /// `request_head_timeout_ms` as a duration.
    pub fn request_head_timeout(&self) -> Duration {
        Duration::from_millis(self.request_head_timeout_ms)
    }
    /// `request_body_timeout_ms` as a duration.
    pub fn request_body_timeout(&self) -> Duration {
        Duration::from_millis(self.request_body_timeout_ms)
    }
    /// `keep_alive_idle_ms` as a duration.
    pub fn keep_alive_idle(&self) -> Duration {
        Duration::from_millis(self.keep_alive_idle_ms)
    }
    /// `shutdown_grace_ms` as a duration.
    pub fn shutdown_grace(&self) -> Duration {
        Duration::from_millis(self.shutdown_grace_ms)
    }
}

/// A configuration file that could not be used.
#[derive(Debug)]
pub enum ConfigError {
    /// The file could not be read.
    Read(std::io::Error),
    /// The JSON is malformed or names an unknown field (serde's message has line and column).
    Parse(serde_json::Error),
    /// A value is out of its allowed range.
    Invalid {
        /// The field.
        field: &'static str,
        /// What it must be.
        expected: &'static str,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Read(e) => write!(f, "cannot read: {e}"),
            ConfigError::Parse(e) => write!(f, "{e}"),
            ConfigError::Invalid { field, expected } => write!(f, "'{field}': expected {expected}"),
        }
    }
}

impl std::error::Error for ConfigError {}

impl Config {
    /// Reads a JSON configuration file; errors do not name the file (the caller does).
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(ConfigError::Read)?;
        Config::from_json(&text)
    }

    /// Parses and checks a JSON configuration.
    pub fn from_json(text: &str) -> Result<Config, ConfigError> {
        let config: Config = serde_json::from_str(text).map_err(ConfigError::Parse)?;
        config.check()?;
        Ok(config)
    }

    /// Checks the values that would make the server useless or unsafe.
    pub fn check(&self) -> Result<(), ConfigError> {
        let l = &self.limits;
        let positive: [(&'static str, usize); 16] = [
            ("limits.max_connections", l.max_connections),
            ("limits.max_connections_per_ip", l.max_connections_per_ip),
            ("limits.max_rooms", l.max_rooms),
            ("limits.max_participants_per_room", l.max_participants_per_room),
            ("limits.max_viewers_per_room", l.max_viewers_per_room),
            ("limits.receiver_queue_packets", l.receiver_queue_packets),
            ("limits.receiver_queue_control", l.receiver_queue_control),
            ("limits.max_fps", l.max_fps as usize),
            ("limits.max_render_fps", l.max_render_fps as usize),
            ("limits.max_renderers", l.max_renderers),
            ("limits.max_rendered_viewers_per_ip", l.max_rendered_viewers_per_ip),
            ("limits.render_queue_images", l.render_queue_images),
            ("limits.jpeg_quality", usize::from(l.jpeg_quality)),
            ("limits.request_head_timeout_ms", usize::try_from(l.request_head_timeout_ms).unwrap_or(usize::MAX)),
            ("limits.request_body_timeout_ms", usize::try_from(l.request_body_timeout_ms).unwrap_or(usize::MAX)),
            ("limits.keep_alive_idle_ms", usize::try_from(l.keep_alive_idle_ms).unwrap_or(usize::MAX)),
        ];
        for (field, value) in positive {
            if value == 0 {
                return Err(ConfigError::Invalid { field, expected: "a number above 0" });
            }
        }
        if l.max_message_bytes < 1024 {
            return Err(ConfigError::Invalid { field: "limits.max_message_bytes", expected: "at least 1024" });
        }
        if l.jpeg_quality > 100 {
            return Err(ConfigError::Invalid { field: "limits.jpeg_quality", expected: "1 to 100" });
        }
        if l.default_render_size < facecast_protocol::MIN_FRAME_SIZE || l.default_render_size > l.max_render_size {
            return Err(ConfigError::Invalid {
                field: "limits.default_render_size",
                expected: "at least 16 and at most limits.max_render_size",
            });
        }
        if self.models.is_empty() {
            return Err(ConfigError::Invalid { field: "models", expected: "at least one model name" });
        }
        if let Some(cluster) = &self.cluster {
            cluster.check()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_file_keeps_the_other_defaults() {
        let c = Config::from_json(r#"{"demo": false, "limits": {"max_fps": 30}}"#).unwrap();
        assert!(!c.demo);
        assert_eq!(c.limits.max_fps, 30);
        assert_eq!(c.limits.max_message_bytes, Limits::default().max_message_bytes);
    }

    #[test]
    fn a_cluster_needs_a_server_a_valid_node_name_and_sane_timing() {
        let c = Config::from_json(r#"{"cluster": {"nats": ["nats://127.0.0.1:4222"], "node": "eu-1"}}"#).unwrap();
        let cluster = c.cluster.unwrap();
        assert_eq!((cluster.node.as_deref(), cluster.heartbeat_ms, cluster.node_timeout_ms), (Some("eu-1"), 500, 3000));
        for (json, field) in [
            (r#"{"cluster": {}}"#, "'cluster.nats'"),
            (r#"{"cluster": {"nats": ["nats://h:1"], "node": "a.b"}}"#, "'cluster.node'"),
            (
                r#"{"cluster": {"nats": ["nats://h:1"], "heartbeat_ms": 500, "node_timeout_ms": 900}}"#,
                "'cluster.node_timeout_ms'",
            ),
            (r#"{"cluster": {"nats": ["nats://h:1"], "tls_cert_file": "c.pem"}}"#, "'cluster.tls_cert_file'"),
            (r#"{"cluster": {"nats": ["nats://h:1"], "user": "u"}}"#, "'cluster.user'"),
        ] {
            let e = Config::from_json(json).unwrap_err().to_string();
            assert!(e.starts_with(field), "{json}: {e}");
        }
        let e = Config::from_json(r#"{"cluster": {"nats": ["nats://h:1"], "nodes": "a"}}"#).unwrap_err();
        assert!(e.to_string().contains("nodes"), "{e}");
    }

    #[test]
    fn unknown_fields_and_zero_limits_are_refused() {
        let e = Config::from_json(r#"{"limits": {"max_fsp": 30}}"#).unwrap_err();
        assert!(e.to_string().contains("max_fsp"), "{e}");
        let e = Config::from_json(r#"{"limits": {"max_connections": 0}}"#).unwrap_err();
        assert_eq!(e.to_string(), "'limits.max_connections': expected a number above 0");
    }
}
