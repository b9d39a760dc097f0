//! A view-only socket: `hello` (with the view token in a private room, and a mode), then the
//! room's streams: their packets (`fap`), their packets and composed textures (`texture`), or
//! rendered frames (`frame`), the images from `crate::render`. A viewer has nothing to publish;
//! data it sends is refused as bad.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Instant;

use axum::extract::ws::WebSocket;

use super::{Incoming, NoHello, read_hello, refuse, run_session};
use crate::ingest::BadMessageWindow;
use crate::metrics;
use crate::render::ViewRequest;
use crate::room::Room;
use crate::server::AppState;
use facecast_protocol::{CLOSE_POLICY, ErrorCode, REASON_TOO_MANY_BAD_MESSAGES, Role, ServerMessage};

/// Runs one viewer socket to its end.
pub async fn run(mut socket: WebSocket, app: Arc<AppState>, room: Arc<Room>, peer: SocketAddr) {
    let hello = match read_hello(&mut socket, &app, Role::Viewer).await {
        Ok(h) => h,
        Err(NoHello::Gone) => return,
        Err(NoHello::Refused(code, message)) => {
            return refuse(socket, &app, code, format!("room {}: {message}", room.name())).await;
        }
    };
    if !room.check_view_token(hello.token.as_deref()) {
        let message = format!("room {}: this room is private; the view token is missing or wrong", room.name());
        return refuse(socket, &app, ErrorCode::BadToken, message).await;
    }
    let request = match ViewRequest::from_hello(&hello, &app.limits) {
        Ok(r) => r,
        Err(e) => return refuse(socket, &app, ErrorCode::BadMode, format!("room {}: {e}", room.name())).await,
    };
    if request.render.is_some() && !app.renders.can_render() {
        let message =
            format!("room {}: hello field 'mode': this server has no face to render with; use fap", room.name());
        return refuse(socket, &app, ErrorCode::BadMode, message).await;
    }
    // Each renderer is a `Player` with its buffers: one address holds a bounded number of them
    // (sizes snap to `FRAME_SIZES`, and it may have `max_rendered_viewers_per_ip` such viewers).
    let rendered_place = match request.render {
        Some(_) => match app.renders.admit_viewer(peer.ip()) {
            Some(place) => Some(place),
            None => {
                let limit = app.limits.max_rendered_viewers_per_ip;
                let message = format!(
                    "room {}: this address has {limit} texture or frame viewers open \
                     (max_rendered_viewers_per_ip); close one, or use fap",
                    room.name()
                );
                return refuse(socket, &app, ErrorCode::RenderLimit, message).await;
            }
        },
        None => None,
    };
    let receiver = match room.join_viewer(request.mode) {
        Ok(r) => r,
        Err(e) => return refuse(socket, &app, e.code(), e.to_string()).await,
    };
    tracing::debug!(room = room.name(), %peer, "viewer joined");
    metrics::inc(&app.metrics.viewers);
    let queue = receiver.queue().clone();
    let following = request.render.map(|settings| app.renders.follow(room.clone(), settings, queue.clone()));
    let mut bad = BadMessageWindow::new(app.limits.max_bad_frames, app.limits.bad_frame_window());
    let refused = format!("room {}: viewers only watch; join as a participant to publish", room.name());
    run_session(socket, &app, queue.clone(), |_: Incoming| {
        metrics::inc(&app.metrics.bad_frames);
        queue.push_control(ServerMessage::error(ErrorCode::NotAllowed, refused.clone()).to_json().into());
        if bad.record(Instant::now()) {
            metrics::inc(&app.metrics.sockets_closed_by_policy);
            queue.close(CLOSE_POLICY, REASON_TOO_MANY_BAD_MESSAGES);
        }
    })
    .await;
    drop(following);
    drop(rendered_place);
    drop(receiver);
    metrics::dec(&app.metrics.viewers);
    tracing::debug!(room = room.name(), %peer, "viewer left");
}
