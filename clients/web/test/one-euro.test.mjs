// The One Euro filter (js/one-euro.js) against its definition (Casiez et al. 2012).
import { test } from "node:test";
import assert from "node:assert/strict";
import { OneEuroBank, OneEuroFilter, smoothingFactor } from "../js/one-euro.js";

/** A deterministic noise in −1..1 (a linear congruential generator). */
function noise(seed = 1) {
  let s = seed;
  return () => {
    s = (s * 1103515245 + 12345) % 2147483648;
    return (s / 2147483648) * 2 - 1;
  };
}

test("the smoothing factor is a first-order low-pass's", () => {
  const tau = 1 / (2 * Math.PI * 1);
  assert.ok(Math.abs(smoothingFactor(0.04, 1) - 1 / (1 + tau / 0.04)) < 1e-12);
  assert.equal(smoothingFactor(0, 1), 0);
});

test("the first sample passes, a constant stays, a sample at the same time changes nothing", () => {
  const f = new OneEuroFilter({ minCutoff: 1, beta: 0.5 });
  assert.equal(f.filter(7, 0), 7);
  assert.equal(f.filter(7, 0.04), 7);
  assert.equal(f.filter(100, 0.04), 7);
  f.reset();
  assert.equal(f.filter(3, 1), 3);
});

test("with beta 0 it is a low-pass at min cutoff: one step by hand", () => {
  const f = new OneEuroFilter({ minCutoff: 2, beta: 0 });
  f.filter(0, 0);
  const a = smoothingFactor(0.04, 2);
  assert.ok(Math.abs(f.filter(10, 0.04) - a * 10) < 1e-12);
});

test("jitter on a still signal shrinks; a fast move lags less when beta rises", () => {
  const rand = noise(7);
  const still = new OneEuroFilter({ minCutoff: 1, beta: 1 });
  let rawSq = 0;
  let outSq = 0;
  for (let i = 0; i < 250; i++) {
    const x = 0.01 * rand();
    const y = still.filter(x, i / 25);
    if (i > 25) {
      rawSq += x * x;
      outSq += y * y;
    }
  }
  assert.ok(Math.sqrt(outSq / rawSq) < 0.5, `jitter ratio ${Math.sqrt(outSq / rawSq)}`);
  // A ramp of 1 unit per second: the lag (ramp − output) after a second, for two betas.
  const lag = (beta) => {
    const f = new OneEuroFilter({ minCutoff: 1, beta });
    let y = 0;
    for (let i = 0; i <= 25; i++) y = f.filter(i / 25, i / 25);
    return 1 - y;
  };
  assert.ok(lag(5) < lag(0) / 2, `lag ${lag(5)} with beta 5, ${lag(0)} with 0`);
  assert.ok(lag(0) > 0.1);
});

test("a bank keeps a filter per channel and takes new parameters without a jump", () => {
  const bank = new OneEuroBank({ minCutoff: 1, beta: 0 });
  bank.filter(3, 0, 0);
  bank.filter(4, 100, 0);
  const a = bank.filter(3, 1, 0.04);
  assert.ok(a > 0 && a < 1);
  assert.equal(bank.filter(4, 100, 0.04), 100);
  bank.set({ minCutoff: 5 });
  assert.equal(bank.filters.get(3).minCutoff, 5);
  assert.equal(bank.filter(3, a, 0.08), a);
  bank.reset();
  assert.equal(bank.filter(3, 9, 1), 9);
});
