// The overlay's figures (stats.js) and the reconnection back-off (reconnect.js).
import { test } from "node:test";
import assert from "node:assert/strict";
import { StreamStats } from "../js/stats.js";
import { FIRST_DELAY_MS, MAX_DELAY_MS, reconnectDelay } from "../js/reconnect.js";

const frame = (number, timeMs) => ({ number, time: BigInt(timeMs * 1000) });

test("fps and kbit/s over the last two seconds", () => {
  const s = new StreamStats(0);
  for (let k = 0; k < 100; k++) {
    s.bytes(10, 1000 + 40 * k);
    s.frame(frame(k, 40 * k), 1000 + 40 * k);
  }
  const { fps, kbps } = s.summary(4990); // the window holds frames 50..=99
  assert.equal(fps, 25);
  assert.equal(kbps, (10 * 8 * 25) / 1000); // 2 kbit/s
});

test("latency is the lag behind the stream's clock above the smallest lag seen", () => {
  const s = new StreamStats(0);
  s.frame(frame(0, 0), 500); // lag 500: the baseline
  s.frame(frame(1, 40), 560); // lag 520
  assert.equal(s.summary(600).latency, 20);
  s.frame(frame(2, 80), 570); // lag 490: a new baseline
  assert.equal(s.summary(600).latency, 0);
  s.frame(frame(3, 120), 20700); // a clock that restarted far behind: the baseline restarts
  assert.equal(s.summary(20700).latency, 0);
  const images = new StreamStats(0);
  images.frame({ number: 5, time: null }, 10);
  assert.equal(images.summary(10).latency, null);
});

test("drops: numbers that skip, and packets that could not be used", () => {
  const s = new StreamStats(0);
  [0, 1, 2, 6, 7].forEach((n) => s.frame(frame(n, 40 * n), 40 * n));
  s.lost(2);
  assert.equal(s.summary(400).drops, 3 + 2);
});

test("the back-off doubles from 0.5 s to 30 s with ±25 % jitter", () => {
  assert.equal(reconnectDelay(0, 0.5), FIRST_DELAY_MS);
  assert.equal(reconnectDelay(3, 0.5), 4000);
  assert.equal(reconnectDelay(10, 0.5), MAX_DELAY_MS);
  assert.equal(reconnectDelay(1000, 0.5), MAX_DELAY_MS);
  assert.equal(reconnectDelay(0, 0), 375);
  assert.ok(reconnectDelay(0, 0.999) < 625);
});
