//! One socket to a room, as a participant or a viewer. A reader task turns what the server sends
//! into [`Event`]s (packets decoded per stream) on a bounded channel: a caller that stops asking
//! for events makes the task stop reading, so the server sees a slow receiver, as it would.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use fap_codec::wire::{WireDecoder, WireEncoder, WireOptions, is_key_packet};
use fap_codec::{FapFrame, FrameRate};
use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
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

/// A stream the room announced.
#[derive(Clone, Debug, Deserialize, PartialEq, Eq)]
pub struct StreamInfo {
    /// Its tag.
    pub stream: u32,
    /// The participant's name.
    pub name: String,
    /// The face model.
    pub model: String,
}

/// Something the server sent.
// Frames are the common event and are moved, not stored in bulk: boxing them buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The room as it was at join.
    Room {
        /// Own stream (participants).
        you: Option<u32>,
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
        stream: u32,
        /// Its name.
        name: String,
    },
    /// An error message.
    Error {
        /// Its code.
        code: String,
        /// Its text.
        message: String,
        /// Whether the server wants a key packet from this publisher.
        need_key: bool,
    },
    /// A decoded frame of a stream.
    Frame {
        /// The stream's tag.
        stream: u32,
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
        stream: u32,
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

/// What a rendered image is (`docs/protocol.md`, "Data: rendered images").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// A whole rendered frame (`frame` mode).
    Frame,
    /// The whole composed texture (`texture` mode); the patches that follow apply to it.
    TextureKey,
    /// A changed rectangle of the composed texture.
    TexturePatch,
}

/// A rendered image as the server sent it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// The stream it shows.
    pub stream: u32,
    /// What it is.
    pub kind: ImageKind,
    /// Its file format: `jpeg`, `webp` or `png`.
    pub format: &'static str,
    /// The frame number it shows.
    pub frame: u32,
    /// Where it goes: x, y, width, height (a frame: 0, 0, its size).
    pub rect: [u16; 4],
    /// The image file.
    pub bytes: Vec<u8>,
}

/// How a viewer asks for the faces (its hello's `mode`, `size`, `fps`, `format`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ViewMode {
    /// `fap` (when `None`), `texture` or `frame`.
    pub mode: Option<String>,
    /// `frame`: the images' side, pixels.
    pub size: Option<u32>,
    /// `frame`: the most images a second.
    pub fps: Option<u32>,
    /// `texture` and `frame`: `jpeg`, `webp` or `png`.
    pub format: Option<String>,
}

