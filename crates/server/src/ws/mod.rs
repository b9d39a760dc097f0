//! WebSocket sessions. `participant` and `viewer` decide who may join and what their messages
//! mean; this module owns what both share: reading the `hello`, refusing a socket with a reason,
//! and the session loop — a send task that drains the receiver's queue (and pings), and a read
//! loop that enforces the size limit and idle timeout, hands messages to the role, and on any
//! close waits briefly for the peer's close frame so that ours is not lost to a reset.

pub mod participant;
pub mod viewer;

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket};
use futures_util::stream::SplitSink;
use futures_util::{SinkExt, StreamExt};
use tokio::time::{Instant, timeout, timeout_at};

use crate::metrics::{self, Metrics};
use crate::receiver::{Outgoing, ReceiverQueue};
use crate::server::AppState;
use facecast_protocol::{
    CLOSE_GOING_AWAY, CLOSE_NORMAL, CLOSE_POLICY, CLOSE_TOO_BIG, ClientMessage, ErrorCode, Hello, REASON_IDLE,
    REASON_SHUTDOWN, Role, ServerMessage, close_reason, parse_client_message, too_big_reason,
};

/// A message from the peer, after the size check.
#[derive(Debug)]
pub(crate) enum Incoming {
    /// A text frame.
    Text(Utf8Bytes),
    /// A binary frame.
    Binary(bytes::Bytes),
}

/// A close frame's reason is at most 123 bytes.
fn close_message(code: u16, reason: &str) -> Message {
    Message::Close(Some(CloseFrame { code, reason: Utf8Bytes::from(close_reason(reason)) }))
}

/// Refuses a socket that has not joined: an error message, a close frame with the code's close
/// code, and a short wait for the peer's close. The reason is the message (cut to 123 bytes),
/// but for `too_big`, whose reason is the same on every path ([`too_big_reason`]).
pub(crate) async fn refuse(mut socket: WebSocket, app: &AppState, error: ErrorCode, message: String) {
    let code = error.close_code().unwrap_or(CLOSE_POLICY);
    tracing::debug!(code, %error, "{message}");
    metrics::inc(&app.metrics.sockets_closed_by_policy);
    let reason = match error {
        ErrorCode::TooBig => too_big_reason(app.limits.max_message_bytes),
        _ => message.clone(),
    };
    let text = ServerMessage::error(error, message).to_json();
    let linger = app.limits.close_linger();
    let _ = timeout(linger, async {
        socket.send(Message::Text(Utf8Bytes::from(text))).await?;
        socket.send(close_message(code, &reason)).await?;
        while let Some(Ok(_)) = socket.next().await {}
        Ok::<(), axum::Error>(())
    })
    .await;
}

/// Why no hello was read.
#[derive(Debug)]
pub(crate) enum NoHello {
    /// The socket closed (or broke) first: nothing is sent.
    Gone,
    /// The first message is refused with this code and message.
    Refused(ErrorCode, String),
}

