// The deformation basis of docs/basis-format.md: read (§2, with §3's refusals) and applied to a
// FAP frame (§4) on the CPU, in f32 arithmetic rounded after every operation as the document
// writes it (Math.fround), in the same order as the engine's DeformationBasis::deform.

const f = Math.fround;

/** The translational FAPs: those that may have entries (§2.2). */
export function translational(n) {
  return n >= 4 && n <= 68 && !(n >= 23 && n <= 26) && n !== 29 && n !== 30 && n !== 47 && !(n >= 48 && n <= 50);
}

/** A basis that breaks §2 or §3, with the offset of the field. */
export class BasisError extends Error {
  constructor(offset, message) {
    super(`basis byte ${offset}: ${message}`);
    this.name = "BasisError";
    this.offset = offset;
  }
}

class Reader {
  constructor(bytes) {
    this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.pos = 0;
  }
  need(n, what) {
    if (this.pos + n > this.view.byteLength) throw new BasisError(this.pos, `expected ${what}, found the end`);
  }
  u8(what) {
    this.need(1, what);
    return this.view.getUint8(this.pos++);
  }
  u16(what) {
    this.need(2, what);
    const v = this.view.getUint16(this.pos, true);
    this.pos += 2;
    return v;
  }
  u32(what) {
    this.need(4, what);
    const v = this.view.getUint32(this.pos, true);
    this.pos += 4;
    return v;
  }
  f32(what) {
    this.need(4, what);
    const v = this.view.getFloat32(this.pos, true);
    if (!Number.isFinite(v)) throw new BasisError(this.pos, `expected a finite ${what}, found ${v}`);
    this.pos += 4;
    return v;
  }
  vec3(what) {
    return [this.f32(what), this.f32(what), this.f32(what)];
  }
  count(entryBytes, what) {
    const at = this.pos;
    const n = this.u32(`the count of ${what}`);
    if (n * entryBytes > this.view.byteLength - this.pos) {
      throw new BasisError(at, `${n} ${what} do not fit in the ${this.view.byteLength - this.pos} bytes left`);
    }
    return n;
  }
  position(P, what) {
    const at = this.pos;
    const i = this.u32(what);
    if (i >= P) throw new BasisError(at, `expected a position below ${P}, found ${i}`);
    return i;
  }
  positions(P, what) {
    const n = this.count(4, what);
    const out = new Uint32Array(n);
    for (let k = 0; k < n; k++) out[k] = this.position(P, what);
    return out;
  }
  flag(what, max = 1) {
    const at = this.pos;
    const v = this.u8(what);
    if (v > max) throw new BasisError(at, `expected ${what} 0..=${max}, found ${v}`);
    return v;
  }
}

/**
 * Reads a basis (Uint8Array). FAP n's entries are `fap[n] = {index: Uint32Array, delta:
 * Float32Array (3 per entry)}`; the rig sections are null where the model lacks them.
 */
