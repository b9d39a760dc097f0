// Face landmarks → MPEG-4 FAPs, by the standard's definitions (docs/capture.md, "The webcam
// (MediaPipe face mesh)"). Pure: no page, no tracker; the studio's camera feeds it MediaPipe face
// mesh's landmarks (468, or 478 with the irises) and the FAP table of GET /api/faps.
//
// Coordinates: "face space" is the camera's, turned to the standard's axes: x to the face's own
// left (the image's right: the image is not mirrored), y up, z towards the camera, in pixels (a
// landmark's z is in the image width's units, as its x). The neutral face sets the head's own
// frame (x from the right eye's outer corner to the left one's, y from the chin to the forehead);
// each frame is fitted onto the neutral face by a rigid motion and a scale (Horn's quaternion
// method, the closed form of Kabsch's) on points an expression does not move, so that what is
// left is the face's own motion, measured in the head's frame and the neutral face's FAPU.

/** The MediaPipe landmark of each MPEG-4 feature point used (L/R: the face's own left/right). */
export const FEATURE_POINTS = {
  "2.1": 152, // chin, bottom
  "2.2": 13, // inner upper lip, middle
  "2.3": 14, // inner lower lip, middle
  "2.4": 308, // inner lip corner L
  "2.5": 78, // inner lip corner R
  "2.6": 311, // inner upper lip, midpoint L
  "2.7": 81, // inner upper lip, midpoint R
  "2.8": 402, // inner lower lip, midpoint L
  "2.9": 178, // inner lower lip, midpoint R
  "3.1": 386, // upper eyelid L, middle
  "3.2": 159, // upper eyelid R
  "3.3": 374, // lower eyelid L
  "3.4": 145, // lower eyelid R
  "3.5": 473, // pupil L (iris centre; 478-point model)
  "3.6": 468, // pupil R
  "3.7": 362, // eye L, inner corner
  "3.11": 263, // eye L, outer corner
  "3.8": 133, // eye R, inner corner
  "3.12": 33, // eye R, outer corner
  "4.1": 336, // brow L, inner
  "4.2": 107, // brow R, inner
  "4.3": 334, // brow L, middle
  "4.4": 105, // brow R, middle
  "4.5": 300, // brow L, outer
  "4.6": 70, // brow R, outer
  "5.3": 330, // cheek L, below the eye
  "5.4": 101, // cheek R
  "8.1": 0, // outer upper lip, middle
  "8.2": 17, // outer lower lip, middle
  "8.3": 291, // outer lip corner L
  "8.4": 61, // outer lip corner R
  "8.5": 269, // outer upper lip, midpoint L
  "8.6": 39, // outer upper lip, midpoint R
  "8.7": 405, // outer lower lip, midpoint L
  "8.8": 181, // outer lower lip, midpoint R
  "9.1": 327, // nostril L
  "9.2": 98, // nostril R
  "9.3": 4, // nose tip
  "9.15": 2, // nose base (below the tip)
};

/** Landmarks no expression moves (forehead, nose bridge, eye corners, temples): the rigid fit's. */
export const RIGID = [10, 151, 9, 8, 168, 6, 197, 195, 33, 133, 362, 263, 127, 356, 234, 454,
  21, 251, 54, 284, 103, 332];

/** Each measured low-level FAP's feature point (the standard's, as in fap-codec's table). */
export const FAP_POINTS = {
  3: "2.1", 4: "2.2", 5: "2.3", 6: "2.4", 7: "2.5", 8: "2.6", 9: "2.7", 10: "2.8", 11: "2.9",
  12: "2.4", 13: "2.5", 19: "3.1", 20: "3.2", 21: "3.3", 22: "3.4",
  31: "4.1", 32: "4.2", 33: "4.3", 34: "4.4", 35: "4.5", 36: "4.6", 37: "4.1", 38: "4.2",
  41: "5.3", 42: "5.4",
  51: "8.1", 52: "8.2", 53: "8.3", 54: "8.4", 55: "8.5", 56: "8.6", 57: "8.7", 58: "8.8",
  59: "8.3", 60: "8.4", 61: "9.1", 62: "9.2", 63: "9.3",
};

/** The FAPs this module measures: the displacements above, gaze (23–26), the head (48–50). */
export const MEASURED = [...Object.keys(FAP_POINTS).map(Number), 23, 24, 25, 26, 48, 49, 50]
  .sort((a, b) => a - b);

/** Unidirectional FAPs (the table's U): a negative displacement is sent as 0. */
const UNIDIRECTIONAL = new Set([3, 14, 41, 42, 47]);

