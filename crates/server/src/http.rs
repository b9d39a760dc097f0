//! The HTTP side: health, metrics, the room API, the viewer's pages (`web.rs`), and the two WebSocket
//! upgrades (checked for Origin and room before the upgrade, so a refused browser costs nothing).

use std::sync::Arc;

use axum::Json;
use axum::Router;
use axum::extract::ws::{WebSocket, WebSocketUpgrade};
use axum::extract::{ConnectInfo, Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{delete, get, post};

use crate::model_assets::{Asset, PeriView};
use crate::replay;
use crate::room::Room;
use crate::rooms::CreateError;
use crate::server::{AppState, PeerAddr};
use crate::ws;
use facecast_protocol::{CreatedRoom, ErrorCode, RoomRequest, ServerMessage};

/// The routes.
pub fn router(state: Arc<AppState>) -> Router {
    Router::new()
        .route("/", get(crate::web::index))
        .route("/rooms/{room}", get(crate::web::room))
        .route("/studio", get(crate::web::studio))
        .route("/web/{*path}", get(crate::web::asset))
        .route("/healthz", get(|| async { "ok\n" }))
        .route("/metrics", get(metrics))
        .route("/api/rooms", get(list_rooms).post(create_room))
        .route("/api/faps", get(fap_table))
        .route("/api/arkit", get(arkit_table))
        .route("/api/models", get(list_models))
        .route("/api/models/{model}", get(model_summary))
        .route("/api/models/{model}/{asset}", get(model_asset))
        .route("/api/models/{model}/peris/{peri}/{view}", get(peri_image))
        .route("/api/rooms/{room}", delete(delete_room))
        .route("/api/rooms/{room}/participants/{name}", delete(remove_participant))
        .route("/api/rooms/{room}/replay", post(start_replay))
        .route("/ws/{room}/participant", get(participant_socket))
        .route("/ws/{room}/view", get(viewer_socket))
        .with_state(state)
}

async fn metrics(State(app): State<Arc<AppState>>) -> Response {
    let (high_water, dropped) =
        app.rooms.all().iter().map(|r| r.queue_stats()).fold((0, 0), |(hw, d), (h, n)| (hw.max(h), d + n));
    let text = app.metrics.render(app.rooms.len(), high_water, dropped);
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text).into_response()
}

async fn list_rooms(State(app): State<Arc<AppState>>) -> Response {
    Json(app.rooms.list_public()).into_response()
}

async fn arkit_table() -> Response {
    static TABLE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let json = TABLE.get_or_init(crate::arkit_table::json).clone();
    ([(header::CONTENT_TYPE, "application/json")], json).into_response()
}

async fn fap_table() -> Response {
    static TABLE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let json = TABLE.get_or_init(crate::fap_table::json).clone();
    ([(header::CONTENT_TYPE, "application/json")], json).into_response()
}

async fn list_models(State(app): State<Arc<AppState>>) -> Response {
    let summaries: Vec<_> = app.assets.names().iter().filter_map(|m| app.assets.summary(m)).collect();
    Json(summaries).into_response()
}

fn no_model(model: &str) -> Response {
    json_error(ErrorCode::NoModel, format!("model {model}: the server has no such face"))
}

async fn model_summary(State(app): State<Arc<AppState>>, Path(model): Path<String>) -> Response {
    match app.assets.summary(&model) {
        Some(summary) => Json(summary).into_response(),
        None => no_model(&model),
    }
}

async fn model_asset(State(app): State<Arc<AppState>>, Path((model, asset)): Path<(String, String)>) -> Response {
    let Some(kind) = Asset::parse(&asset) else {
        let message = format!("model {model}: asset '{asset}': expected basis, mesh or texture");
        return json_error(ErrorCode::NoAsset, message);
    };
    let assets = app.assets.clone();
    let name = model.clone();
    // The first request per model makes its assets (the basis, a JPEG): off the async threads.
    match tokio::task::spawn_blocking(move || assets.bytes(&name, kind)).await {
        Ok(Some(Ok(bytes))) => ([(header::CONTENT_TYPE, kind.content_type())], bytes).into_response(),
        Ok(Some(Err(e))) => json_error(ErrorCode::Internal, e),
        Ok(None) => no_model(&model),
        Err(e) => json_error(ErrorCode::Internal, format!("model {model}: {e}")),
    }
}

