// How long the page waits before reconnecting: exponential back-off from 0.5 s, doubling per
// failed attempt up to 30 s, with ±25 % jitter so that many viewers of a restarted server do not
// all come back in the same instant. The attempt count restarts when a `room` message arrives.

export const FIRST_DELAY_MS = 500;
export const MAX_DELAY_MS = 30000;

/** The wait before attempt `attempt` (0 for the first reconnection); `random` in [0, 1). */
export function reconnectDelay(attempt, random = Math.random()) {
  const base = Math.min(MAX_DELAY_MS, FIRST_DELAY_MS * 2 ** Math.min(attempt, 16));
  return base * (0.75 + 0.5 * random);
}
