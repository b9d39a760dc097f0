//! A room: its participants' streams and everyone who receives them.
//!
//! Each stream is encoded once, by the server, into shared `Bytes` (stream tag + packet) that go
//! into every receiver's queue by reference count. The server re-encodes what a publisher sends
//! (after decoding it to check it) rather than forwarding the publisher's bytes, so that it owns
//! the key-packet schedule: a late joiner gets at once a key packet made from the stream's current
//! state, and the stream's next packet is a key packet for everyone, from which the joiner follows
//! the shared deltas. Frames a publisher sent too fast or badly never reach the encoder, so they
//! cannot break anybody's delta chain.
//!
//! One lock per room guards its streams and receivers; it is held to encode one frame and push
//! it into every queue, never across an `.await`. Receivers are kept apart from sockets: anything
//! with a [`ReceiverQueue`] can be one (a recorder, a renderer).
//!
//! For the rendered viewer modes each stream also keeps its latest frame in a `watch` channel
//! ([`Room::stream_feeds`]): publishing replaces it and never waits; `crate::render` reads it.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use bytes::Bytes;
use fap_codec::wire::{WireEncodeError, WireEncoder, WireOptions};
use fap_codec::{FapFrame, FrameRate};
use tokio::sync::watch;

use crate::auth::TokenHash;
use crate::config::Limits;
use crate::metrics::{self, Metrics};
use crate::receiver::{Pushed, ReceiverQueue};
use crate::record::{RecordSink, SinkState};
use facecast_protocol::{CLOSE_POLICY, ErrorCode, ServerMessage, StreamId, StreamInfo, ViewMode, data_frame};

/// What a room of a cluster (`crate::cluster`) tells the rest of the cluster. The room calls it
/// under its lock, so every method returns at once (it queues; NATS is written by a task).
pub trait ClusterLink: fmt::Debug + Send + Sync {
    /// A local stream's data frame (stream tag + packet), its `seq`-th since the stream began.
    fn publish(&self, stream: StreamId, seq: u64, data: &Bytes);
    /// Asks the node `origin`, where `stream` is published, for a key packet soon.
    fn request_key(&self, stream: StreamId, origin: &str);
    /// A local stream ended after `packets` packets: the other nodes are told on its subject,
    /// after its last packet.
    fn ended(&self, stream: StreamId, packets: u64);
    /// A local participant left: its roster entry goes.
    fn released(&self, stream: StreamId);
    /// Whether the room has local receivers now (the node subscribes to it only while it has).
    fn receivers_changed(&self, any: bool);
}

/// A stream published on another node of the cluster: its packets arrive from NATS in order,
/// numbered, and are forwarded as they came, or not at all until the next key packet after a gap.
/// They are decoded here only when needed: at once while a renderer watches the stream,
/// otherwise when a receiver joins (for its key packet). Until then they wait in `pending`, the
/// packets since the decoder's state; when `pending` would pass [`REMOTE_PENDING`] it is dropped
/// and the stream's node asked for a key packet, from which the state starts again. So a node
/// that only forwards decodes nothing but a key packet now and then.
#[derive(Debug)]
struct Remote {
    /// The node it is published on.
    node: String,
    /// That node's boot id when the stream joined.
    boot: String,
    decoder: fap_codec::wire::WireDecoder,
    /// The number the next packet must have to follow on.
    next_seq: Option<u64>,
    /// Whether the packets so far follow on from a key packet without a gap.
    synced: bool,
    /// The data frames forwarded since the decoder's state, not decoded yet.
    pending: Vec<Bytes>,
    /// Whether the decoder's state is lost (`pending` overflowed) until the next key packet.
    stale: bool,
    /// When a key packet was asked of the stream's node, until one comes.
    key_asked: Option<Instant>,
    /// Since when the roster no longer lists it, while its end has not come on its subject.
    leaving_since: Option<Instant>,
}

/// How long a node waits for the key packet it asked for before asking again.
pub const KEY_REQUEST_RETRY: Duration = Duration::from_millis(500);

/// The most packets of a remote stream kept undecoded: 10 s at 25 fps. The origin's encoder
/// sends a key packet every 250 frames, so this is reached only by a stream without them.
const REMOTE_PENDING: usize = 256;

impl Remote {
    /// Decodes the pending packets: the last frame and the rate, if there is a state to decode
    /// from. A packet that does not decode loses the state (until the next key packet).
    fn catch_up(&mut self) -> Option<(FapFrame, Option<FrameRate>)> {
        let mut last = None;
        for data in self.pending.drain(..) {
            if self.stale {
                break;
            }
            let decoded =
                facecast_protocol::split_data_frame(&data).ok().and_then(|(_, p)| self.decoder.decode(p).ok());
            match decoded {
                Some(frame) => last = Some(frame),
                None => self.stale = true,
            }
        }
        self.pending.clear();
        last.map(|frame| (frame, self.decoder.fps()))
    }
}

/// What [`Room::relay_remote`] did with a packet from another node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Relayed {
    /// Forwarded to the local receivers.
    Forwarded,
    /// Held back: it does not follow on from what was forwarded (a gap); a key packet was asked
    /// for.
    Gap,
    /// No such remote stream here (it left, or the roster has not told this node yet).
    Unknown,
    /// Its tag is not its stream's, or it does not decode; a key packet was asked for.
    Bad,
}

/// A stream's latest relayed frame and its rate (`None` before the first), replaced on every
/// publish: a reader that falls behind sees only the newest (latest wins), and nobody waits.
pub type LatestFrame = Option<(FapFrame, FrameRate)>;

/// One stream's frames, for a renderer.
#[derive(Clone, Debug)]
pub struct StreamFeed {
    /// The stream.
    pub info: StreamInfo,
    /// Its latest frame; closed when the stream ends.
    pub frames: watch::Receiver<LatestFrame>,
}

/// Why someone could not join a room.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum JoinError {
    /// Another participant of the room has this name.
    NameTaken {
        /// The room.
        room: String,
        /// The name.
        name: String,
    },
    /// The room was closed (deleted, or expired) after the socket found it.
    Closed {
        /// The room.
        room: String,
    },
    /// The room has its most participants or viewers.
    Full {
        /// The room.
        room: String,
        /// The limit reached.
        limit: usize,
        /// `participants` or `viewers`.
        what: &'static str,
    },
    /// The room has given out every stream id (1 to 2^32 − 1): ids are never reused while a room
    /// exists, so it takes no more participants; deleting it and making it again starts over.
    Exhausted {
        /// The room.
        room: String,
    },
    /// A clustered node could not reach the cluster's roster (NATS) to admit a participant.
    Unavailable {
        /// The room.
        room: String,
        /// What failed.
        why: String,
    },
}

