// Landmarks → FAPs (js/face-fap.js) on a synthetic face: 478 landmarks whose feature points sit
// where a face has them, in a head frame of known axes, seen by a camera through a known pose.
// Moving a feature point by a known share of its FAPU, or turning the head by known angles, must
// give those FAP values back.
import { test } from "node:test";
import assert from "node:assert/strict";
import {
  FEATURE_POINTS, MEASURED, RIGID, StillWindow, clampFaps, fitSimilarity, makeNeutral,
  measureFaps, rotationYxz, toFaceSpace,
} from "../js/face-fap.js";

const W = 640;
const H = 480;

/** The part of GET /api/faps this module reads: unit, positive direction and limit. */
const TABLE = [
  [3, "MNS", "down", 7440], [4, "MNS", "down", 1116], [5, "MNS", "up", 3720],
  [6, "MW", "left", 1116], [7, "MW", "right", 1116], [8, "MNS", "down", 1116],
  [9, "MNS", "down", 1116], [10, "MNS", "up", 3720], [11, "MNS", "up", 3720],
  [12, "MNS", "up", 1116], [13, "MNS", "up", 1116], [19, "IRISD", "down", 1860],
  [20, "IRISD", "down", 1860], [21, "IRISD", "up", 1860], [22, "IRISD", "up", 1860],
  [23, "AU", "left", 238080], [24, "AU", "left", 238080], [25, "AU", "down", 238080],
  [26, "AU", "down", 238080], [31, "ENS", "up", 3720], [32, "ENS", "up", 3720],
  [33, "ENS", "up", 3720], [34, "ENS", "up", 3720], [35, "ENS", "up", 3720],
  [36, "ENS", "up", 3720], [37, "ES", "right", 1860], [38, "ES", "left", 1860],
  [41, "ENS", "up", 3720], [42, "ENS", "up", 3720], [48, "AU", "down", 316200],
  [49, "AU", "left", 316200], [50, "AU", "right", 316200], [51, "MNS", "down", 3720],
  [52, "MNS", "up", 3720], [53, "MW", "left", 3720], [54, "MW", "right", 3720],
  [55, "MNS", "down", 3720], [56, "MNS", "down", 3720], [57, "MNS", "up", 3720],
  [58, "MNS", "up", 3720], [59, "MNS", "up", 3720], [60, "MNS", "up", 3720],
  [61, "ENS", "left", 1860], [62, "ENS", "right", 1860], [63, "ENS", "up", 1860],
].map(([fap, unit, positive, limit]) => ({ fap, unit, positive, limit }));

/** Where the feature points are on the synthetic head, in its frame (x left, y up, z forward). */
const HEAD = {
  "3.11": [45, 0, 0], "3.12": [-45, 0, 0], "3.7": [15, 0, 2], "3.8": [-15, 0, 2],
  "3.5": [30, 0, 4], "3.6": [-30, 0, 4], "3.1": [30, 6, 4], "3.2": [-30, 6, 4],
  "3.3": [30, -5, 4], "3.4": [-30, -5, 4],
  "4.1": [12, 22, 6], "4.2": [-12, 22, 6], "4.3": [30, 26, 5], "4.4": [-30, 26, 5],
  "4.5": [46, 22, 0], "4.6": [-46, 22, 0], "5.3": [35, -25, 5], "5.4": [-35, -25, 5],
  "9.1": [12, -45, 18], "9.2": [-12, -45, 18], "9.3": [0, -40, 30], "9.15": [0, -50, 20],
  "2.2": [0, -70, 16], "2.3": [0, -72, 16], "2.4": [22, -71, 10], "2.5": [-22, -71, 10],
  "2.6": [11, -70, 14], "2.7": [-11, -70, 14], "2.8": [11, -72, 14], "2.9": [-11, -72, 14],
  "8.1": [0, -64, 20], "8.2": [0, -80, 18], "8.3": [25, -71, 9], "8.4": [-25, -71, 9],
  "8.5": [12, -65, 18], "8.6": [-12, -65, 18], "8.7": [12, -78, 16], "8.8": [-12, -78, 16],
  "2.1": [0, -110, 0],
};
const FOREHEAD = [0, 60, 0]; // landmark 10, at the chin's depth: the head's y axis is its frame's

