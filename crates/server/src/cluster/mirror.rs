//! Every node's copy of the cluster's rooms: it watches the key-value bucket and makes each room
//! record a local room (deleting it closes its sockets here), and each roster the room's remote
//! streams (their `joined` and `left`). It also puts right what the roster says of this node:
//! members of a previous life of the node go, and local participants missing from it go back in.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;
use std::time::Duration;

use async_nats::jetstream::kv::{Entry, Operation};
use futures_util::StreamExt;

use super::Cluster;
use super::names::{BucketKey, parse_bucket_key};
use super::records::{RoomRecord, Roster, parse};
use super::roster::RosterOp;
use facecast_protocol::StreamInfo;

/// Watches the bucket until the node stops; a watch that breaks (NATS restarting) is made again,
/// from the bucket's current state.
pub async fn run(cluster: Arc<Cluster>) {
    loop {
        if let Err(e) = watch(&cluster).await {
            tracing::warn!("cluster: watching the rooms bucket: {e}; watching again");
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

async fn watch(cluster: &Arc<Cluster>) -> Result<(), String> {
    // Rooms deleted while this node could not watch: those the bucket no longer has.
    let present = bucket_rooms(cluster).await?;
    for room in cluster.rooms.all() {
        if room.is_clustered() && !present.contains(room.name()) {
            cluster.rooms.remove(room.name());
        }
    }
    let mut entries = cluster.kv.watch_with_history(">").await.map_err(|e| e.to_string())?;
    // Rosters that came before their room's record.
    let mut early: HashMap<String, Roster> = HashMap::new();
    // Every room's latest roster, reconciled again now and then: whatever made this node's
    // copy differ from it (a stream taken for a dead node's), the copy heals within a period.
    let mut latest: HashMap<String, Roster> = HashMap::new();
    let mut again = tokio::time::interval(RECONCILE_PERIOD);
    again.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            entry = entries.next() => {
                let Some(entry) = entry else { break };
                apply(cluster, &entry.map_err(|e| e.to_string())?, &mut early, &mut latest);
            }
            _ = again.tick() => {
                latest.retain(|name, _| cluster.rooms.get(name).is_some());
                for (name, roster) in &latest {
                    reconcile(cluster, name, roster);
                }
            }
        }
    }
    Err("the watch ended".to_owned())
}

/// The rooms the bucket has now. The listing's consumer goes with it: kept, its subscription
/// would go on taking the server's idle heartbeats, unread, each holding a 32 KB chunk of the
/// client's read buffer (0.4 MB a minute, found by the soak).
async fn bucket_rooms(cluster: &Cluster) -> Result<HashSet<String>, String> {
    let mut keys = cluster.kv.keys().await.map_err(|e| e.to_string())?;
    let mut present = HashSet::new();
    while let Some(key) = keys.next().await {
        if let Some(BucketKey::Room(room)) = parse_bucket_key(&key.map_err(|e| e.to_string())?) {
            present.insert(room);
        }
    }
    Ok(present)
}

/// How often every room is reconciled with its latest roster, changed or not.
const RECONCILE_PERIOD: Duration = Duration::from_secs(2);

fn apply(
    cluster: &Arc<Cluster>,
    entry: &Entry,
    early: &mut HashMap<String, Roster>,
    latest: &mut HashMap<String, Roster>,
) {
    let put = entry.operation == Operation::Put;
    match parse_bucket_key(&entry.key) {
        Some(BucketKey::Room(name)) if put => match parse::<RoomRecord>(&entry.key, &entry.value) {
            Ok(record) if record.name == name => {
                cluster.mirror_room(&record);
                if let Some(roster) = early.remove(&name) {
                    reconcile(cluster, &name, &roster);
                    latest.insert(name, roster);
                }
            }
            Ok(_) => tracing::warn!(key = entry.key, "cluster: a room record under another room's key"),
            Err(e) => tracing::warn!("{e}"),
        },
        Some(BucketKey::Room(name)) => {
            early.remove(&name);
            latest.remove(&name);
            if cluster.rooms.remove(&name).is_some() {
                tracing::info!(room = name, "room deleted (on another node)");
            }
        }
        Some(BucketKey::Roster(name)) => {
            let roster = if put {
                match parse::<Roster>(&entry.key, &entry.value) {
                    Ok(r) => r,
                    Err(e) => return tracing::warn!("{e}"),
                }
            } else {
                Roster::default()
            };
            if cluster.rooms.get(&name).is_some() {
                reconcile(cluster, &name, &roster);
                latest.insert(name, roster);
            } else if early.len() < cluster.limits.max_rooms {
                early.insert(name, roster);
            }
        }
        None => tracing::debug!(key = entry.key, "cluster: a key facecast does not write"),
    }
}

/// Makes the room's remote streams those of the roster, and the roster right about this node.
fn reconcile(cluster: &Arc<Cluster>, name: &str, roster: &Roster) {
    let Some(room) = cluster.rooms.get(name) else { return };
    let node = &cluster.node;
    let others: HashMap<_, _> = roster.members.iter().filter(|m| &m.node != node).map(|m| (m.stream, m)).collect();
    for (stream, _, _) in room.remote_streams() {
        if !others.contains_key(&stream) {
            tracing::debug!(room = name, stream, "cluster: the roster no longer lists the stream");
            room.remote_left_roster(stream);
        }
    }
    let known: HashSet<_> = room.remote_streams().into_iter().map(|(id, _, _)| id).collect();
    for m in others.values().filter(|m| !known.contains(&m.stream)) {
        if cluster.is_known_dead(&m.node, &m.boot) {
            tracing::info!(room = name, stream = m.stream, node = m.node, "cluster: a member of a dead node goes");
            let _ = cluster.roster_ops.send(RosterOp::Evict {
                room: name.to_owned(),
                node: m.node.clone(),
                boot: m.boot.clone(),
            });
            continue;
        }
        let info = StreamInfo { stream: m.stream, name: m.name.clone(), model: m.model.clone() };
        room.add_remote_stream(info, &m.node, &m.boot);
    }
    let local: HashMap<_, _> = room.local_streams().into_iter().map(|info| (info.stream, info)).collect();
    let pending = |stream| cluster.pending_joins(|p| p.contains(&(name.to_owned(), stream)));
    let mut stale_boots = HashSet::new();
    for m in roster.members.iter().filter(|m| &m.node == node) {
        if m.boot != cluster.boot {
            stale_boots.insert(m.boot.clone());
        } else if !local.contains_key(&m.stream) && !pending(m.stream) {
            tracing::debug!(room = name, stream = m.stream, "cluster: releasing a member no longer here");
            let _ = cluster.roster_ops.send(RosterOp::Release { room: name.to_owned(), stream: m.stream });
        }
    }
    for boot in stale_boots {
        let _ = cluster.roster_ops.send(RosterOp::Evict { room: name.to_owned(), node: node.clone(), boot });
    }
    let listed: HashSet<_> = roster.members.iter().filter(|m| &m.node == node).map(|m| m.stream).collect();
    for (stream, info) in local {
        if !listed.contains(&stream) && !pending(stream) {
            tracing::info!(room = name, stream, "cluster: restoring a member the roster lost");
            let member = cluster.member(&info);
            let _ = cluster.roster_ops.send(RosterOp::Restore { room: name.to_owned(), member });
        }
    }
}
