//! A room's tie to the cluster: [`RoomLink`], what the room calls under its lock (it only
//! queues), the outbox task that writes the queue to NATS, and the relay task that subscribes
//! to the room's streams while the room has local receivers.

use std::sync::{Arc, Weak};

use async_nats::connection::State;
use bytes::Bytes;
use futures_util::StreamExt;
use tokio::sync::{mpsc, watch};

use super::names::{key_subject, room_streams, stream_of_subject, stream_prefix};
use super::records::{KeyRequest, RelayPayload, end_payload, relay_payload, split_relay_payload, to_bytes};
use super::roster::RosterOp;
use crate::metrics::{self, Metrics};
use crate::room::{ClusterLink, Relayed, Room};
use facecast_protocol::StreamId;

/// A message for NATS, queued by a room.
#[derive(Debug)]
pub struct Outgoing {
    /// Where it goes.
    pub subject: String,
    /// What it says.
    pub payload: Bytes,
}

/// What a clustered room calls.
#[derive(Debug)]
pub struct RoomLink {
    room: String,
    /// The room's [`stream_prefix`], made once: the subject of every packet starts with it.
    streams: String,
    outbox: mpsc::Sender<Outgoing>,
    roster: mpsc::UnboundedSender<RosterOp>,
    wanted: watch::Sender<bool>,
    metrics: Arc<Metrics>,
}

impl RoomLink {
    /// The link of `room`, and the receiver its relay task watches.
    pub fn new(
        room: &str,
        outbox: mpsc::Sender<Outgoing>,
        roster: mpsc::UnboundedSender<RosterOp>,
        metrics: Arc<Metrics>,
    ) -> (RoomLink, watch::Receiver<bool>) {
        let (wanted, wanted_rx) = watch::channel(false);
        let streams = stream_prefix(room);
        (RoomLink { room: room.to_owned(), streams, outbox, roster, wanted, metrics }, wanted_rx)
    }

    fn send(&self, subject: String, payload: Bytes) {
        if self.outbox.try_send(Outgoing { subject, payload }).is_err() {
            metrics::inc(&self.metrics.cluster_outbox_dropped);
        }
    }
}

impl ClusterLink for RoomLink {
    fn publish(&self, stream: StreamId, seq: u64, data: &Bytes) {
        self.send(format!("{}{stream}", self.streams), relay_payload(seq, data));
    }

    fn request_key(&self, stream: StreamId, origin: &str) {
        metrics::inc(&self.metrics.cluster_key_requests_sent);
        self.send(key_subject(origin), to_bytes(&KeyRequest { room: self.room.clone(), stream }));
    }

    fn ended(&self, stream: StreamId, packets: u64) {
        self.send(format!("{}{stream}", self.streams), end_payload(packets));
    }

    fn released(&self, stream: StreamId) {
        let _ = self.roster.send(RosterOp::Release { room: self.room.clone(), stream });
    }

    fn receivers_changed(&self, any: bool) {
        self.wanted.send_if_modified(|w| std::mem::replace(w, any) != any);
    }
}

/// Writes the rooms' queued messages to NATS in order. While the connection is down they are
/// dropped (and counted), not buffered: stale frames are worth nothing, and the other nodes
/// resume from the key packets sent when it comes back.
pub async fn outbox(client: async_nats::Client, mut queue: mpsc::Receiver<Outgoing>, metrics: Arc<Metrics>) {
    while let Some(Outgoing { subject, payload }) = queue.recv().await {
        if client.connection_state() != State::Connected {
            metrics::inc(&metrics.cluster_outbox_dropped);
            continue;
        }
        match client.publish(subject, payload).await {
            Ok(()) => metrics::inc(&metrics.cluster_messages_out),
            Err(e) => {
                metrics::inc(&metrics.cluster_outbox_dropped);
                tracing::debug!("cluster: publish failed: {e}");
            }
        }
    }
}

/// Subscribes to `room`'s streams while it has local receivers, and relays what comes in. Ends
/// when the room is gone.
pub async fn relay(
    client: async_nats::Client,
    room: Weak<Room>,
    name: String,
    mut wanted: watch::Receiver<bool>,
    metrics: Arc<Metrics>,
) {
    loop {
        while !*wanted.borrow_and_update() {
            if wanted.changed().await.is_err() {
                return;
            }
        }
        let mut subscription = match client.subscribe(room_streams(&name)).await {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!(room = name, "cluster: cannot subscribe to the room's streams: {e}");
                tokio::time::sleep(std::time::Duration::from_millis(500)).await;
                continue;
            }
        };
        // Packets sent before the subscription took hold are lost: ask for key packets now.
        match room.upgrade() {
            Some(room) => room.ask_remote_keys(),
            None => return,
        }
        loop {
            tokio::select! {
                message = subscription.next() => {
                    let Some(message) = message else { break };
                    let Some(room) = room.upgrade() else { return };
                    relay_one(&room, &message, &metrics);
                }
                changed = wanted.changed() => {
                    if changed.is_err() {
                        return;
                    }
                    if !*wanted.borrow() {
                        let _ = subscription.unsubscribe().await;
                        break;
                    }
                }
            }
        }
    }
}

fn relay_one(room: &Room, message: &async_nats::Message, metrics: &Metrics) {
    metrics::inc(&metrics.cluster_messages_in);
    let (Some(stream), Some(payload)) =
        (stream_of_subject(message.subject.as_str()), split_relay_payload(&message.payload))
    else {
        metrics::inc(&metrics.cluster_bad_messages);
        tracing::debug!(room = room.name(), subject = message.subject.as_str(), "cluster: not a stream packet");
        return;
    };
    let (seq, data) = match payload {
        RelayPayload::Packet(seq, data) => (seq, data),
        RelayPayload::End(_) => {
            room.remote_ended(stream);
            return;
        }
    };
    match room.relay_remote(stream, seq, data) {
        Relayed::Forwarded | Relayed::Unknown => {}
        Relayed::Gap => metrics::inc(&metrics.cluster_gaps),
        Relayed::Bad => metrics::inc(&metrics.cluster_bad_messages),
    }
}