/** The synthetic face's 478 landmarks in its head frame (3 numbers each). */
function headLandmarks() {
  const p = new Float64Array(478 * 3);
  let s = 12345;
  const rand = () => ((s = (s * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1;
  for (let i = 0; i < 478; i++) {
    // Elsewhere: points on an ellipsoid around the face (the rigid fit's other points among them).
    const [u, v] = [rand() * Math.PI * 0.6, rand() * Math.PI * 0.45];
    p.set([70 * Math.sin(u) * Math.cos(v), 90 * Math.sin(v) - 20, 40 * Math.cos(u) * Math.cos(v)],
      3 * i);
  }
  for (const [fp, xyz] of Object.entries(HEAD)) p.set(xyz, 3 * FEATURE_POINTS[fp]);
  p.set(FOREHEAD, 3 * 10);
  return p;
}

/**
 * MediaPipe's landmarks (normalised image coordinates) of head-frame points seen with the head
 * turned by `R`, scaled by `s` (pixels per unit) and placed at `at` (pixels, face space).
 */
function seen(head, { R = rotationYxz({}), s = 1.5, at = [320, -240, 0] } = {}) {
  const out = [];
  for (let i = 0; i < head.length / 3; i++) {
    const v = [head[3 * i], head[3 * i + 1], head[3 * i + 2]];
    const r = R.map((row) => s * (row[0] * v[0] + row[1] * v[1] + row[2] * v[2]));
    const [X, Y, Z] = [r[0] + at[0], r[1] + at[1], r[2] + at[2]];
    out.push({ x: X / W, y: -Y / H, z: -Z / W });
  }
  return out;
}

/** Row-major 3×3 product. */
const matMul = (a, b) => a.map((row) => [0, 1, 2].map((j) =>
  row[0] * b[0][j] + row[1] * b[1][j] + row[2] * b[2][j]));

/** The neutral face seen with a slight tilt of its own (its frame is still found). */
const NEUTRAL_POSE = { R: rotationYxz({ yaw: 0.05, pitch: -0.04, roll: 0.03 }), s: 1.5 };
const neutralHead = headLandmarks();
const neutral = makeNeutral(toFaceSpace(seen(neutralHead, NEUTRAL_POSE), W, H));

const measure = (head, pose) =>
  measureFaps(neutral, toFaceSpace(seen(head, pose), W, H), TABLE).values;

/** The head frame points with feature point `fp` moved by `d` (head units). */
function moved(moves) {
  const p = Float64Array.from(neutralHead);
  for (const [fp, d] of moves) {
    const i = 3 * FEATURE_POINTS[fp];
    for (let k = 0; k < 3; k++) p[i + k] += d[k];
  }
  return p;
}

test("the image's right is the face's own left: MediaPipe's 263 and 291 are the left's", () => {
  const lm = seen(neutralHead);
  assert.ok(lm[263].x > lm[33].x && lm[291].x > lm[61].x && lm[473].x > lm[468].x);
  assert.ok(lm[10].y < lm[152].y, "the forehead is above the chin in the image");
});

test("the FAPU come from the neutral face by fap-codec's rules, in its own pixels", () => {
  const s = NEUTRAL_POSE.s;
  const near = (a, b) => Math.abs(a - b) < 1e-9;
  assert.ok(near(neutral.fapu0.IRISD0, 11 * s), `IRISD0 ${neutral.fapu0.IRISD0}`); // 3.1 − 3.3
  assert.ok(near(neutral.fapu0.ES0, 60 * s)); // 3.5 − 3.6
  assert.ok(near(neutral.fapu0.ENS0, 50 * s)); // 3.5 − 9.15
  assert.ok(near(neutral.fapu0.MNS0, 20 * s)); // 9.15 − 2.2
  assert.ok(near(neutral.fapu0.MW0, 50 * s)); // 8.3 − 8.4
});

test("the neutral face, anywhere in the image, at any size and turn, gives the head's turn only",
  () => {
    const zero = measure(neutralHead, NEUTRAL_POSE);
    for (const n of MEASURED) assert.ok(Math.abs(zero[n]) < 1e-6, `FAP${n} = ${zero[n]}`);
    // Turned from the neutral pose by known angles in the head's own frame (R = R_neutral ·
    // R_turn), further off and bigger.
    const turn = { yaw: 0.2, pitch: -0.15, roll: 0.1 };
    const R = matMul(NEUTRAL_POSE.R, rotationYxz(turn));
    const v = measure(neutralHead, { R, s: 2.1, at: [250, -200, 30] });
    assert.ok(Math.abs(v[48] - turn.pitch * 1e5) < 1, `FAP48 ${v[48]}`);
    assert.ok(Math.abs(v[49] - turn.yaw * 1e5) < 1, `FAP49 ${v[49]}`);
    assert.ok(Math.abs(v[50] - turn.roll * 1e5) < 1, `FAP50 ${v[50]}`);
    for (const n of MEASURED.filter((f) => f < 48 || f > 50)) {
      assert.ok(Math.abs(v[n]) < 1e-6, `FAP${n} = ${v[n]} on a turned neutral face`);
    }
  });

test("the standard's directions: pitch down, yaw to the face's left, roll to its right", () => {
  // Pitch down: the nose tip goes down in the image; yaw left: it goes to the image's right;
  // roll right: the forehead goes to the image's left (the face's right).
  const lm = (turn) => seen(neutralHead, { R: rotationYxz(turn) });
  const base = lm({});
  assert.ok(lm({ pitch: 0.2 })[4].y > base[4].y);
  assert.ok(lm({ yaw: 0.2 })[4].x > base[4].x);
  assert.ok(lm({ roll: 0.2 })[10].x < base[10].x);
});

test("each feature point's move is its FAPs' value in FAPU, whatever the head does", () => {
  const { MNS0: mns, MW0: mw, IRISD0: irisd, ENS0: ens, ES0: es } = neutral.fapu0;
  const s = NEUTRAL_POSE.s; // FAPU0 are in pixels; the moves are in head units
  const fapu = (u0) => u0 / s / 1024; // head units per FAP unit
  const head = moved([
    ["8.3", [50 * fapu(mw), 100 * fapu(mns), 0]], // left outer corner: out 50, up 100
    ["8.4", [-30 * fapu(mw), 0, 0]], // right outer corner: out (to the right) 30
    ["2.1", [0, -200 * fapu(mns), 0]], // the jaw down 200
    ["3.1", [0, -300 * fapu(irisd), 0]], // left upper eyelid down 300
    ["3.4", [0, 80 * fapu(irisd), 0]], // right lower eyelid up 80
    ["4.2", [40 * fapu(es), 120 * fapu(ens), 0]], // right inner brow up 120, to the left 40
    ["5.3", [0, 60 * fapu(ens), 0]], // left cheek up 60
    ["9.3", [0, 25 * fapu(ens), 0]], // nose tip up 25
  ]);
  const R = matMul(NEUTRAL_POSE.R, rotationYxz({ yaw: -0.1, pitch: 0.12, roll: -0.05 }));
  const v = measure(head, { R, s: 1.2, at: [300, -260, -10] });
  const expect = { 53: 50, 59: 100, 54: 30, 60: 0, 3: 200, 19: 300, 22: 80, 21: 0, 32: 120, 38: 40,
    31: 0, 41: 60, 63: 25, 12: 0, 4: 0 };
  for (const [n, want] of Object.entries(expect)) {
    assert.ok(Math.abs(v[n] - want) < 1e-6, `FAP${n} = ${v[n]}, expected ${want}`);
  }
  assert.ok(Math.abs(v[49] + 0.1e5) < 1 && Math.abs(v[48] - 0.12e5) < 1);
});

test("gaze: an iris moved in its eye is the eyeball's turn, in AU", () => {
  const r = (12 / 63) * neutral.fapu0.ES0 / NEUTRAL_POSE.s; // the eyeball's radius, head units
  const head = moved([
    ["3.5", [r * Math.sin(0.1), 0, 0]], // left eye looks to the face's left by 0.1 rad
    ["3.6", [0, -r * Math.sin(0.05), 0]], // right eye looks down by 0.05 rad
  ]);
  const v = measure(head, NEUTRAL_POSE);
  assert.ok(Math.abs(v[23] - 10000) < 1e-3, `FAP23 ${v[23]}`);
  assert.ok(Math.abs(v[26] - 5000) < 1e-3, `FAP26 ${v[26]}`);
  assert.ok(Math.abs(v[24]) < 1e-6 && Math.abs(v[25]) < 1e-6);
});

test("values are whole, within the server's limits, unidirectional FAPs not below 0", () => {
  const values = [];
  values[3] = -40.4;
  values[12] = 20000;
  values[13] = -33.5;
  values[48] = 1e9;
  values[41] = -2;
  values[53] = NaN;
  const got = new Map(clampFaps(values, TABLE));
  assert.deepEqual([...got], [[3, 0], [12, 1116], [13, -33], [41, 0], [48, 316200]]);
});

test("the rigid fit recovers a similarity exactly", () => {
  const from = toFaceSpace(seen(neutralHead), W, H);
  const R0 = rotationYxz({ yaw: 0.3, pitch: 0.2, roll: -0.4 });
  const to = new Float64Array(from.length);
  for (let i = 0; i < from.length / 3; i++) {
    const v = [from[3 * i], from[3 * i + 1], from[3 * i + 2]];
    to.set(R0.map((row) => 0.7 * (row[0] * v[0] + row[1] * v[1] + row[2] * v[2]) + 5), 3 * i);
  }
  const { R, s, t } = fitSimilarity(from, to, RIGID);
  assert.ok(Math.abs(s - 0.7) < 1e-9);
  for (let i = 0; i < 3; i++) {
    assert.ok(Math.abs(t[i] - 5) < 1e-6);
    for (let j = 0; j < 3; j++) assert.ok(Math.abs(R[i][j] - R0[i][j]) < 1e-9);
  }
});

test("the neutral face is the first still second; motion or too few frames is not", () => {
  const base = toFaceSpace(seen(neutralHead), W, H);
  let s = 99;
  const rand = () => ((s = (s * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1;
  const jitter = (amount) => base.map((v) => v + amount * rand());
  const still = new StillWindow();
  // Half a second of a moving face (the eye separation is 135 px: 8 px of jitter is 0.06).
  for (let i = 0; i < 15; i++) assert.equal(still.push(i / 30, jitter(8)), null);
  let found = null;
  let at = null;
  for (let i = 15; i < 90 && !found; i++) {
    found = still.push(i / 30, jitter(0.5));
    at = i / 30;
  }
  assert.ok(found, `no still second found (motion ${still.motion})`);
  assert.ok(at >= 1.4 && at < 1.6, `found at ${at} s`);
  const err = Math.max(...found.map((v, k) => Math.abs(v - base[k])));
  assert.ok(err < 0.5, `the mean is the face: ${err}`);
  assert.equal(still.push(3, jitter(20)), found, "once found, it stays");
  // Four frames a second: a second holds five, just enough; three a second never is.
  const sparse = new StillWindow();
  for (let i = 0; i < 4; i++) assert.equal(sparse.push(i / 4, base), null, "too few frames");
  assert.ok(sparse.push(1, base), "five frames over a second");
  const sparser = new StillWindow();
  for (let i = 0; i < 10; i++) assert.equal(sparser.push(i / 3, base), null, "too few frames");
});
