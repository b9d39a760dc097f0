// The browser's stream decoder on the vectors the Rust codec writes (tests/web_vectors.rs):
// the same bytes must give the same frames, exactly.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { WireDecoder, WireError, decodeStreamFile, maskList, parseDataFrame, readVarint } from "../js/wire.js";

const dir = new URL("./vectors/", import.meta.url);
const read = (name) => new Uint8Array(readFileSync(new URL(name, dir)));
const names = JSON.parse(readFileSync(new URL("streams.json", dir), "utf8"));

/** A decoded frame in the vectors' JSON form. */
function asJson(f) {
  const mask = maskList(f);
  const out = {
    number: f.number,
    time_us: Number(f.time),
    key: f.key,
    mask,
    values: mask.filter((n) => n >= 3).map((n) => f.values[n]),
  };
  if (f.mask[1]) out.viseme = [f.viseme.select1, f.viseme.select2, f.viseme.blend, +f.viseme.def];
  if (f.mask[2]) {
    const e = f.expression;
    out.expression = [e.select1, e.intensity1, e.select2, e.intensity2, +e.init_face, +e.def];
  }
  return out;
}

test("the vector list is not empty and names every kind of stream", () => {
  assert.ok(names.length >= 8, names.join(", "));
  for (const n of ["worked-example", "demo-ada", "every-group", "golden-q4"]) assert.ok(names.includes(n), n);
});

for (const name of names) {
  test(`${name}: every frame as the Rust codec decodes it`, () => {
    const expected = JSON.parse(readFileSync(new URL(`${name}.json`, dir), "utf8"));
    const { name: streamName, frames } = decodeStreamFile(read(`${name}.fcs`));
    assert.equal(streamName, expected.name);
    assert.equal(frames.length, expected.frames.length);
    frames.forEach((f, i) => assert.deepEqual(asJson(f), expected.frames[i], `frame ${i}`));
  });
}

test("the worked example's bytes (wire-format.md §5) as data frames of stream 1", () => {
  const d = new WireDecoder();
  const key = parseDataFrame(Uint8Array.from([1, 0xfc, 0x07, 0x99, 0xd4, 0xfa, 0, 0, 0x1b, 0x63, 0x76, 0xa8, 0x47, 0x7d, 0xba, 0xb5]));
  assert.equal(key.stream, 1);
  const a = d.decode(key.packet);
  assert.deepEqual([a.key, a.values[3], a.values[6], a.values[7]], [true, 120, -40, -40]);
  assert.deepEqual(d.fps, [25, 1]);
  const b = d.decode(parseDataFrame(Uint8Array.from([1, 0x10, 0x8c, 0x72])).packet);
  assert.deepEqual([b.number, b.time, b.values[3], b.values[6], b.values[7]], [1, 40000n, 124, -44, -44]);
});

test("a delta packet before any key packet is an error, and so is one after an error", () => {
  const d = new WireDecoder();
  assert.throws(() => d.decode(Uint8Array.from([0x10, 0x8c, 0x72])), (e) => e instanceof WireError && /no key frame/.test(e.message));
  assert.equal(d.synced, false);
});

test("malformed stream files name where", () => {
  assert.throws(() => decodeStreamFile(Uint8Array.from([0x46, 0x43, 0x53, 0x32, 0])), /byte 0: the magic/);
  const good = read("worked-example.fcs");
  assert.throws(() => decodeStreamFile(good.subarray(0, good.length - 2)), /packet 1, byte \d+: a whole packet/);
  // A key packet whose version field is not 0.
  const bad = Uint8Array.from([...good.subarray(0, 4 + 1 + 14), 4, 0xff, 0xff, 0xff, 0xff]);
  assert.throws(() => decodeStreamFile(bad), WireError);
});

test("LEB128 stream tags and the image header (protocol.md)", () => {
  assert.deepEqual(readVarint(Uint8Array.from([0x96, 0x01]), 0), [150, 2]);
  const header = [0, 1, 3, 3, 0x2c, 1, 0, 0, 10, 0, 20, 0, 64, 0, 32, 0, 0x89, 0x50];
  const { image } = parseDataFrame(Uint8Array.from(header));
  assert.deepEqual(
    [image.stream, image.kind, image.format, image.frame, image.x, image.y, image.width, image.height, image.bytes.length],
    [1, "texture_patch", "image/png", 300, 10, 20, 64, 32, 2],
  );
  assert.throws(() => parseDataFrame(Uint8Array.from([0, 1, 9, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])), /image kind/);
});

test("a stream tag is at most five bytes and at most 2^32 - 1, as protocol.md says", () => {
  const packet = [0x10, 0x8c, 0x72];
  const top = parseDataFrame(Uint8Array.from([0xff, 0xff, 0xff, 0xff, 0x0f, ...packet]));
  assert.equal(top.stream, 4294967295);
  assert.deepEqual([...top.packet], packet);
  assert.equal(parseDataFrame(Uint8Array.from([0x81, 0x00, ...packet])).stream, 1);
  const above = Uint8Array.from([0xff, 0xff, 0xff, 0xff, 0x1f, ...packet]);
  assert.throws(() => parseDataFrame(above), /a stream id of at most 2\^32 - 1/);
  const six = Uint8Array.from([0x80, 0x80, 0x80, 0x80, 0x80, 0x01, ...packet]);
  assert.throws(() => parseDataFrame(six), /a LEB128 number of at most 5 bytes/);
});

