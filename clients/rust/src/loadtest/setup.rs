//! Setting up and clearing away: the rooms made (each with its join token) through the first URL
//! and deleted after the run, and every socket connected to its URL by the spread, at most
//! [`CONNECT_CONCURRENCY`] at once, within [`SETUP_LIMIT`].

use std::sync::Arc;
use std::sync::atomic::Ordering;

use facecast_protocol::{CreatedRoom, Hello, RoomRequest};
use fap_codec::FrameRate;
use tokio::sync::Semaphore;
use tokio::time::timeout;

use super::delivery::{Errors, participant_name};
use super::lean::LeanSocket;
use super::{LoadtestError, LoadtestOptions, LoadtestProgress, SETUP_LIMIT};
use crate::ClientError;
use crate::http::request_with_token;

/// Sockets connecting at once.
const CONNECT_CONCURRENCY: usize = 64;

/// A participant socket (room index, participant index, URL index) or why it did not join.
pub(super) type ConnectedParticipant = (usize, usize, usize, Result<LeanSocket, ClientError>);
/// A viewer socket (room index, URL index) or why it did not join.
pub(super) type ConnectedViewer = (usize, usize, Result<LeanSocket, ClientError>);

/// The URL the rooms are made and deleted through: the first.
fn rooms_url(options: &LoadtestOptions) -> &str {
    options.urls.first().map_or("", String::as_str)
}

/// Makes the test's rooms, `lt<pid>-<index>`, with the admin token if one is given.
pub(super) async fn create_rooms(options: &LoadtestOptions) -> Result<Vec<CreatedRoom>, LoadtestError> {
    let run_id = std::process::id();
    let url = rooms_url(options);
    let mut rooms = Vec::with_capacity(options.rooms);
    for r in 0..options.rooms {
        let name = format!("lt{run_id}-{r}");
        let body = serde_json::to_string(&RoomRequest { room: Some(name.clone()), private: false }).unwrap_or_default();
        let created = request_with_token(url, "POST", "/api/rooms", &body, options.admin_token.as_deref())
            .await
            .and_then(|(status, answer)| {
                if status != 201 {
                    return Err(ClientError::Http { url: url.to_owned(), error: format!("{status}: {answer}") });
                }
                serde_json::from_str::<CreatedRoom>(&answer)
                    .map_err(|e| ClientError::Http { url: url.to_owned(), error: e.to_string() })
            })
            .map_err(|error| LoadtestError::CreateRoom { room: name.clone(), error })?;
        rooms.push(created);
    }
    Ok(rooms)
}

/// Connects every participant, then every viewer (so that viewers see every stream in their
/// room message), each to its URL by the spread; a socket that fails is kept as its error.
pub(super) async fn connect_all(
    options: &LoadtestOptions,
    rooms: &[CreatedRoom],
    progress: &Arc<LoadtestProgress>,
) -> Result<(Vec<ConnectedParticipant>, Vec<ConnectedViewer>), LoadtestError> {
    let wanted = (options.rooms * (options.participants_per_room + options.viewers_per_room)) as u64;
    let gate = Arc::new(Semaphore::new(CONNECT_CONCURRENCY));
    let reading = options.reading;
    let (nodes, spread) = (options.urls.len(), &options.spread);
    let connect = async {
        let mut participants = Vec::new();
        let mut tasks = tokio::task::JoinSet::new();
        for (r, room) in rooms.iter().enumerate() {
            for p in 0..options.participants_per_room {
                let node = spread.participant(r, p, nodes);
                let (url, room, token, gate, progress) =
                    (options.urls[node].clone(), room.room.clone(), room.token.clone(), gate.clone(), progress.clone());
                let fps = options.fps;
                tasks.spawn(async move {
                    let _permit = gate.acquire_owned().await;
                    let hello = Hello::participant(&participant_name(p), &token, None);
                    let c = LeanSocket::connect(&url, &room, "participant", &hello, fps, reading).await;
                    progress.connected.fetch_add(1, Ordering::Relaxed);
                    (r, p, node, c)
                });
            }
        }
        while let Some(joined) = tasks.join_next().await {
            if let Ok(participant) = joined {
                participants.push(participant);
            }
        }
        let mut viewers = Vec::new();
        let mut tasks = tokio::task::JoinSet::new();
        for (r, room) in rooms.iter().enumerate() {
            for v in 0..options.viewers_per_room {
                let node = spread.viewer(r, options.participants_per_room, v, nodes);
                let (url, room, gate, progress) =
                    (options.urls[node].clone(), room.room.clone(), gate.clone(), progress.clone());
                let hello = options.view.hello(None);
                tasks.spawn(async move {
                    let _permit = gate.acquire_owned().await;
                    let c = LeanSocket::connect(&url, &room, "view", &hello, FrameRate::per_second(25), reading).await;
                    progress.connected.fetch_add(1, Ordering::Relaxed);
                    (r, node, c)
                });
            }
        }
        while let Some(joined) = tasks.join_next().await {
            if let Ok(viewer) = joined {
                viewers.push(viewer);
            }
        }
        (participants, viewers)
    };
    timeout(SETUP_LIMIT, connect)
        .await
        .map_err(|_| LoadtestError::SetupTimedOut { connected: progress.connected.load(Ordering::Relaxed), wanted })
}

/// Deletes the test's rooms (a server keeps at most `max_rooms`); a room that cannot be deleted
/// expires by itself once empty.
pub(super) async fn delete_rooms(options: &LoadtestOptions, rooms: &[CreatedRoom], errors: &Errors) {
    for room in rooms {
        let path = format!("/api/rooms/{}", room.room);
        match request_with_token(rooms_url(options), "DELETE", &path, "", Some(&room.token)).await {
            Ok((204 | 404, _)) => {}
            Ok((status, answer)) => errors.push(format!("deleting room {}: {status}: {answer}", room.room)),
            Err(e) => errors.push(format!("deleting room {}: {e}", room.room)),
        }
    }
}
