//! The server as a whole: binding, the accept loop with its connection caps, running until a
//! shutdown signal, and waiting for every socket to say goodbye.
//!
//! The accept loop takes connections from [`CappedListener`]: a `Semaphore` holds the total number
//! of open connections (at the cap, accepting waits, as mini-redis does), and a per-IP count
//! refuses the excess of one address with a plain `503` before any HTTP is parsed. Each connection
//! is served by hyper's HTTP/1 connection (with upgrades, for WebSockets) under the slow-HTTP
//! deadlines: a [`CappedStream`] closes a connection whose request head takes longer than
//! `request_head_timeout_ms` or that idles between requests longer than `keep_alive_idle_ms`, and
//! a request body slower than `request_body_timeout_ms` is answered `408` and its connection
//! closed. Upgraded connections (WebSockets) have their own timeouts instead.

use std::collections::HashMap;
use std::convert::Infallible;
use std::future::Future;
use std::io;
use std::net::{IpAddr, SocketAddr};
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::Router;
use axum::extract::ConnectInfo;
use axum::http::{Request, StatusCode, header};
use axum::response::IntoResponse;
use axum::serve::Listener;
use bytes::Bytes;
use http_body::{Body as HttpBody, Frame, SizeHint};
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt, ReadBuf};
use tokio::net::{TcpListener, TcpSocket, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};
use tokio::time::{Instant, Sleep};

use crate::auth::{OriginPolicy, Token};
use crate::cluster::{Cluster, ClusterError};
use crate::config::{Config, Limits};
use crate::faces::Faces;
use crate::metrics::{self, Metrics};
use crate::model_assets::ModelAssets;
use crate::render::RenderHub;
use crate::rooms::{CreateError, Rooms};
use crate::shutdown::{Shutdown, ShutdownTrigger};
use crate::{demo, http};
use facecast_protocol::{CLOSE_GOING_AWAY, REASON_SHUTDOWN};

/// What every request handler and socket shares.
#[derive(Debug)]
pub struct AppState {
    /// The configuration.
    pub config: Config,
    /// `config.limits`, shared with the rooms.
    pub limits: Arc<Limits>,
    /// The rooms.
    pub rooms: Arc<Rooms>,
    /// The counters.
    pub metrics: Arc<Metrics>,
    /// The Origin allow-list.
    pub origins: OriginPolicy,
    /// Cloned into every socket task; counts it as running until dropped.
    pub shutdown: Shutdown,
    /// The renderers of the `texture` and `frame` viewer modes.
    pub renders: Arc<RenderHub>,
    /// The face models' assets for viewers.
    pub assets: Arc<ModelAssets>,
    /// The cluster this node belongs to (`config.cluster`), if any.
    pub cluster: Option<Arc<Cluster>>,
}

/// Why the server could not start.
#[derive(Debug)]
pub enum StartError {
    /// The address could not be bound.
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        error: io::Error,
    },
    /// The demo room could not be made.
    Demo(CreateError),
    /// The cluster could not be joined.
    Cluster(ClusterError),
}

