//! Clustering: several nodes joined by NATS serve the same rooms (`docs/cluster.md`).
//!
//! - `names`: subjects, the bucket and its keys, node names.
//! - `records`: what nodes write to each other (room records, rosters, heartbeats, key
//!   requests, relay payloads), parsed as untrusted input.
//! - `link`: a room's tie to NATS: [`link::RoomLink`] (what the room calls under its lock), the
//!   outbox task that publishes, and the relay task that subscribes while the room has local
//!   receivers.
//! - `roster`: participants cluster-wide, by compare-and-set; the background roster task.
//! - `mirror`: the bucket watched into local rooms and remote streams.
//! - `liveness`: heartbeats, dead nodes.
//!
//! **Invariant:** a node that runs alone (no `cluster` in its configuration) makes none of this:
//! its rooms have no link, and the only cost on its paths is a `None` checked.

mod link;
mod liveness;
mod mirror;
pub(crate) mod names;
pub(crate) mod records;
mod roster;

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use async_nats::connection::State;
use async_nats::jetstream::{self, kv};
use futures_util::StreamExt;
use tokio::sync::mpsc;

use crate::auth::{Token, TokenHash};
use crate::config::{ClusterConfig, Limits};
use crate::metrics::Metrics;
use crate::room::{JoinError, Participant, Room};
use crate::rooms::{CreateError, CreatedRoom, Rooms};
use facecast_protocol::{StreamId, StreamInfo, is_valid_name};

pub use names::is_valid_node_name;
use names::{ROOMS_BUCKET, key_subject, room_key, roster_key};
use records::{KeyRequest, Member, RoomRecord, parse, to_bytes};
use roster::RosterOp;

/// Why a node could not join its cluster.
#[derive(Debug)]
pub enum ClusterError {
    /// A credentials file could not be read.
    Credentials {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// No NATS server of the list could be reached.
    Connect {
        /// The servers.
        servers: String,
        /// Why.
        error: String,
    },
    /// JetStream (the key-value bucket) is not available on the NATS server.
    Bucket(String),
    /// No node name or boot id could be drawn.
    Random(crate::auth::RandomError),
}

impl fmt::Display for ClusterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClusterError::Credentials { path, error } => {
                write!(f, "cluster: cannot read the NATS credentials {}: {error}", path.display())
            }
            ClusterError::Connect { servers, error } => {
                write!(f, "cluster: cannot connect to NATS at {servers}: {error}")
            }
            ClusterError::Random(e) => write!(f, "cluster: {e}"),
            ClusterError::Bucket(e) => write!(
                f,
                "cluster: cannot open the key-value bucket {ROOMS_BUCKET} (is JetStream on? nats-server -js): {e}"
            ),
        }
    }
}

impl std::error::Error for ClusterError {}

