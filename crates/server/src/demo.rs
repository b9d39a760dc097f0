//! The public room `demo`: three built-in participants, each looping its own clip made here from
//! FAP values (a talker, a smiler, a listener who nods), so that a fresh server shows a meeting
//! with nothing else running. They publish through the same [`Publisher`] as sockets do.

use std::sync::Arc;
use std::time::Duration;

use fap_codec::{Expression, FapFrame, FrameRate, Viseme};
use tokio::task::JoinHandle;

use crate::auth::Token;
use crate::cluster::Cluster;
use crate::ingest::fap_limit;
use crate::room::{JoinError, Publisher, Room, frame_interval};
use crate::rooms::{CreateError, Rooms};
use crate::shutdown::Shutdown;

/// The demo room's name.
pub const DEMO_ROOM: &str = "demo";

/// The built-in participants and their clips.
pub const DEMO_PARTICIPANTS: [(&str, Clip); 3] = [("ada", Clip::Talker), ("ben", Clip::Smiler), ("cleo", Clip::Nodder)];

/// How long each clip is before it loops, in frames at 25 fps.
pub const CLIP_FRAMES: u32 = 200;

/// A built-in clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clip {
    /// Visemes one after another with the jaw and lips moving, and a blink now and then.
    Talker,
    /// Joy rising and falling, then surprise, with eyebrows and blinks.
    Smiler,
    /// Head nods and turns, a slight smile.
    Nodder,
}

fn wave(n: u32, period: u32, phase: f64) -> f64 {
    (std::f64::consts::TAU * (f64::from(n % period) / f64::from(period)) + phase).sin()
}

fn put(frame: &mut FapFrame, fap: u8, value: f64) {
    let limit = fap_limit(fap).unwrap_or(0);
    frame.set(fap, (value.round() as i32).clamp(-limit, limit));
}

fn blink(frame: &mut FapFrame, n: u32, every: u32) {
    // Lids down over three frames and up over three.
    let t = n % every;
    let closed = match t {
        0..=2 => f64::from(t + 1) / 3.0,
        3..=5 => f64::from(6 - t) / 3.0,
        _ => 0.0,
    };
    put(frame, 19, 1024.0 * closed);
    put(frame, 20, 1024.0 * closed);
}

impl Clip {
    /// Frame `n` (its number and time set for 25 fps); the content repeats every [`CLIP_FRAMES`].
    pub fn frame(self, n: u32) -> FapFrame {
        let mut f = FapFrame { number: n, time_us: u64::from(n) * 40_000, ..FapFrame::default() };
        let k = n % CLIP_FRAMES;
        match self {
            Clip::Talker => {
                let syllable = k / 6;
                let blend = 63 - (k % 6) * 10;
                f.mask.set(1, true);
                f.viseme = Viseme {
                    select1: (syllable % 14 + 1) as u8,
                    select2: ((syllable + 1) % 14 + 1) as u8,
                    blend: blend as u8,
                    def: false,
                };
                let open = (wave(k, 12, 0.0) * 0.5 + 0.5) * 500.0;
                put(&mut f, 3, open);
                put(&mut f, 4, -open * 0.3);
                put(&mut f, 5, open * 0.2);
                put(&mut f, 6, 80.0 * wave(k, 40, 0.0));
                put(&mut f, 7, 80.0 * wave(k, 40, 0.0));
                blink(&mut f, k, 100);
            }
            Clip::Smiler => {
                let rise = wave(k, CLIP_FRAMES, 0.0);
                f.mask.set(2, true);
                f.expression = if rise >= 0.0 {
                    Expression { select1: 1, intensity1: (rise * 63.0) as u8, ..Expression::default() }
                } else {
                    Expression { select1: 6, intensity1: (-rise * 63.0) as u8, ..Expression::default() }
                };
                let smile = rise.max(0.0) * 300.0;
                put(&mut f, 12, smile);
                put(&mut f, 13, smile);
                put(&mut f, 6, smile * 0.8);
                put(&mut f, 7, smile * 0.8);
                let brows = (-rise).max(0.0) * 400.0;
                for fap in 31..=36 {
                    put(&mut f, fap, brows);
                }
                blink(&mut f, k + 37, 80);
            }
            Clip::Nodder => {
                put(&mut f, 48, 8_000.0 * wave(k, 50, 0.0));
                put(&mut f, 49, 15_000.0 * wave(k, CLIP_FRAMES, 1.0));
                put(&mut f, 50, 3_000.0 * wave(k, 100, 2.0));
                put(&mut f, 12, 120.0);
                put(&mut f, 13, 120.0);
                put(&mut f, 59, 100.0);
                put(&mut f, 60, 100.0);
                blink(&mut f, k + 11, 120);
            }
        }
        f
    }
}

/// Opens the demo room and starts its participants (they stop at shutdown). Returns its join
/// token, so that `facecast send` can join the demo too.
pub fn open(rooms: &Rooms, model: &str, shutdown: Shutdown) -> Result<Token, CreateError> {
    let created = rooms.create(Some(DEMO_ROOM), false)?;
    for (name, clip) in DEMO_PARTICIPANTS {
        // A fresh room has no participants, so the names are free.
        if let Ok(participant) = created.room.join_participant(name, model) {
            tokio::spawn(play(participant.publisher, clip, shutdown.clone()));
        }
    }
    Ok(created.token)
}

