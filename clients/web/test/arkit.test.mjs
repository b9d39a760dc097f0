// arkit.js on the vectors tests/web_vectors.rs writes from face-capture's mapping: the same
// table, the same poses, exactly the same frames.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { arkitFrame } from "../js/arkit.js";

const vectors = JSON.parse(readFileSync(new URL("./vectors/arkit.json", import.meta.url), "utf8"));

test("every pose maps to the frame face-capture's mapping makes", () => {
  const { table, cases } = vectors;
  assert.equal(table.blendshapes.length, 52);
  assert.ok(cases.length >= 20);
  for (const [i, c] of cases.entries()) {
    const frame = arkitFrame(table, c.pose);
    const mask = [];
    const values = [];
    for (let fap = 1; fap <= 68; fap++) {
      if (frame.mask[fap]) {
        mask.push(fap);
        values.push(frame.values[fap]);
      }
    }
    assert.deepEqual(mask, c.mask, `case ${i}: mask`);
    assert.deepEqual(values, c.values, `case ${i}: values`);
  }
});

test("weights outside 0..1 are clamped, and non-numbers count as 0", () => {
  const { table } = vectors;
  const jaw = table.blendshapes.indexOf("jawOpen");
  const pose = (w) => {
    const weights = new Array(52).fill(0);
    weights[jaw] = w;
    return { weights, head: null, leftEye: null, rightEye: null };
  };
  assert.deepEqual(arkitFrame(table, pose(3)).values, arkitFrame(table, pose(1)).values);
  assert.deepEqual(arkitFrame(table, pose(NaN)).values, arkitFrame(table, pose(0)).values);
  assert.ok(arkitFrame(table, pose(1)).values[3] > 0, "jawOpen opens the jaw (FAP3)");
});