/// This node's membership of a cluster.
#[derive(Debug)]
pub struct Cluster {
    node: String,
    boot: String,
    config: ClusterConfig,
    client: async_nats::Client,
    kv: kv::Store,
    rooms: Arc<Rooms>,
    limits: Arc<Limits>,
    metrics: Arc<Metrics>,
    outbox: mpsc::Sender<link::Outgoing>,
    roster_ops: mpsc::UnboundedSender<RosterOp>,
    /// Members written to a roster whose local join has not happened yet.
    pending: Mutex<HashSet<(String, StreamId)>>,
    peers: Mutex<HashMap<String, liveness::Peer>>,
    connected_since: Mutex<Option<Instant>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Cluster {
    /// Connects to NATS, opens (or makes) the rooms bucket and starts the node's cluster tasks:
    /// publishing, the roster, the bucket's watch, heartbeats and key requests.
    pub async fn join(
        config: &ClusterConfig,
        rooms: Arc<Rooms>,
        limits: Arc<Limits>,
        metrics: Arc<Metrics>,
    ) -> Result<Arc<Cluster>, ClusterError> {
        let node = match &config.node {
            Some(node) => node.clone(),
            None => format!("node-{}", crate::hex::random::<4>().map_err(ClusterError::Random)?),
        };
        let boot = crate::hex::random::<8>().map_err(ClusterError::Random)?;
        let (events_tx, mut events) = mpsc::unbounded_channel();
        let mut options = async_nats::ConnectOptions::new()
            .name(format!("facecast {node}"))
            .connection_timeout(Duration::from_secs(5))
            .max_reconnects(None)
            // A node's own packets and heartbeats would come back to its own subscriptions, to be
            // dropped there: a third of the traffic in meetings spread over three nodes.
            .no_echo()
            .event_callback(move |event| {
                let tx = events_tx.clone();
                async move {
                    let _ = tx.send(event);
                }
            });
        if let Some(path) = &config.credentials_file {
            options = options
                .credentials_file(path)
                .await
                .map_err(|error| ClusterError::Credentials { path: path.clone(), error })?;
        }
        if let (Some(user), Some(password)) = (&config.user, &config.password) {
            options = options.user_and_password(user.clone(), password.clone());
        }
        if let Some(token) = &config.token {
            options = options.token(token.clone());
        }
        if let Some(ca) = &config.tls_ca_file {
            options = options.add_root_certificates(ca.clone());
        }
        if let (Some(cert), Some(key)) = (&config.tls_cert_file, &config.tls_key_file) {
            options = options.add_client_certificate(cert.clone(), key.clone());
        }
        options = options.require_tls(config.tls_required);
        let servers = config.nats.join(",");
        let client = options
            .connect(config.nats.clone())
            .await
            .map_err(|e| ClusterError::Connect { servers: servers.clone(), error: e.to_string() })?;
        let kv = open_bucket(&client).await?;
        let (outbox, outbox_rx) = mpsc::channel(config.outbox_packets);
        let (roster_ops, roster_rx) = mpsc::unbounded_channel();
        let cluster = Arc::new(Cluster {
            node,
            boot,
            config: config.clone(),
            client: client.clone(),
            kv,
            rooms,
            limits,
            metrics: metrics.clone(),
            outbox,
            roster_ops,
            pending: Mutex::new(HashSet::new()),
            peers: Mutex::new(HashMap::new()),
            connected_since: Mutex::new(Some(Instant::now())),
        });
        tracing::info!(node = cluster.node, servers, "cluster: joined");
        tokio::spawn(link::outbox(client, outbox_rx, metrics));
        tokio::spawn(roster::run(cluster.clone(), roster_rx));
        tokio::spawn(mirror::run(cluster.clone()));
        tokio::spawn(liveness::run(cluster.clone()));
        tokio::spawn(key_requests(cluster.clone()));
        let c = cluster.clone();
        tokio::spawn(async move {
            while let Some(event) = events.recv().await {
                c.on_event(event);
            }
        });
        Ok(cluster)
    }

    /// This node's name.
    pub fn node(&self) -> &str {
        &self.node
    }

    fn on_event(&self, event: async_nats::Event) {
        match event {
            async_nats::Event::Connected => {
                tracing::info!(node = self.node, "cluster: connected to NATS");
                *lock(&self.connected_since) = Some(Instant::now());
                // Others may have missed packets meanwhile: every stream starts again at a key.
                for room in self.rooms.all().iter().filter(|r| r.is_clustered()) {
                    room.force_local_keys();
                    room.ask_remote_keys();
                }
            }
            async_nats::Event::Disconnected => {
                tracing::warn!(node = self.node, "cluster: disconnected from NATS; reconnecting");
                *lock(&self.connected_since) = None;
            }
            other => tracing::debug!(node = self.node, "cluster: {other}"),
        }
    }

    fn is_connected(&self) -> bool {
        self.client.connection_state() == State::Connected
    }

    /// Whether this node has been connected for at least `span`.
    fn connected_for(&self, span: Duration) -> bool {
        self.is_connected() && lock(&self.connected_since).is_some_and(|t| t.elapsed() >= span)
    }

    fn peers(&self) -> MutexGuard<'_, HashMap<String, liveness::Peer>> {
        lock(&self.peers)
    }

