// The studio's .fap writer on the vectors tests/web_vectors.rs writes: for the frames each stream
// vector decodes to, fap-text.js writes byte for byte the text fap-codec's writer wrote.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { decodeStreamFile, emptyFrame } from "../js/wire.js";
import { fapFile, frameLines, headerLine } from "../js/fap-text.js";

const dir = new URL("./vectors/", import.meta.url);
const names = JSON.parse(readFileSync(new URL("streams.json", dir), "utf8"));

test("every stream vector's frames are written as fap-codec writes them", () => {
  assert.ok(names.length >= 5);
  for (const name of names) {
    const { name: stream, frames } = decodeStreamFile(new Uint8Array(readFileSync(new URL(`${name}.fcs`, dir))));
    const expected = readFileSync(new URL(`${name}.fap`, dir), "utf8");
    // The frame rate is the one token the writer takes from outside the frames.
    const fps = expected.split("\n")[0].split(" ").at(-2);
    assert.equal(fapFile(stream, fps, frames), expected, name);
  }
});

test("names become one token and frame numbers must rise", () => {
  assert.equal(headerLine(" my  studio ", 25, 0), "2.1 my_studio 25 0\n");
  assert.equal(headerLine("", 25, 3), "2.1 facecast 25 3\n");
  const a = { ...emptyFrame(), number: 4 };
  a.mask[31] = 1;
  a.values[31] = -120;
  const lines = frameLines(a).split("\n");
  assert.equal(lines[0].split(" ").length, 68);
  assert.equal(lines[0].split(" ")[30], "1");
  assert.equal(lines[1], "4 -120");
  assert.throws(() => fapFile("x", 25, [a, { ...a, number: 4 }]), /frame 4 follows frame 4: frame numbers must rise/);
  // Frames 4 and 9 declare 10: one above the last number, gaps counted.
  assert.equal(fapFile("x", 25, [a, { ...a, number: 9 }]).split("\n")[0], "2.1 x 25 10");
  assert.equal(fapFile("x", 25, []), "2.1 x 25 0\n");
});
