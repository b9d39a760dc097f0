// deform.js against the engine: the synthetic face's basis and the positions deform() gives for
// frames that reach every stage (tests/web_vectors.rs writes them), within 1e-4.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { BasisError, deform, parseBasis } from "../js/deform.js";

const dir = new URL("./vectors/", import.meta.url);
const bytes = new Uint8Array(readFileSync(new URL("deform-synthetic.basis", dir)));
const vector = JSON.parse(readFileSync(new URL("deform-synthetic.json", dir), "utf8"));

/** A frame of the vectors' JSON in the decoder's form. */
function frameOf(j) {
  const mask = new Uint8Array(69);
  const values = new Int32Array(69);
  j.mask.forEach((n) => (mask[n] = 1));
  j.mask.filter((n) => n >= 3).forEach((n, k) => (values[n] = j.values[k]));
  const [vs1 = 0, vs2 = 0, blend = 0, vdef = 0] = j.viseme ?? [];
  const [es1 = 0, i1 = 0, es2 = 0, i2 = 0, init = 0, edef = 0] = j.expression ?? [];
  return {
    mask,
    values,
    viseme: { select1: vs1, select2: vs2, blend, def: !!vdef },
    expression: { select1: es1, intensity1: i1, select2: es2, intensity2: i2, init_face: !!init, def: !!edef },
  };
}

test("the basis reads, with every rig section of the synthetic face", () => {
  const basis = parseBasis(bytes);
  assert.equal(basis.positions * 3, vector.rest.length);
  assert.ok(basis.jaw && basis.head && basis.eyes[0] && basis.eyes[1] && basis.pupils[0] && basis.tongue);
});

for (const [k, { frame, positions }] of vector.frames.entries()) {
  test(`frame ${k}: the positions the engine deforms to, within 1e-4`, () => {
    const basis = parseBasis(bytes);
    const rest = Float32Array.from(vector.rest);
    const out = deform(basis, rest, frameOf(frame), new Float32Array(rest.length));
    let worst = 0;
    let moved = 0;
    for (let i = 0; i < out.length; i++) {
      worst = Math.max(worst, Math.abs(out[i] - positions[i]));
      if (Math.fround(positions[i]) !== rest[i]) moved++;
    }
    assert.ok(moved > 0, "the frame moves the face");
    assert.ok(worst <= 1e-4, `largest difference ${worst}`);
  });
}

test("a cut or corrupted basis is refused with its offset", () => {
  assert.throws(() => parseBasis(bytes.subarray(0, bytes.length - 1)), BasisError);
  const bad = bytes.slice();
  bad[4] = 2;
  assert.throws(() => parseBasis(bad), /basis byte 4: expected version 1/);
  assert.throws(() => parseBasis(Uint8Array.from([...bytes, 0])), /expected the end/);
});

test("the animated part of a frame keeps only the FAPs the face animates (Player::animated_part)", async () => {
  const { animatedPart } = await import("../js/model.js");
  const frame = frameOf({ mask: [1, 3, 23, 31], values: [120, 5000, 80], viseme: [10, 0, 63, 0] });
  const animated = new Uint8Array(69);
  animated[3] = animated[31] = 1;
  const part = animatedPart(frame, animated);
  assert.deepEqual([part.mask[1], part.mask[3], part.mask[23], part.mask[31]], [1, 1, 0, 1]);
  assert.deepEqual([part.values[3], part.values[23], part.values[31]], [120, 0, 80]);
  assert.equal(frame.mask[23], 1, "the frame itself is left alone");
});

/** A basis of `P` positions, FAP blocks `blocks[n] = [[i, dx, dy, dz], …]`, no rig. */
function basisOf(P, blocks) {
  const parts = [];
  const u32 = (v) => parts.push(new Uint8Array(new Uint32Array([v]).buffer));
  const f32 = (v) => parts.push(new Uint8Array(new Float32Array([v]).buffer));
  parts.push(Uint8Array.from([0x46, 0x43, 0x44, 0x42, 1, 0, 0, 0]));
  u32(P);
  for (let n = 1; n <= 68; n++) {
    const entries = blocks[n] ?? [];
    u32(entries.length);
    for (const [i, ...d] of entries) {
      u32(i);
      d.forEach(f32);
    }
  }
  parts.push(new Uint8Array(7));
  return parseBasis(Uint8Array.from(parts.flatMap((p) => [...p])));
}

test("a lip pair on one vertex moves it by its mean; a zero partner takes no weight", () => {
  // FAP6 and FAP53 both reach positions 0 and 1 alike; FAP53 alone reaches position 2.
  const basis = basisOf(3, {
    6: [[0, 0.5, 0, 0], [1, 0.25, 0, 0]],
    53: [[0, 0.5, 0, 0], [1, 0.25, 0, 0], [2, 0.5, 0, 0]],
  });
  const run = (faps) => {
    const frame = frameOf({ mask: faps.map(([n]) => n), values: faps.map(([, v]) => v) });
    return Array.from(deform(basis, new Float32Array(9), frame, new Float32Array(9)));
  };
  const x = (out) => [out[0], out[3], out[6]];
  assert.deepEqual(x(run([[6, 200]])), [100, 50, 0]);
  assert.deepEqual(x(run([[6, 200], [53, 200]])), [100, 50, 100], "not 200, 100: their mean");
  assert.deepEqual(x(run([[6, 300], [53, 100]])), [100, 50, 50]);
  assert.deepEqual(x(run([[6, 200], [53, 0]])), [100, 50, 0], "a partner at 0 takes no weight");
  assert.deepEqual(x(run([[6, 0], [53, 200]])), [100, 50, 100]);
});
