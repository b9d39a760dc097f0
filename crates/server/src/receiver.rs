//! One receiver's outgoing queue: what a socket (or, later, a recorder or renderer) has yet to
//! send. Publishers push shared `Bytes` into it and never wait; the socket's send task pops.
//!
//! The queue is bounded. When its data packets reach the limit it drops every queued packet,
//! counts them, and skips each affected stream ahead to its next key packet (a delta is useless
//! without the packets before it), so a receiver that stops reading costs a fixed amount of memory
//! and delays nobody. Control messages (joins, leaves, errors) are never dropped; if those pile up
//! the receiver is closed as too slow.

use std::collections::VecDeque;
use std::sync::Mutex;

use bytes::Bytes;
use tokio::sync::Notify;

use facecast_protocol::{CLOSE_POLICY, REASON_SLOW_RECEIVER, StreamId};

/// Something for the socket to send.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outgoing {
    /// A JSON control message (UTF-8).
    Control(Bytes),
    /// A data frame: stream tag and packet.
    Data(Bytes),
}

/// Why a receiver is closing: the close frame its socket sends.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CloseReason {
    /// The WebSocket close code.
    pub code: u16,
    /// A short reason (at most 123 bytes go on the wire).
    pub reason: String,
}

/// What a push did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pushed {
    /// Queued.
    Queued,
    /// Not queued: the receiver waits for this stream's next key packet, or is closed.
    Skipped,
    /// The queue overflowed: its packets were dropped and the receiver now waits for key packets;
    /// the caller should ask the streams for one.
    Overflowed,
}

#[derive(Debug, Default)]
struct QueueState {
    items: VecDeque<Outgoing>,
    data_len: usize,
    control_len: usize,
    /// Streams whose deltas are skipped until their next key packet (a handful, so a `Vec`).
    awaiting_key: Vec<StreamId>,
    /// For each queued data item, its stream (parallel to the data items in `items`).
    data_streams: VecDeque<StreamId>,
    dropped: u64,
    high_water: usize,
    closed: Option<CloseReason>,
}

impl QueueState {
    fn move_ready(&mut self, out: &mut Vec<Outgoing>, max: usize) {
        while out.len() < max {
            let Some(item) = self.items.pop_front() else { break };
            match item {
                Outgoing::Control(_) => self.control_len -= 1,
                Outgoing::Data(_) => {
                    self.data_len -= 1;
                    self.data_streams.pop_front();
                }
            }
            out.push(item);
        }
    }
}

/// The bounded queue. See the module documentation.
#[derive(Debug)]
pub struct ReceiverQueue {
    state: Mutex<QueueState>,
    ready: Notify,
    max_packets: usize,
    max_control: usize,
}

