// The control side of docs/protocol.md as the pages speak it: the hellos they send, the close
// codes and error codes they read. The Rust crate facecast-protocol declares the same; the node
// tests check this module against the vectors tests/web_vectors.rs writes from that crate
// (test/vectors/protocol.json), so the two cannot drift. The data frames are wire.js's.

/** WebSocket close codes the server uses (RFC 6455 §7.4.1). */
export const CLOSE = Object.freeze({
  NORMAL: 1000,
  GOING_AWAY: 1001,
  POLICY: 1008,
  TOO_BIG: 1009,
  INTERNAL: 1011,
  TRY_AGAIN_LATER: 1013,
});

/** A viewer's modes, and the image formats of `texture` and `frame`. */
export const VIEW_MODES = Object.freeze(["fap", "texture", "frame"]);
export const IMAGE_FORMATS = Object.freeze(["jpeg", "webp", "png"]);

// Every error code the server sends: [wire name, HTTP status or 0, close code or 0].
const CODES = [
  ["no_hello", 0, 1008], ["bad_message", 0, 1008], ["bad_token", 401, 1008],
  ["bad_name", 400, 1008], ["bad_model", 0, 1008], ["bad_mode", 0, 1008],
  ["wrong_role", 0, 1008], ["name_taken", 409, 1008], ["room_full", 503, 1013],
  ["room_exhausted", 503, 1008], ["no_room", 404, 1001], ["bad_frame", 0, 0],
  ["bad_text", 0, 0], ["out_of_range", 0, 0], ["bad_rate", 0, 0], ["rate_limited", 0, 0],
  ["not_allowed", 0, 0], ["too_big", 0, 1009], ["render_unavailable", 0, 0],
  ["render_failed", 0, 0], ["render_limit", 0, 1013], ["bad_origin", 403, 0],
  ["room_exists", 409, 0], ["bad_request", 400, 0], ["too_many_rooms", 503, 0],
  ["no_model", 404, 0], ["no_asset", 404, 0], ["no_participant", 404, 0],
  ["replay_off", 403, 0], ["bad_file", 400, 0], ["no_file", 404, 0], ["other_room", 403, 0],
  ["bad_recording", 400, 0], ["too_many_replays", 503, 0], ["internal", 500, 0],
  ["cluster_unavailable", 503, 1013],
];

/** Error code → `{http, close}` (`null` where it is not an HTTP error or closes no socket). */
export const ERROR_CODES = new Map(
  CODES.map(([code, http, close]) => {
    return [code, Object.freeze({ http: http || null, close: close || null })];
  }),
);

/** Whether a close code refuses for good: retrying the same hello would be refused again. */
export function isRefusal(code) {
  return code === CLOSE.POLICY || code === CLOSE.TOO_BIG;
}

/** A participant's hello; `model` undefined or null asks for the server's default face. */
export function participantHello({ name, token, model }) {
  const hello = { type: "hello", name, token };
  if (model != null) hello.model = model;
  return hello;
}

/** A viewer's hello: `token` for a private room, the mode and the fields that mode takes. */
export function viewerHello({ token, mode = "fap", size, fps, format }) {
  const hello = { type: "hello" };
  if (token != null) hello.token = token;
  hello.mode = mode;
  if (size != null) hello.size = size;
  if (fps != null) hello.fps = fps;
  if (format != null) hello.format = format;
  return hello;
}

/** A chunk of `.fap` text for the server to parse and publish. */
export function fapText(text) {
  return { type: "fap_text", text };
}