export function parseBasis(bytes) {
  const r = new Reader(bytes);
  const magic = String.fromCharCode(r.u8("the magic"), r.u8("the magic"), r.u8("the magic"), r.u8("the magic"));
  if (magic !== "FCDB") throw new BasisError(0, `expected the magic FCDB, found ${JSON.stringify(magic)}`);
  const version = r.u16("the version");
  if (version !== 1) throw new BasisError(4, `expected version 1, found ${version}`);
  if (r.u16("the reserved field") !== 0) throw new BasisError(6, "expected the reserved field 0");
  const P = r.u32("the position count");
  if (P > 4000000) throw new BasisError(8, `expected at most 4000000 positions, found ${P}`);
  const fap = [null];
  for (let n = 1; n <= 68; n++) {
    const at = r.pos;
    const count = r.count(16, `FAP${n} entries`);
    if (count > 0 && !translational(n)) throw new BasisError(at, `FAP${n} is not translational but has ${count} entries`);
    const index = new Uint32Array(count);
    const delta = new Float32Array(3 * count);
    for (let k = 0; k < count; k++) {
      index[k] = r.position(P, `a position of FAP${n}`);
      for (let c = 0; c < 3; c++) delta[3 * k + c] = r.f32(`FAP${n} displacement`);
    }
    fap.push({ index, delta });
  }
  let jaw = null;
  if (r.flag("the jaw flag")) {
    jaw = { pivot: r.vec3("jaw pivot"), chin: r.vec3("jaw chin"), mns: r.f32("MNS"), positions: r.positions(P, "jaw positions") };
  }
  let head = null;
  const kind = r.flag("the head kind", 2);
  if (kind > 0) {
    const pivot = r.vec3("head pivot");
    head = { pivot, positions: kind === 2 ? r.positions(P, "head positions") : null };
  }
  const eyes = [0, 1].map(() =>
    r.flag("an eyeball flag") ? { centre: r.vec3("eyeball centre"), positions: r.positions(P, "eyeball positions") } : null,
  );
  const pupils = [0, 1].map(() => {
    if (!r.flag("a pupil flag")) return null;
    const at = r.pos;
    const r0 = r.f32("pupil r0");
    const g = r.f32("pupil g");
    const rmax = r.f32("pupil rmax");
    if (r0 < 0 || g < 0 || rmax < r0) throw new BasisError(at, `expected 0 ≤ r0 ≤ rmax and g ≥ 0, found ${r0}, ${g}, ${rmax}`);
    const n = r.count(12, "pupil entries");
    const index = new Uint32Array(n);
    const offset = new Float32Array(2 * n);
    for (let k = 0; k < n; k++) {
      index[k] = r.position(P, "a pupil position");
      offset[2 * k] = r.f32("pupil ox");
      offset[2 * k + 1] = r.f32("pupil oy");
    }
    return { r0, g, rmax, index, offset };
  });
  let tongue = null;
  if (r.flag("the tongue flag")) {
    tongue = {
      tip: r.position(P, "the tongue tip"),
      body: r.position(P, "the tongue body"),
      left: r.positions(P, "left tongue positions"),
      right: r.positions(P, "right tongue positions"),
    };
  }
  if (r.pos !== bytes.length) throw new BasisError(r.pos, `expected the end, found ${bytes.length - r.pos} more bytes`);
  lipWeights(fap);
  return { positions: P, fap, jaw, head, eyes, pupils, tongue };
}

/** The inner and outer lip FAPs that move the same part of the lips (the engine's `LIP_PAIRS`). */
export const LIP_PAIRS = [4, 5, 6, 7, 8, 9, 10, 11, 12, 13].map((n) => [n, n + 47]);

/** The axis a lip FAP shares along (§4.2): 0 for the stretches 6, 7, 53, 54, 1 for the others. */
export function lipAxis(n) {
  if (n === 6 || n === 7 || n === 53 || n === 54) return 0;
  if ((n >= 4 && n <= 13) || (n >= 51 && n <= 60)) return 1;
  return -1;
}

const length3 = (x, y, z) => f(Math.sqrt(f(f(f(x * x) + f(y * y)) + f(z * z))));

/**
 * §4.2's lip weights (the engine's `lip_weights`): for a lip FAP with entries, `fap[n].weight[k]`
 * is entry k's length over the FAP's longest, and `fap[n].anchor` the position of its (first)
 * longest entry; null and -1 otherwise.
 */
function lipWeights(fap) {
  for (let n = 1; n <= 68; n++) {
    fap[n].weight = null;
    fap[n].anchor = -1;
    if (lipAxis(n) < 0) continue;
    const { index, delta } = fap[n];
    const lengths = new Float32Array(index.length);
    let longest = 0;
    for (let k = 0; k < index.length; k++) {
      lengths[k] = length3(delta[3 * k], delta[3 * k + 1], delta[3 * k + 2]);
      if (lengths[k] > longest) {
        longest = lengths[k];
        fap[n].anchor = index[k];
      }
    }
    if (longest > 0) fap[n].weight = lengths.map((l) => f(l / longest));
    else fap[n].anchor = -1;
  }
}

