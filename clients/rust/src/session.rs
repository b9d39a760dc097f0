//! One socket to a room, as a participant or a viewer. A reader task turns what the server sends
//! into [`Event`]s (packets decoded per stream) on a bounded channel: a caller that stops asking
//! for events makes the task stop reading, so the server sees a slow receiver, as it would.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use facecast_protocol::{
    DataFrame, ErrorCode, Hello, ImageFormat, ImageKind, ServerMessage, StreamId, StreamInfo, ViewMode,
    parse_data_frame, parse_server_message,
};
use fap_codec::wire::{WireDecoder, WireEncoder, WireOptions, is_key_packet};
use fap_codec::{FapFrame, FrameRate};
use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use tokio::net::TcpStream;
use tokio::sync::mpsc;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::protocol::frame::coding::CloseCode;
use tokio_tungstenite::tungstenite::protocol::{CloseFrame, WebSocketConfig};
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

use crate::{ClientError, ServerUrl};

/// A client's WebSocket.
pub(crate) type Socket = WebSocketStream<MaybeTlsStream<TcpStream>>;

/// How many events wait for the caller before the reader stops reading the socket.
const EVENT_BUFFER: usize = 1024;

/// Something the server sent.
// Frames are the common event and are moved, not stored in bulk: boxing them buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The room as it was at join.
    Room {
        /// Own stream (participants).
        you: Option<StreamId>,
        /// The streams this socket receives.
        streams: Vec<StreamInfo>,
        /// Viewers in the room.
        viewers: usize,
    },
    /// A participant joined.
    Joined(StreamInfo),
    /// A participant left.
    Left {
        /// Its tag.
        stream: StreamId,
        /// Its name.
        name: String,
    },
    /// An error message.
    Error {
        /// Its code (one this client does not know is [`ErrorCode::Other`]).
        code: ErrorCode,
        /// Its text.
        message: String,
        /// Whether the server wants a key packet from this publisher.
        need_key: bool,
    },
    /// A decoded frame of a stream.
    Frame {
        /// The stream's tag.
        stream: StreamId,
        /// The frame.
        frame: FapFrame,
        /// Whether its packet was a key packet.
        key: bool,
        /// The frame rate of the stream's last key packet.
        fps: FrameRate,
        /// The data message's size in bytes (tag included).
        bytes: usize,
    },
    /// A rendered image (`texture` and `frame` viewers).
    Image(Image),
    /// A packet that did not decode (a delta before any key packet, say).
    Undecodable {
        /// The stream's tag.
        stream: StreamId,
        /// Why.
        error: String,
    },
    /// The server closed the socket (the last event).
    Closed {
        /// The close code, if a close frame came.
        code: Option<u16>,
        /// Its reason, or what broke.
        reason: String,
    },
}

/// A rendered image as the server sent it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// The stream it shows.
    pub stream: StreamId,
    /// What it is.
    pub kind: ImageKind,
    /// Its file format.
    pub format: ImageFormat,
    /// The frame number it shows.
    pub frame: u32,
    /// Where it goes: x, y, width, height (a frame: 0, 0, its size).
    pub rect: [u16; 4],
    /// The image file.
    pub bytes: Vec<u8>,
}

/// How a viewer asks for the faces (its hello's `mode`, `size`, `fps`, `format`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ViewSettings {
    /// The mode.
    pub mode: ViewMode,
    /// `frame`: the images' side, pixels (the server's default if `None`).
    pub size: Option<u32>,
    /// `frame`: the most images a second (the stream's rate if `None`).
    pub fps: Option<u32>,
    /// `texture` and `frame`: the image format (JPEG if `None`).
    pub format: Option<ImageFormat>,
}

impl ViewSettings {
    /// The viewer's hello, with `token` for a private room.
    pub fn hello(&self, token: Option<&str>) -> Hello {
        Hello::viewer(token, self.mode, self.size, self.fps, self.format)
    }
}

/// What a control message (a text frame) from the server means; a `left` stream's decoder goes.
pub(crate) fn control_event(text: &str, decoders: &mut HashMap<StreamId, WireDecoder>) -> Event {
    match parse_server_message(text) {
        Ok(ServerMessage::Room { you, streams, viewers, .. }) => Event::Room { you, streams, viewers },
        Ok(ServerMessage::Joined(info)) => Event::Joined(info),
        Ok(ServerMessage::Left { stream, name }) => {
            decoders.remove(&stream);
            Event::Left { stream, name }
        }
        Ok(ServerMessage::Error { code, message, need_key }) => Event::Error { code, message, need_key },
        Err(e) => Event::Error {
            code: ErrorCode::Other("client".into()),
            message: format!("unreadable control message: {e}"),
            need_key: false,
        },
    }
}