async fn peri_image(
    State(app): State<Arc<AppState>>,
    Path((model, peri, view)): Path<(String, String, String)>,
) -> Response {
    let Some(which) = PeriView::parse(&view) else {
        let message = format!("model {model}, PERI {peri}: '{view}': expected front or side");
        return json_error(ErrorCode::NoAsset, message);
    };
    let assets = app.assets.clone();
    let (m, p) = (model.clone(), peri.clone());
    match tokio::task::spawn_blocking(move || assets.peri_png(&m, &p, which)).await {
        Ok(Some(png)) => ([(header::CONTENT_TYPE, "image/png")], png).into_response(),
        Ok(None) => {
            let message = format!("model {model}: no PERI '{peri}' with a {view} view");
            json_error(ErrorCode::NoAsset, message)
        }
        Err(e) => json_error(ErrorCode::Internal, format!("model {model}: {e}")),
    }
}

/// An error answer: the code's status, and its `error` message as the body.
fn json_error(code: ErrorCode, message: impl Into<String>) -> Response {
    let status = code.http_status().and_then(|s| StatusCode::from_u16(s).ok());
    let status = status.unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    let body = ServerMessage::error(code, message).to_json();
    (status, [(header::CONTENT_TYPE, "application/json")], body).into_response()
}

async fn create_room(State(app): State<Arc<AppState>>, headers: HeaderMap, body: axum::body::Bytes) -> Response {
    if let Some(admin) = &app.config.admin_token {
        let offered = bearer(&headers);
        if !offered.is_some_and(|t| crate::auth::Token::from_secret(admin.clone()).matches(t)) {
            return json_error(ErrorCode::BadToken, "creating rooms needs the admin token");
        }
    }
    let request: RoomRequest = if body.iter().all(u8::is_ascii_whitespace) {
        RoomRequest::default()
    } else {
        match serde_json::from_slice(&body) {
            Ok(r) => r,
            Err(e) => {
                return json_error(ErrorCode::BadRequest, format!("request body: {e}"));
            }
        }
    };
    let created = match &app.cluster {
        Some(cluster) => cluster.create_room(request.room.as_deref(), request.private, true).await,
        None => app.rooms.create(request.room.as_deref(), request.private),
    };
    match created {
        Ok(created) => {
            tracing::info!(room = created.room.name(), private = request.private, "room created");
            let answer = CreatedRoom {
                room: created.room.name().to_owned(),
                token: created.token.expose().to_owned(),
                view_token: created.view_token.map(|t| t.expose().to_owned()),
            };
            (StatusCode::CREATED, Json(answer)).into_response()
        }
        Err(e @ CreateError::BadName(_)) => json_error(ErrorCode::BadName, e.to_string()),
        Err(e @ CreateError::Exists(_)) => json_error(ErrorCode::RoomExists, e.to_string()),
        Err(e @ CreateError::TooMany(_)) => json_error(ErrorCode::TooManyRooms, e.to_string()),
        Err(e @ CreateError::Random(_)) => json_error(ErrorCode::Internal, e.to_string()),
        Err(e @ CreateError::Unavailable(_)) => json_error(ErrorCode::ClusterUnavailable, e.to_string()),
    }
}

fn bearer(headers: &HeaderMap) -> Option<&str> {
    headers.get(header::AUTHORIZATION).and_then(|v| v.to_str().ok()).and_then(|v| v.strip_prefix("Bearer "))
}

/// Whether the request's bearer token is the admin token (one is configured).
fn is_admin(app: &AppState, headers: &HeaderMap) -> bool {
    let offered = bearer(headers);
    let admin = app.config.admin_token.as_ref();
    admin.is_some_and(|a| offered.is_some_and(|t| crate::auth::Token::from_secret(a.clone()).matches(t)))
}

/// The room called `room`, if the request's bearer token is its join token or the admin token;
/// `doing` says what needs it, for the refusal.
fn owned_room(app: &AppState, headers: &HeaderMap, room: &str, doing: &str) -> Result<Arc<Room>, Response> {
    let Some(room) = app.rooms.get(room) else {
        return Err(json_error(ErrorCode::NoRoom, format!("room {room} does not exist")));
    };
    if !is_admin(app, headers) && !room.check_join_token(bearer(headers)) {
        let message = format!("room {}: {doing} needs the room's join token (or the admin token)", room.name());
        return Err(json_error(ErrorCode::BadToken, message));
    }
    Ok(room)
}

/// `DELETE /api/rooms/{room}`: the room's join token (or the admin token) as a bearer token.
async fn delete_room(State(app): State<Arc<AppState>>, Path(room): Path<String>, headers: HeaderMap) -> Response {
    let room = match owned_room(&app, &headers, &room, "deleting it") {
        Ok(room) => room,
        Err(refused) => return refused,
    };
    // Another request may have deleted it meanwhile: that is the same outcome.
    match &app.cluster {
        Some(cluster) if room.is_clustered() => {
            if let Err(e) = cluster.delete_room(room.name()).await {
                return json_error(ErrorCode::ClusterUnavailable, format!("room {}: {e}", room.name()));
            }
        }
        _ => {
            app.rooms.remove(room.name());
        }
    }
    tracing::info!(room = room.name(), "room deleted");
    StatusCode::NO_CONTENT.into_response()
}

