//! The registry of renderers and their tasks, and the viewer side that follows a room's streams.
//!
//! Lock order: the registry's map, then a renderer's subscriber list; neither is held across an
//! `.await`. A renderer task retires itself (under both locks, so no viewer can join a dying one)
//! when it wakes to find no subscriber, and ends when its stream does.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;
use std::net::IpAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use peri_engine::Face;
use tokio::sync::{Notify, Semaphore, watch};
use tokio::time::Instant;

use super::draw::{Rendered, StreamRenderer};
use super::{RenderMode, RenderSettings};
use crate::config::Limits;
use crate::faces::Faces;
use crate::metrics::{self, Metrics};
use crate::receiver::{Pushed, ReceiverQueue};
use crate::room::{LatestFrame, Room, StreamFeed};
use facecast_protocol::{ErrorCode, ServerMessage, StreamId};

/// Images are counted in a receiver's queue under their stream's id with this bit set, so that
/// skipping a stream's packets to a key packet and skipping its images to a key image stay apart.
const IMAGE_QUEUE_BIT: StreamId = 1 << 31;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct JobKey {
    room: String,
    stream: StreamId,
    settings: RenderSettings,
}

#[derive(Debug, Default)]
struct Subscribers {
    next: u64,
    queues: Vec<(u64, Arc<ReceiverQueue>)>,
    /// The next images must be keys (someone joined, or a queue overflowed).
    want_key: bool,
}

/// One renderer: a stream with a setting, and who watches it.
#[derive(Debug)]
struct Job {
    key: JobKey,
    /// The stream's feed (compared with a new subscriber's, so that a renderer of an ended
    /// stream is never joined).
    frames: watch::Receiver<LatestFrame>,
    subscribers: Mutex<Subscribers>,
    wake: Notify,
}

/// Why a stream is not rendered for a viewer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SubscribeError {
    /// The server has no face of the stream's model.
    NoFace {
        /// The room.
        room: String,
        /// The participant.
        name: String,
        /// The model.
        model: String,
    },
    /// `max_renderers` renderers run.
    Busy {
        /// The room.
        room: String,
        /// The participant.
        name: String,
        /// The limit.
        limit: usize,
    },
}

impl fmt::Display for SubscribeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SubscribeError::NoFace { room, name, model } => {
                write!(f, "room {room}, stream {name}: the server has no face '{model}' to render it with")
            }
            SubscribeError::Busy { room, name, limit } => {
                write!(f, "room {room}, stream {name}: not rendered, the server runs its most renderers ({limit})")
            }
        }
    }
}

impl std::error::Error for SubscribeError {}

/// A viewer's place among a renderer's subscribers; leaves on drop.
#[derive(Debug)]
struct Subscription {
    job: Arc<Job>,
    id: u64,
}

impl Drop for Subscription {
    fn drop(&mut self) {
        lock(&self.job.subscribers).queues.retain(|(id, _)| *id != self.id);
        // The renderer retires when it finds nobody left.
        self.job.wake.notify_one();
    }
}

/// Every renderer of the server.
#[derive(Debug)]
pub struct RenderHub {
    faces: Faces,
    limits: Arc<Limits>,
    metrics: Arc<Metrics>,
    /// One draw per core at a time, all renderers together.
    draws: Arc<Semaphore>,
    jobs: Mutex<HashMap<JobKey, Arc<Job>>>,
    /// Bumped whenever a renderer ends, so that streams refused at `max_renderers` are tried again.
    freed: watch::Sender<u64>,
    /// `texture` and `frame` viewers open, by address (`max_rendered_viewers_per_ip`).
    viewers_by_ip: Mutex<HashMap<IpAddr, usize>>,
}

/// A rendered viewer's place under `max_rendered_viewers_per_ip`; freed on drop.
#[derive(Debug)]
pub struct RenderedViewer {
    hub: Arc<RenderHub>,
    ip: IpAddr,
}

impl Drop for RenderedViewer {
    fn drop(&mut self) {
        let mut counts = lock(&self.hub.viewers_by_ip);
        if let Some(n) = counts.get_mut(&self.ip) {
            *n -= 1;
            if *n == 0 {
                counts.remove(&self.ip);
            }
        }
    }
}