/// A data message (a binary frame) decoded with its stream's decoder.
pub(crate) fn data_event(data: &[u8], decoders: &mut HashMap<StreamId, WireDecoder>) -> Event {
    match parse_data_frame(data) {
        Err(e) => Event::Undecodable { stream: 0, error: e.to_string() },
        Ok(DataFrame::Image { header, image }) => Event::Image(Image {
            stream: header.stream,
            kind: header.kind,
            format: header.format,
            frame: header.frame,
            rect: header.rect,
            bytes: image.to_vec(),
        }),
        Ok(DataFrame::Packet { stream, packet }) => {
            let decoder = decoders.entry(stream).or_default();
            match decoder.decode(packet) {
                Ok(frame) => Event::Frame {
                    stream,
                    frame,
                    key: is_key_packet(packet),
                    fps: decoder.fps().unwrap_or(FrameRate::per_second(25)),
                    bytes: data.len(),
                },
                Err(e) => Event::Undecodable { stream, error: format!("{e:?}") },
            }
        }
    }
}

/// The event of a close frame (or of a close without one).
pub(crate) fn closed_event(frame: Option<CloseFrame>) -> Event {
    let (code, reason) = frame.map_or((None, String::new()), |f| (Some(u16::from(f.code)), f.reason.to_string()));
    Event::Closed { code, reason }
}

async fn read_loop(mut stream: SplitStream<Socket>, events: mpsc::Sender<Event>, key_wanted: Arc<AtomicBool>) {
    let mut decoders: HashMap<StreamId, WireDecoder> = HashMap::new();
    let closed = loop {
        let message = match stream.next().await {
            None => break Event::Closed { code: None, reason: "the connection ended".into() },
            Some(Err(e)) => break Event::Closed { code: None, reason: e.to_string() },
            Some(Ok(m)) => m,
        };
        let event = match message {
            Message::Text(text) => {
                let event = control_event(&text, &mut decoders);
                if let Event::Error { need_key: true, .. } = &event {
                    key_wanted.store(true, Ordering::Relaxed);
                }
                event
            }
            Message::Binary(data) => data_event(&data, &mut decoders),
            Message::Close(frame) => {
                // Reading on lets tungstenite answer the close and see the end.
                while let Some(Ok(_)) = stream.next().await {}
                break closed_event(frame);
            }
            Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => continue,
        };
        if events.send(event).await.is_err() {
            return;
        }
    };
    let _ = events.send(closed).await;
}

struct Connection {
    sink: SplitSink<Socket, Message>,
    events: mpsc::Receiver<Event>,
    key_wanted: Arc<AtomicBool>,
    room: String,
}

/// How much a socket reads at once. tungstenite zeroes this much of its read buffer before every
/// read (128 KiB by default), which for a stream of few-byte packets was most of a read's cost;
/// larger messages still arrive whole (the buffer grows to a frame's length).
const READ_BUFFER_BYTES: usize = 4096;

/// Opens a WebSocket to `url` with the client's socket settings.
pub(crate) async fn open_socket(url: &str) -> Result<Socket, tokio_tungstenite::tungstenite::Error> {
    let config = WebSocketConfig::default().read_buffer_size(READ_BUFFER_BYTES);
    let (socket, _) = tokio_tungstenite::connect_async_with_config(url, Some(config), false).await?;
    Ok(socket)
}

/// Opens `endpoint` (`participant` or `view`) of `room` on the server at `url` and sends `hello`.
pub(crate) async fn connect(url: &str, room: &str, endpoint: &str, hello: &Hello) -> Result<Socket, ClientError> {
    let ws_url = ServerUrl::parse(url)?.socket(room, endpoint);
    let failed = |error: String| ClientError::Connect { url: ws_url.clone(), error };
    let mut socket = open_socket(ws_url.as_str()).await.map_err(|e| failed(e.to_string()))?;
    socket.send(Message::text(hello.to_json())).await.map_err(|e| failed(e.to_string()))?;
    Ok(socket)
}

