// model.js's framing: the server's camera (the engine's Player::framing) when the model summary
// has one, else the estimate from the positions the FAPs move.
import { test } from "node:test";
import assert from "node:assert/strict";
import { framing } from "../js/model.js";

/** A basis whose FAP3 moves positions 0 and 1 (the others move nothing). */
const basis = { fap: Array.from({ length: 69 }, (_, n) => ({ index: n === 3 ? [0, 1] : [] })) };
const rest = new Float32Array([-1, -1, 0, 1, 1, 0, 5, 5, 5]);

test("the summary's camera is the framing", () => {
  const camera = { centre: [0, -3.64, 1.5], distance: 46, fov: 0.5 };
  assert.deepEqual(framing(rest, basis, camera), camera);
});

test("without a usable camera the FAPs' positions are boxed", () => {
  const estimate = framing(rest, basis);
  assert.deepEqual(estimate.centre, [0, 0.2, 0]); // the box's middle, a tenth of its height up
  assert.equal(estimate.fov, 0.5);
  assert.ok(Math.abs(estimate.distance - 1.5 / Math.tan(0.25)) < 1e-9);
  for (const bad of [{ centre: [0, 0], distance: 1, fov: 0.5 }, { centre: [0, 0, 0], distance: 0,
    fov: 0.5 }, { centre: [0, 0, 0], distance: 1 }]) {
    assert.deepEqual(framing(rest, basis, bad), estimate, JSON.stringify(bad));
  }
});
