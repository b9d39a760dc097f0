//! What every participant publishes, encoded once for all of them.

use bytes::Bytes;
use fap_codec::wire::{WireEncoder, WireOptions};
use fap_codec::{FapFrame, FrameRate};
use std::time::Duration;

use super::LoadtestError;

/// What every participant publishes: the file's frames as it loops, renumbered 0, 1, 2, …, and
/// their packets, encoded once for all participants (their encoders would all write the same
/// bytes), for up to [`MAX_SCRIPTED`] frames.
pub(super) struct Script {
    frames: Vec<FapFrame>,
    pub(super) fps: FrameRate,
    pub(super) packets: Vec<Bytes>,
}

/// The most frames encoded ahead (an hour at 25 fps); a longer run encodes on from a key packet.
const MAX_SCRIPTED: u64 = 90_000;

impl Script {
    pub(super) fn new(frames: &[FapFrame], fps: FrameRate, duration: Duration) -> Result<Script, LoadtestError> {
        let count = (duration.as_secs_f64() * fps.as_f64()).ceil() as u64 + 1;
        let mut script = Script { frames: frames.to_vec(), fps, packets: Vec::new() };
        let mut encoder =
            WireEncoder::new(fps, WireOptions::default()).map_err(|e| LoadtestError::Encode(e.to_string()))?;
        for n in 0..count.min(MAX_SCRIPTED) as u32 {
            let packet =
                encoder.encode(&script.frame(n)).map_err(|e| LoadtestError::Encode(format!("frame {n}: {e}")))?;
            script.packets.push(Bytes::from(packet));
        }
        Ok(script)
    }

    /// Frame `n`: the file's frame `n` modulo its length, numbered `n`, at its time.
    pub(super) fn frame(&self, n: u32) -> FapFrame {
        let source = &self.frames[n as usize % self.frames.len()];
        FapFrame { number: n, time_us: self.fps.frame_time_us(u64::from(n)), ..*source }
    }
}
