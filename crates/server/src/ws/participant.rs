//! A participant socket: `hello` with a name, the join token and optionally a face model; then
//! it publishes its stream (binary packets, or `.fap` text chunks) and receives everyone else's.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Instant;

use axum::extract::ws::WebSocket;
use fap_codec::{FapFrame, FrameRate};

use super::{Incoming, NoHello, read_hello, refuse, run_session};
use crate::ingest::Ingest;
use crate::metrics;
use crate::receiver::ReceiverQueue;
use crate::record;
use crate::room::{Publisher, Room};
use crate::server::AppState;
use facecast_protocol::is_valid_name;
use facecast_protocol::{
    CLOSE_POLICY, ClientMessage, ErrorCode, REASON_TOO_MANY_BAD_FRAMES, Role, ServerMessage, parse_client_message,
};

/// Runs one participant socket to its end.
pub async fn run(mut socket: WebSocket, app: Arc<AppState>, room: Arc<Room>, peer: SocketAddr) {
    let rn = room.name().to_owned();
    let hello = match read_hello(&mut socket, &app, Role::Participant).await {
        Ok(h) => h,
        Err(NoHello::Gone) => return,
        Err(NoHello::Refused(code, message)) => {
            return refuse(socket, &app, code, format!("room {rn}: {message}")).await;
        }
    };
    if !room.check_join_token(hello.token.as_deref()) {
        let message = format!("room {rn}: the join token is missing or wrong");
        return refuse(socket, &app, ErrorCode::BadToken, message).await;
    }
    let name = hello.name.unwrap_or_default();
    if !is_valid_name(&name) {
        let message = format!("room {rn}: name '{name}': expected 1 to 64 ASCII letters, digits, '-', '_' or '.'");
        return refuse(socket, &app, ErrorCode::BadName, message).await;
    }
    let models = &app.config.models;
    let model = hello.model.unwrap_or_else(|| models[0].clone());
    if !models.contains(&model) {
        let message = format!("room {rn}: model '{model}': expected one of {}", models.join(", "));
        return refuse(socket, &app, ErrorCode::BadModel, message).await;
    }
    let participant = match crate::cluster::join_participant(app.cluster.as_ref(), &room, &name, &model).await {
        Ok(p) => p,
        Err(e) => return refuse(socket, &app, e.code(), e.to_string()).await,
    };
    tracing::debug!(room = rn, name, %peer, "participant joined");
    if let Some(dir) = &app.config.record_dir {
        // The file is made at the stream's first packet; if it cannot be, the session goes on
        // unrecorded and the operator is told.
        let sink = record::start(dir, &rn, &name, &app.limits, app.metrics.clone(), app.shutdown.clone());
        participant.publisher.record(sink);
    }
    metrics::inc(&app.metrics.participants);
    let queue = participant.receiver.queue().clone();
    let limits = &app.limits;
    let mut input = Input {
        app: &app,
        queue: &queue,
        publisher: &participant.publisher,
        ingest: Ingest::new(&rn, &name, limits.max_fps, limits.max_bad_frames, limits.bad_frame_window()),
        last_rate_warning: None,
    };
    run_session(socket, &app, queue.clone(), |incoming| input.handle(incoming)).await;
    drop(participant);
    metrics::dec(&app.metrics.participants);
    tracing::debug!(room = rn, name, %peer, "participant left");
}

/// A participant's input side.
struct Input<'a> {
    app: &'a AppState,
    queue: &'a ReceiverQueue,
    publisher: &'a Publisher,
    ingest: Ingest,
    last_rate_warning: Option<Instant>,
}

impl Input<'_> {
    fn handle(&mut self, incoming: Incoming) {
        match incoming {
            Incoming::Binary(packet) => match self.ingest.packet(&packet) {
                Ok((frame, fps)) => self.publish(&frame, fps),
                Err(e) => self.refuse(&e.to_string(), e.code(), e.needs_key()),
            },
            Incoming::Text(text) => match parse_client_message(&text) {
                Ok(ClientMessage::FapText { text }) => {
                    let (frames, error) = self.ingest.text(&text);
                    for (frame, fps) in frames {
                        self.publish(&frame, fps);
                    }
                    if let Some(e) = error {
                        self.refuse(&e.to_string(), e.code(), false);
                    }
                }
                Ok(ClientMessage::Hello(_)) => {
                    let why = format!("{}: hello was already received", self.at());
                    self.refuse(&why, ErrorCode::BadMessage, false);
                }
                Err(e) => self.refuse(&format!("{}: {e}", self.at()), ErrorCode::BadMessage, false),
            },
        }
    }

    fn at(&self) -> String {
        format!("room {}, stream {}", self.publisher.room().name(), self.publisher.name())
    }

    fn publish(&mut self, frame: &FapFrame, fps: FrameRate) {
        metrics::inc(&self.app.metrics.frames_received);
        let now = Instant::now();
        if !self.ingest.admit(now) {
            metrics::inc(&self.app.metrics.rate_limited_frames);
            if self.last_rate_warning.is_none_or(|t| now.duration_since(t).as_secs() >= 1) {
                self.last_rate_warning = Some(now);
                let why = format!(
                    "{}: frame {}: above {} frames per second; dropped",
                    self.at(),
                    frame.number,
                    self.app.limits.max_fps
                );
                self.queue.push_control(ServerMessage::error(ErrorCode::RateLimited, why).to_json().into());
            }
            return;
        }
        if let Err(e) = self.publisher.publish(frame, fps) {
            self.refuse(&e.to_string(), ErrorCode::BadFrame, false);
        }
    }

    fn refuse(&mut self, message: &str, code: ErrorCode, need_key: bool) {
        metrics::inc(&self.app.metrics.bad_frames);
        let error = ServerMessage::Error { code, message: message.to_owned(), need_key };
        self.queue.push_control(error.to_json().into());
        if self.ingest.count_bad(Instant::now()) {
            metrics::inc(&self.app.metrics.sockets_closed_by_policy);
            self.queue.close(CLOSE_POLICY, REASON_TOO_MANY_BAD_FRAMES);
        }
    }
}
