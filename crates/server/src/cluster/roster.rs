//! Rosters: each room's participants on every node, in the key-value bucket, changed only by
//! compare-and-set on the entry's revision. Joining writes the member before the local join, so
//! two nodes can never give out one name or one stream id, and `max_participants_per_room`
//! holds cluster-wide. Leaving, and removing a dead node's members, go through one task per
//! node ([`run`]) that retries until the bucket answers.

use std::sync::Arc;
use std::time::Duration;

use async_nats::jetstream::kv::{self, Operation};
use tokio::sync::mpsc;

use super::Cluster;
use super::names::roster_key;
use super::records::{Member, Roster, parse, to_bytes};
use crate::room::{JoinError, Participant, Room};
use facecast_protocol::StreamId;

/// How often one change is tried against concurrent writers before giving up.
const MAX_TRIES: usize = 32;

/// A roster change the node makes in the background.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RosterOp {
    /// This node's participant left.
    Release {
        /// The room.
        room: String,
        /// Its stream.
        stream: StreamId,
    },
    /// A dead node's (or a node's previous life's) participants go.
    Evict {
        /// The room.
        room: String,
        /// The node.
        node: String,
        /// Its boot id then.
        boot: String,
    },
    /// This node's participant is missing from the roster (another node thought this one dead,
    /// or the bucket lost it): it goes back in, if its name and id are still free.
    Restore {
        /// The room.
        room: String,
        /// The member.
        member: Member,
    },
}

/// Why a roster change did not happen.
#[derive(Debug)]
pub enum RosterError {
    /// The change itself was refused (name taken, room full).
    Join(JoinError),
    /// The bucket did not answer, or answered with an error.
    Unavailable(String),
}

/// Reads the roster: it, and the revision to update (`None`: create).
async fn read(cluster: &Cluster, key: &str) -> Result<(Roster, Option<u64>), String> {
    let entry = tokio::time::timeout(cluster.config.kv_timeout(), cluster.kv.entry(key))
        .await
        .map_err(|_| "the key-value bucket did not answer in time".to_owned())?
        .map_err(|e| e.to_string())?;
    match entry {
        Some(e) if e.operation == Operation::Put => {
            let roster = parse::<Roster>(key, &e.value).map_err(|e| e.to_string())?;
            Ok((roster, Some(e.revision)))
        }
        _ => Ok((Roster { next_stream: 1, members: Vec::new() }, None)),
    }
}

/// Writes `roster` if nobody changed it since `revision`: `Ok(false)` if somebody did.
async fn write(cluster: &Cluster, key: &str, roster: &Roster, revision: Option<u64>) -> Result<bool, String> {
    let value = to_bytes(roster);
    let timeout = cluster.config.kv_timeout();
    let late = |_| "the key-value bucket did not answer in time".to_owned();
    match revision {
        Some(rev) => match tokio::time::timeout(timeout, cluster.kv.update(key, value, rev)).await.map_err(late)? {
            Ok(_) => Ok(true),
            Err(e) if e.kind() == kv::UpdateErrorKind::WrongLastRevision => Ok(false),
            Err(e) => Err(e.to_string()),
        },
        None => match tokio::time::timeout(timeout, cluster.kv.create(key, value)).await.map_err(late)? {
            Ok(_) => Ok(true),
            Err(e) if e.kind() == kv::CreateErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(e.to_string()),
        },
    }
}

/// Changes the roster of `room` by `change` (which may refuse, or say there is nothing to do
/// with `Ok(false)`), retrying against concurrent writers.
async fn modify<T>(
    cluster: &Cluster,
    room: &str,
    mut change: impl FnMut(&mut Roster) -> Result<Option<T>, JoinError>,
) -> Result<Option<T>, RosterError> {
    let key = roster_key(room);
    for _ in 0..MAX_TRIES {
        let (mut roster, revision) = read(cluster, &key).await.map_err(RosterError::Unavailable)?;
        let Some(out) = change(&mut roster).map_err(RosterError::Join)? else { return Ok(None) };
        if write(cluster, &key, &roster, revision).await.map_err(RosterError::Unavailable)? {
            return Ok(Some(out));
        }
    }
    Err(RosterError::Unavailable(format!("{MAX_TRIES} concurrent changes of the roster in a row")))
}