impl fmt::Display for JoinError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            JoinError::NameTaken { room, name } => {
                write!(f, "room {room}: a participant named '{name}' is already publishing; choose another name")
            }
            JoinError::Full { room, limit, what } => write!(f, "room {room}: full ({limit} {what})"),
            JoinError::Closed { room } => write!(f, "room {room} was closed"),
            JoinError::Unavailable { room, why } => {
                write!(f, "room {room}: the cluster cannot be reached to join ({why}); try again later")
            }
            JoinError::Exhausted { room } => write!(
                f,
                "room {room}: every stream id (1 to 2^32 - 1) has been given out; delete the room and make it again"
            ),
        }
    }
}

impl std::error::Error for JoinError {}

impl JoinError {
    /// Its code on the wire.
    pub fn code(&self) -> ErrorCode {
        match self {
            JoinError::NameTaken { .. } => ErrorCode::NameTaken,
            JoinError::Closed { .. } => ErrorCode::NoRoom,
            JoinError::Full { .. } => ErrorCode::RoomFull,
            JoinError::Exhausted { .. } => ErrorCode::RoomExhausted,
            JoinError::Unavailable { .. } => ErrorCode::ClusterUnavailable,
        }
    }
}

/// Why a frame was not published.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PublishError {
    /// The room.
    pub room: String,
    /// The participant.
    pub name: String,
    /// What the encoder refused.
    pub cause: WireEncodeError,
}

impl fmt::Display for PublishError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "room {}, stream {}: {}", self.room, self.name, self.cause)
    }
}

impl std::error::Error for PublishError {}

/// One published face stream.
#[derive(Debug)]
struct Stream {
    info: StreamInfo,
    encoder: Option<WireEncoder>,
    fps: Option<FrameRate>,
    packet: Vec<u8>,
    /// The last frame relayed, to make a late joiner's key packet from.
    last_frame: Option<FapFrame>,
    /// That key packet, once made (shared by every joiner until the next frame).
    joiner_key: Option<(u32, Bytes)>,
    /// When a key packet was last forced for receivers that lost packets.
    last_forced_key: Option<Instant>,
    /// The latest frame, for renderers.
    latest: watch::Sender<LatestFrame>,
    /// Where the stream is being recorded (`record.rs`), if it is.
    recorder: Option<RecordSink>,
    /// Set when the room's owner removes the participant, or the room closes: a built-in
    /// participant (a replay) stops; a socket's receiver is closed beside it.
    removed: watch::Sender<bool>,
    /// Packets sent to the cluster so far (a local stream of a clustered room).
    sent: u64,
    /// Set for a stream published on another node.
    remote: Option<Remote>,
}

impl Stream {
    fn joiner_key(&mut self) -> Option<Bytes> {
        self.catch_up_remote();
        let frame = self.last_frame?;
        if let Some((number, bytes)) = &self.joiner_key
            && *number == frame.number
        {
            return Some(bytes.clone());
        }
        let fps = self.fps?;
        // A fresh encoder's first packet is a key packet; the frame was encoded once already.
        let packet = WireEncoder::new(fps, WireOptions::default()).and_then(|mut e| e.encode(&frame)).ok()?;
        let bytes = Bytes::from(data_frame(self.info.stream, &packet));
        self.joiner_key = Some((frame.number, bytes.clone()));
        Some(bytes)
    }

    /// A remote stream's pending packets decoded into its last frame.
    fn catch_up_remote(&mut self) {
        let Some(remote) = &mut self.remote else { return };
        if remote.stale {
            // No state to make a joiner's key packet from until the next key packet.
            self.last_frame = None;
            return;
        }
        if let Some((frame, fps)) = remote.catch_up() {
            self.last_frame = Some(frame);
            self.fps = fps.or(self.fps);
            if let Some(fps) = self.fps {
                self.latest.send_replace(Some((frame, fps)));
            }
        }
        if remote.stale {
            self.last_frame = None;
        }
    }

    fn force_key(&mut self) {
        if let Some(e) = &mut self.encoder {
            e.request_key();
        }
    }

    /// A key packet soon: made here for a local stream, asked of its node for a remote one.
    fn ask_key(&mut self, link: Option<&Arc<dyn ClusterLink>>) {
        match (&mut self.remote, link) {
            (Some(remote), Some(link)) => {
                // One request outstanding at a time: the key packet it brings serves everyone.
                if remote.key_asked.is_none_or(|t| t.elapsed() >= KEY_REQUEST_RETRY) {
                    remote.key_asked = Some(Instant::now());
                    link.request_key(self.info.stream, &remote.node);
                }
            }
            (Some(_), None) => {}
            (None, _) => self.force_key(),
        }
    }

    fn new(info: StreamInfo, remote: Option<Remote>) -> Stream {
        Stream {
            info,
            encoder: None,
            fps: None,
            packet: Vec::new(),
            last_frame: None,
            joiner_key: None,
            last_forced_key: None,
            latest: watch::Sender::new(None),
            recorder: None,
            removed: watch::Sender::new(false),
            sent: 0,
            remote,
        }
    }
}

#[derive(Debug)]
struct ReceiverEntry {
    queue: Arc<ReceiverQueue>,
    /// A participant does not receive its own stream.
    own: Option<StreamId>,
    is_viewer: bool,
    /// Whether it gets the streams' packets (not a `frame` viewer).
    packets: bool,
}

#[derive(Debug, Default)]
struct RoomState {
    /// The id of the next participant to join: above [`StreamId::MAX`] once the room has given
    /// out every id.
    next_stream: u64,
    next_receiver: u64,
    streams: BTreeMap<StreamId, Stream>,
    receivers: BTreeMap<u64, ReceiverEntry>,
    viewers: usize,
    /// Since when nobody has been in the room (`None` while someone is).
    empty_since: Option<Instant>,
    /// The viewers other nodes of the cluster have in the room, by node (their heartbeats).
    remote_viewers: BTreeMap<String, usize>,
    /// Packets of remote streams this node has not been told of yet: a stream's first packets
    /// may come before the roster's news of its joining. Replayed when it joins; bounded.
    early: BTreeMap<StreamId, EarlyPackets>,
    /// Remote streams that ended here (ids are never reused in a room), so that a roster that
    /// still lists one does not bring it back; the most recent [`ENDED_KEPT`].
    ended: std::collections::BTreeSet<StreamId>,
}

/// Ended remote stream ids a room remembers.
const ENDED_KEPT: usize = 4096;

/// A remote stream's packets that came before the stream did.
#[derive(Debug)]
struct EarlyPackets {
    since: Instant,
    packets: Vec<(u64, Bytes)>,
}

/// Remote streams whose packets are kept before they join, at most.
const EARLY_STREAMS: usize = 8;
/// Packets kept per such stream, at most.
const EARLY_PACKETS: usize = 256;
/// How long such packets are kept.
const EARLY_FOR: Duration = Duration::from_secs(2);

impl RoomState {
    fn note_if_empty(&mut self) {
        if self.streams.is_empty()
            && self.receivers.is_empty()
            && self.remote_viewers.is_empty()
            && self.empty_since.is_none()
        {
            self.empty_since = Some(Instant::now());
        }
    }

    /// Viewers on every node.
    fn all_viewers(&self) -> usize {
        self.viewers + self.remote_viewers.values().sum::<usize>()
    }

