// A face's overlay figures: frames a second, kbit/s of its stream's binary messages, latency and
// drops. Latency has no timestamp to go by (packets carry the stream's own clock, not the
// publisher's wall clock), so it is the arrival lag behind the stream's frame clock, relative to
// the smallest lag seen: lag = arrival time − frame time; latency = lag − min(lag). It reads 0
// for the best-delivered frame and grows with queueing and jitter after it; a constant network
// delay does not show. The minimum restarts when the lag jumps by more than ten seconds (a
// publisher whose clock restarted, a replay that loops without rising times).

const WINDOW_MS = 2000;
const CLOCK_JUMP_MS = 10000;

export class StreamStats {
  constructor(now = performance.now()) {
    this.events = []; // [time ms, bytes, frames]
    this.minLag = Infinity;
    this.latency = 0;
    this.drops = 0;
    this.lastNumber = null;
    this.start = now;
  }

  /** A binary message of `bytes` bytes for this stream arrived at `now`. */
  bytes(bytes, now = performance.now()) {
    this.events.push([now, bytes, 0]);
  }

  /** A frame decoded at `now` (`time` null: unknown); numbers that skip count as drops. */
  frame(frame, now = performance.now()) {
    this.events.push([now, 0, 1]);
    if (this.lastNumber !== null && frame.number > this.lastNumber + 1) this.drops += frame.number - this.lastNumber - 1;
    this.lastNumber = frame.number;
    if (frame.time === null) {
      this.latency = null; // server-drawn images carry no stream time
      return;
    }
    const lag = now - Number(frame.time) / 1000;
    if (lag < this.minLag || lag - this.minLag > CLOCK_JUMP_MS) this.minLag = lag;
    this.latency = lag - this.minLag;
  }

  /** Packets that could not be used (a decode error, or deltas while waiting for a key packet). */
  lost(count = 1) {
    this.drops += count;
  }

  /** `{fps, kbps, latency, drops}` over the last two seconds. */
  summary(now = performance.now()) {
    while (this.events.length && this.events[0][0] < now - WINDOW_MS) this.events.shift();
    const span = Math.min(WINDOW_MS, Math.max(now - this.start, 1)) / 1000;
    let bytes = 0;
    let frames = 0;
    for (const [, b, f] of this.events) {
      bytes += b;
      frames += f;
    }
    return { fps: frames / span, kbps: (bytes * 8) / 1000 / span, latency: this.latency, drops: this.drops };
  }
}