/// A socket waiting for its `room` message: an `error` and then a close before it are the
/// server's refusal ([`ClientError::Refused`]); a close alone is [`ClientError::Closed`].
#[derive(Debug)]
pub(crate) struct Joining {
    room: String,
    refusal: Option<(ErrorCode, String)>,
}

impl Joining {
    pub(crate) fn new(room: &str) -> Joining {
        Joining { room: room.to_owned(), refusal: None }
    }

    /// Takes the next event: `Some(Ok)` with the room message once joined, `Some(Err)` once
    /// refused or closed, `None` to wait on.
    pub(crate) fn event(&mut self, event: Event) -> Option<Result<Event, ClientError>> {
        match event {
            room @ Event::Room { .. } => Some(Ok(room)),
            Event::Error { code, message, .. } => {
                self.refusal = Some((code, message));
                None
            }
            Event::Closed { code, reason } => {
                let room = std::mem::take(&mut self.room);
                Some(Err(match self.refusal.take() {
                    Some((code, message)) => ClientError::Refused { room, code, message },
                    None => ClientError::Closed { room, code, reason },
                }))
            }
            _ => None,
        }
    }

    /// The socket ended with no close frame (or its reader went away).
    pub(crate) fn ended(self) -> ClientError {
        ClientError::Closed { room: self.room, code: None, reason: "the connection ended".into() }
    }
}

impl Connection {
    async fn open(url: &str, room: &str, endpoint: &str, hello: &Hello) -> Result<Connection, ClientError> {
        let (sink, stream) = connect(url, room, endpoint, hello).await?.split();
        let (tx, events) = mpsc::channel(EVENT_BUFFER);
        let key_wanted = Arc::new(AtomicBool::new(false));
        tokio::spawn(read_loop(stream, tx, key_wanted.clone()));
        Ok(Connection { sink, events, key_wanted, room: room.to_owned() })
    }

    /// Waits for the room message; an error message and close before it are the refusal.
    async fn joined(&mut self) -> Result<Event, ClientError> {
        let mut joining = Joining::new(&self.room);
        while let Some(event) = self.events.recv().await {
            if let Some(done) = joining.event(event) {
                return done;
            }
        }
        Err(joining.ended())
    }

    async fn send(&mut self, message: Message) -> Result<(), ClientError> {
        self.sink.send(message).await.map_err(|e| ClientError::Closed {
            room: self.room.clone(),
            code: None,
            reason: e.to_string(),
        })
    }

    async fn close(&mut self) {
        let frame = CloseFrame { code: CloseCode::Normal, reason: "".into() };
        let _ = self.sink.send(Message::Close(Some(frame))).await;
    }
}

/// A participant's socket: publish one stream, receive the others'.
pub struct ParticipantClient {
    conn: Connection,
    encoder: Option<WireEncoder>,
    fps: FrameRate,
    packet: Vec<u8>,
    /// The room message the server answered the hello with.
    pub joined: Event,
}

impl std::fmt::Debug for ParticipantClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParticipantClient").field("room", &self.conn.room).finish_non_exhaustive()
    }
}

impl ParticipantClient {
    /// Joins `room` on the server at `url` as `name` with the join token; `model` `None` takes
    /// the server's default face. Frames sent with [`send_frame`](Self::send_frame) are encoded
    /// at `fps`.
    pub async fn connect(
        url: &str,
        room: &str,
        name: &str,
        token: &str,
        model: Option<&str>,
        fps: FrameRate,
    ) -> Result<ParticipantClient, ClientError> {
        let hello = Hello::participant(name, token, model);
        let mut conn = Connection::open(url, room, "participant", &hello).await?;
        let joined = conn.joined().await?;
        Ok(ParticipantClient { conn, encoder: None, fps, packet: Vec::new(), joined })
    }

    /// Encodes and sends one frame; a key packet when the server asked for one.
    pub async fn send_frame(&mut self, frame: &FapFrame) -> Result<(), ClientError> {
        let encoder = match &mut self.encoder {
            Some(e) => e,
            None => self.encoder.insert(
                WireEncoder::new(self.fps, WireOptions::default()).map_err(|e| ClientError::Encode(e.to_string()))?,
            ),
        };
        if self.conn.key_wanted.swap(false, Ordering::Relaxed) {
            encoder.request_key();
        }
        encoder.encode_into(frame, &mut self.packet).map_err(|e| ClientError::Encode(e.to_string()))?;
        let packet = std::mem::take(&mut self.packet);
        self.conn.send(Message::binary(packet)).await
    }