/**
 * `E(i) / S(i)` per axis over the frame's active lip FAPs (§4.2), a Float32Array per axis, or
 * null for an axis with fewer than two of them. `active(n)`: the frame carries n, non-zero.
 */
function lipScale(basis, active, count) {
  const lips = [];
  for (let n = 1; n <= 68; n++) {
    if (active(n) && lipAxis(n) >= 0 && basis.fap[n].anchor >= 0) {
      lips.push([lipAxis(n), basis.fap[n].anchor, n]);
    }
  }
  lips.sort((a, b) => a[0] - b[0] || a[1] - b[1] || a[2] - b[2]);
  return [0, 1].map((axis) => {
    const group = lips.filter((l) => l[0] === axis);
    if (group.length < 2) return null;
    const sum = new Float32Array(count);
    const reach = new Float32Array(count);
    const most = new Float32Array(count);
    group.forEach(([, anchor, n], k) => {
      const { index, weight } = basis.fap[n];
      for (let j = 0; j < index.length; j++) {
        const i = index[j];
        if (i >= count) continue;
        sum[i] = sum[i] + weight[j];
        most[i] = Math.max(most[i], weight[j]);
      }
      if (k + 1 < group.length && group[k + 1][1] === anchor) return;
      for (const [, a, m] of group.slice(0, k + 1)) {
        if (a !== anchor) continue;
        for (const i of basis.fap[m].index) {
          if (i >= count) continue;
          reach[i] = reach[i] + most[i];
          most[i] = 0;
        }
      }
    });
    return sum.map((s, i) => (s > 0 ? f(Math.min(reach[i], 1) / s) : 1));
  });
}

// ---- §4.1 high-level FAPs: facecast's profiles (crates/peri-engine/src/deform/high_level.rs) ----

export const VISEME_PROFILES = [
  [],
  [[4, 60], [5, 60], [16, 30], [17, 30], [51, 40], [52, 40]],
  [[3, 80], [5, 120], [52, 100], [17, 20]],
  [[3, 150], [45, 100]],
  [[3, 150], [44, 150]],
  [[3, 200], [46, 150]],
  [[3, 120], [6, -100], [7, -100], [16, 150], [17, 150]],
  [[3, 60], [6, 80], [7, 80]],
  [[3, 150], [44, 120]],
  [[3, 150], [6, -80], [7, -80], [16, 100], [17, 100]],
  [[3, 500], [6, 50], [7, 50]],
  [[3, 300], [6, 120], [7, 120]],
  [[3, 200], [6, 150], [7, 150]],
  [[3, 400], [6, -150], [7, -150], [16, 100], [17, 100]],
  [[3, 200], [6, -250], [7, -250], [16, 200], [17, 200]],
];

export const EXPRESSION_PROFILES = [
  [],
  [[12, 120], [13, 120], [59, 120], [60, 120], [6, 100], [7, 100], [53, 100], [54, 100], [41, 80], [42, 80], [19, 20], [20, 20]],
  [[31, 100], [32, 100], [35, -50], [36, -50], [12, -80], [13, -80], [59, -80], [60, -80], [19, 80], [20, 80]],
  [[31, -120], [32, -120], [33, -60], [34, -60], [37, 80], [38, 80], [4, 40], [5, 40]],
  [[31, 150], [32, 150], [33, 150], [34, 150], [35, 150], [36, 150], [19, -100], [20, -100], [3, 150], [6, 80], [7, 80]],
  [[4, -80], [51, -80], [31, -60], [32, -60], [41, 60], [42, 60]],
  [[31, 250], [32, 250], [33, 250], [34, 250], [35, 250], [36, 250], [19, -150], [20, -150], [3, 350]],
];

const roundHalfAway = (x) => Math.sign(x) * Math.round(Math.abs(x));