    fn broadcast_control(&self, message: &ServerMessage, except: Option<u64>) {
        let bytes = Bytes::from(message.to_json());
        for (id, r) in &self.receivers {
            if Some(*id) != except {
                r.queue.push_control(bytes.clone());
            }
        }
    }

    /// Every stream's next packet a key packet, for receivers that lost packets; at most once per
    /// `gap` per stream.
    fn refresh_keys(&mut self, gap: Duration, link: Option<&Arc<dyn ClusterLink>>) {
        let now = Instant::now();
        for st in self.streams.values_mut() {
            if st.last_forced_key.is_none_or(|t| now.duration_since(t) >= gap) {
                st.last_forced_key = Some(now);
                st.ask_key(link);
            }
        }
    }

    /// Pushes a stream's data frame into every receiver that takes it; whether a queue
    /// overflowed (each overflow counted).
    fn fan_out(&self, stream_id: StreamId, bytes: &Bytes, key: bool, metrics: &Metrics) -> bool {
        let mut overflowed = false;
        for r in self.receivers.values() {
            if r.packets
                && r.own != Some(stream_id)
                && r.queue.push_data(stream_id, bytes.clone(), key) == Pushed::Overflowed
            {
                overflowed = true;
                // One overflow (the packets it dropped are the queue's own count).
                metrics::inc(&metrics.packets_dropped);
            }
        }
        overflowed
    }
}

/// A room. Shared as `Arc<Room>` by the registry, its sockets and its built-in participants.
#[derive(Debug)]
pub struct Room {
    name: String,
    join_token: TokenHash,
    view_token: Option<TokenHash>,
    limits: Arc<Limits>,
    metrics: Arc<Metrics>,
    state: Mutex<RoomState>,
    /// Bumped whenever a stream starts or ends (renderers follow the room's streams by it).
    stream_set: watch::Sender<u64>,
    /// Whether the room goes once it has been empty for `empty_room_ttl_ms` (rooms made through
    /// the API do; the demo room and those an embedding inserts stay).
    expires: bool,
    /// Set once the room is deleted or expired: nobody joins it any more.
    closed: std::sync::atomic::AtomicBool,
    /// Set in a cluster: where the room's packets and key requests go.
    link: Option<Arc<dyn ClusterLink>>,
}

/// A room as `GET /api/rooms` lists it.
#[derive(Clone, Debug, serde::Serialize, PartialEq, Eq)]
pub struct RoomSummary {
    /// The room's name.
    pub room: String,
    /// Whether viewers need a token.
    pub private: bool,
    /// Its participants' streams.
    pub streams: Vec<StreamInfo>,
    /// How many view-only watchers it has.
    pub viewers: usize,
}

impl Room {
    /// A room. `view_token` makes it private: viewers must present it.
    pub fn new(
        name: String,
        join_token: TokenHash,
        view_token: Option<TokenHash>,
        limits: Arc<Limits>,
        metrics: Arc<Metrics>,
    ) -> Self {
        Room {
            name,
            join_token,
            view_token,
            limits,
            metrics,
            state: Mutex::new(RoomState { next_stream: 1, empty_since: Some(Instant::now()), ..RoomState::default() }),
            stream_set: watch::Sender::new(0),
            expires: false,
            closed: std::sync::atomic::AtomicBool::new(false),
            link: None,
        }
    }

    /// The room, as a room of a cluster.
    pub fn with_link(mut self, link: Arc<dyn ClusterLink>) -> Self {
        self.link = Some(link);
        self
    }

    /// Whether it goes once empty for `empty_room_ttl_ms`.
    pub fn expires(&self) -> bool {
        self.expires
    }

    /// The hashes of its join token and view token.
    pub fn token_hashes(&self) -> (TokenHash, Option<TokenHash>) {
        (self.join_token, self.view_token)
    }

    /// The room, going once it has been empty for `empty_room_ttl_ms`.
    pub fn expiring(mut self) -> Self {
        self.expires = true;
        self
    }

    /// How long the room has been empty at `now`, if it expires and is empty.
    pub fn idle_for(&self, now: Instant) -> Option<Duration> {
        if !self.expires {
            return None;
        }
        self.lock().empty_since.map(|since| now.saturating_duration_since(since))
    }

    /// Closes the room: every receiver gets this close frame, every built-in participant stops,
    /// and nobody joins it any more (the registry has dropped it already).
    pub fn close(&self, code: u16, reason: &str) {
        self.closed.store(true, std::sync::atomic::Ordering::Release);
        let s = self.lock();
        for st in s.streams.values() {
            st.removed.send_replace(true);
        }
        for r in s.receivers.values() {
            r.queue.close(code, reason);
        }
    }

    /// Removes the participant called `name`: a socket is closed with 1008 and `reason`, a replay
    /// stops; the others are told it left once it has. Whether there was one.
    pub fn remove_participant(&self, name: &str, reason: &str) -> bool {
        let s = self.lock();
        let Some(stream) = s.streams.values().find(|st| st.info.name == name) else { return false };
        stream.removed.send_replace(true);
        let id = stream.info.stream;
        for r in s.receivers.values().filter(|r| r.own == Some(id)) {
            r.queue.close(CLOSE_POLICY, reason);
        }
        true
    }

    fn check_open(&self) -> Result<(), JoinError> {
        if self.closed.load(std::sync::atomic::Ordering::Acquire) {
            return Err(JoinError::Closed { room: self.name.clone() });
        }
        Ok(())
    }

    fn lock(&self) -> MutexGuard<'_, RoomState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The room's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether `offered` is the join token.
    pub fn check_join_token(&self, offered: Option<&str>) -> bool {
        offered.is_some_and(|t| self.join_token.matches(t))
    }

    /// Whether `offered` lets a viewer in: any offer for a public room, the view token (or the
    /// join token) for a private one.
    pub fn check_view_token(&self, offered: Option<&str>) -> bool {
        match &self.view_token {
            None => true,
            Some(view) => offered.is_some_and(|t| view.matches(t) || self.join_token.matches(t)),
        }
    }

    /// Whether viewers need a token.
    pub fn is_private(&self) -> bool {
        self.view_token.is_some()
    }

    /// The room for listing.
    pub fn summary(&self) -> RoomSummary {
        let s = self.lock();
        RoomSummary {
            room: self.name.clone(),
            private: self.view_token.is_some(),
            streams: s.streams.values().map(|st| st.info.clone()).collect(),
            viewers: s.all_viewers(),
        }
    }

    /// Whether nobody is in the room.
    pub fn is_empty(&self) -> bool {
        let s = self.lock();
        s.streams.is_empty() && s.receivers.is_empty()
    }

    fn new_queue(&self) -> Arc<ReceiverQueue> {
        Arc::new(ReceiverQueue::new(self.limits.receiver_queue_packets, self.limits.receiver_queue_control))
    }

    /// Every stream's feed of latest frames, for renderers.
    pub fn stream_feeds(&self) -> Vec<StreamFeed> {
        let s = self.lock();
        s.streams.values().map(|st| StreamFeed { info: st.info.clone(), frames: st.latest.subscribe() }).collect()
    }

