//! Which nodes are alive: every node publishes a heartbeat (with its viewers in each room) every
//! `heartbeat_ms`, and takes a node not heard from for `node_timeout_ms` for dead: its
//! participants leave on this node at once, and its roster entries go. A node judges only once
//! it has itself been connected for `node_timeout_ms`, so that an outage of NATS (which silences
//! everybody) kills nobody. A node that shuts down says so in a last heartbeat.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::Instant;

use futures_util::StreamExt;

use super::Cluster;
use super::names::HEARTBEAT_SUBJECT;
use super::records::{Heartbeat, parse, to_bytes};
use super::roster::RosterOp;

/// How long a remote stream the roster dropped waits for its end to come on its subject.
const LEAVE_GRACE: std::time::Duration = std::time::Duration::from_secs(1);

/// What a node knows of another.
#[derive(Debug)]
pub struct Peer {
    /// Its boot id.
    pub boot: String,
    /// When its last heartbeat came.
    pub last_seen: Instant,
    /// The rooms it said it has viewers in.
    pub rooms: BTreeSet<String>,
}

/// This node's heartbeat now.
pub fn heartbeat(cluster: &Cluster, leaving: bool) -> Heartbeat {
    let viewers: BTreeMap<String, usize> = cluster
        .rooms
        .all()
        .iter()
        .filter(|r| r.is_clustered())
        .map(|r| (r.name().to_owned(), r.local_viewers()))
        .filter(|(_, n)| *n > 0)
        .collect();
    Heartbeat { node: cluster.node.clone(), boot: cluster.boot.clone(), viewers, leaving }
}

/// Sends heartbeats and hears the others' until the node stops.
pub async fn run(cluster: Arc<Cluster>) {
    let mut heard = loop {
        match cluster.client.subscribe(HEARTBEAT_SUBJECT).await {
            Ok(s) => break s,
            Err(e) => {
                tracing::warn!("cluster: cannot subscribe to heartbeats: {e}");
                tokio::time::sleep(cluster.config.heartbeat()).await;
            }
        }
    };
    let mut ticks = tokio::time::interval(cluster.config.heartbeat());
    ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = ticks.tick() => {
                let beat = to_bytes(&heartbeat(&cluster, false));
                if cluster.is_connected() {
                    let _ = cluster.client.publish(HEARTBEAT_SUBJECT, beat).await;
                }
                bury_the_dead(&cluster);
                for room in cluster.rooms.all().iter().filter(|r| r.is_clustered()) {
                    room.retry_remote_keys();
                    room.sweep_leaving(LEAVE_GRACE);
                }
            }
            message = heard.next() => {
                let Some(message) = message else { return };
                match parse::<Heartbeat>(HEARTBEAT_SUBJECT, &message.payload) {
                    Ok(beat) => hear(&cluster, beat),
                    Err(e) => tracing::debug!("{e}"),
                }
            }
        }
    }
}

fn hear(cluster: &Cluster, beat: Heartbeat) {
    if beat.node == cluster.node {
        if beat.boot != cluster.boot {
            tracing::error!(node = beat.node, "cluster: another node has this node's name; give each node its own");
        }
        return;
    }
    let rooms: BTreeSet<String> = beat.viewers.keys().cloned().collect();
    let before = {
        let mut peers = cluster.peers();
        if beat.leaving {
            peers.remove(&beat.node)
        } else {
            let peer = Peer { boot: beat.boot.clone(), last_seen: Instant::now(), rooms: rooms.clone() };
            peers.insert(beat.node.clone(), peer)
        }
    };
    for (room, n) in &beat.viewers {
        if let Some(room) = cluster.rooms.get(room) {
            room.set_remote_viewers(&beat.node, if beat.leaving { 0 } else { *n });
        }
    }
    if let Some(before) = &before {
        for gone in before.rooms.difference(&rooms) {
            if let Some(room) = cluster.rooms.get(gone) {
                room.set_remote_viewers(&beat.node, 0);
            }
        }
    }
    let restarted = before.as_ref().is_some_and(|p| p.boot != beat.boot);
    if beat.leaving || restarted {
        // Its participants (of that life) are gone now; no need to wait for the timeout.
        let boot = before.map_or(beat.boot, |p| p.boot);
        evict(cluster, &beat.node, &boot);
    }
}

/// Removes the streams of every node not heard from for `node_timeout_ms`.
fn bury_the_dead(cluster: &Cluster) {
    let timeout = cluster.config.node_timeout();
    if !cluster.connected_for(timeout) {
        return;
    }
    let now = Instant::now();
    let dead: Vec<(String, Peer)> = {
        let mut peers = cluster.peers();
        let names: Vec<String> =
            peers.iter().filter(|(_, p)| now.duration_since(p.last_seen) >= timeout).map(|(n, _)| n.clone()).collect();
        names.into_iter().filter_map(|n| peers.remove(&n).map(|p| (n, p))).collect()
    };
    for (node, peer) in &dead {
        tracing::warn!(node, "cluster: node not heard from for {timeout:?}: its participants leave");
        for room in &peer.rooms {
            if let Some(room) = cluster.rooms.get(room) {
                room.set_remote_viewers(node, 0);
            }
        }
    }
    // Streams of nodes never heard from at all (or of a previous life) go the same way.
    for room in cluster.rooms.all() {
        for (stream, node, boot) in room.remote_streams() {
            if !cluster.is_alive(&node, &boot) {
                tracing::info!(room = room.name(), stream, node, "cluster: a stream of a node not heard from leaves");
                room.remove_remote_stream(stream);
                let _ = cluster.roster_ops.send(RosterOp::Evict { room: room.name().to_owned(), node, boot });
            }
        }
    }
}

/// Removes `node`'s streams of the life `boot` from every room, here and in the rosters.
fn evict(cluster: &Cluster, node: &str, boot: &str) {
    for room in cluster.rooms.all() {
        let mut any = false;
        for (stream, n, b) in room.remote_streams() {
            if n == node && b == boot {
                room.remove_remote_stream(stream);
                any = true;
            }
        }
        if any {
            let op = RosterOp::Evict { room: room.name().to_owned(), node: node.to_owned(), boot: boot.to_owned() };
            let _ = cluster.roster_ops.send(op);
        }
    }
}