/// A viewer following a room's streams with its renderers; stops (and unsubscribes) on drop.
#[derive(Debug)]
pub struct Following {
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Following {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl RenderHub {
    /// A hub drawing with `faces`.
    pub fn new(faces: Faces, limits: Arc<Limits>, metrics: Arc<Metrics>) -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let draws = Arc::new(Semaphore::new(cores));
        let (jobs, freed, viewers_by_ip) = (Mutex::default(), watch::Sender::new(0), Mutex::default());
        RenderHub { faces, limits, metrics, draws, jobs, freed, viewers_by_ip }
    }

    /// A place for one more `texture` or `frame` viewer from `ip`, or `None` when that address
    /// has `max_rendered_viewers_per_ip` already.
    pub fn admit_viewer(self: &Arc<Self>, ip: IpAddr) -> Option<RenderedViewer> {
        let mut counts = lock(&self.viewers_by_ip);
        let n = counts.entry(ip).or_insert(0);
        if *n >= self.limits.max_rendered_viewers_per_ip {
            return None;
        }
        *n += 1;
        Some(RenderedViewer { hub: self.clone(), ip })
    }

    /// Whether it has any face to render with.
    pub fn can_render(&self) -> bool {
        !self.faces.is_empty()
    }

    /// Renderers running now.
    #[cfg(test)]
    fn running(&self) -> usize {
        lock(&self.jobs).len()
    }

    /// Feeds `queue` with `settings`' images of every stream of `room`, as streams come and go,
    /// until the returned handle drops. Streams that cannot be rendered get an error message.
    pub fn follow(self: &Arc<Self>, room: Arc<Room>, settings: RenderSettings, queue: Arc<ReceiverQueue>) -> Following {
        let hub = self.clone();
        Following { task: tokio::spawn(async move { hub.follow_room(room, settings, queue).await }) }
    }

    async fn follow_room(self: Arc<Self>, room: Arc<Room>, settings: RenderSettings, queue: Arc<ReceiverQueue>) {
        let mut changes = room.watch_streams();
        let mut freed = self.freed.subscribe();
        let mut subscriptions: BTreeMap<StreamId, Subscription> = BTreeMap::new();
        // Streams without a face are not tried again; those refused at `max_renderers` are, when
        // a renderer ends (the viewer is told once, and gets images from then on).
        let mut no_face: BTreeSet<StreamId> = BTreeSet::new();
        let mut busy: BTreeSet<StreamId> = BTreeSet::new();
        loop {
            changes.borrow_and_update();
            freed.borrow_and_update();
            let feeds = room.stream_feeds();
            let present = |id: &StreamId| feeds.iter().any(|f| f.info.stream == *id);
            subscriptions.retain(|id, _| present(id));
            no_face.retain(present);
            busy.retain(present);
            for feed in &feeds {
                let id = feed.info.stream;
                if subscriptions.contains_key(&id) || no_face.contains(&id) {
                    continue;
                }
                match self.subscribe(&room, feed, settings, &queue) {
                    Ok(s) => {
                        busy.remove(&id);
                        subscriptions.insert(id, s);
                    }
                    Err(e) => {
                        let first = match e {
                            SubscribeError::NoFace { .. } => no_face.insert(id),
                            SubscribeError::Busy { .. } => busy.insert(id),
                        };
                        if first {
                            queue.push_control(
                                ServerMessage::error(ErrorCode::RenderUnavailable, e.to_string()).to_json().into(),
                            );
                        }
                    }
                }
            }
            tokio::select! {
                changed = changes.changed() => if changed.is_err() {
                    return;
                },
                _ = freed.changed(), if !busy.is_empty() => {}
            }
        }
    }

    fn subscribe(
        self: &Arc<Self>,
        room: &Arc<Room>,
        feed: &StreamFeed,
        settings: RenderSettings,
        queue: &Arc<ReceiverQueue>,
    ) -> Result<Subscription, SubscribeError> {
        let key = JobKey { room: room.name().to_owned(), stream: feed.info.stream, settings };
        let mut jobs = lock(&self.jobs);
        let job = match jobs.get(&key) {
            Some(job) if job.frames.same_channel(&feed.frames) => job.clone(),
            _ => {
                let face = self.faces.get(&feed.info.model).cloned().ok_or_else(|| SubscribeError::NoFace {
                    room: room.name().to_owned(),
                    name: feed.info.name.clone(),
                    model: feed.info.model.clone(),
                })?;
                if jobs.len() >= self.limits.max_renderers {
                    return Err(SubscribeError::Busy {
                        room: room.name().to_owned(),
                        name: feed.info.name.clone(),
                        limit: self.limits.max_renderers,
                    });
                }
                let job = Arc::new(Job {
                    key: key.clone(),
                    frames: feed.frames.clone(),
                    subscribers: Mutex::default(),
                    wake: Notify::new(),
                });
                jobs.insert(key, job.clone());
                metrics::inc(&self.metrics.renderers);
                let (hub, task_job, room) = (self.clone(), job.clone(), room.clone());
                tokio::spawn(async move {
                    hub.run(&task_job, room, face).await;
                    hub.finish(&task_job);
                });
                job
            }
        };
        let mut subscribers = lock(&job.subscribers);
        let id = subscribers.next;
        subscribers.next += 1;
        subscribers.queues.push((id, queue.clone()));
        subscribers.want_key = true;
        drop(subscribers);
        drop(jobs);
        job.wake.notify_one();
        Ok(Subscription { job, id })
    }

    /// Takes the renderer out of the registry if nobody watches it; then it must stop.
    fn retire_if_unwatched(&self, job: &Arc<Job>) -> bool {
        let mut jobs = lock(&self.jobs);
        if !lock(&job.subscribers).queues.is_empty() {
            return false;
        }
        if jobs.get(&job.key).is_some_and(|j| Arc::ptr_eq(j, job)) {
            jobs.remove(&job.key);
        }
        true
    }

    fn finish(&self, job: &Arc<Job>) {
        let mut jobs = lock(&self.jobs);
        if jobs.get(&job.key).is_some_and(|j| Arc::ptr_eq(j, job)) {
            jobs.remove(&job.key);
        }
        drop(jobs);
        metrics::dec(&self.metrics.renderers);
        self.freed.send_modify(|n| *n += 1);
    }

    /// The renderer's loop: wait for a new frame (or a viewer that needs a key), pace, draw on the
    /// blocking pool, hand the images to every subscriber.
    async fn run(&self, job: &Arc<Job>, room: Arc<Room>, face: Arc<Face>) {
        let stream = job.key.stream;
        let settings = job.key.settings;
        let mut frames = job.frames.clone();
        frames.mark_changed();
        let mut renderer: Option<StreamRenderer> = None;
        let mut next_at = Instant::now();
        loop {
            let fresh = tokio::select! {
                changed = frames.changed() => {
                    if changed.is_err() {
                        return; // the stream ended
                    }
                    true
                }
                _ = job.wake.notified() => false,
            };
            if self.retire_if_unwatched(job) {
                return;
            }
            if !fresh && !lock(&job.subscribers).want_key {
                continue;
            }
            let Some((_, stream_fps)) = *frames.borrow() else { continue };
            if let RenderMode::Frame { fps, .. } = settings.mode {
                // Frames that come while this waits replace each other: the newest is drawn.
                tokio::time::sleep_until(next_at).await;
                let stream_rate = f64::from(stream_fps.numerator) / f64::from(stream_fps.denominator.max(1));
                let rate = fps.map_or(stream_rate, f64::from).min(f64::from(self.limits.max_render_fps)).max(0.1);
                next_at = Instant::now() + Duration::from_secs_f64(1.0 / rate);
            }
            let Some((frame, _)) = *frames.borrow_and_update() else { continue };
            // Taken only now that there is a frame to draw: a key asked for before the first
            // frame is still owed.
            let want_key = std::mem::take(&mut lock(&job.subscribers).want_key);
            let Ok(permit) = self.draws.clone().acquire_owned().await else { return };
            let (face, quality) = (face.clone(), self.limits.jpeg_quality);
            let taken = renderer.take();
            let drawn = tokio::task::spawn_blocking(move || {
                let _permit = permit;
                let mut r = match taken {
                    Some(r) => r,
                    None => match StreamRenderer::new(stream, face, settings, quality) {
                        Ok(r) => r,
                        Err(e) => return (None, Err(e)),
                    },
                };
                // A texture renderer's first images are always the whole texture.
                let key = want_key || matches!(settings.mode, RenderMode::Frame { .. });
                let images = r.render(&frame, key);
                (Some(r), images)
            })
            .await;
            let images = match drawn {
                Ok((r, Ok(images))) => {
                    renderer = r;
                    images
                }
                Ok((_, Err(e))) => {
                    tracing::warn!(room = room.name(), "render failed: {e}");
                    self.tell(
                        job,
                        &ServerMessage::error(ErrorCode::RenderFailed, format!("room {}, {e}", room.name())),
                    );
                    return;
                }
                Err(e) => {
                    tracing::warn!(room = room.name(), stream, "render task failed: {e}");
                    let message = format!("room {}, stream {stream}: the renderer stopped", room.name());
                    self.tell(job, &ServerMessage::error(ErrorCode::RenderFailed, message));
                    return;
                }
            };
            let overflowed = self.deliver(job, stream, &images);
            // Counted once queued, so that a count seen includes the images.
            match settings.mode {
                RenderMode::Frame { .. } => metrics::inc(&self.metrics.frames_rendered),
                RenderMode::Texture => metrics::inc(&self.metrics.textures_composed),
            }
            if overflowed && matches!(settings.mode, RenderMode::Texture) {
                // Its queue lost patches (key image next) and packets (key packet next).
                lock(&job.subscribers).want_key = true;
                room.refresh_keys();
            }
        }
    }

    /// Queues `images` for every subscriber; whether some queue overflowed.
    fn deliver(&self, job: &Job, stream: StreamId, images: &[Rendered]) -> bool {
        let subscribers = lock(&job.subscribers);
        let mut overflowed = false;
        for (_, queue) in &subscribers.queues {
            for image in images {
                if queue.push_data(stream | IMAGE_QUEUE_BIT, image.bytes.clone(), image.key) == Pushed::Overflowed {
                    overflowed = true;
                    metrics::inc(&self.metrics.packets_dropped);
                }
            }
        }
        overflowed
    }

    fn tell(&self, job: &Job, message: &ServerMessage) {
        let bytes = bytes::Bytes::from(message.to_json());
        for (_, queue) in &lock(&job.subscribers).queues {
            queue.push_control(bytes.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::Ordering;

    use fap_codec::{FapFrame, FrameRate};

    use super::*;
    use crate::receiver::Outgoing;
    use facecast_protocol::{DataFrame, ImageFormat, ViewMode, parse_data_frame};

    fn face() -> Arc<Face> {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/faces/synthetic");
        Arc::new(Face::load_dir(dir).unwrap())
    }

    async fn until(what: &str, done: impl Fn() -> bool) {
        let waited = tokio::time::timeout(Duration::from_secs(20), async {
            while !done() {
                tokio::time::sleep(Duration::from_millis(2)).await;
            }
        });
        waited.await.unwrap_or_else(|_| panic!("timed out: {what}"));
    }

    /// A `frame` viewer that never reads holds at most `render_queue_images` images, the newest
    /// last; the publisher's call returns at once however busy the renderer is; the renderer
    /// retires when the viewer goes.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_stalled_frame_viewer_holds_a_bounded_queue_of_the_newest_images() {
        let limits = Arc::new(Limits { render_queue_images: 4, max_render_fps: 1000, ..Limits::default() });
        let metrics = Arc::new(Metrics::default());
        let hub = Arc::new(RenderHub::new(Faces::single("default", face()), limits.clone(), metrics.clone()));
        let room = Arc::new(Room::new("r".into(), crate::auth::TokenHash::of("j"), None, limits, metrics.clone()));
        let ada = room.join_participant("ada", "default").unwrap();
        let viewer = room.join_viewer(ViewMode::Frame).unwrap();
        let settings =
            RenderSettings { mode: RenderMode::Frame { size: 16, fps: Some(1000) }, format: ImageFormat::Jpeg };
        let following = hub.follow(room.clone(), settings, viewer.queue().clone());
        until("subscribed", || hub.running() == 1).await;
        let fps = FrameRate::per_second(25);
        let mut slowest = Duration::ZERO;
        for n in 0..30u32 {
            let mut frame = FapFrame { number: n, time_us: u64::from(n) * 40_000, ..FapFrame::default() };
            frame.set(3, 40 * n as i32);
            let start = std::time::Instant::now();
            ada.publisher.publish(&frame, fps).unwrap();
            slowest = slowest.max(start.elapsed());
            until("drawn", || metrics.frames_rendered.load(Ordering::Relaxed) > u64::from(n)).await;
        }
        // A publish hands the frame over and returns at once; the bound is loose for a busy
        // machine's stalls.
        assert!(slowest < Duration::from_secs(1), "a publish took {slowest:?}");
        let queue = viewer.queue();
        assert!(queue.high_water() <= 4, "{}", queue.high_water());
        assert!(queue.dropped() > 0);
        let mut out = Vec::new();
        queue.next_batch(&mut out, 100).await.unwrap();
        let frames: Vec<u32> = out
            .iter()
            .filter_map(|o| match o {
                Outgoing::Data(b) => match parse_data_frame(b) {
                    Ok(DataFrame::Image { header, .. }) => Some(header.frame),
                    other => panic!("expected an image, found {other:?}"),
                },
                Outgoing::Control(_) => None,
            })
            .collect();
        assert_eq!(frames.last(), Some(&29), "the newest image is kept: {frames:?}");
        drop(following);
        until("the renderer retires", || metrics.renderers.load(Ordering::Relaxed) == 0).await;
        assert_eq!(hub.running(), 0);
    }
}