    /// Changes whenever a stream starts or ends.
    pub fn watch_streams(&self) -> watch::Receiver<u64> {
        self.stream_set.subscribe()
    }

    /// Asks every stream for a key packet soon (a renderer's push overflowed a queue that also
    /// holds packets), within `key_refresh_min_interval_ms`.
    pub fn refresh_keys(&self) {
        self.lock().refresh_keys(self.limits.key_refresh_min_interval(), self.link.as_ref());
    }

    /// Adds a receiver: queues the room message, then a key packet of every stream now, and
    /// makes every stream's next packet a key packet the receiver will follow on from.
    fn add_receiver(
        &self,
        s: &mut RoomState,
        queue: &Arc<ReceiverQueue>,
        own: Option<StreamId>,
        is_viewer: bool,
        packets: bool,
    ) -> u64 {
        let streams: Vec<StreamInfo> =
            s.streams.values().filter(|st| Some(st.info.stream) != own).map(|st| st.info.clone()).collect();
        let viewers = s.all_viewers() + usize::from(is_viewer);
        queue
            .push_control(ServerMessage::Room { room: self.name.clone(), you: own, streams, viewers }.to_json().into());
        for stream in s.streams.values_mut() {
            if Some(stream.info.stream) == own || !packets {
                continue;
            }
            let remote = stream.remote.is_some();
            if let Some(key) = stream.joiner_key() {
                queue.push_data(stream.info.stream, key, true);
            } else if !remote {
                continue;
            }
            // A remote stream with nothing decoded yet starts this receiver at its next key.
            queue.await_key(stream.info.stream);
            // Joiners come in crowds: a remote stream has one request outstanding at a time.
            stream.ask_key(self.link.as_ref());
        }
        let id = s.next_receiver;
        s.next_receiver += 1;
        let first = s.receivers.is_empty();
        s.receivers.insert(id, ReceiverEntry { queue: queue.clone(), own, is_viewer, packets });
        s.empty_since = None;
        if is_viewer {
            s.viewers += 1;
        }
        if first && let Some(link) = &self.link {
            link.receivers_changed(true);
        }
        id
    }

    /// Joins as a participant: a stream under `name` for the face model `model`, and a receiver of
    /// every other stream. The others are told.
    pub fn join_participant(self: &Arc<Self>, name: &str, model: &str) -> Result<Participant, JoinError> {
        self.join_participant_as(name, model, None)
    }

    /// [`Room::join_participant`] with the stream id the cluster's roster gave out (`None`: the
    /// room's own next id).
    pub fn join_participant_as(
        self: &Arc<Self>,
        name: &str,
        model: &str,
        given: Option<StreamId>,
    ) -> Result<Participant, JoinError> {
        self.check_open()?;
        let mut s = self.lock();
        if s.streams.values().any(|st| st.info.name == name) {
            return Err(JoinError::NameTaken { room: self.name.clone(), name: name.to_owned() });
        }
        if s.streams.len() >= self.limits.max_participants_per_room {
            return Err(JoinError::Full {
                room: self.name.clone(),
                limit: self.limits.max_participants_per_room,
                what: "participants",
            });
        }
        let id = match given {
            Some(id) if s.streams.contains_key(&id) => return Err(JoinError::Exhausted { room: self.name.clone() }),
            Some(id) => id,
            None => {
                let Ok(id) = StreamId::try_from(s.next_stream) else {
                    return Err(JoinError::Exhausted { room: self.name.clone() });
                };
                s.next_stream += 1;
                id
            }
        };
        let info = StreamInfo { stream: id, name: name.to_owned(), model: model.to_owned() };
        s.broadcast_control(&ServerMessage::Joined(info.clone()), None);
        s.streams.insert(id, Stream::new(info, None));
        self.stream_set.send_modify(|v| *v += 1);
        let queue = self.new_queue();
        let receiver = self.add_receiver(&mut s, &queue, Some(id), false, true);
        Ok(Participant {
            publisher: Publisher { room: self.clone(), stream: id, name: name.to_owned() },
            receiver: Receiver { room: self.clone(), id: receiver, queue },
        })
    }

    /// Joins as a view-only watcher. A `frame` viewer's queue holds `render_queue_images` images
    /// (they are large) and gets no packets; its images come from `crate::render`.
    pub fn join_viewer(self: &Arc<Self>, mode: ViewMode) -> Result<Receiver, JoinError> {
        self.check_open()?;
        let mut s = self.lock();
        if s.all_viewers() >= self.limits.max_viewers_per_room {
            return Err(JoinError::Full {
                room: self.name.clone(),
                limit: self.limits.max_viewers_per_room,
                what: "viewers",
            });
        }
        let queue = match mode {
            ViewMode::Frame => {
                Arc::new(ReceiverQueue::new(self.limits.render_queue_images, self.limits.receiver_queue_control))
            }
            ViewMode::Fap | ViewMode::Texture => self.new_queue(),
        };
        let id = self.add_receiver(&mut s, &queue, None, true, mode.gets_packets());
        Ok(Receiver { room: self.clone(), id, queue })
    }

    fn publish(&self, stream_id: StreamId, name: &str, frame: &FapFrame, fps: FrameRate) -> Result<(), PublishError> {
        let mut guard = self.lock();
        let s = &mut *guard;
        let error = |cause| PublishError { room: self.name.clone(), name: name.to_owned(), cause };
        let Some(stream) = s.streams.get_mut(&stream_id) else { return Ok(()) };
        if stream.remote.is_some() {
            return Ok(());
        }
        if stream.fps != Some(fps) || stream.encoder.is_none() {
            // A new rate starts a new encoder, whose first packet is a key packet.
            let mut encoder = WireEncoder::new(fps, WireOptions::default()).map_err(error)?;
            if let Some(last) = &stream.last_frame {
                // Keep the order check across the switch: encode nothing, but refuse going back.
                if frame.number <= last.number {
                    return Err(error(WireEncodeError::SequenceOrder { previous: last.number, number: frame.number }));
                }
            }
            encoder.request_key();
            stream.encoder = Some(encoder);
            stream.fps = Some(fps);
        }
        let encoder = stream.encoder.as_mut().expect("set above");
        encoder.encode_into(frame, &mut stream.packet).map_err(error)?;
        let key = fap_codec::wire::is_key_packet(&stream.packet);
        let bytes = Bytes::from(data_frame(stream_id, &stream.packet));
        stream.last_frame = Some(*frame);
        stream.latest.send_replace(Some((*frame, fps)));
        if let Some(sink) = &mut stream.recorder {
            match sink.push(&stream.packet, key) {
                SinkState::Recording => {}
                SinkState::NeedKey => {
                    let now = Instant::now();
                    let gap = self.limits.key_refresh_min_interval();
                    if stream.last_forced_key.is_none_or(|t| now.duration_since(t) >= gap) {
                        stream.last_forced_key = Some(now);
                        stream.force_key();
                    }
                }
                SinkState::Ended => stream.recorder = None,
            }
        }
        if let Some(link) = &self.link {
            link.publish(stream_id, stream.sent, &bytes);
            stream.sent += 1;
        }
        let overflowed = s.fan_out(stream_id, &bytes, key, &self.metrics);
        metrics::inc(&self.metrics.frames_published);
        if overflowed {
            // Every stream may have lost packets in that queue; refresh each, but not too often.
            s.refresh_keys(self.limits.key_refresh_min_interval(), self.link.as_ref());
        }
        Ok(())
    }

