//! The server as a whole: binding, the accept loop with its connection caps, running until a
//! shutdown signal, and waiting for every socket to say goodbye.
//!
//! The accept loop is axum's, fed by [`CappedListener`]: a `Semaphore` holds the total number of
//! open connections (at the cap, accepting waits, as mini-redis does), and a per-IP count refuses
//! the excess of one address with a plain `503` before any HTTP is parsed.

use std::collections::HashMap;
use std::future::Future;
use std::io;
use std::net::{IpAddr, SocketAddr};
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::extract::connect_info::Connected;
use axum::serve::{IncomingStream, Listener};
use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt, ReadBuf};
use tokio::net::{TcpListener, TcpSocket, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use crate::auth::{OriginPolicy, Token};
use crate::config::{Config, Limits};
use crate::faces::Faces;
use crate::metrics::{self, Metrics};
use crate::model_assets::ModelAssets;
use crate::protocol::close;
use crate::render::RenderHub;
use crate::rooms::{CreateError, Rooms};
use crate::shutdown::{Shutdown, ShutdownTrigger};
use crate::{demo, http};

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
}

impl std::fmt::Display for StartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StartError::Bind { addr, error } => write!(f, "cannot listen on {addr}: {error}"),
            StartError::Demo(e) => write!(f, "cannot open the demo room: {e}"),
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
        let demo_token = if config.demo {
            let model = config.models[0].clone();
            Some(demo::open(&rooms, &model, trigger.subscribe()).map_err(StartError::Demo)?)
        } else {
            None
        };
        let assets = Arc::new(ModelAssets::new(faces.clone(), limits.jpeg_quality));
        let renders = Arc::new(RenderHub::new(faces, limits.clone(), metrics.clone()));
        let shutdown = trigger.subscribe();
        let state = Arc::new(AppState { config, limits, rooms, metrics, origins, shutdown, renders, assets });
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

    /// Serves until `signal` completes, then closes every socket with a close frame (1001) and
    /// waits up to `shutdown_grace_ms` for them to finish.
    pub async fn run(self, signal: impl Future<Output = ()> + Send + 'static) -> io::Result<()> {
        let Server { listener, state, trigger, demo_token: _ } = self;
        let grace = state.limits.shutdown_grace();
        let rooms = state.rooms.clone();
        if let Some(ttl) = state.limits.empty_room_ttl() {
            tokio::spawn(expire_rooms(rooms.clone(), ttl, trigger.subscribe()));
        }
        let listener = CappedListener::new(listener, &state.limits, state.metrics.clone());
        let app = http::router(state).into_make_service_with_connect_info::<PeerAddr>();
        let fire = trigger.firer();
        let stop = async move {
            signal.await;
            tracing::info!("shutting down: closing every socket");
            fire.fire();
            for room in rooms.all() {
                room.close_all(close::GOING_AWAY, "server shutting down");
            }
        };
        axum::serve(listener, app).with_graceful_shutdown(stop).await?;
        if tokio::time::timeout(grace, trigger.wait_for_tasks()).await.is_err() {
            tracing::warn!("sockets still open after {grace:?}; stopping anyway");
        }
        Ok(())
    }
}

/// Deletes the rooms that have been empty for `ttl`, looking a few times per `ttl`.
async fn expire_rooms(rooms: Arc<Rooms>, ttl: Duration, mut shutdown: Shutdown) {
    let period = (ttl / 4).clamp(Duration::from_millis(50), Duration::from_secs(30));
    let mut ticks = tokio::time::interval(period);
    loop {
        tokio::select! {
            _ = shutdown.recv() => return,
            _ = ticks.tick() => {
                for name in rooms.expire_idle(ttl) {
                    tracing::info!(room = name, "room expired: empty for {ttl:?}");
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

impl Connected<IncomingStream<'_, CappedListener>> for PeerAddr {
    fn connect_info(stream: IncomingStream<'_, CappedListener>) -> Self {
        PeerAddr(*stream.remote_addr())
    }
}

/// The listener with the connection caps.
#[derive(Debug)]
pub struct CappedListener {
    inner: TcpListener,
    total: Arc<Semaphore>,
    per_ip: Arc<Mutex<HashMap<IpAddr, usize>>>,
    max_per_ip: usize,
    metrics: Arc<Metrics>,
}

impl CappedListener {
    fn new(inner: TcpListener, limits: &Limits, metrics: Arc<Metrics>) -> Self {
        CappedListener {
            inner,
            total: Arc::new(Semaphore::new(limits.max_connections)),
            per_ip: Arc::default(),
            max_per_ip: limits.max_connections_per_ip,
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
            return (CappedStream { stream, _permit: permit, _slot: slot }, addr);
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

/// A TCP connection holding its places under both caps until it closes.
#[derive(Debug)]
pub struct CappedStream {
    stream: TcpStream,
    _permit: OwnedSemaphorePermit,
    _slot: IpSlot,
}

impl AsyncRead for CappedStream {
    fn poll_read(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_read(cx, buf)
    }
}

impl AsyncWrite for CappedStream {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write(cx, buf)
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
        Pin::new(&mut self.stream).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}