    fn is_alive(&self, node: &str, boot: &str) -> bool {
        let timeout = self.config.node_timeout();
        self.peers().get(node).is_some_and(|p| p.boot == boot && p.last_seen.elapsed() < timeout)
    }

    /// Whether `node`'s life `boot` is known to be over: this node has been connected long enough
    /// to have heard it, and has not.
    fn is_known_dead(&self, node: &str, boot: &str) -> bool {
        self.connected_for(self.config.node_timeout()) && !self.is_alive(node, boot)
    }

    fn pending_joins<T>(&self, f: impl FnOnce(&mut HashSet<(String, StreamId)>) -> T) -> T {
        f(&mut lock(&self.pending))
    }

    fn member(&self, info: &StreamInfo) -> Member {
        Member {
            stream: info.stream,
            name: info.name.clone(),
            model: info.model.clone(),
            node: self.node.clone(),
            boot: self.boot.clone(),
        }
    }

    /// The local copy of a room of the bucket (made if this node has none yet).
    fn mirror_room(&self, record: &RoomRecord) -> Option<Arc<Room>> {
        if let Some(room) = self.rooms.get(&record.name) {
            return Some(room);
        }
        let Some((join, view)) = record.hashes() else {
            tracing::warn!(room = record.name, "cluster: a room record with malformed token hashes");
            return None;
        };
        self.make_room(&record.name, join, view, record.expires).ok()
    }

    fn make_room(
        &self,
        name: &str,
        join: TokenHash,
        view: Option<TokenHash>,
        expires: bool,
    ) -> Result<Arc<Room>, CreateError> {
        let (link, wanted) =
            link::RoomLink::new(name, self.outbox.clone(), self.roster_ops.clone(), self.metrics.clone());
        let room =
            Room::new(name.to_owned(), join, view, self.limits.clone(), self.metrics.clone()).with_link(Arc::new(link));
        let room = self.rooms.insert_room(if expires { room.expiring() } else { room })?;
        let relay =
            link::relay(self.client.clone(), Arc::downgrade(&room), name.to_owned(), wanted, self.metrics.clone());
        tokio::spawn(relay);
        Ok(room)
    }

    /// Creates a room on every node: its record goes into the bucket (refused if the name is
    /// taken anywhere), then into this node's registry. `expires` as [`Rooms::create`]'s rooms.
    pub async fn create_room(
        &self,
        name: Option<&str>,
        private: bool,
        expires: bool,
    ) -> Result<CreatedRoom, CreateError> {
        let name = match name {
            Some(n) => n.to_owned(),
            None => format!("room-{}", &Token::random().map_err(CreateError::Random)?.expose()[..10]),
        };
        if !is_valid_name(&name) {
            return Err(CreateError::BadName(name));
        }
        if self.rooms.len() >= self.limits.max_rooms {
            return Err(CreateError::TooMany(self.limits.max_rooms));
        }
        let token = Token::random().map_err(CreateError::Random)?;
        let view_token = if private { Some(Token::random().map_err(CreateError::Random)?) } else { None };
        let record = RoomRecord {
            name: name.clone(),
            private,
            join_sha256: token.hash().to_hex(),
            view_sha256: view_token.as_ref().map(|t| t.hash().to_hex()),
            expires,
            created_by: self.node.clone(),
        };
        let created =
            tokio::time::timeout(self.config.kv_timeout(), self.kv.create(room_key(&name), to_bytes(&record)))
                .await
                .map_err(|_| CreateError::Unavailable("the key-value bucket did not answer in time".to_owned()))?;
        match created {
            Ok(_) => {}
            Err(e) if e.kind() == kv::CreateErrorKind::AlreadyExists => return Err(CreateError::Exists(name)),
            Err(e) => return Err(CreateError::Unavailable(e.to_string())),
        }
        let room = match self.make_room(&name, token.hash(), view_token.as_ref().map(Token::hash), expires) {
            Ok(room) => room,
            // The watch made it first.
            Err(CreateError::Exists(_)) => self.rooms.get(&name).ok_or(CreateError::Exists(name))?,
            Err(e) => return Err(e),
        };
        Ok(CreatedRoom { room, token, view_token })
    }