    /// A stream of another node joined (the cluster's roster says so): the room's receivers are
    /// told, and its packets are taken from now on. Nothing if the id is known already.
    pub fn add_remote_stream(&self, info: StreamInfo, node: &str, boot: &str) {
        let mut s = self.lock();
        let id = info.stream;
        if s.streams.contains_key(&id) || s.ended.contains(&id) {
            return;
        }
        s.broadcast_control(&ServerMessage::Joined(info.clone()), None);
        let remote = Remote {
            node: node.to_owned(),
            boot: boot.to_owned(),
            decoder: fap_codec::wire::WireDecoder::new(),
            pending: Vec::new(),
            stale: false,
            key_asked: None,
            leaving_since: None,
            next_seq: None,
            synced: false,
        };
        let early = s.early.remove(&id);
        let mut stream = Stream::new(info, Some(remote));
        if !s.receivers.is_empty() && early.as_ref().is_none_or(|e| e.packets.is_empty()) {
            stream.ask_key(self.link.as_ref());
        }
        s.streams.insert(id, stream);
        s.empty_since = None;
        self.stream_set.send_modify(|v| *v += 1);
        // Under the same lock, so that no later packet overtakes them.
        for (seq, data) in early.map(|e| e.packets).unwrap_or_default() {
            self.relay_locked(&mut s, id, seq, data);
        }
    }

    /// A stream of another node left (its roster entry went, or its node died): as a local
    /// participant leaving. Whether it was here.
    pub fn remove_remote_stream(&self, stream_id: StreamId) -> bool {
        if self.lock().streams.get(&stream_id).is_none_or(|st| st.remote.is_none()) {
            return false;
        }
        self.leave_participant(stream_id);
        true
    }

    /// A remote stream's end came on its subject, after its last packet: it leaves now, for
    /// good (a roster that still lists it does not bring it back). A stream removed for another
    /// reason (its node thought dead) comes back if the roster lists it again.
    pub fn remote_ended(&self, stream_id: StreamId) {
        {
            let mut s = self.lock();
            s.ended.insert(stream_id);
            while s.ended.len() > ENDED_KEPT {
                s.ended.pop_first();
            }
        }
        self.remove_remote_stream(stream_id);
    }

    /// The roster no longer lists a remote stream. Its last packets may still be on their way
    /// (the roster and the packets travel apart), so it leaves when its end comes, or after
    /// `grace` ([`Room::sweep_leaving`]).
    pub fn remote_left_roster(&self, stream_id: StreamId) {
        let mut s = self.lock();
        if let Some(remote) = s.streams.get_mut(&stream_id).and_then(|st| st.remote.as_mut()) {
            remote.leaving_since.get_or_insert_with(Instant::now);
        }
    }

    /// Removes the remote streams the roster dropped more than `grace` ago whose end never came.
    pub fn sweep_leaving(&self, grace: Duration) {
        let gone: Vec<StreamId> = {
            let s = self.lock();
            let late =
                |st: &Stream| st.remote.as_ref().and_then(|r| r.leaving_since).is_some_and(|t| t.elapsed() >= grace);
            s.streams.values().filter(|st| late(st)).map(|st| st.info.stream).collect()
        };
        for id in gone {
            self.remove_remote_stream(id);
        }
    }

    /// The streams of other nodes here: id, node and the node's boot id.
    pub fn remote_streams(&self) -> Vec<(StreamId, String, String)> {
        let s = self.lock();
        let remote = |st: &Stream| st.remote.as_ref().map(|r| (st.info.stream, r.node.clone(), r.boot.clone()));
        s.streams.values().filter_map(remote).collect()
    }

    /// Whether the room is a room of a cluster.
    pub fn is_clustered(&self) -> bool {
        self.link.is_some()
    }

    /// Asks every remote stream's node for a key packet now (this node has just subscribed, or
    /// come back to NATS), if the room has receivers.
    pub fn ask_remote_keys(&self) {
        let Some(link) = &self.link else { return };
        let mut s = self.lock();
        if s.receivers.is_empty() {
            return;
        }
        for st in s.streams.values_mut() {
            if let Some(remote) = &mut st.remote {
                remote.synced = false;
                remote.key_asked = Some(Instant::now());
                link.request_key(st.info.stream, &remote.node);
            }
        }
    }

    /// Asks again for the key packets asked for more than `KEY_REQUEST_RETRY` ago that have
    /// not come (a request or its answer lost), if the room has receivers.
    pub fn retry_remote_keys(&self) {
        let mut s = self.lock();
        if s.receivers.is_empty() {
            return;
        }
        for st in s.streams.values_mut() {
            if st.remote.as_ref().is_some_and(|r| r.key_asked.is_some_and(|t| t.elapsed() >= KEY_REQUEST_RETRY)) {
                st.ask_key(self.link.as_ref());
            }
        }
    }

    /// The local streams here (published on this node).
    pub fn local_streams(&self) -> Vec<StreamInfo> {
        let s = self.lock();
        s.streams.values().filter(|st| st.remote.is_none()).map(|st| st.info.clone()).collect()
    }

    /// A packet of a remote stream, the `seq`-th its node sent (`data`: stream tag + packet, as
    /// local receivers get it). It is forwarded only if it follows on from the last one without
    /// a gap, or is a key packet; otherwise it is held back and a key packet asked for, so that
    /// no receiver ever decodes a delta against the wrong state.
    pub fn relay_remote(&self, stream_id: StreamId, seq: u64, data: Bytes) -> Relayed {
        self.relay_locked(&mut self.lock(), stream_id, seq, data)
    }