/** Unit vectors of the table's positive directions, in the head's frame. */
const DIRECTIONS = {
  up: [0, 1, 0], down: [0, -1, 0], left: [1, 0, 0], right: [-1, 0, 0], forward: [0, 0, 1],
};

/** An eyeball's radius over the eye separation ES0 (12 mm over 63 mm, an adult's). */
const EYEBALL_RADIUS_ES0 = 12 / 63;

/** Angular unit: 1e-5 rad. */
const AU_PER_RAD = 1e5;

/**
 * MediaPipe's landmarks (`[{x, y, z}]`, normalised to the image) in face space for an image of
 * `width` × `height` pixels: a Float64Array of 3 numbers per landmark.
 */
export function toFaceSpace(landmarks, width, height) {
  const out = new Float64Array(landmarks.length * 3);
  landmarks.forEach((p, i) => {
    out[3 * i] = p.x * width;
    out[3 * i + 1] = -p.y * height;
    out[3 * i + 2] = -p.z * width;
  });
  return out;
}

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
  a[0] * b[1] - a[1] * b[0]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const unit = (a) => scale(a, 1 / norm(a));
const point = (p, i) => [p[3 * i], p[3 * i + 1], p[3 * i + 2]];
/** Row-major 3×3 times a vector, and its transpose times a vector. */
const mul = (m, v) => [dot(m[0], v), dot(m[1], v), dot(m[2], v)];
const mulT = (m, v) => [
  m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
  m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
  m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
];
const matMul = (a, b) => a.map((row) => [0, 1, 2].map((j) =>
  row[0] * b[0][j] + row[1] * b[1][j] + row[2] * b[2][j]));
const transpose = (m) => [0, 1, 2].map((i) => [m[0][i], m[1][i], m[2][i]]);