impl std::fmt::Display for StartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StartError::Bind { addr, error } => write!(f, "cannot listen on {addr}: {error}"),
            StartError::Demo(e) => write!(f, "cannot open the demo room: {e}"),
            StartError::Cluster(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for StartError {}

/// A bound server, not yet serving.
#[derive(Debug)]
pub struct Server {
    listener: TcpListener,
    state: Arc<AppState>,
    trigger: ShutdownTrigger,
    demo_token: Option<Token>,
}

impl Server {
    /// Binds `config.bind` (port 0 picks a free port) and opens the demo room if configured.
    /// Without faces it relays `fap` streams only: see [`Server::bind_with_faces`].
    pub async fn bind(config: Config) -> Result<Server, StartError> {
        Server::bind_with_faces(config, Faces::none()).await
    }

    /// [`Server::bind`] with the face models the `texture` and `frame` viewer modes draw with,
    /// by the model names of `config.models`.
    pub async fn bind_with_faces(config: Config, faces: Faces) -> Result<Server, StartError> {
        let listener =
            listen(config.bind, &config.limits).map_err(|error| StartError::Bind { addr: config.bind, error })?;
        let limits = Arc::new(config.limits.clone());
        let metrics = Arc::new(Metrics::default());
        let rooms = Arc::new(Rooms::new(limits.clone(), metrics.clone()));
        let trigger = ShutdownTrigger::new();
        let origins = OriginPolicy::new(&config.allowed_origins);
        let cluster = match &config.cluster {
            Some(c) => Some(
                Cluster::join(c, rooms.clone(), limits.clone(), metrics.clone()).await.map_err(StartError::Cluster)?,
            ),
            None => None,
        };
        let model = config.models[0].clone();
        let demo_token = match (&cluster, config.demo) {
            (_, false) => None,
            (None, true) => Some(demo::open(&rooms, &model, trigger.subscribe()).map_err(StartError::Demo)?),
            (Some(cluster), true) => {
                demo::open_clustered(cluster, &rooms, &model, trigger.subscribe()).await.map_err(StartError::Demo)?
            }
        };
        let assets = Arc::new(ModelAssets::new(faces.clone(), limits.jpeg_quality));
        let renders = Arc::new(RenderHub::new(faces, limits.clone(), metrics.clone()));
        let shutdown = trigger.subscribe();
        let state = Arc::new(AppState { config, limits, rooms, metrics, origins, shutdown, renders, assets, cluster });
        Ok(Server { listener, state, trigger, demo_token })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        // A bound listener always has an address.
        self.listener.local_addr().unwrap_or(self.state.config.bind)
    }

    /// The demo room's join token, if it runs.
    pub fn demo_token(&self) -> Option<&Token> {
        self.demo_token.as_ref()
    }

    /// The rooms (to create some before serving, in tests and embeddings).
    pub fn rooms(&self) -> Arc<Rooms> {
        self.state.rooms.clone()
    }

    /// The counters.
    pub fn metrics(&self) -> Arc<Metrics> {
        self.state.metrics.clone()
    }

    /// The cluster it belongs to, if any.
    pub fn cluster(&self) -> Option<Arc<Cluster>> {
        self.state.cluster.clone()
    }

    /// Serves until `signal` completes, then closes every socket with a close frame (1001) and
    /// waits up to `shutdown_grace_ms` for them to finish.
    pub async fn run(self, signal: impl Future<Output = ()> + Send + 'static) -> io::Result<()> {
        let Server { listener, state, trigger, demo_token: _ } = self;
        let grace = state.limits.shutdown_grace();
        let rooms = state.rooms.clone();
        if let Some(ttl) = state.limits.empty_room_ttl() {
            tokio::spawn(expire_rooms(rooms.clone(), state.cluster.clone(), ttl, trigger.subscribe()));
        }
        let cluster = state.cluster.clone();
        let mut listener = CappedListener::new(listener, &state.limits, state.metrics.clone());
        let body_timeout = state.limits.request_body_timeout();
        let metrics = state.metrics.clone();
        let app = http::router(state);
        let fire = trigger.firer();
        let stop = async move {
            signal.await;
            tracing::info!("shutting down: closing every socket");
            fire.fire();
            for room in rooms.all() {
                room.close_all(CLOSE_GOING_AWAY, REASON_SHUTDOWN);
            }
            if let Some(cluster) = cluster {
                cluster.leave().await;
            }
        };
        // Every connection task holds a `done` receiver; `closed()` waits for the last to go.
        let (done_tx, done_rx) = watch::channel(());
        let (stopping_tx, stopping_rx) = watch::channel(false);
        tokio::pin!(stop);
        loop {
            let (stream, addr) = tokio::select! {
                accepted = listener.accept() => accepted,
                () = &mut stop => break,
            };
            let conn = Connection { app: app.clone(), addr, body_timeout, metrics: metrics.clone() };
            tokio::spawn(conn.serve(stream, stopping_rx.clone(), done_rx.clone()));
        }
        // The router holds the state, whose `Shutdown` counts as a task until dropped.
        drop((listener, app));
        let _ = stopping_tx.send(true);
        drop(done_rx);
        done_tx.closed().await;
        if tokio::time::timeout(grace, trigger.wait_for_tasks()).await.is_err() {
            tracing::warn!("sockets still open after {grace:?}; stopping anyway");
        }
        Ok(())
    }
}

/// Deletes the rooms that have been empty for `ttl`, looking a few times per `ttl`.
async fn expire_rooms(rooms: Arc<Rooms>, cluster: Option<Arc<Cluster>>, ttl: Duration, mut shutdown: Shutdown) {
    let period = (ttl / 4).clamp(Duration::from_millis(50), Duration::from_secs(30));
    let mut ticks = tokio::time::interval(period);
    loop {
        tokio::select! {
            _ = shutdown.recv() => return,
            _ = ticks.tick() => {
                for name in rooms.expire_idle(ttl) {
                    tracing::info!(room = name, "room expired: empty for {ttl:?}");
                    if let Some(cluster) = &cluster {
                        // Everyone's view of it was empty too (remote streams and viewers count).
                        if let Err(e) = cluster.delete_room(&name).await {
                            tracing::warn!(room = name, "cluster: the expired room stays in the bucket: {e}");
                        }
                    }
                }
            }
        }
    }
}

/// A listening socket; accepted sockets inherit its send buffer size.
fn listen(addr: SocketAddr, limits: &Limits) -> io::Result<TcpListener> {
    let socket = if addr.is_ipv4() { TcpSocket::new_v4()? } else { TcpSocket::new_v6()? };
    #[cfg(unix)]
    socket.set_reuseaddr(true)?;
    if let Some(bytes) = limits.socket_send_buffer_bytes {
        socket.set_send_buffer_size(bytes)?;
    }
    socket.bind(addr)?;
    socket.listen(1024)
}

/// The peer's address, as handlers see it (`ConnectInfo<PeerAddr>`).
#[derive(Clone, Copy, Debug)]
pub struct PeerAddr(pub SocketAddr);

/// What serving one connection needs.
struct Connection {
    app: Router,
    addr: SocketAddr,
    body_timeout: Duration,
    metrics: Arc<Metrics>,
}

impl Connection {
    /// Serves `stream` until it closes; once `stopping`, lets its request in flight finish and
    /// closes it. Holds `_done` until then.
    async fn serve(self, stream: CappedStream, mut stopping: watch::Receiver<bool>, _done: watch::Receiver<()>) {
        let phase = stream.phase.clone();
        let Connection { app, addr, body_timeout, metrics } = self;
        let service = hyper::service::service_fn(move |request: Request<Incoming>| {
            let (mut app, phase, metrics) = (app.clone(), phase.clone(), metrics.clone());
            async move {
                phase.set(Phase::Busy);
                let late = Arc::new(AtomicBool::new(false));
                let mut request = request.map(|body| TimedBody::new(body, body_timeout, late.clone()));
                request.extensions_mut().insert(ConnectInfo(PeerAddr(addr)));
                let response = match tower_service::Service::call(&mut app, request).await {
                    Ok(response) => response,
                    Err(never) => match never {},
                };
                let response = if late.load(Ordering::Relaxed) {
                    metrics::inc(&metrics.http_timeouts);
                    let headers = [(header::CONNECTION, "close")];
                    (StatusCode::REQUEST_TIMEOUT, headers, "request body too slow\n").into_response()
                } else {
                    response
                };
                if response.status() == StatusCode::SWITCHING_PROTOCOLS {
                    phase.set(Phase::Upgraded);
                } else {
                    phase.set(Phase::Idle(Instant::now()));
                }
                Ok::<_, Infallible>(response)
            }
        });
        let conn = hyper::server::conn::http1::Builder::new()
            .keep_alive(true)
            .serve_connection(TokioIo::new(stream), service)
            .with_upgrades();
        tokio::pin!(conn);
        tokio::select! {
            result = conn.as_mut() => {
                if let Err(e) = result {
                    tracing::debug!(%addr, "connection ended: {e}");
                }
                return;
            }
            _ = stopping.wait_for(|stopping| *stopping) => conn.as_mut().graceful_shutdown(),
        }
        let _ = conn.await;
    }
}

/// Where a connection is in its requests, for the slow-HTTP deadlines.
#[derive(Clone, Copy, Debug)]
enum Phase {
    /// Waiting for a request head, or reading one, since then.
    Head(Instant),
    /// A request is being answered (its body has its own deadline: [`TimedBody`]).
    Busy,
    /// Between keep-alive requests, since the last byte written.
    Idle(Instant),
    /// A WebSocket now, with its own timeouts.
    Upgraded,
}

/// A connection's [`Phase`], shared by its stream and its requests.
#[derive(Debug)]
struct PhaseCell {
    phase: Mutex<Phase>,
    head: Duration,
    idle: Duration,
}

impl PhaseCell {
    fn set(&self, phase: Phase) {
        *self.phase.lock().unwrap_or_else(|e| e.into_inner()) = phase;
    }

    /// Bytes arrived: an idle connection starts its next request head.
    fn on_read(&self) {
        let mut phase = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        if let Phase::Idle(_) = *phase {
            *phase = Phase::Head(Instant::now());
        }
    }

    /// Bytes left: an idle connection (still writing its last answer) is idle from now.
    fn on_write(&self) {
        let mut phase = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        if let Phase::Idle(_) = *phase {
            *phase = Phase::Idle(Instant::now());
        }
    }

    /// When the connection is to be closed unless it moves on.
    fn deadline(&self) -> Option<Instant> {
        match *self.phase.lock().unwrap_or_else(|e| e.into_inner()) {
            Phase::Head(since) => Some(since + self.head),
            Phase::Idle(since) => Some(since + self.idle),
            Phase::Busy | Phase::Upgraded => None,
        }
    }
}

/// A request body that fails once `request_body_timeout_ms` has passed since its head, setting
/// `late` (the answer becomes a `408`).
struct TimedBody {
    inner: Incoming,
    deadline: Pin<Box<Sleep>>,
    late: Arc<AtomicBool>,
}

impl TimedBody {
    fn new(inner: Incoming, timeout: Duration, late: Arc<AtomicBool>) -> Self {
        TimedBody { inner, deadline: Box::pin(tokio::time::sleep(timeout)), late }
    }
}

impl HttpBody for TimedBody {
    type Data = Bytes;
    type Error = Box<dyn std::error::Error + Send + Sync>;

    fn poll_frame(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Result<Frame<Bytes>, Self::Error>>> {
        let this = &mut *self;
        match Pin::new(&mut this.inner).poll_frame(cx) {
            Poll::Ready(frame) => Poll::Ready(frame.map(|f| f.map_err(Into::into))),
            Poll::Pending => {
                if this.deadline.as_mut().poll(cx).is_ready() {
                    this.late.store(true, Ordering::Relaxed);
                    return Poll::Ready(Some(Err("request body too slow".into())));
                }
                Poll::Pending
            }
        }
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.inner.size_hint()
    }
}

/// The listener with the connection caps.
#[derive(Debug)]
pub struct CappedListener {
    inner: TcpListener,
    total: Arc<Semaphore>,
    per_ip: Arc<Mutex<HashMap<IpAddr, usize>>>,
    max_per_ip: usize,
    head_timeout: Duration,
    keep_alive_idle: Duration,
    metrics: Arc<Metrics>,
}

impl CappedListener {
    fn new(inner: TcpListener, limits: &Limits, metrics: Arc<Metrics>) -> Self {
        CappedListener {
            inner,
            total: Arc::new(Semaphore::new(limits.max_connections)),
            per_ip: Arc::default(),
            max_per_ip: limits.max_connections_per_ip,
            head_timeout: limits.request_head_timeout(),
            keep_alive_idle: limits.keep_alive_idle(),
            metrics,
        }
    }

    fn take_ip_slot(&self, ip: IpAddr) -> Option<IpSlot> {
        let mut map = self.per_ip.lock().unwrap_or_else(|e| e.into_inner());
        let count = map.entry(ip).or_insert(0);
        if *count >= self.max_per_ip {
            return None;
        }
        *count += 1;
        Some(IpSlot { ip, map: self.per_ip.clone(), metrics: self.metrics.clone() })
    }
}

impl Listener for CappedListener {
    type Io = CappedStream;
    type Addr = SocketAddr;

    async fn accept(&mut self) -> (CappedStream, SocketAddr) {
        loop {
            let Ok(permit) = self.total.clone().acquire_owned().await else {
                // The semaphore is never closed; if it were, waiting is all that is left.
                std::future::pending::<()>().await;
                continue;
            };
            let (stream, addr) = match self.inner.accept().await {
                Ok(accepted) => accepted,
                Err(e) => {
                    // Mostly "too many open files": back off instead of spinning.
                    tracing::warn!("accept failed: {e}");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                    continue;
                }
            };
            metrics::inc(&self.metrics.connections_accepted);
            let _ = stream.set_nodelay(true);
            let Some(slot) = self.take_ip_slot(addr.ip()) else {
                metrics::inc(&self.metrics.connections_refused);
                tokio::spawn(refuse(stream));
                continue;
            };
            metrics::inc(&self.metrics.connections_open);
            let now = Instant::now();
            let phase = Arc::new(PhaseCell {
                phase: Mutex::new(Phase::Head(now)),
                head: self.head_timeout,
                idle: self.keep_alive_idle,
            });
            let stream = CappedStream {
                stream,
                phase,
                timer: Box::pin(tokio::time::sleep_until(now + self.head_timeout)),
                cut: false,
                metrics: self.metrics.clone(),
                _permit: permit,
                _slot: slot,
            };
            return (stream, addr);
        }
    }

    fn local_addr(&self) -> io::Result<SocketAddr> {
        self.inner.local_addr()
    }
}

async fn refuse(mut stream: TcpStream) {
    let body = "too many connections from your address\n";
    let response = format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: text/plain\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = tokio::time::timeout(Duration::from_secs(2), stream.write_all(response.as_bytes())).await;
    let _ = stream.shutdown().await;
}

/// One IP address's share of the per-IP cap, given back on drop.
#[derive(Debug)]
struct IpSlot {
    ip: IpAddr,
    map: Arc<Mutex<HashMap<IpAddr, usize>>>,
    metrics: Arc<Metrics>,
}

impl Drop for IpSlot {
    fn drop(&mut self) {
        let mut map = self.map.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(count) = map.get_mut(&self.ip) {
            *count -= 1;
            if *count == 0 {
                map.remove(&self.ip);
            }
        }
        metrics::dec(&self.metrics.connections_open);
    }
}

/// A TCP connection holding its places under both caps until it closes. Reading fails with
/// `TimedOut` (and hyper closes the connection) once its [`Phase`]'s deadline has passed: a request
/// head too slow, or a keep-alive idle too long.
#[derive(Debug)]
pub struct CappedStream {
    stream: TcpStream,
    phase: Arc<PhaseCell>,
    timer: Pin<Box<Sleep>>,
    cut: bool,
    metrics: Arc<Metrics>,
    _permit: OwnedSemaphorePermit,
    _slot: IpSlot,
}

impl AsyncRead for CappedStream {
    fn poll_read(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        let this = &mut *self;
        if this.cut {
            return Poll::Ready(Err(io::ErrorKind::TimedOut.into()));
        }
        let before = buf.filled().len();
        match Pin::new(&mut this.stream).poll_read(cx, buf) {
            Poll::Ready(Ok(())) => {
                if buf.filled().len() > before {
                    this.phase.on_read();
                }
                Poll::Ready(Ok(()))
            }
            Poll::Pending => {
                let Some(deadline) = this.phase.deadline() else { return Poll::Pending };
                if this.timer.deadline() != deadline {
                    this.timer.as_mut().reset(deadline);
                }
                if this.timer.as_mut().poll(cx).is_pending() {
                    return Poll::Pending;
                }
                this.cut = true;
                metrics::inc(&this.metrics.http_timeouts);
                Poll::Ready(Err(io::Error::new(io::ErrorKind::TimedOut, "request too slow or idle too long")))
            }
            ready => ready,
        }
    }
}

impl AsyncWrite for CappedStream {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        let written = Pin::new(&mut self.stream).poll_write(cx, buf);
        if let Poll::Ready(Ok(n)) = written
            && n > 0
        {
            self.phase.on_write();
        }
        written
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let written = Pin::new(&mut self.stream).poll_write_vectored(cx, bufs);
        if let Poll::Ready(Ok(n)) = written
            && n > 0
        {
            self.phase.on_write();
        }
        written
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}