/// `DELETE /api/rooms/{room}/participants/{name}`: removes a participant (a socket or a replay).
async fn remove_participant(
    State(app): State<Arc<AppState>>,
    Path((room, name)): Path<(String, String)>,
    headers: HeaderMap,
) -> Response {
    let room = match owned_room(&app, &headers, &room, "removing a participant") {
        Ok(room) => room,
        Err(refused) => return refused,
    };
    if room.remove_participant(&name, "removed by the room's owner") {
        tracing::info!(room = room.name(), name, "participant removed");
        StatusCode::NO_CONTENT.into_response()
    } else {
        json_error(ErrorCode::NoParticipant, format!("room {}: no participant named '{name}'", room.name()))
    }
}

/// `POST /api/rooms/{room}/replay`: the room's join token (or the admin token) as a bearer token,
/// and a [`facecast_protocol::ReplayRequest`]. Only the admin token replays another room's recording.
async fn start_replay(
    State(app): State<Arc<AppState>>,
    Path(room): Path<String>,
    headers: HeaderMap,
    body: axum::body::Bytes,
) -> Response {
    let room = match owned_room(&app, &headers, &room, "replaying") {
        Ok(room) => room,
        Err(refused) => return refused,
    };
    let request: facecast_protocol::ReplayRequest = match serde_json::from_slice(&body) {
        Ok(r) => r,
        Err(e) => return json_error(ErrorCode::BadRequest, format!("request body: {e}")),
    };
    match replay::start(&app, &room, request, is_admin(&app, &headers)).await {
        Ok(started) => (StatusCode::ACCEPTED, Json(started)).into_response(),
        Err(e) => json_error(e.code(), format!("room {}: {e}", room.name())),
    }
}

/// The checks before an upgrade: Origin, then the room.
fn admit(app: &AppState, headers: &HeaderMap, room: &str) -> Result<Arc<Room>, Response> {
    let origin = headers.get(header::ORIGIN).and_then(|v| v.to_str().ok());
    let host = headers.get(header::HOST).and_then(|v| v.to_str().ok());
    if !app.origins.allows(origin, host) {
        return Err(json_error(
            ErrorCode::BadOrigin,
            format!("origin {} is not allowed to connect", origin.unwrap_or("")),
        ));
    }
    app.rooms.get(room).ok_or_else(|| json_error(ErrorCode::NoRoom, format!("room {room} does not exist")))
}

/// How much a socket reads at once. tungstenite zeroes this much of its read buffer before every
/// read (128 KiB by default): for the few-byte messages of a FAP stream that memset was most of
/// the cost of a read. A larger message still arrives whole: the buffer grows to the frame's length.
pub const READ_BUFFER_BYTES: usize = 4096;

fn limit_sizes(upgrade: WebSocketUpgrade, app: &AppState) -> WebSocketUpgrade {
    // tungstenite stops at twice the limit (bounded memory); between the limit and that, the
    // socket code sees the message and closes with 1009 and a reason.
    let hard = app.limits.max_message_bytes.saturating_mul(2);
    upgrade.max_message_size(hard).max_frame_size(hard).read_buffer_size(READ_BUFFER_BYTES)
}

async fn participant_socket(
    State(app): State<Arc<AppState>>,
    Path(room): Path<String>,
    ConnectInfo(peer): ConnectInfo<PeerAddr>,
    headers: HeaderMap,
    upgrade: WebSocketUpgrade,
) -> Response {
    session(app, &room, peer, &headers, upgrade, ws::participant::run)
}

async fn viewer_socket(
    State(app): State<Arc<AppState>>,
    Path(room): Path<String>,
    ConnectInfo(peer): ConnectInfo<PeerAddr>,
    headers: HeaderMap,
    upgrade: WebSocketUpgrade,
) -> Response {
    session(app, &room, peer, &headers, upgrade, ws::viewer::run)
}

/// Admits an upgrade to `room` and hands the socket to `run` (a participant's or a viewer's
/// session), or answers the refusal.
fn session<Run, Session>(
    app: Arc<AppState>,
    room: &str,
    peer: PeerAddr,
    headers: &HeaderMap,
    upgrade: WebSocketUpgrade,
    run: Run,
) -> Response
where
    Run: FnOnce(WebSocket, Arc<AppState>, Arc<Room>, std::net::SocketAddr) -> Session + Send + 'static,
    Session: Future<Output = ()> + Send + 'static,
{
    match admit(&app, headers, room) {
        Ok(room) => limit_sizes(upgrade, &app).on_upgrade(move |socket| run(socket, app, room, peer.0)).into_response(),
        Err(refusal) => refusal,
    }
}
