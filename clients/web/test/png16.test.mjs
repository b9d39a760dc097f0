// png16.js on the james face's ratio images, against checksums of the logs the engine reads
// from the same files (tests/web_vectors.rs writes them).
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { PngError, decodeGrey16, decodeRatioImage } from "../js/png16.js";

const repo = new URL("../../../", import.meta.url);
const expected = JSON.parse(readFileSync(new URL("./vectors/ratio-pngs.json", import.meta.url), "utf8"));

test("there are ratio images to check", () => assert.ok(expected.length >= 8));

for (const e of expected) {
  test(`${e.file}: the logs the engine reads`, async () => {
    const bytes = new Uint8Array(readFileSync(new URL(e.file, repo)));
    const logs = await decodeRatioImage(bytes, e.width, e.height);
    let sum = 0;
    let weighted = 0;
    let min = Infinity;
    let max = -Infinity;
    logs.forEach((l2, i) => {
      const l = Math.round(l2 * 1024);
      sum += l;
      weighted += (i % 9973) * l;
      min = Math.min(min, l);
      max = Math.max(max, l);
    });
    assert.deepEqual({ sum, weighted, min, max }, { sum: e.sum, weighted: e.weighted, min: e.min, max: e.max });
    await assert.rejects(decodeRatioImage(bytes, e.width + 1, e.height), /expected the rectangle's/);
  });
}

test("not a 16-bit grey PNG, or a cut one, is an error", async () => {
  await assert.rejects(decodeGrey16(Uint8Array.from([1, 2, 3])), PngError);
  const bytes = new Uint8Array(readFileSync(new URL(expected[0].file, repo)));
  await assert.rejects(decodeGrey16(bytes.subarray(0, 60)), PngError);
  const eightBit = bytes.slice();
  eightBit[24] = 8; // IHDR bit depth
  await assert.rejects(decodeGrey16(eightBit), /expected 16-bit greyscale/);
});