/** The eigenvector of the largest eigenvalue of a symmetric 4×4 matrix (cyclic Jacobi). */
function topEigenvector(a) {
  const m = a.map((r) => r.slice());
  const v = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
  for (let sweep = 0; sweep < 50; sweep++) {
    let off = 0;
    for (let p = 0; p < 4; p++) for (let q = p + 1; q < 4; q++) off += m[p][q] * m[p][q];
    if (off < 1e-30) break;
    for (let p = 0; p < 4; p++) {
      for (let q = p + 1; q < 4; q++) {
        if (Math.abs(m[p][q]) < 1e-300) continue;
        const theta = (m[q][q] - m[p][p]) / (2 * m[p][q]);
        const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
        const c = 1 / Math.sqrt(t * t + 1);
        const s = t * c;
        for (let k = 0; k < 4; k++) {
          const mkp = m[k][p];
          const mkq = m[k][q];
          m[k][p] = c * mkp - s * mkq;
          m[k][q] = s * mkp + c * mkq;
        }
        for (let k = 0; k < 4; k++) {
          const mpk = m[p][k];
          const mqk = m[q][k];
          m[p][k] = c * mpk - s * mqk;
          m[q][k] = s * mpk + c * mqk;
        }
        for (let k = 0; k < 4; k++) {
          const vkp = v[k][p];
          const vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  let best = 0;
  for (let i = 1; i < 4; i++) if (m[i][i] > m[best][best]) best = i;
  return [v[0][best], v[1][best], v[2][best], v[3][best]];
}

/**
 * The similarity that best carries the points `from` onto `to` (indices `which` of both):
 * `to ≈ s·R·from + t`, least squares (Horn 1987). Returns `{R, s, t}`, R row-major.
 */
export function fitSimilarity(from, to, which) {
  const n = which.length;
  let cf = [0, 0, 0];
  let ct = [0, 0, 0];
  for (const i of which) {
    cf = [cf[0] + from[3 * i], cf[1] + from[3 * i + 1], cf[2] + from[3 * i + 2]];
    ct = [ct[0] + to[3 * i], ct[1] + to[3 * i + 1], ct[2] + to[3 * i + 2]];
  }
  cf = scale(cf, 1 / n);
  ct = scale(ct, 1 / n);
  const S = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
  let sf = 0;
  let st = 0;
  for (const i of which) {
    const a = sub(point(from, i), cf);
    const b = sub(point(to, i), ct);
    sf += dot(a, a);
    st += dot(b, b);
    for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) S[r][c] += a[r] * b[c];
  }
  const [[xx, xy, xz], [yx, yy, yz], [zx, zy, zz]] = S;
  const q = topEigenvector([
    [xx + yy + zz, yz - zy, zx - xz, xy - yx],
    [yz - zy, xx - yy - zz, xy + yx, zx + xz],
    [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
    [xy - yx, zx + xz, yz + zy, -xx - yy + zz],
  ]);
  const [w, x, y, z] = q;
  const R = [
    [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
    [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
    [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
  ];
  const s = Math.sqrt(st / sf);
  const t = sub(ct, scale(mul(R, cf), s));
  return { R, s, t };
}

/**
 * Yaw, pitch and roll (radians) of a rotation in the head's frame, R = Ry(yaw) Rx(pitch) Rz(roll):
 * each positive turn is right-handed about its axis (x to the face's left, y up, z forward), so
 * pitch > 0 looks down (FAP48), yaw > 0 turns to the face's left (FAP49), roll > 0 tilts the
 * top of the head to the face's right (FAP50).
 */
export function eulerYxz(R) {
  const pitch = Math.asin(Math.max(-1, Math.min(1, -R[1][2])));
  return { yaw: Math.atan2(R[0][2], R[2][2]), pitch, roll: Math.atan2(R[1][0], R[1][1]) };
}

/** The rotation Ry(yaw)·Rx(pitch)·Rz(roll) (for tests and synthetic faces). */
export function rotationYxz({ yaw = 0, pitch = 0, roll = 0 }) {
  const [ca, sa, cb, sb, cc, sc] = [Math.cos(yaw), Math.sin(yaw), Math.cos(pitch),
    Math.sin(pitch), Math.cos(roll), Math.sin(roll)];
  const Ry = [[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]];
  const Rx = [[1, 0, 0], [0, cb, -sb], [0, sb, cb]];
  const Rz = [[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]];
  return matMul(matMul(Ry, Rx), Rz);
}

/** Whether a landmark set has the irises (the 478-point model). */
const hasIrises = (points) => points.length >= 478 * 3;

/** Feature point `fp` of `points` (head frame or face space); pupils fall back to eye centres. */
function fpOf(points, fp) {
  if ((fp === "3.5" || fp === "3.6") && !hasIrises(points)) {
    const [a, b] = fp === "3.5" ? ["3.7", "3.11"] : ["3.8", "3.12"];
    return scale([0, 1, 2].map((k) => points[3 * FEATURE_POINTS[a] + k]
      + points[3 * FEATURE_POINTS[b] + k]), 0.5);
  }
  return point(points, FEATURE_POINTS[fp]);
}

/**
 * The neutral face from its landmarks in face space: the head's frame (`axes`, rows x, y, z in
 * face space; `origin`), the landmarks in that frame (`head`), and the FAPU0 distances.
 */
export function makeNeutral(points) {
  const eyeL = fpOf(points, "3.11");
  const eyeR = fpOf(points, "3.12");
  const x = unit(sub(eyeL, eyeR));
  const up = sub(point(points, 10), point(points, 152));
  const y = unit(sub(up, scale(x, dot(up, x))));
  const z = cross(x, y);
  const axes = [x, y, z];
  const origin = scale([0, 1, 2].map((k) => eyeL[k] + eyeR[k]), 0.5);
  const head = new Float64Array(points.length);
  for (let i = 0; i < points.length / 3; i++) {
    const p = mul(axes, sub(point(points, i), origin));
    head.set(p, 3 * i);
  }
  const fp = (name) => fpOf(head, name);
  const fapu0 = {
    IRISD0: fp("3.1")[1] - fp("3.3")[1],
    ES0: fp("3.5")[0] - fp("3.6")[0],
    ENS0: fp("3.5")[1] - fp("9.15")[1],
    MNS0: fp("9.15")[1] - fp("2.2")[1],
    MW0: fp("8.3")[0] - fp("8.4")[0],
  };
  for (const [k, v] of Object.entries(fapu0)) {
    if (!(v > 0)) throw new Error(`the neutral face's ${k} is ${v}: not a frontal face`);
  }
  return { space: Float64Array.from(points), head, axes, origin, fapu0 };
}

/**
 * A frame's landmarks (face space) in the neutral head's frame, and the head's rotation from
 * neutral: `{head, rotation: {yaw, pitch, roll}, scale}`.
 */
export function toHeadFrame(neutral, points) {
  // The neutral face space → this frame's face space: points ≈ s·R·neutral + t.
  const { R, s, t } = fitSimilarity(neutral.space, points, RIGID);
  const head = new Float64Array(points.length);
  for (let i = 0; i < points.length / 3; i++) {
    const back = scale(mulT(R, sub(point(points, i), t)), 1 / s); // into neutral face space
    head.set(mul(neutral.axes, sub(back, neutral.origin)), 3 * i);
  }
  // The same rotation seen in the head's frame: A·R·Aᵀ (A's rows are the head's axes).
  const rotation = eulerYxz(matMul(matMul(neutral.axes, R), transpose(neutral.axes)));
  return { head, rotation, scale: s };
}

/** The unit of a FAP in the neutral face, per FAP value (FAPU = FAPU0 / 1024). */
const fapuOf = (neutral, unitName) => neutral.fapu0[`${unitName}0`] / 1024;

/**
 * The FAPs of a frame's landmarks (face space), as real numbers (not yet rounded, filtered or
 * clamped), indexed by FAP number (`values[n]`, undefined where not measured). `table` is GET
 * /api/faps's `faps` (unit and positive direction of each).
 */
export function measureFaps(neutral, points, table) {
  const { head, rotation } = toHeadFrame(neutral, points);
  const values = [];
  const byNumber = new Map(table.map((f) => [f.fap, f]));
  for (const [n, fp] of Object.entries(FAP_POINTS)) {
    const info = byNumber.get(Number(n));
    const dir = info && DIRECTIONS[info.positive];
    if (!dir) continue;
    const d = sub(fpOf(head, fp), fpOf(neutral.head, fp));
    values[n] = dot(d, dir) / fapuOf(neutral, info.unit);
  }
  values[48] = rotation.pitch * AU_PER_RAD;
  values[49] = rotation.yaw * AU_PER_RAD;
  values[50] = rotation.roll * AU_PER_RAD;
  if (hasIrises(points)) {
    // Gaze: the iris centre's move from its neutral place in its eye (the corners' midpoint), as
    // the turn of an eyeball of an adult's radius for this face's eye separation.
    const radius = EYEBALL_RADIUS_ES0 * neutral.fapu0.ES0;
    const angle = (v) => Math.asin(Math.max(-1, Math.min(1, v / radius))) * AU_PER_RAD;
    for (const [pupil, inner, outer, yawFap, pitchFap] of [["3.5", "3.7", "3.11", 23, 25],
      ["3.6", "3.8", "3.12", 24, 26]]) {
      const inEye = (p) => sub(fpOf(p, pupil), scale([0, 1, 2].map((k) => fpOf(p, inner)[k]
        + fpOf(p, outer)[k]), 0.5));
      const d = sub(inEye(head), inEye(neutral.head));
      values[yawFap] = angle(d[0]); // positive: to the face's left
      values[pitchFap] = angle(-d[1]); // positive: down
    }
  }
  return { values, rotation };
}

/**
 * Whole FAP values within what the server accepts (`limit` in the table), unidirectional FAPs
 * not below 0: a list of `[fap, value]` for every FAP measured.
 */
export function clampFaps(values, table) {
  const out = [];
  for (const f of table) {
    const v = values[f.fap];
    if (v === undefined || !Number.isFinite(v)) continue;
    const low = UNIDIRECTIONAL.has(f.fap) ? 0 : -f.limit;
    out.push([f.fap, Math.max(low, Math.min(f.limit, Math.round(v)))]);
  }
  return out;
}

/**
 * Finds the neutral face: the first window of `seconds` (1 s) in which no feature point moves
 * more than `threshold` (0.03) of the eye separation from the window's mean, with at least
 * `minFrames` (5) frames in it. `push(t, points)` returns the window's mean landmarks once it is
 * found (and from then on, the same), else null; `reset()` looks again.
 */
export class StillWindow {
  constructor({ seconds = 1, threshold = 0.03, minFrames = 5 } = {}) {
    Object.assign(this, { seconds, threshold, minFrames });
    this.reset();
  }

  reset() {
    this.frames = [];
    this.found = null;
    this.motion = null;
  }

  push(t, points) {
    if (this.found) return this.found;
    this.frames.push({ t, points });
    while (this.frames.length > 1 && t - this.frames[0].t > this.seconds) this.frames.shift();
    if (this.frames.length < this.minFrames || t - this.frames[0].t < this.seconds * 0.9) {
      return null;
    }
    const which = Object.values(FEATURE_POINTS).filter((i) => 3 * i < points.length);
    const mean = new Float64Array(points.length);
    for (const f of this.frames) for (let k = 0; k < mean.length; k++) mean[k] += f.points[k];
    for (let k = 0; k < mean.length; k++) mean[k] /= this.frames.length;
    const es = norm(sub(fpOf(mean, "3.11"), fpOf(mean, "3.12")));
    let worst = 0;
    for (const f of this.frames) {
      for (const i of which) worst = Math.max(worst, norm(sub(point(f.points, i), point(mean, i))));
    }
    this.motion = worst / es;
    if (this.motion > this.threshold) return null;
    this.found = mean;
    return mean;
  }
}
