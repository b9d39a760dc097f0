//! Counters every part of the server bumps, and their Prometheus text form for `GET /metrics`.

use std::fmt::Write;
use std::sync::atomic::{AtomicU64, Ordering};

/// The server's counters and gauges. Relaxed atomics: each number is exact, their mutual
/// consistency at one instant is not promised.
#[derive(Debug, Default)]
pub struct Metrics {
    /// TCP connections accepted since start.
    pub connections_accepted: AtomicU64,
    /// TCP connections refused by the total or per-IP cap.
    pub connections_refused: AtomicU64,
    /// TCP connections open now.
    pub connections_open: AtomicU64,
    /// Participant sockets open now.
    pub participants: AtomicU64,
    /// Viewer sockets open now.
    pub viewers: AtomicU64,
    /// Frames publishers sent that decoded.
    pub frames_received: AtomicU64,
    /// Frames relayed (encoded once, put into every receiver's queue).
    pub frames_published: AtomicU64,
    /// Messages refused as bad (undecodable, out of range, out of order).
    pub bad_frames: AtomicU64,
    /// Frames dropped by the per-stream frame-rate cap.
    pub rate_limited_frames: AtomicU64,
    /// Data messages written to sockets.
    pub packets_sent: AtomicU64,
    /// Bytes of data messages written to sockets.
    pub bytes_sent: AtomicU64,
    /// Writes to sockets (one carries every message that was ready).
    pub socket_writes: AtomicU64,
    /// Overflows of receivers' queues (each drops every data message the queue held), exported
    /// as `receiver_queue_overflows_total`. The packets dropped are counted by the queues
    /// themselves: see [`Metrics::render`].
    pub packets_dropped: AtomicU64,
    /// Data messages dropped by the queues of receivers that have left (those of receivers still
    /// there are added at each scrape).
    pub packets_dropped_by_departed: AtomicU64,
    /// The highest `packets_dropped_total` exported, so that it never goes down (a receiver
    /// leaving a room no longer listed, say).
    packets_dropped_exported: AtomicU64,
    /// Connections closed for a request head or body slower than its limit, or a keep-alive idle
    /// longer than its limit.
    pub http_timeouts: AtomicU64,
    /// Sockets closed for sending too much, too badly or too slowly reading.
    pub sockets_closed_by_policy: AtomicU64,
    /// Renderers (a stream drawn with one setting for its viewers) running now.
    pub renderers: AtomicU64,
    /// Frames drawn for `frame` viewers (once per renderer, however many watch it).
    pub frames_rendered: AtomicU64,
    /// Textures composed for `texture` viewers (once per renderer).
    pub textures_composed: AtomicU64,
    /// Recordings being written now.
    pub recordings_open: AtomicU64,
    /// Packets a recording skipped because its writer fell behind.
    pub recording_packets_dropped: AtomicU64,
    /// Recordings not made because `max_recordings` were being written.
    pub recordings_refused: AtomicU64,
    /// Messages this node published to NATS (stream packets, key requests).
    pub cluster_messages_out: AtomicU64,
    /// Stream packets this node received from NATS.
    pub cluster_messages_in: AtomicU64,
    /// Messages for NATS dropped: the outbox was full or the connection down.
    pub cluster_outbox_dropped: AtomicU64,
    /// Remote packets held back because one before them was lost (until the next key packet).
    pub cluster_gaps: AtomicU64,
    /// Messages from NATS that were not what their subject promised.
    pub cluster_bad_messages: AtomicU64,
    /// Packets of streams not known yet that could not be kept until their stream came.
    pub cluster_early_dropped: AtomicU64,
    /// Key packets this node asked other nodes for.
    pub cluster_key_requests_sent: AtomicU64,
    /// Key packet requests other nodes sent to this one.
    pub cluster_key_requests_received: AtomicU64,
    /// Replays playing now.
    pub replays_running: AtomicU64,
}

/// Adds 1.
pub(crate) fn inc(counter: &AtomicU64) {
    counter.fetch_add(1, Ordering::Relaxed);
}

/// Subtracts 1.
pub(crate) fn dec(counter: &AtomicU64) {
    counter.fetch_sub(1, Ordering::Relaxed);
}