    /// Sends a binary message as it is (tests of what the server refuses).
    pub async fn send_raw(&mut self, data: Vec<u8>) -> Result<(), ClientError> {
        self.conn.send(Message::binary(data)).await
    }

    /// Sends a chunk of `.fap` text.
    pub async fn send_fap_text(&mut self, text: &str) -> Result<(), ClientError> {
        let message = facecast_protocol::ClientMessage::FapText { text: text.to_owned() };
        self.conn.send(Message::text(message.to_json())).await
    }

    /// The next event; `None` after [`Event::Closed`].
    pub async fn next_event(&mut self) -> Option<Event> {
        self.conn.events.recv().await
    }

    /// Sends a close frame (1000) and waits for the server's, up to two seconds. Returns the
    /// error messages that came meanwhile (about the last frames sent, say).
    pub async fn close(mut self) -> Vec<String> {
        self.conn.close().await;
        let mut errors = Vec::new();
        let _ = tokio::time::timeout(std::time::Duration::from_secs(2), async {
            while let Some(event) = self.conn.events.recv().await {
                match event {
                    Event::Closed { .. } => break,
                    Event::Error { message, .. } => errors.push(message),
                    _ => {}
                }
            }
        })
        .await;
        errors
    }
}

/// A viewer's socket.
pub struct ViewerClient {
    conn: Connection,
    /// The room message the server answered the hello with.
    pub joined: Event,
}

impl std::fmt::Debug for ViewerClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ViewerClient").field("room", &self.conn.room).finish_non_exhaustive()
    }
}

impl ViewerClient {
    /// Watches `room` in `fap` mode; `token` is the view token of a private room.
    pub async fn connect(url: &str, room: &str, token: Option<&str>) -> Result<ViewerClient, ClientError> {
        ViewerClient::connect_with(url, room, token, &ViewSettings::default()).await
    }

    /// Watches `room` in the mode `mode` asks for.
    pub async fn connect_with(
        url: &str,
        room: &str,
        token: Option<&str>,
        mode: &ViewSettings,
    ) -> Result<ViewerClient, ClientError> {
        let mut conn = Connection::open(url, room, "view", &mode.hello(token)).await?;
        let joined = conn.joined().await?;
        Ok(ViewerClient { conn, joined })
    }

    /// The next event; `None` after [`Event::Closed`].
    pub async fn next_event(&mut self) -> Option<Event> {
        self.conn.events.recv().await
    }

    /// Sends a binary message (which the server refuses from a viewer).
    pub async fn send_raw(&mut self, data: Vec<u8>) -> Result<(), ClientError> {
        self.conn.send(Message::binary(data)).await
    }

    /// Sends a close frame and waits for the server's, up to two seconds.
    pub async fn close(mut self) {
        self.conn.close().await;
        let _ = tokio::time::timeout(std::time::Duration::from_secs(2), async {
            while let Some(event) = self.conn.events.recv().await {
                if matches!(event, Event::Closed { .. }) {
                    break;
                }
            }
        })
        .await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_with_a_code_this_client_does_not_know_is_kept() {
        let mut decoders = HashMap::new();
        let text = r#"{"type":"error","code":"quota_exceeded","message":"room r: over quota"}"#;
        let event = control_event(text, &mut decoders);
        let mut joining = Joining::new("r");
        assert!(joining.event(event).is_none(), "an error alone does not end the join");
        match joining.event(Event::Closed { code: Some(1008), reason: "room r: over quota".into() }) {
            Some(Err(ClientError::Refused { room, code, message })) => {
                assert_eq!((room.as_str(), message.as_str()), ("r", "room r: over quota"));
                assert_eq!(code, ErrorCode::Other("quota_exceeded".into()));
            }
            other => panic!("expected a refusal, found {other:?}"),
        }
        let known = control_event(r#"{"type":"error","code":"room_full","message":"m"}"#, &mut decoders);
        assert!(matches!(known, Event::Error { code: ErrorCode::RoomFull, .. }), "{known:?}");
    }

    #[test]
    fn a_close_alone_is_closed_not_refused() {
        let mut joining = Joining::new("r");
        let closed = joining.event(Event::Closed { code: Some(1001), reason: "idle timeout".into() });
        assert!(matches!(closed, Some(Err(ClientError::Closed { code: Some(1001), .. }))), "{closed:?}");
    }
}
