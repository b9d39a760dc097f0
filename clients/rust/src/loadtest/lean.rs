//! The lean socket: a participant or viewer socket read in the task that counts. It connects,
//! reads its refusal and decodes as the client's sessions do (`session::connect`,
//! `session::Joining`, `session::control_event`, `session::data_event`).

use std::collections::HashMap;
use std::time::Duration;

use bytes::Bytes;
use facecast_protocol::{Hello, StreamId, split_data_frame};
use fap_codec::FrameRate;
use fap_codec::wire::{PacketHeaderReader, WireDecoder, WireEncoder, WireOptions};
use futures_util::{SinkExt, StreamExt};
use tokio::time::timeout;
use tokio_tungstenite::tungstenite::Message;

use super::Reading;
use super::script::Script;
use crate::session::{Joining, Socket, closed_event, connect, control_event, data_event};
use crate::{ClientError, Event};

/// What a load-test socket got: an event, or (reading headers only) a packet's frame number.
// An arrival is made and used once, on the stack; boxing the event would add an allocation to
// every decoded frame.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub(super) enum Arrival {
    Event(Event),
    Packet { stream: StreamId, number: u32, bytes: usize },
}

impl Arrival {
    pub(super) fn is_closed(&self) -> bool {
        matches!(self, Arrival::Event(Event::Closed { .. }))
    }
}

/// A participant or viewer socket read in the task that counts: no reader task and no channel hop
/// per frame, unlike [`crate::ParticipantClient`] and [`crate::ViewerClient`], so that thousands
/// of them cost the load generator less than they cost the server. Same protocol, same decoding
/// (`session::control_event`, `session::data_event`).
pub(super) struct LeanSocket {
    socket: Socket,
    reading: Reading,
    decoders: HashMap<StreamId, WireDecoder>,
    readers: HashMap<StreamId, PacketHeaderReader>,
    room: String,
    pub(super) joined: Event,
    encoder: Option<WireEncoder>,
    fps: FrameRate,
    packet: Vec<u8>,
    key_wanted: bool,
}

impl LeanSocket {
    /// Opens `endpoint` (`participant` or `view`) of `room` and sends `hello`; frames sent are
    /// encoded at `fps`. Joined at the room message; refused as the client's sessions are.
    pub(super) async fn connect(
        url: &str,
        room: &str,
        endpoint: &str,
        hello: &Hello,
        fps: FrameRate,
        reading: Reading,
    ) -> Result<LeanSocket, ClientError> {
        let socket = connect(url, room, endpoint, hello).await?;
        let closed = Event::Closed { code: None, reason: String::new() };
        let mut lean = LeanSocket {
            socket,
            reading,
            decoders: HashMap::new(),
            readers: HashMap::new(),
            room: room.to_owned(),
            joined: closed,
            encoder: None,
            fps,
            packet: Vec::new(),
            key_wanted: false,
        };
        let mut joining = Joining::new(room);
        loop {
            match lean.next_arrival().await {
                Some(Arrival::Event(event)) => match joining.event(event) {
                    Some(Ok(room)) => {
                        lean.joined = room;
                        return Ok(lean);
                    }
                    Some(Err(refused)) => return Err(refused),
                    None => {}
                },
                Some(Arrival::Packet { .. }) => {}
                None => return Err(joining.ended()),
            }
        }
    }

    /// The next arrival; `None` once the socket has ended.
    pub(super) async fn next_arrival(&mut self) -> Option<Arrival> {
        loop {
            let message = match self.socket.next().await? {
                Ok(m) => m,
                Err(e) => return Some(Arrival::Event(Event::Closed { code: None, reason: e.to_string() })),
            };
            return Some(match message {
                Message::Text(text) => {
                    let event = control_event(&text, &mut self.decoders);
                    match &event {
                        Event::Error { need_key: true, .. } => self.key_wanted = true,
                        Event::Left { stream, .. } => drop(self.readers.remove(stream)),
                        _ => {}
                    }
                    Arrival::Event(event)
                }
                Message::Binary(data) => self.packet(&data),
                Message::Close(frame) => Arrival::Event(closed_event(frame)),
                Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => continue,
            });
        }
    }

    /// A data message, read as far as `reading` says (images are always read whole).
    fn packet(&mut self, data: &[u8]) -> Arrival {
        match (self.reading, split_data_frame(data)) {
            (Reading::Headers, Ok((stream, packet))) if stream != 0 => {
                match self.readers.entry(stream).or_default().read(packet) {
                    Ok(header) => Arrival::Packet { stream, number: header.number, bytes: data.len() },
                    Err(e) => Arrival::Event(Event::Undecodable { stream, error: format!("{e:?}") }),
                }
            }
            _ => Arrival::Event(data_event(data, &mut self.decoders)),
        }
    }

    /// Sends frame `n` of `script`: its shared packet, or once the server asked for a key packet
    /// (or the script's packets ran out) this socket's own encoding, from a key packet on.
    pub(super) async fn publish(&mut self, script: &Script, n: u32) -> Result<(), ClientError> {
        let key_wanted = std::mem::take(&mut self.key_wanted);
        let packet = match script.packets.get(n as usize) {
            Some(packet) if self.encoder.is_none() && !key_wanted => packet.clone(),
            _ => {
                let encoder = match &mut self.encoder {
                    Some(e) => e,
                    // A new encoder's first packet is a key packet.
                    None => self.encoder.insert(
                        WireEncoder::new(self.fps, WireOptions::default())
                            .map_err(|e| ClientError::Encode(e.to_string()))?,
                    ),
                };
                if key_wanted {
                    encoder.request_key();
                }
                encoder
                    .encode_into(&script.frame(n), &mut self.packet)
                    .map_err(|e| ClientError::Encode(e.to_string()))?;
                Bytes::from(std::mem::take(&mut self.packet))
            }
        };
        self.socket.send(Message::binary(packet)).await.map_err(|e| ClientError::Closed {
            room: self.room.clone(),
            code: None,
            reason: e.to_string(),
        })
    }

    /// Sends a close frame and waits for the server's, up to two seconds.
    pub(super) async fn close(mut self) {
        let _ = timeout(Duration::from_secs(2), async {
            let _ = self.socket.close(None).await;
            while let Some(Ok(_)) = self.socket.next().await {}
        })
        .await;
    }
}