impl Metrics {
    /// The Prometheus text exposition, with what the rooms know added: how many there are, the
    /// longest data queue any of their receivers has had, and the data messages their receivers'
    /// queues have dropped (`live_dropped`; with those of departed receivers, this is
    /// `packets_dropped_total`).
    pub fn render(&self, rooms: usize, queue_high_water: usize, live_dropped: u64) -> String {
        let total = self.packets_dropped_by_departed.load(Ordering::Relaxed) + live_dropped;
        let dropped = AtomicU64::new(self.packets_dropped_exported.fetch_max(total, Ordering::Relaxed).max(total));
        let rows: [(&str, &str, &str, &AtomicU64); 31] = [
            ("connections_accepted_total", "counter", "TCP connections accepted", &self.connections_accepted),
            ("connections_refused_total", "counter", "TCP connections refused by a cap", &self.connections_refused),
            ("connections_open", "gauge", "TCP connections open", &self.connections_open),
            ("participants", "gauge", "participant sockets open", &self.participants),
            ("viewers", "gauge", "viewer sockets open", &self.viewers),
            ("frames_received_total", "counter", "frames publishers sent that decoded", &self.frames_received),
            ("frames_published_total", "counter", "frames relayed to receivers", &self.frames_published),
            ("bad_frames_total", "counter", "publisher messages refused", &self.bad_frames),
            ("rate_limited_frames_total", "counter", "frames over the fps cap", &self.rate_limited_frames),
            ("packets_sent_total", "counter", "data messages written to sockets", &self.packets_sent),
            ("bytes_sent_total", "counter", "bytes of data messages written", &self.bytes_sent),
            ("socket_writes_total", "counter", "writes of ready messages to sockets", &self.socket_writes),
            ("packets_dropped_total", "counter", "data messages receivers' queues dropped", &dropped),
            ("receiver_queue_overflows_total", "counter", "overflows of receivers' queues", &self.packets_dropped),
            (
                "http_timeouts_total",
                "counter",
                "connections closed for a slow request or an idle keep-alive",
                &self.http_timeouts,
            ),
            ("sockets_closed_by_policy_total", "counter", "sockets closed by a limit", &self.sockets_closed_by_policy),
            ("renderers", "gauge", "renderers running", &self.renderers),
            ("frames_rendered_total", "counter", "frames drawn for frame viewers", &self.frames_rendered),
            ("textures_composed_total", "counter", "textures composed for texture viewers", &self.textures_composed),
            ("recordings_open", "gauge", "recordings being written", &self.recordings_open),
            (
                "recording_packets_dropped_total",
                "counter",
                "packets recordings skipped",
                &self.recording_packets_dropped,
            ),
            ("recordings_refused_total", "counter", "recordings refused by max_recordings", &self.recordings_refused),
            ("replays_running", "gauge", "recorded files being replayed", &self.replays_running),
            ("cluster_messages_out_total", "counter", "messages published to NATS", &self.cluster_messages_out),
            ("cluster_messages_in_total", "counter", "stream packets received from NATS", &self.cluster_messages_in),
            (
                "cluster_outbox_dropped_total",
                "counter",
                "messages for NATS dropped (outbox full or disconnected)",
                &self.cluster_outbox_dropped,
            ),
            ("cluster_gaps_total", "counter", "remote packets held back after a gap", &self.cluster_gaps),
            ("cluster_bad_messages_total", "counter", "malformed messages from NATS", &self.cluster_bad_messages),
            (
                "cluster_early_dropped_total",
                "counter",
                "packets of streams not known yet, let go before their stream came",
                &self.cluster_early_dropped,
            ),
            (
                "cluster_key_requests_sent_total",
                "counter",
                "key packets asked of other nodes",
                &self.cluster_key_requests_sent,
            ),
            (
                "cluster_key_requests_received_total",
                "counter",
                "key packets other nodes asked for",
                &self.cluster_key_requests_received,
            ),
        ];
        let mut out = String::new();
        for (name, kind, help, value) in rows {
            let _ = writeln!(out, "# HELP facecast_{name} {help}.\n# TYPE facecast_{name} {kind}");
            let _ = writeln!(out, "facecast_{name} {}", value.load(Ordering::Relaxed));
        }
        let _ = writeln!(out, "# HELP facecast_rooms Rooms open.\n# TYPE facecast_rooms gauge\nfacecast_rooms {rooms}");
        let _ = writeln!(
            out,
            "# HELP facecast_receiver_queue_high_water Longest data queue of a connected receiver.\n# TYPE facecast_receiver_queue_high_water gauge\nfacecast_receiver_queue_high_water {queue_high_water}"
        );
        out
    }
}