/** The frame with FAP1 and FAP2 turned into low-level values: `{mask, values}` (by FAP number). */
export function effectiveFrame(frame) {
  const mask = frame.mask.slice();
  const values = frame.values.slice();
  if (!mask[1] && !mask[2]) return { mask, values };
  const add = new Float32Array(69);
  const touched = new Uint8Array(69);
  const apply = (profile, weight) => {
    for (const [n, v] of profile) {
      add[n] = f(add[n] + f(v * weight));
      touched[n] = 1;
    }
  };
  if (mask[1]) {
    const v = frame.viseme;
    const w = f(v.blend / 63);
    apply(VISEME_PROFILES[Math.min(v.select1, 14)], w);
    apply(VISEME_PROFILES[Math.min(v.select2, 14)], f(1 - w));
  }
  if (mask[2]) {
    const e = frame.expression;
    apply(EXPRESSION_PROFILES[Math.min(e.select1, 6)], f(e.intensity1 / 63));
    apply(EXPRESSION_PROFILES[Math.min(e.select2, 6)], f(e.intensity2 / 63));
  }
  mask[1] = mask[2] = 0;
  for (let n = 3; n <= 68; n++) {
    if (!touched[n]) continue;
    values[n] = (frame.mask[n] ? frame.values[n] : 0) + roundHalfAway(add[n]);
    mask[n] = 1;
  }
  return { mask, values };
}

// ---- §4.8 rotations: quaternions [x, y, z, w] ----

function axisAngle(ax, ay, az, angle) {
  const s = f(Math.sin(f(angle * 0.5)));
  return [f(ax * s), f(ay * s), f(az * s), f(Math.cos(f(angle * 0.5)))];
}

/** p · q (apply q, then p). */
function mul(p, q) {
  const [px, py, pz, pw] = p;
  const [qx, qy, qz, qw] = q;
  return [
    f(f(f(pw * qx) + f(qw * px)) + f(f(py * qz) - f(pz * qy))),
    f(f(f(pw * qy) + f(qw * py)) + f(f(pz * qx) - f(px * qz))),
    f(f(f(pw * qz) + f(qw * pz)) + f(f(px * qy) - f(py * qx))),
    f(f(pw * qw) - f(f(f(px * qx) + f(py * qy)) + f(pz * qz))),
  ];
}

/** Turns the listed positions of `out` (every one when `list` is null) about `pivot` by `q`. */
function turn(out, list, pivot, q) {
  const [bx, by, bz, w] = q;
  const ww = f(f(w * w) - f(f(f(bx * bx) + f(by * by)) + f(bz * bz)));
  const w2 = f(2 * w);
  const count = list ? list.length : out.length / 3;
  for (let k = 0; k < count; k++) {
    const i = list ? list[k] : k;
    if (3 * i + 2 >= out.length) continue;
    const ux = f(out[3 * i] - pivot[0]);
    const uy = f(out[3 * i + 1] - pivot[1]);
    const uz = f(out[3 * i + 2] - pivot[2]);
    const d2 = f(2 * f(f(f(ux * bx) + f(uy * by)) + f(uz * bz)));
    // b × u
    const cx = f(f(by * uz) - f(bz * uy));
    const cy = f(f(bz * ux) - f(bx * uz));
    const cz = f(f(bx * uy) - f(by * ux));
    out[3 * i] = f(pivot[0] + f(f(f(ux * ww) + f(bx * d2)) + f(cx * w2)));
    out[3 * i + 1] = f(pivot[1] + f(f(f(uy * ww) + f(by * d2)) + f(cy * w2)));
    out[3 * i + 2] = f(pivot[2] + f(f(f(uz * ww) + f(bz * d2)) + f(cz * w2)));
  }
}

function jawAngle(chin, drop) {
  const oy = chin[1];
  const oz = chin[2];
  const r = f(Math.sqrt(f(f(oy * oy) + f(oz * oz))));
  if (r === 0) return 0;
  const c = Math.min(Math.max(f(f(oy - drop) / r), -1), 1);
  return f(f(Math.acos(c)) - f(Math.atan2(oz, oy)));
}

/**
 * Deforms `rest` (Float32Array, 3 per position) by `frame` (a decoded frame: mask, values,
 * viseme, expression) into `out` (Float32Array of the same length), as §4 says.
 */