    fn relay_locked(&self, s: &mut RoomState, stream_id: StreamId, seq: u64, data: Bytes) -> Relayed {
        let link = self.link.as_ref();
        let Some(stream) = s.streams.get_mut(&stream_id) else {
            let lost = keep_early(&mut s.early, stream_id, seq, data);
            self.metrics.cluster_early_dropped.fetch_add(lost, std::sync::atomic::Ordering::Relaxed);
            return Relayed::Unknown;
        };
        let Some(remote) = &mut stream.remote else { return Relayed::Unknown };
        let packet = match facecast_protocol::split_data_frame(&data) {
            Ok((tag, packet)) if tag == stream_id => packet,
            _ => {
                remote.synced = false;
                stream.ask_key(link);
                return Relayed::Bad;
            }
        };
        let key = fap_codec::wire::is_key_packet(packet);
        let follows = remote.synced && remote.next_seq == Some(seq);
        remote.next_seq = seq.checked_add(1);
        if !key && !follows {
            remote.synced = false;
            stream.ask_key(link);
            return Relayed::Gap;
        }
        remote.synced = true;
        if key {
            // A key packet carries the whole state: what was pending is not needed.
            remote.pending.clear();
            remote.stale = false;
            remote.key_asked = None;
        }
        // A copy: `data` shares the NATS client's read buffer, which a packet kept for seconds
        // would pin (with everything read beside it).
        remote.pending.push(Bytes::copy_from_slice(&data));
        if stream.latest.receiver_count() > 0 {
            // A renderer watches: it needs every frame.
            stream.catch_up_remote();
            if stream.remote.as_ref().is_some_and(|r| r.stale) {
                stream.ask_key(link);
            }
        } else if remote.pending.len() >= REMOTE_PENDING {
            remote.pending.clear();
            remote.stale = true;
            stream.ask_key(link);
        }
        let overflowed = s.fan_out(stream_id, &data, key, &self.metrics);
        metrics::inc(&self.metrics.frames_published);
        if overflowed {
            s.refresh_keys(self.limits.key_refresh_min_interval(), link);
        }
        Relayed::Forwarded
    }

    /// Another node asked for a key packet of a local stream (its receivers joined or lost
    /// packets): the stream's next packet is one. Requests between two packets make one key
    /// packet, and each asking node has one request outstanding per stream.
    pub fn key_requested(&self, stream_id: StreamId) {
        let mut s = self.lock();
        if let Some(stream) = s.streams.get_mut(&stream_id).filter(|st| st.remote.is_none()) {
            stream.force_key();
        }
    }

    /// Every local stream's next packet a key packet (the cluster connection came back: other
    /// nodes may have missed packets).
    pub fn force_local_keys(&self) {
        for st in self.lock().streams.values_mut().filter(|st| st.remote.is_none()) {
            st.force_key();
        }
    }

    /// The viewers `node` has in the room now (from its heartbeat).
    pub fn set_remote_viewers(&self, node: &str, viewers: usize) {
        let mut s = self.lock();
        if viewers == 0 {
            if s.remote_viewers.remove(node).is_some() {
                s.note_if_empty();
            }
        } else {
            s.remote_viewers.insert(node.to_owned(), viewers);
            s.empty_since = None;
        }
    }

    /// The nodes that have told of viewers here.
    pub fn remote_viewer_nodes(&self) -> Vec<String> {
        self.lock().remote_viewers.keys().cloned().collect()
    }

    /// The viewers on this node.
    pub fn local_viewers(&self) -> usize {
        self.lock().viewers
    }

    fn attach_recorder(&self, stream_id: StreamId, sink: RecordSink) {
        if let Some(stream) = self.lock().streams.get_mut(&stream_id) {
            // The recording starts at a key packet: the next one, made now if frames came before.
            stream.force_key();
            stream.recorder = Some(sink);
        }
    }

    fn leave_participant(&self, stream_id: StreamId) {
        let mut s = self.lock();
        if let Some(stream) = s.streams.remove(&stream_id) {
            if stream.remote.is_none()
                && let Some(link) = &self.link
            {
                link.ended(stream_id, stream.sent);
                link.released(stream_id);
            }
            let left = ServerMessage::Left { stream: stream_id, name: stream.info.name };
            s.broadcast_control(&left, None);
            // Dropping `stream.latest` closes its feed: its renderers end.
            self.stream_set.send_modify(|v| *v += 1);
            for r in s.receivers.values() {
                r.queue.forget_stream(stream_id);
            }
        }
        s.note_if_empty();
    }

    fn remove_receiver(&self, id: u64) {
        let mut s = self.lock();
        if let Some(r) = s.receivers.remove(&id) {
            // Its drops stay counted (`Metrics::render` adds those of the receivers still here).
            self.metrics.packets_dropped_by_departed.fetch_add(r.queue.dropped(), std::sync::atomic::Ordering::Relaxed);
            if r.is_viewer {
                s.viewers -= 1;
            }
            if s.receivers.is_empty()
                && let Some(link) = &self.link
            {
                link.receivers_changed(false);
            }
        }
        s.note_if_empty();
    }

    /// Closes every receiver with this code (server shutdown).
    pub fn close_all(&self, code: u16, reason: &str) {
        for r in self.lock().receivers.values() {
            r.queue.close(code, reason);
        }
    }

    /// The largest data queue any receiver has had, and the packets all receivers skipped.
    pub fn queue_stats(&self) -> (usize, u64) {
        let s = self.lock();
        s.receivers.values().fold((0, 0), |(hw, d), r| (hw.max(r.queue.high_water()), d + r.queue.dropped()))
    }
}

/// Keeps a packet of a stream not known yet, within the bounds above; how many packets were let
/// go instead (this one, or those kept too long for streams that never came).
fn keep_early(early: &mut BTreeMap<StreamId, EarlyPackets>, stream: StreamId, seq: u64, data: Bytes) -> u64 {
    let now = Instant::now();
    let mut lost = 0;
    early.retain(|_, e| {
        let keep = now.duration_since(e.since) < EARLY_FOR;
        if !keep {
            lost += e.packets.len() as u64;
        }
        keep
    });
    if !early.contains_key(&stream) && early.len() >= EARLY_STREAMS {
        return lost + 1;
    }
    let entry = early.entry(stream).or_insert_with(|| EarlyPackets { since: now, packets: Vec::new() });
    if entry.packets.len() < EARLY_PACKETS {
        entry.packets.push((seq, data));
    } else {
        lost += 1;
    }
    lost
}

/// A participant's two halves.
#[derive(Debug)]
pub struct Participant {
    /// Its stream.
    pub publisher: Publisher,
    /// Its view of the others.
    pub receiver: Receiver,
}

/// The right to publish one stream. Dropping it ends the stream and tells the room.
#[derive(Debug)]
pub struct Publisher {
    room: Arc<Room>,
    stream: StreamId,
    name: String,
}

impl Publisher {
    /// Encodes `frame` once and queues it for every receiver. Never waits for a receiver.
    pub fn publish(&self, frame: &FapFrame, fps: FrameRate) -> Result<(), PublishError> {
        self.room.publish(self.stream, &self.name, frame, fps)
    }

    /// Records the stream from its next packet on, which is a key packet (`record.rs`). The
    /// recording ends when the stream does.
    pub fn record(&self, sink: RecordSink) {
        self.room.attach_recorder(self.stream, sink);
    }

    /// The stream's tag.
    pub fn stream(&self) -> StreamId {
        self.stream
    }

    /// The participant's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The room.
    pub fn room(&self) -> &Arc<Room> {
        &self.room
    }

    /// Becomes true when the room's owner removes this participant or the room closes.
    pub fn removed(&self) -> watch::Receiver<bool> {
        let s = self.room.lock();
        match s.streams.get(&self.stream) {
            Some(st) => st.removed.subscribe(),
            None => watch::Sender::new(true).subscribe(),
        }
    }
}

