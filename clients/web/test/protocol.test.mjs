// The pages' protocol module (js/protocol.js) and data-frame reader (js/wire.js) on the vectors
// tests/web_vectors.rs writes from the Rust crate facecast-protocol: the same codes, the same
// hellos byte for byte, the same reading of every data frame.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import {
  CLOSE, ERROR_CODES, IMAGE_FORMATS, VIEW_MODES, fapText, participantHello, viewerHello,
} from "../js/protocol.js";
import { parseDataFrame } from "../js/wire.js";

const file = new URL("./vectors/protocol.json", import.meta.url);
const vectors = JSON.parse(readFileSync(file, "utf8"));

test("the close codes are the crate's", () => {
  assert.deepEqual({ ...CLOSE }, vectors.close);
});

test("every error code, with its HTTP status and close code, is the crate's", () => {
  const ours = [...ERROR_CODES].map(([code, { http, close }]) => ({ code, http, close }));
  assert.deepEqual(ours, vectors.errors);
});

test("the view modes and image formats are the crate's", () => {
  assert.deepEqual([...VIEW_MODES], vectors.view_modes);
  assert.deepEqual([...IMAGE_FORMATS], vectors.image_formats.map((f) => f.name));
});

test("hellos and fap_text are written as the crate writes them", () => {
  for (const { role, args, json } of vectors.hellos) {
    const hello = role === "participant" ? participantHello(args) : viewerHello(args);
    assert.equal(JSON.stringify(hello), json, JSON.stringify(args));
  }
  for (const { text, json } of vectors.fap_text) assert.equal(JSON.stringify(fapText(text)), json);
});

test("every data frame reads as the crate reads it", () => {
  const types = new Map(vectors.image_formats.map((f) => [f.code, f.type]));
  for (const v of vectors.data_frames) {
    const bytes = Uint8Array.from(v.bytes);
    if (v.error) {
      assert.throws(() => parseDataFrame(bytes), undefined, `${v.bytes}: ${v.error}`);
      continue;
    }
    const parsed = parseDataFrame(bytes);
    if (v.image) {
      const { stream, kind, format, frame, rect, image } = v.image;
      const got = parsed.image;
      assert.ok(got, `${v.bytes}: an image`);
      const place = [got.x, got.y, got.width, got.height];
      assert.deepEqual(
        [got.stream, got.kind, got.format, got.frame, place, [...got.bytes]],
        [stream, kind, types.get(format), frame, rect, image],
      );
    } else {
      assert.deepEqual([parsed.stream, [...parsed.packet]], [v.stream, v.packet], `${v.bytes}`);
    }
  }
});

test("the messages the server sends have the types the pages handle", () => {
  const handled = new Set(["room", "joined", "left", "error"]);
  for (const text of vectors.server_messages) {
    const message = JSON.parse(text);
    assert.ok(handled.has(message.type), text);
    if (message.type === "error") assert.ok(ERROR_CODES.has(message.code), message.code);
  }
});