/// Opens the demo room of a cluster: the first node to start makes it and plays its
/// participants; a node that finds them playing elsewhere plays nothing, but tries again every
/// [`DEMO_TAKEOVER_PERIOD`], so that when the node that plays them dies (and its members are
/// taken off the roster) one of the others takes them over. The join token, if this node made
/// the room.
pub async fn open_clustered(
    cluster: &Arc<Cluster>,
    rooms: &Rooms,
    model: &str,
    shutdown: Shutdown,
) -> Result<Option<Token>, CreateError> {
    let (room, token) = match cluster.create_room(Some(DEMO_ROOM), false, false).await {
        Ok(created) => (created.room, Some(created.token)),
        Err(CreateError::Exists(_)) => {
            // Made by another node: this node's copy comes with the bucket's watch.
            let mut waited = Duration::ZERO;
            loop {
                if let Some(room) = rooms.get(DEMO_ROOM) {
                    break (room, None);
                }
                if waited >= Duration::from_secs(5) {
                    tracing::warn!("cluster: the demo room exists but has not reached this node");
                    return Ok(None);
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
                waited += Duration::from_millis(50);
            }
        }
        Err(e) => return Err(e),
    };
    let mut playing: Vec<Option<JoinHandle<()>>> = DEMO_PARTICIPANTS.iter().map(|_| None).collect();
    play_the_free(cluster, &room, model, &shutdown, &mut playing, true).await;
    tokio::spawn(keep_playing(cluster.clone(), room, model.to_owned(), shutdown, playing));
    Ok(token)
}

/// How often a clustered node tries again to play the demo participants nobody plays.
pub const DEMO_TAKEOVER_PERIOD: Duration = Duration::from_secs(2);

/// Joins each demo participant this node does not play; those another node plays stay there
/// (the roster's compare-and-set gives each name to one node). Whether the room is still open.
/// Other failures (NATS away) are warned of the `first` time, and tried again quietly.
async fn play_the_free(
    cluster: &Arc<Cluster>,
    room: &Arc<Room>,
    model: &str,
    shutdown: &Shutdown,
    playing: &mut [Option<JoinHandle<()>>],
    first: bool,
) -> bool {
    for ((name, clip), task) in DEMO_PARTICIPANTS.into_iter().zip(playing.iter_mut()) {
        if task.as_ref().is_some_and(|t| !t.is_finished()) {
            continue;
        }
        match cluster.join_participant(room, name, model).await {
            Ok(participant) => {
                tracing::info!(name, "demo participant plays on this node");
                *task = Some(tokio::spawn(play(participant.publisher, clip, shutdown.clone())));
            }
            Err(JoinError::NameTaken { .. }) => tracing::debug!(name, "demo participant plays on another node"),
            Err(JoinError::Closed { .. }) => return false,
            Err(e) if first => tracing::warn!("demo participant {name} does not play yet: {e}"),
            Err(e) => tracing::debug!("demo participant {name} does not play yet: {e}"),
        }
    }
    true
}

async fn keep_playing(
    cluster: Arc<Cluster>,
    room: Arc<Room>,
    model: String,
    mut shutdown: Shutdown,
    mut playing: Vec<Option<JoinHandle<()>>>,
) {
    loop {
        tokio::select! {
            _ = shutdown.recv() => return,
            _ = tokio::time::sleep(DEMO_TAKEOVER_PERIOD) => {}
        }
        if !play_the_free(&cluster, &room, &model, &shutdown, &mut playing, false).await {
            return;
        }
    }
}

async fn play(publisher: Publisher, clip: Clip, mut shutdown: Shutdown) {
    let fps = FrameRate::per_second(25);
    let mut ticks = tokio::time::interval(frame_interval(fps));
    ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut n = 0u32;
    loop {
        tokio::select! {
            _ = shutdown.recv() => return,
            _ = ticks.tick() => {}
        }
        if let Err(e) = publisher.publish(&clip.frame(n), fps) {
            tracing::warn!("demo participant stops: {e}");
            return;
        }
        // u32 frame numbers last 5 years at 25 fps; then the participant stops.
        let Some(next) = n.checked_add(1) else { return };
        n = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fap_codec::wire::{WireDecoder, WireEncoder, WireOptions};

    #[test]
    fn clips_are_valid_distinct_and_loop() {
        for (_, clip) in DEMO_PARTICIPANTS {
            let mut enc = WireEncoder::new(FrameRate::per_second(25), WireOptions::default()).unwrap();
            let mut dec = WireDecoder::new();
            for n in 0..2 * CLIP_FRAMES {
                let f = clip.frame(n);
                assert_eq!(dec.decode(&enc.encode(&f).unwrap()).unwrap(), f);
                for fap in f.mask.iter().filter(|&n| n >= 3) {
                    assert!(f.values[usize::from(fap) - 1].abs() <= fap_limit(fap).unwrap());
                }
                assert!(f.same_content(&clip.frame(n + CLIP_FRAMES)));
            }
        }
        assert!(!Clip::Talker.frame(10).same_content(&Clip::Smiler.frame(10)));
        assert!(!Clip::Smiler.frame(10).same_content(&Clip::Nodder.frame(10)));
    }
}