/// Joins `name` to `room` as a participant of this node: the roster first, then the room.
pub async fn join(cluster: &Arc<Cluster>, room: &Arc<Room>, name: &str, model: &str) -> Result<Participant, JoinError> {
    let limit = cluster.limits.max_participants_per_room;
    let rn = room.name().to_owned();
    let member = |stream| Member {
        stream,
        name: name.to_owned(),
        model: model.to_owned(),
        node: cluster.node.clone(),
        boot: cluster.boot.clone(),
    };
    // Every id a try reserved is pending until its outcome is known, so that the roster's watch
    // on this node does not take the member for a leftover and release it.
    let mut tried = Vec::new();
    let reserved = modify(cluster, &rn, |roster| {
        if roster.members.iter().any(|m| m.name == name) {
            return Err(JoinError::NameTaken { room: rn.clone(), name: name.to_owned() });
        }
        if roster.members.len() >= limit {
            return Err(JoinError::Full { room: rn.clone(), limit, what: "participants" });
        }
        let Ok(id) = StreamId::try_from(roster.next_stream.max(1)) else {
            return Err(JoinError::Exhausted { room: rn.clone() });
        };
        roster.next_stream = u64::from(id) + 1;
        roster.members.push(member(id));
        cluster.pending_joins(|p| p.insert((rn.clone(), id)));
        tried.push(id);
        Ok(Some(id))
    })
    .await;
    let written = match &reserved {
        Ok(Some(id)) => Some(*id),
        _ => None,
    };
    cluster.pending_joins(|p| {
        for id in tried.iter().filter(|&&id| Some(id) != written) {
            p.remove(&(rn.clone(), *id));
        }
    });
    let id = match reserved {
        Ok(Some(id)) => id,
        Ok(None) => unreachable!("a join always changes the roster"),
        Err(RosterError::Join(e)) => return Err(e),
        Err(RosterError::Unavailable(why)) => return Err(JoinError::Unavailable { room: rn, why }),
    };
    let joined = room.join_participant_as(name, model, Some(id));
    // Only this join's own id: other joins into the room on this node may be pending too.
    cluster.pending_joins(|p| p.remove(&(rn.clone(), id)));
    if joined.is_err() {
        let _ = cluster.roster_ops.send(RosterOp::Release { room: rn, stream: id });
    }
    joined
}

/// Applies one background change; `Err` if the bucket did not answer (try again later).
async fn apply(cluster: &Cluster, op: &RosterOp) -> Result<(), String> {
    let result = match op {
        RosterOp::Release { room, stream } => {
            let node = &cluster.node;
            modify(cluster, room, |r| {
                let before = r.members.len();
                r.members.retain(|m| !(m.stream == *stream && &m.node == node));
                Ok((r.members.len() != before).then_some(()))
            })
            .await
        }
        RosterOp::Evict { room, node, boot } => {
            modify(cluster, room, |r| {
                let before = r.members.len();
                r.members.retain(|m| !(&m.node == node && &m.boot == boot));
                Ok((r.members.len() != before).then_some(()))
            })
            .await
        }
        RosterOp::Restore { room, member } => {
            modify(cluster, room, |r| {
                if r.members.iter().any(|m| m.name == member.name || m.stream == member.stream) {
                    // Taken meanwhile: the participant stays, seen on this node only.
                    return Ok(None);
                }
                r.members.push(member.clone());
                // A roster the bucket lost starts again above every id still in use.
                r.next_stream = r.next_stream.max(u64::from(member.stream) + 1);
                Ok(Some(()))
            })
            .await
        }
    };
    match result {
        Ok(_) | Err(RosterError::Join(_)) => Ok(()),
        Err(RosterError::Unavailable(why)) => Err(why),
    }
}

/// The node's roster task: applies changes in order, retrying each while the bucket does not
/// answer (a restarting NATS), until the node stops.
pub async fn run(cluster: Arc<Cluster>, mut ops: mpsc::UnboundedReceiver<RosterOp>) {
    while let Some(op) = ops.recv().await {
        let mut delay = Duration::from_millis(100);
        while let Err(why) = apply(&cluster, &op).await {
            tracing::debug!("cluster: roster change {op:?} waits: {why}");
            tokio::time::sleep(delay).await;
            delay = (delay * 2).min(Duration::from_secs(2));
        }
    }
}