    /// Deletes a room on every node: here at once, elsewhere when their watch sees it go.
    pub async fn delete_room(&self, name: &str) -> Result<(), CreateError> {
        let timeout = self.config.kv_timeout();
        let late = |_| CreateError::Unavailable("the key-value bucket did not answer in time".to_owned());
        let deleted = tokio::time::timeout(timeout, self.kv.delete(room_key(name))).await.map_err(late)?;
        deleted.map_err(|e| CreateError::Unavailable(e.to_string()))?;
        self.rooms.remove(name);
        // The roster goes too (a room made again under the name starts at stream 1).
        let _ = tokio::time::timeout(timeout, self.kv.delete(roster_key(name))).await;
        Ok(())
    }

    /// Joins a participant of this node to `room`, cluster-wide (`roster.rs`).
    pub async fn join_participant(
        self: &Arc<Self>,
        room: &Arc<Room>,
        name: &str,
        model: &str,
    ) -> Result<Participant, JoinError> {
        roster::join(self, room, name, model).await
    }

    /// Says goodbye (shutdown): the other nodes drop this one's participants at once.
    pub async fn leave(&self) {
        let beat = to_bytes(&liveness::heartbeat(self, true));
        let _ = self.client.publish(names::HEARTBEAT_SUBJECT, beat).await;
        let _ = tokio::time::timeout(Duration::from_secs(1), self.client.flush()).await;
    }
}

/// Joins a participant: through the cluster's roster on a clustered node, straight into the room
/// on a node alone.
pub async fn join_participant(
    cluster: Option<&Arc<Cluster>>,
    room: &Arc<Room>,
    name: &str,
    model: &str,
) -> Result<Participant, JoinError> {
    match cluster {
        Some(cluster) if room.is_clustered() => cluster.join_participant(room, name, model).await,
        _ => room.join_participant(name, model),
    }
}

async fn open_bucket(client: &async_nats::Client) -> Result<kv::Store, ClusterError> {
    let js = jetstream::new(client.clone());
    if let Ok(store) = js.get_key_value(ROOMS_BUCKET).await {
        return Ok(store);
    }
    let config = kv::Config {
        bucket: ROOMS_BUCKET.to_owned(),
        description: "facecast: rooms and their rosters (docs/cluster.md)".to_owned(),
        history: 1,
        storage: jetstream::stream::StorageType::File,
        ..kv::Config::default()
    };
    match js.create_key_value(config).await {
        Ok(store) => Ok(store),
        // Another node made it meanwhile.
        Err(e) => js.get_key_value(ROOMS_BUCKET).await.map_err(|_| ClusterError::Bucket(e.to_string())),
    }
}

/// Answers other nodes' requests for key packets of this node's streams.
async fn key_requests(cluster: Arc<Cluster>) {
    let subject = key_subject(&cluster.node);
    let mut requests = loop {
        match cluster.client.subscribe(subject.clone()).await {
            Ok(s) => break s,
            Err(e) => {
                tracing::warn!("cluster: cannot subscribe to {subject}: {e}");
                tokio::time::sleep(cluster.config.heartbeat()).await;
            }
        }
    };
    while let Some(message) = requests.next().await {
        crate::metrics::inc(&cluster.metrics.cluster_key_requests_received);
        match parse::<KeyRequest>(&subject, &message.payload) {
            Ok(request) => {
                if let Some(room) = cluster.rooms.get(&request.room) {
                    room.key_requested(request.stream);
                }
            }
            Err(e) => tracing::debug!("{e}"),
        }
    }
}