impl ReceiverQueue {
    /// A queue holding at most `max_packets` data packets and `max_control` control messages.
    pub fn new(max_packets: usize, max_control: usize) -> Self {
        ReceiverQueue {
            state: Mutex::new(QueueState::default()),
            ready: Notify::new(),
            max_packets: max_packets.max(1),
            max_control: max_control.max(1),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, QueueState> {
        // A panic while holding this lock cannot leave the queue inconsistent in a way that
        // matters more than losing the receiver, so a poisoned lock is used as is.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues a data frame of `stream`; `key` says whether its packet is a key packet.
    pub fn push_data(&self, stream: StreamId, frame: Bytes, key: bool) -> Pushed {
        let mut s = self.lock();
        if s.closed.is_some() {
            return Pushed::Skipped;
        }
        if let Some(i) = s.awaiting_key.iter().position(|&id| id == stream) {
            if !key {
                s.dropped += 1;
                return Pushed::Skipped;
            }
            s.awaiting_key.swap_remove(i);
        }
        let mut outcome = Pushed::Queued;
        if s.data_len >= self.max_packets {
            let state = &mut *s;
            state.items.retain(|item| matches!(item, Outgoing::Control(_)));
            state.dropped += state.data_len as u64;
            for id in state.data_streams.drain(..) {
                if !state.awaiting_key.contains(&id) {
                    state.awaiting_key.push(id);
                }
            }
            state.data_len = 0;
            outcome = Pushed::Overflowed;
            if !key {
                state.dropped += 1;
                if !state.awaiting_key.contains(&stream) {
                    state.awaiting_key.push(stream);
                }
                return outcome;
            }
            state.awaiting_key.retain(|&id| id != stream);
        }
        s.items.push_back(Outgoing::Data(frame));
        s.data_streams.push_back(stream);
        s.data_len += 1;
        s.high_water = s.high_water.max(s.data_len);
        drop(s);
        self.ready.notify_one();
        outcome
    }

    /// Makes the receiver skip `stream`'s deltas until its next key packet (after a late joiner's
    /// key packet made from the current state, which the stream's next deltas do not follow).
    pub fn await_key(&self, stream: StreamId) {
        let mut s = self.lock();
        if !s.awaiting_key.contains(&stream) {
            s.awaiting_key.push(stream);
        }
    }

    /// Forgets a stream that ended.
    pub fn forget_stream(&self, stream: StreamId) {
        self.lock().awaiting_key.retain(|&id| id != stream);
    }

    /// Queues a control message. Too many unsent control messages close the receiver as too slow.
    pub fn push_control(&self, message: Bytes) {
        let mut s = self.lock();
        if s.closed.is_some() {
            return;
        }
        if s.control_len >= self.max_control {
            s.closed = Some(CloseReason { code: CLOSE_POLICY, reason: REASON_SLOW_RECEIVER.to_owned() });
        } else {
            s.items.push_back(Outgoing::Control(message));
            s.control_len += 1;
        }
        drop(s);
        self.ready.notify_one();
    }

    /// Closes the receiver: the socket sends what control messages are queued, then this close
    /// frame. The first reason wins.
    pub fn close(&self, code: u16, reason: impl Into<String>) {
        let mut s = self.lock();
        if s.closed.is_none() {
            s.closed = Some(CloseReason { code, reason: reason.into() });
        }
        drop(s);
        self.ready.notify_one();
    }

    /// Whether the receiver is closing.
    pub fn is_closed(&self) -> bool {
        self.lock().closed.is_some()
    }

    /// Moves up to `max` items into `out`, waiting until there is at least one. Returns the close
    /// reason instead once the receiver is closed and its control messages are out (queued data
    /// is not sent after a close).
    pub async fn next_batch(&self, out: &mut Vec<Outgoing>, max: usize) -> Result<(), CloseReason> {
        loop {
            {
                let mut s = self.lock();
                let state = &mut *s;
                if let Some(reason) = &state.closed {
                    let reason = reason.clone();
                    let controls = state.items.drain(..).filter(|i| matches!(i, Outgoing::Control(_)));
                    out.extend(controls);
                    state.control_len = 0;
                    state.data_len = 0;
                    state.data_streams.clear();
                    return if out.is_empty() { Err(reason) } else { Ok(()) };
                }
                state.move_ready(out, max);
                if !out.is_empty() {
                    return Ok(());
                }
            }
            // One consumer: a notification that came while we looked is kept as a permit.
            self.ready.notified().await;
        }
    }

    /// Moves what is queued into `out`, up to `max` items, without waiting; nothing once the
    /// receiver is closed ([`next_batch`](Self::next_batch) says how it closes).
    pub fn take_ready(&self, out: &mut Vec<Outgoing>, max: usize) {
        let mut s = self.lock();
        if s.closed.is_none() {
            s.move_ready(out, max);
        }
    }

    /// Packets this receiver skipped so far.
    pub fn dropped(&self) -> u64 {
        self.lock().dropped
    }

    /// The longest its data queue has been.
    pub fn high_water(&self) -> usize {
        self.lock().high_water
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::{CLOSE_NORMAL, CLOSE_TOO_BIG};

    fn data(b: u8) -> Bytes {
        Bytes::from(vec![b])
    }

    async fn drain(q: &ReceiverQueue) -> Vec<Outgoing> {
        let mut out = Vec::new();
        let waited = tokio::time::timeout(std::time::Duration::from_secs(5), q.next_batch(&mut out, 1000)).await;
        waited.expect("something queued").unwrap();
        out
    }

    #[tokio::test]
    async fn overflow_drops_the_queue_and_waits_for_a_key() {
        let q = ReceiverQueue::new(3, 10);
        assert_eq!(q.push_data(1, data(0), true), Pushed::Queued);
        q.push_control(Bytes::from_static(b"{}"));
        assert_eq!(q.push_data(1, data(1), false), Pushed::Queued);
        assert_eq!(q.push_data(2, data(2), true), Pushed::Queued);
        assert_eq!(q.push_data(1, data(3), false), Pushed::Overflowed);
        assert_eq!(q.dropped(), 4);
        // Stream 2's deltas are skipped as well: its packets were among the dropped ones.
        assert_eq!(q.push_data(2, data(4), false), Pushed::Skipped);
        assert_eq!(q.push_data(1, data(5), true), Pushed::Queued);
        assert_eq!(q.push_data(1, data(6), false), Pushed::Queued);
        assert_eq!(q.dropped(), 5);
        assert_eq!(
            drain(&q).await,
            vec![Outgoing::Control(Bytes::from_static(b"{}")), Outgoing::Data(data(5)), Outgoing::Data(data(6))]
        );
        assert_eq!(q.high_water(), 3);
    }

    #[tokio::test]
    async fn a_key_packet_that_overflows_is_kept() {
        let q = ReceiverQueue::new(1, 10);
        q.push_data(1, data(0), true);
        assert_eq!(q.push_data(1, data(1), true), Pushed::Overflowed);
        assert_eq!(drain(&q).await, vec![Outgoing::Data(data(1))]);
        assert_eq!(q.push_data(1, data(2), false), Pushed::Queued);
        assert_eq!(q.push_data(1, data(3), false), Pushed::Overflowed);
        assert_eq!(q.push_data(1, data(4), false), Pushed::Skipped);
        assert_eq!(q.dropped(), 4);
    }

    #[tokio::test]
    async fn await_key_skips_deltas_only() {
        let q = ReceiverQueue::new(10, 10);
        q.await_key(7);
        assert_eq!(q.push_data(7, data(0), false), Pushed::Skipped);
        assert_eq!(q.push_data(8, data(1), false), Pushed::Queued);
        assert_eq!(q.push_data(7, data(2), true), Pushed::Queued);
        assert_eq!(q.push_data(7, data(3), false), Pushed::Queued);
        assert_eq!(drain(&q).await.len(), 3);
    }

    #[tokio::test]
    async fn close_sends_control_messages_then_the_reason() {
        let q = ReceiverQueue::new(10, 2);
        q.push_data(1, data(0), true);
        q.push_control(Bytes::from_static(b"a"));
        q.close(CLOSE_TOO_BIG, "too big");
        q.close(CLOSE_NORMAL, "later reasons lose");
        assert_eq!(drain(&q).await, vec![Outgoing::Control(Bytes::from_static(b"a"))]);
        let mut out = Vec::new();
        let reason = q.next_batch(&mut out, 10).await.unwrap_err();
        assert_eq!(reason.code, CLOSE_TOO_BIG);
        let slow = ReceiverQueue::new(10, 1);
        slow.push_control(Bytes::from_static(b"a"));
        slow.push_control(Bytes::from_static(b"b"));
        assert!(slow.is_closed());
    }
}