export function deform(basis, rest, frame, out) {
  const { mask, values } = effectiveFrame(frame);
  out.set(rest);
  const value = (n) => (mask[n] ? f(values[n]) : 0);
  // §4.2 the translational blend; the active lip FAPs share the positions they reach together.
  const active = (n) => !!mask[n] && translational(n) && values[n] !== 0;
  const scale = lipScale(basis, active, out.length / 3);
  for (let n = 3; n <= 68; n++) {
    if (!active(n)) continue;
    const v = f(values[n]);
    const { index, delta } = basis.fap[n];
    const s = lipAxis(n) >= 0 ? scale[lipAxis(n)] : null;
    for (let k = 0; k < index.length; k++) {
      const i = 3 * index[k];
      if (i + 2 >= out.length) continue;
      let [dx, dy, dz] = [f(delta[3 * k] * v), f(delta[3 * k + 1] * v), f(delta[3 * k + 2] * v)];
      if (s) [dx, dy, dz] = [f(dx * s[index[k]]), f(dy * s[index[k]]), f(dz * s[index[k]])];
      out[i] = out[i] + dx;
      out[i + 1] = out[i + 1] + dy;
      out[i + 2] = out[i + 2] + dz;
    }
  }
  // §4.3 the jaw.
  if (basis.jaw && mask[3]) {
    const angle = jawAngle(basis.jaw.chin, f(f(values[3]) * basis.jaw.mns));
    turn(out, basis.jaw.positions, basis.jaw.pivot, axisAngle(1, 0, 0, angle));
  }
  // §4.4 the tongue roll.
  if (basis.tongue && mask[47]) {
    const theta = f(f(values[47]) * 1e-5);
    const { tip, body, left, right } = basis.tongue;
    const b = [out[3 * body], out[3 * body + 1], out[3 * body + 2]];
    const t = [f(out[3 * tip] - b[0]), f(out[3 * tip + 1] - b[1]), f(out[3 * tip + 2] - b[2])];
    const len = f(Math.sqrt(f(f(f(t[0] * t[0]) + f(t[1] * t[1])) + f(t[2] * t[2]))));
    const inv = f(1 / len);
    if (theta !== 0 && len !== 0 && Number.isFinite(inv)) {
      const a = t.map((c) => f(c * inv));
      turn(out, left, b, axisAngle(a[0], a[1], a[2], theta));
      turn(out, right, b, axisAngle(a[0], a[1], a[2], -theta));
    }
  }
  // §4.5 the pupils.
  basis.pupils.forEach((pupil, side) => {
    const n = 29 + side;
    if (!pupil || !mask[n]) return;
    const v = f(values[n]);
    if (v === 0 || pupil.r0 <= 0) return;
    const r = Math.min(Math.max(f(pupil.r0 + f(v * pupil.g)), 0), pupil.rmax);
    const s = f(f(r - pupil.r0) / pupil.r0);
    for (let k = 0; k < pupil.index.length; k++) {
      const i = 3 * pupil.index[k];
      if (i + 2 >= out.length) continue;
      out[i] = out[i] + f(pupil.offset[2 * k] * s);
      out[i + 1] = out[i + 1] + f(pupil.offset[2 * k + 1] * s);
    }
  });
  // §4.6 the eyeballs.
  basis.eyes.forEach((eye, side) => {
    if (!eye) return;
    const yaw = f(value(23 + side) * 1e-5);
    const pitch = f(value(25 + side) * 1e-5);
    if (yaw === 0 && pitch === 0) return;
    turn(out, eye.positions, eye.centre, mul(axisAngle(0, 1, 0, yaw), axisAngle(1, 0, 0, pitch)));
  });
  // §4.7 the head.
  if (basis.head) {
    const pitch = f(value(48) * 1e-5);
    const yaw = f(value(49) * 1e-5);
    const roll = f(value(50) * 1e-5);
    if (pitch !== 0 || yaw !== 0 || roll !== 0) {
      const q = mul(mul(axisAngle(0, 1, 0, yaw), axisAngle(1, 0, 0, pitch)), axisAngle(0, 0, 1, roll));
      turn(out, basis.head.positions, basis.head.pivot, q);
    }
  }
  return out;
}