/// Reads the first message, which must be a `hello` within `hello_timeout`, without fields of
/// the other `role`.
pub(crate) async fn read_hello(socket: &mut WebSocket, app: &AppState, role: Role) -> Result<Hello, NoHello> {
    let deadline = Instant::now() + app.limits.hello_timeout();
    let refused = |code, message: &str| Err(NoHello::Refused(code, message.to_owned()));
    let limit = app.limits.max_message_bytes;
    loop {
        let message = match timeout_at(deadline, socket.next()).await {
            Err(_) => return refused(ErrorCode::NoHello, "expected a hello message first, found silence"),
            // tungstenite's own cap (twice ours) refuses the message before it is read whole.
            Ok(Some(Err(e))) if is_too_big(&e) => {
                return refused(ErrorCode::TooBig, &format!("message above the limit of {limit} bytes"));
            }
            Ok(None) | Ok(Some(Err(_))) => return Err(NoHello::Gone),
            Ok(Some(Ok(m))) => m,
        };
        let len = match &message {
            Message::Text(t) => t.len(),
            Message::Binary(b) => b.len(),
            _ => 0,
        };
        if len > limit {
            return refused(ErrorCode::TooBig, &format!("message of {len} bytes is above the limit of {limit}"));
        }
        match message {
            Message::Text(text) => {
                return match parse_client_message(&text) {
                    Ok(ClientMessage::Hello(hello)) => match hello.other_role_field(role) {
                        None => Ok(hello),
                        Some(field) => {
                            let takes = match role {
                                Role::Participant => "a participant's hello takes name, token and model",
                                Role::Viewer => "a viewer's hello takes token, mode, size, fps and format",
                            };
                            refused(ErrorCode::WrongRole, &format!("hello field '{field}': {takes}"))
                        }
                    },
                    Ok(_) => refused(ErrorCode::NoHello, "expected a hello message first"),
                    Err(e) => refused(ErrorCode::BadMessage, &e.to_string()),
                };
            }
            Message::Ping(_) | Message::Pong(_) => continue,
            Message::Close(_) => return Err(NoHello::Gone),
            Message::Binary(_) => {
                return refused(ErrorCode::NoHello, "expected a hello text message first, found binary");
            }
        }
    }
}

/// Runs a joined session until it closes. `on_message` gets each text or binary message that is
/// within the size limit; it answers through `queue` (push an error, or close it).
pub(crate) async fn run_session(
    socket: WebSocket,
    app: &AppState,
    queue: Arc<ReceiverQueue>,
    mut on_message: impl FnMut(Incoming),
) {
    let (sink, mut stream) = socket.split();
    // A clustered node's packets come one NATS message at a time, spread over the tick: waiting
    // a few more turns of the scheduler gathers a meeting's frames into one write.
    let yields = if app.cluster.is_some() { CLUSTER_WRITE_YIELDS } else { 1 };
    let sender = send_loop(sink, queue.clone(), app.limits.ping_interval(), app.metrics.clone(), yields);
    let mut sender = tokio::spawn(sender);
    let mut shutdown = app.shutdown.clone();
    let limits = &app.limits;
    let mut closing_since: Option<Instant> = None;
    let mut last_heard = Instant::now();
    let mut sender_done = false;
    loop {
        let deadline = match closing_since {
            Some(t) => t + limits.close_linger(),
            None => last_heard + limits.idle_timeout(),
        };
        tokio::select! {
            _ = shutdown.recv(), if closing_since.is_none() => {
                queue.close(CLOSE_GOING_AWAY, REASON_SHUTDOWN);
            }
            _ = &mut sender, if !sender_done => {
                sender_done = true;
                // The close frame is out (or the socket broke): wait briefly for the peer's.
                queue.close(CLOSE_NORMAL, "");
            }
            read = timeout_at(deadline, stream.next()) => match read {
                Err(_) if closing_since.is_some() => break,
                Err(_) => queue.close(CLOSE_GOING_AWAY, REASON_IDLE),
                Ok(None) => break,
                Ok(Some(Err(e))) => {
                    if closing_since.is_some() {
                        break;
                    }
                    // tungstenite's own cap (twice ours) is the only size error it reports.
                    tracing::debug!("read failed: {e}");
                    if is_too_big(&e) {
                        let why = format!("message above the limit of {} bytes", limits.max_message_bytes);
                        too_big(app, &queue, why);
                    } else {
                        break;
                    }
                }
                Ok(Some(Ok(message))) => {
                    last_heard = Instant::now();
                    let incoming = match message {
                        Message::Close(_) => {
                            // tungstenite answers the close itself; reading on sees the end.
                            queue.close(CLOSE_NORMAL, "");
                            None
                        }
                        Message::Ping(_) | Message::Pong(_) => None,
                        Message::Text(t) => Some((t.len(), Incoming::Text(t))),
                        Message::Binary(b) => Some((b.len(), Incoming::Binary(b))),
                    };
                    if let Some((len, incoming)) = incoming
                        && closing_since.is_none()
                    {
                        if len > limits.max_message_bytes {
                            let why = format!("message of {len} bytes is above the limit of {}", limits.max_message_bytes);
                            too_big(app, &queue, why);
                        } else {
                            on_message(incoming);
                        }
                    }
                }
            },
        }
        if closing_since.is_none() && queue.is_closed() {
            closing_since = Some(Instant::now());
        }
    }
    queue.close(CLOSE_NORMAL, "");
    if !sender_done && timeout(limits.close_linger(), &mut sender).await.is_err() {
        sender.abort();
    }
}