/// An image data frame's body after its tag 0: stream id (LEB128), kind, format, frame number (u32
/// LE), rectangle (four u16 LE), the image file. `Err` names the byte that broke it.
fn image_event(body: &[u8], offset: usize) -> Result<Image, String> {
    let (stream, rest) = split_tag(body).ok_or(format!("byte {offset}: expected a stream id"))?;
    let at = offset + body.len() - rest.len();
    if rest.len() < 14 {
        return Err(format!("byte {at}: expected kind, format, frame number and rectangle (14 bytes)"));
    }
    let kind = match rest[0] {
        1 => ImageKind::Frame,
        2 => ImageKind::TextureKey,
        3 => ImageKind::TexturePatch,
        k => return Err(format!("byte {at}: expected an image kind of 1 to 3, found {k}")),
    };
    let format = match rest[1] {
        1 => "jpeg",
        2 => "webp",
        3 => "png",
        f => return Err(format!("byte {}: expected an image format of 1 to 3, found {f}", at + 1)),
    };
    let frame = u32::from_le_bytes([rest[2], rest[3], rest[4], rest[5]]);
    let rect = std::array::from_fn(|i| u16::from_le_bytes([rest[6 + 2 * i], rest[7 + 2 * i]]));
    Ok(Image { stream, kind, format, frame, rect, bytes: rest[14..].to_vec() })
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum Control {
    Room {
        #[serde(default)]
        you: Option<u32>,
        streams: Vec<StreamInfo>,
        viewers: usize,
    },
    Joined(StreamInfo),
    Left {
        stream: u32,
        name: String,
    },
    Error {
        code: String,
        message: String,
        #[serde(default)]
        need_key: bool,
    },
}

pub(crate) fn split_tag(frame: &[u8]) -> Option<(u32, &[u8])> {
    let mut value: u64 = 0;
    for (i, &b) in frame.iter().enumerate().take(5) {
        value |= u64::from(b & 0x7f) << (7 * i);
        if b & 0x80 == 0 {
            return u32::try_from(value).ok().map(|id| (id, &frame[i + 1..]));
        }
    }
    None
}

/// What a control message (a text frame) from the server means; a `left` stream's decoder goes.
pub(crate) fn control_event(text: &str, decoders: &mut HashMap<u32, WireDecoder>) -> Event {
    match serde_json::from_str::<Control>(text) {
        Ok(Control::Room { you, streams, viewers }) => Event::Room { you, streams, viewers },
        Ok(Control::Joined(info)) => Event::Joined(info),
        Ok(Control::Left { stream, name }) => {
            decoders.remove(&stream);
            Event::Left { stream, name }
        }
        Ok(Control::Error { code, message, need_key }) => Event::Error { code, message, need_key },
        Err(e) => {
            Event::Error { code: "client".into(), message: format!("unreadable control message: {e}"), need_key: false }
        }
    }
}

/// A data message (a binary frame) decoded with its stream's decoder.
pub(crate) fn data_event(data: &[u8], decoders: &mut HashMap<u32, WireDecoder>) -> Event {
    match split_tag(data) {
        None => Event::Undecodable { stream: 0, error: "no stream tag".into() },
        Some((0, body)) => match image_event(body, data.len() - body.len()) {
            Ok(image) => Event::Image(image),
            Err(error) => Event::Undecodable { stream: 0, error: format!("image frame, {error}") },
        },
        Some((stream, packet)) => {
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

async fn read_loop(mut stream: SplitStream<Socket>, events: mpsc::Sender<Event>, key_wanted: Arc<AtomicBool>) {
    let mut decoders: HashMap<u32, WireDecoder> = HashMap::new();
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
                let (code, reason) =
                    frame.map_or((None, String::new()), |f| (Some(u16::from(f.code)), f.reason.to_string()));
                // Reading on lets tungstenite answer the close and see the end.
                while let Some(Ok(_)) = stream.next().await {}
                break Event::Closed { code, reason };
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

impl Connection {
    async fn open(url: &str, room: &str, endpoint: &str, hello: serde_json::Value) -> Result<Connection, ClientError> {
        let server = ServerUrl::parse(url)?;
        let ws_url = server.socket(room, endpoint);
        let socket = open_socket(ws_url.as_str())
            .await
            .map_err(|e| ClientError::Connect { url: ws_url.clone(), error: e.to_string() })?;
        let (mut sink, stream) = socket.split();
        sink.send(Message::text(hello.to_string()))
            .await
            .map_err(|e| ClientError::Connect { url: ws_url.clone(), error: e.to_string() })?;
        let (tx, events) = mpsc::channel(EVENT_BUFFER);
        let key_wanted = Arc::new(AtomicBool::new(false));
        tokio::spawn(read_loop(stream, tx, key_wanted.clone()));
        Ok(Connection { sink, events, key_wanted, room: room.to_owned() })
    }

    /// Waits for the room message; an error message and close before it are the refusal.
    async fn joined(&mut self) -> Result<Event, ClientError> {
        let mut refusal: Option<(String, String)> = None;
        loop {
            match self.events.recv().await {
                Some(room @ Event::Room { .. }) => return Ok(room),
                Some(Event::Error { code, message, .. }) => refusal = Some((code, message)),
                Some(Event::Closed { code, reason }) => {
                    return Err(match refusal {
                        Some((code, message)) => ClientError::Refused { room: self.room.clone(), code, message },
                        None => ClientError::Closed { room: self.room.clone(), code, reason },
                    });
                }
                None => {
                    return Err(ClientError::Closed {
                        room: self.room.clone(),
                        code: None,
                        reason: "reader ended".into(),
                    });
                }
                Some(_) => {}
            }
        }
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
        let mut hello = serde_json::json!({"type": "hello", "name": name, "token": token});
        if let Some(model) = model {
            hello["model"] = model.into();
        }
        let mut conn = Connection::open(url, room, "participant", hello).await?;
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
        let message = serde_json::json!({"type": "fap_text", "text": text});
        self.conn.send(Message::text(message.to_string())).await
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
        ViewerClient::connect_with(url, room, token, &ViewMode::default()).await
    }

    /// Watches `room` in the mode `mode` asks for.
    pub async fn connect_with(
        url: &str,
        room: &str,
        token: Option<&str>,
        mode: &ViewMode,
    ) -> Result<ViewerClient, ClientError> {
        let mut hello = serde_json::json!({"type": "hello", "mode": mode.mode.as_deref().unwrap_or("fap")});
        if let Some(token) = token {
            hello["token"] = token.into();
        }
        if let Some(size) = mode.size {
            hello["size"] = size.into();
        }
        if let Some(fps) = mode.fps {
            hello["fps"] = fps.into();
        }
        if let Some(format) = &mode.format {
            hello["format"] = format.as_str().into();
        }
        let mut conn = Connection::open(url, room, "view", hello).await?;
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