impl Drop for Publisher {
    fn drop(&mut self) {
        self.room.leave_participant(self.stream);
    }
}

/// A place in a room's fan-out. Dropping it leaves.
#[derive(Debug)]
pub struct Receiver {
    room: Arc<Room>,
    id: u64,
    queue: Arc<ReceiverQueue>,
}

impl Receiver {
    /// Its queue.
    pub fn queue(&self) -> &Arc<ReceiverQueue> {
        &self.queue
    }
}

impl Drop for Receiver {
    fn drop(&mut self) {
        self.room.remove_receiver(self.id);
    }
}

/// How long a stream at `fps` waits between frames.
pub fn frame_interval(fps: FrameRate) -> Duration {
    let num = u64::from(fps.numerator.max(1));
    // Never zero (a timer's period must not be), whatever the rate.
    Duration::from_micros((u64::from(fps.denominator) * 1_000_000 / num).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::receiver::Outgoing;
    use fap_codec::wire::WireDecoder;

    fn room_with_queues(receiver_queue_packets: usize) -> Arc<Room> {
        let limits = Limits { receiver_queue_packets, key_refresh_min_interval_ms: 0, ..Limits::default() };
        Arc::new(Room::new("r".into(), TokenHash::of("j"), None, Arc::new(limits), Arc::default()))
    }

    fn room() -> Arc<Room> {
        room_with_queues(16)
    }

    fn frame(n: u32, jaw: i32) -> FapFrame {
        let mut f = FapFrame { number: n, time_us: u64::from(n) * 40_000, ..FapFrame::default() };
        f.set(3, jaw);
        f.set(6, -jaw / 2);
        f
    }

    async fn take(q: &ReceiverQueue) -> Vec<Outgoing> {
        let mut out = Vec::new();
        let waited = tokio::time::timeout(Duration::from_secs(5), q.next_batch(&mut out, 1000)).await;
        waited.expect("something queued").unwrap();
        out
    }

    fn decode_all(items: &[Outgoing], dec: &mut WireDecoder) -> Vec<FapFrame> {
        items
            .iter()
            .filter_map(|i| match i {
                Outgoing::Data(b) => Some(dec.decode(facecast_protocol::split_data_frame(b).unwrap().1).unwrap()),
                Outgoing::Control(_) => None,
            })
            .collect()
    }

    #[tokio::test]
    async fn a_late_joiner_starts_from_the_current_state_and_follows_on() {
        let room = room();
        let fps = FrameRate::per_second(25);
        let ada = room.join_participant("ada", "default").unwrap();
        let early = room.join_viewer(ViewMode::Fap).unwrap();
        for n in 0..3 {
            ada.publisher.publish(&frame(n, 100 + n as i32), fps).unwrap();
        }
        let late = room.join_viewer(ViewMode::Fap).unwrap();
        for n in 3..5 {
            ada.publisher.publish(&frame(n, 100 + n as i32), fps).unwrap();
        }
        let mut dec = WireDecoder::new();
        let early_frames = decode_all(&take(early.queue()).await, &mut dec);
        assert_eq!(early_frames, (0..5).map(|n| frame(n, 100 + n as i32)).collect::<Vec<_>>());
        let items = take(late.queue()).await;
        let Outgoing::Data(first) = &items[1] else { panic!("room message, then data: {items:?}") };
        assert!(fap_codec::wire::is_key_packet(facecast_protocol::split_data_frame(first).unwrap().1));
        let late_frames = decode_all(&items, &mut WireDecoder::new());
        assert_eq!(late_frames, (2..5).map(|n| frame(n, 100 + n as i32)).collect::<Vec<_>>());
    }

    /// What a clustered room asked of the cluster.
    #[derive(Debug, Default)]
    struct Asked(Mutex<Vec<(StreamId, String)>>);

    impl ClusterLink for Asked {
        fn publish(&self, _: StreamId, _: u64, _: &Bytes) {}
        fn ended(&self, _: StreamId, _: u64) {}
        fn request_key(&self, stream: StreamId, origin: &str) {
            self.0.lock().unwrap().push((stream, origin.to_owned()));
        }
        fn released(&self, _: StreamId) {}
        fn receivers_changed(&self, _: bool) {}
    }

    #[tokio::test]
    async fn remote_packets_after_a_gap_wait_for_a_key_packet_and_early_ones_wait_for_the_join() {
        let asked = Arc::new(Asked::default());
        let limits = Limits { key_refresh_min_interval_ms: 0, ..Limits::default() };
        let room = Arc::new(
            Room::new("r".into(), TokenHash::of("j"), None, Arc::new(limits), Arc::default()).with_link(asked.clone()),
        );
        let viewer = room.join_viewer(ViewMode::Fap).unwrap();
        let fps = FrameRate::per_second(25);
        let mut origin = WireEncoder::new(fps, WireOptions::default()).unwrap();
        let packets: Vec<Bytes> =
            (0..6).map(|n| Bytes::from(data_frame(7, &origin.encode(&frame(n, n as i32)).unwrap()))).collect();
        // Packet 0 (a key packet) comes before the roster says stream 7 joined: it is kept.
        assert_eq!(room.relay_remote(7, 0, packets[0].clone()), Relayed::Unknown);
        room.add_remote_stream(StreamInfo { stream: 7, name: "ada".into(), model: "default".into() }, "b", "x");
        assert_eq!(room.relay_remote(7, 1, packets[1].clone()), Relayed::Forwarded);
        // Packet 2 is lost: 3 and 4 are held back, and a key packet is asked of node b.
        assert_eq!(room.relay_remote(7, 3, packets[3].clone()), Relayed::Gap);
        assert_eq!(room.relay_remote(7, 4, packets[4].clone()), Relayed::Gap);
        assert!(asked.0.lock().unwrap().contains(&(7, "b".to_owned())));
        let mut key = WireEncoder::new(fps, WireOptions::default()).unwrap();
        let key5 = Bytes::from(data_frame(7, &key.encode(&frame(5, 5)).unwrap()));
        assert_eq!(room.relay_remote(7, 5, key5), Relayed::Forwarded);
        // A packet whose tag is not its subject's stream is refused.
        let wrong_tag = Bytes::from(data_frame(8, &key.encode(&frame(6, 6)).unwrap()));
        assert_eq!(room.relay_remote(7, 6, wrong_tag), Relayed::Bad);
        let items = take(viewer.queue()).await;
        let got = decode_all(&items, &mut WireDecoder::new());
        assert_eq!(got, vec![frame(0, 0), frame(1, 1), frame(5, 5)], "nothing decoded against a lost packet");
    }

    #[test]
    fn early_packets_are_kept_within_bounds_and_what_is_let_go_is_counted() {
        let mut early = BTreeMap::new();
        let packet = Bytes::from_static(&[7, 0xfc]);
        for stream in 1..=EARLY_STREAMS as StreamId {
            assert_eq!(keep_early(&mut early, stream, 0, packet.clone()), 0);
        }
        assert_eq!(keep_early(&mut early, 99, 0, packet.clone()), 1, "a stream past the cap is let go");
        for seq in 1..EARLY_PACKETS as u64 {
            assert_eq!(keep_early(&mut early, 1, seq, packet.clone()), 0);
        }
        assert_eq!(keep_early(&mut early, 1, 999, packet.clone()), 1, "a packet past the cap is let go");
        assert_eq!(early[&1].packets.len(), EARLY_PACKETS);
        // Stream 2's one packet has been kept too long: it goes, counted, and 99 finds room.
        early.get_mut(&2).unwrap().since -= EARLY_FOR;
        assert_eq!(keep_early(&mut early, 99, 1, packet), 1);
        assert!(!early.contains_key(&2) && early.contains_key(&99));
    }

    #[tokio::test]
    async fn a_forwarding_node_decodes_remote_packets_only_when_a_receiver_joins() {
        let asked = Arc::new(Asked::default());
        let limits = Limits { key_refresh_min_interval_ms: 0, receiver_queue_packets: 1024, ..Limits::default() };
        let room = Arc::new(
            Room::new("r".into(), TokenHash::of("j"), None, Arc::new(limits), Arc::default()).with_link(asked.clone()),
        );
        let early = room.join_viewer(ViewMode::Fap).unwrap();
        room.add_remote_stream(StreamInfo { stream: 7, name: "ada".into(), model: "default".into() }, "b", "x");
        let fps = FrameRate::per_second(25);
        // No periodic key packets (the server's encoder makes one every 250 frames).
        let mut origin = WireEncoder::new(fps, WireOptions { key_interval: 0, ..WireOptions::default() }).unwrap();
        let mut send = |n: u32| {
            if n == 10 {
                // The key packet the joiner's node asked for.
                origin.request_key();
            }
            let packet = Bytes::from(data_frame(7, &origin.encode(&frame(n, n as i32)).unwrap()));
            assert_eq!(room.relay_remote(7, u64::from(n), packet), Relayed::Forwarded);
        };
        for n in 0..10 {
            send(n);
        }
        // A joiner now: the ten pending packets are decoded for its key packet of frame 9.
        let late = room.join_viewer(ViewMode::Fap).unwrap();
        let items = take(late.queue()).await;
        assert_eq!(decode_all(&items, &mut WireDecoder::new()), vec![frame(9, 9)]);
        // Past REMOTE_PENDING undecoded packets the state is dropped and a key packet asked for.
        asked.0.lock().unwrap().clear();
        for n in 10..10 + REMOTE_PENDING as u32 {
            send(n);
        }
        let (pending, stale) = {
            let s = room.lock();
            let r = s.streams[&7].remote.as_ref().unwrap();
            (r.pending.len(), r.stale)
        };
        assert_eq!(asked.0.lock().unwrap().len(), 1, "one key packet asked of node b ({pending} pending, {stale})");
        let stale = room.join_viewer(ViewMode::Fap).unwrap();
        assert!(room.lock().streams[&7].last_frame.is_none(), "no state to make a joiner's key from");
        // Every packet was forwarded all along: the first viewer has them all.
        let all = decode_all(&take(early.queue()).await, &mut WireDecoder::new());
        assert_eq!(all.len(), 10 + REMOTE_PENDING);
        drop(stale);
    }

    #[tokio::test]
    async fn packets_dropped_counts_packets_not_overflows() {
        let room = room_with_queues(4);
        let fps = FrameRate::per_second(25);
        let ada = room.join_participant("ada", "default").unwrap();
        let stalled = room.join_viewer(ViewMode::Fap).unwrap();
        for n in 0..22 {
            ada.publisher.publish(&frame(n, n as i32), fps).unwrap();
        }
        let (high_water, dropped) = room.queue_stats();
        let overflows = room.metrics.packets_dropped.load(std::sync::atomic::Ordering::Relaxed);
        assert!(dropped > overflows && overflows > 0, "{dropped} packets in {overflows} overflows");
        let text = room.metrics.render(1, high_water, dropped);
        assert!(text.contains(&format!("\nfacecast_packets_dropped_total {dropped}\n")), "{text}");
        assert!(text.contains(&format!("\nfacecast_receiver_queue_overflows_total {overflows}\n")), "{text}");
        // A receiver that leaves takes nothing from the count.
        drop(stalled);
        let text = room.metrics.render(1, 0, 0);
        assert!(text.contains(&format!("\nfacecast_packets_dropped_total {dropped}\n")), "{text}");
    }

    #[tokio::test]
    async fn names_are_unique_and_free_again_after_leaving() {
        let room = room();
        let ada = room.join_participant("ada", "default").unwrap();
        let ben = room.join_participant("ben", "default").unwrap();
        assert!(matches!(room.join_participant("ada", "default"), Err(JoinError::NameTaken { .. })));
        let ada_stream = ada.publisher.stream();
        drop(ada);
        let told = take(ben.receiver.queue()).await;
        let left = Bytes::from(ServerMessage::Left { stream: ada_stream, name: "ada".into() }.to_json());
        assert_eq!(told.last(), Some(&Outgoing::Control(left)));
        let again = room.join_participant("ada", "default").unwrap();
        assert_ne!(again.publisher.stream(), ada_stream, "stream ids are not reused");
    }

    #[tokio::test]
    async fn the_last_stream_id_is_given_out_once_and_then_joins_are_refused() {
        let room = room();
        room.lock().next_stream = u64::from(StreamId::MAX);
        let last = room.join_participant("ada", "default").unwrap();
        assert_eq!(last.publisher.stream(), StreamId::MAX);
        let refused = room.join_participant("ben", "default").unwrap_err();
        assert!(matches!(refused, JoinError::Exhausted { .. }), "{refused:?}");
        drop(last);
        let e = room.join_participant("ada", "default").unwrap_err();
        assert!(e.to_string().contains("every stream id"), "{e}");
    }

    #[tokio::test]
    async fn a_slow_receiver_overflows_alone_and_recovers_at_a_forced_key() {
        let room = room_with_queues(4);
        let fps = FrameRate::per_second(25);
        let ada = room.join_participant("ada", "default").unwrap();
        let slow = room.join_viewer(ViewMode::Fap).unwrap();
        let fast = room.join_viewer(ViewMode::Fap).unwrap();
        let mut fast_dec = WireDecoder::new();
        let mut fast_frames = Vec::new();
        // 4 queued, the 5th overflows, a forced key packet starts the next 4: the queue ends on 20, 21.
        for n in 0..22 {
            ada.publisher.publish(&frame(n, n as i32), fps).unwrap();
            fast_frames.extend(decode_all(&take(fast.queue()).await, &mut fast_dec));
        }
        assert_eq!(fast_frames, (0..22).map(|n| frame(n, n as i32)).collect::<Vec<_>>());
        assert!(slow.queue().dropped() > 0);
        assert!(slow.queue().high_water() <= 4);
        let got = decode_all(&take(slow.queue()).await, &mut WireDecoder::new());
        assert_eq!(got, vec![frame(20, 20), frame(21, 21)]);
    }
}