/// Closes a joined socket for a message above the limit: a `too_big` error saying `why`, then
/// 1009 with the one reason every path gives ([`too_big_reason`]).
fn too_big(app: &AppState, queue: &ReceiverQueue, why: String) {
    metrics::inc(&app.metrics.sockets_closed_by_policy);
    queue.push_control(ServerMessage::error(ErrorCode::TooBig, why).to_json().into());
    queue.close(CLOSE_TOO_BIG, too_big_reason(app.limits.max_message_bytes));
}

/// Whether a read failed on tungstenite's size cap.
fn is_too_big(e: &axum::Error) -> bool {
    let inner = std::error::Error::source(e);
    matches!(inner.and_then(|i| i.downcast_ref::<tungstenite::Error>()), Some(tungstenite::Error::Capacity(_)))
}

/// How often a clustered node's send task yields before a write (a node alone yields once).
const CLUSTER_WRITE_YIELDS: usize = 4;

/// Writes the queue to the socket, batching what is ready (after `yields` turns of the
/// scheduler); pings every `ping_interval`; sends the close frame when the queue closes.
async fn send_loop(
    mut sink: SplitSink<WebSocket, Message>,
    queue: Arc<ReceiverQueue>,
    ping_interval: std::time::Duration,
    metrics: Arc<Metrics>,
    yields: usize,
) {
    const BATCH: usize = 64;
    let mut batch = Vec::with_capacity(BATCH);
    let mut ping = tokio::time::interval_at(Instant::now() + ping_interval, ping_interval);
    loop {
        tokio::select! {
            next = queue.next_batch(&mut batch, BATCH) => match next {
                Ok(()) => {
                    if batch.len() < BATCH {
                        // Let the tasks that are ready run first: in a meeting the other
                        // publishers' frames of this tick arrive meanwhile and go out in the same
                        // write, one system call instead of one per stream.
                        for _ in 0..yields {
                            tokio::task::yield_now().await;
                        }
                        queue.take_ready(&mut batch, BATCH);
                    }
                    // Counted once a batch: the counters are shared by every socket's task.
                    let (mut packets, mut bytes_out) = (0, 0);
                    for item in batch.drain(..) {
                        let message = match item {
                            Outgoing::Control(json) => match Utf8Bytes::try_from(json) {
                                Ok(text) => Message::Text(text),
                                Err(_) => continue,
                            },
                            Outgoing::Data(bytes) => {
                                packets += 1;
                                bytes_out += bytes.len() as u64;
                                Message::Binary(bytes)
                            }
                        };
                        if sink.feed(message).await.is_err() {
                            queue.close(CLOSE_NORMAL, "");
                            return;
                        }
                    }
                    metrics.packets_sent.fetch_add(packets, Ordering::Relaxed);
                    metrics.bytes_sent.fetch_add(bytes_out, Ordering::Relaxed);
                    metrics::inc(&metrics.socket_writes);
                    if sink.flush().await.is_err() {
                        queue.close(CLOSE_NORMAL, "");
                        return;
                    }
                }
                Err(reason) => {
                    let _ = sink.send(close_message(reason.code, &reason.reason)).await;
                    return;
                }
            },
            _ = ping.tick() => {
                if sink.send(Message::Ping(bytes::Bytes::new())).await.is_err() {
                    queue.close(CLOSE_NORMAL, "");
                    return;
                }
            }
        }
    }
}
