// The room page (/rooms/{room}): one WebSocket to /ws/{room}/view, one face per stream in a grid.
// In fap mode (the default) each stream's packets are decoded in the page (wire.js), the face
// deformed (deform.js) and drawn with its PERIs (render.js), one face.js Face a stream; without
// WebGL2, or with ?mode=frame, the server draws the frames and the page shows its images.
// docs/web-viewer.md has the map.

import { parseDataFrame } from "./wire.js";
import { CANVAS_SIZE, Face, errorShower, parseControl } from "./face.js";
import { reconnectDelay } from "./reconnect.js";
import { viewerHello } from "./protocol.js";
import { contextState, loseContextForTests, onContextRestored, webgl2Available } from "./render.js";

const params = new URLSearchParams(location.search);
const room = decodeURIComponent(location.pathname.replace(/^\/rooms\//, "").replace(/\/$/, ""));
const token = params.get("token");

const $ = (id) => document.getElementById(id);
const ui = { grid: $("grid"), status: $("status"), errors: $("errors"), peris: $("peris"), split: $("split"), mode: $("mode") };

const state = {
  mode: params.get("mode") === "frame" || !webgl2Available() ? "frame" : "fap",
  peris: true,
  split: false,
  paused: false,
  faces: new Map(), // stream id → Face
  socket: null,
  attempts: 0,
  ready: false,
  everReady: false,
  errors: [],
  notice: null, // the line saying why the connection was lost: it goes when the room is back
};

/** Shows an error on the page (and keeps it for the test hook); `face` scopes it to one face. */
const showError = errorShower(ui.errors, state.errors);

function setStatus(text) {
  ui.status.textContent = text;
}

function addFace(stream) {
  if (state.faces.has(stream.stream)) return;
  state.faces.set(
    stream.stream,
    new Face(stream, {
      grid: ui.grid,
      view: state,
      showError,
      onWebglFailure: (why) => {
        showError(`WebGL2 failed (${why}); switching to server-drawn frames`);
        switchMode("frame");
      },
    }),
  );
  ui.grid.dataset.count = state.faces.size;
}

function removeFace(id) {
  state.faces.get(id)?.leave();
  state.faces.delete(id);
  ui.grid.dataset.count = state.faces.size;
}

function clearFaces() {
  for (const id of [...state.faces.keys()]) removeFace(id);
}

/** Takes the connection-lost line off the page (it stays in the test hook's `errors()`). */
function dismissNotice() {
  state.notice?.remove();
  state.notice = null;
  if (ui.errors.childElementCount === 0) ui.errors.hidden = true;
}

function control(text) {
  const message = parseControl(text, showError);
  if (!message) return;
  switch (message.type) {
    case "room":
      state.attempts = 0;
      state.ready = state.everReady = true;
      dismissNotice();
      clearFaces();
      message.streams.forEach(addFace);
      setStatus(`room ${message.room}: ${message.streams.length} face(s), ${message.viewers} viewer(s), ${state.mode} mode`);
      break;
    case "joined":
      addFace(message);
      break;
    case "left":
      removeFace(message.stream);
      break;
    case "error":
      if (message.code === "render_unavailable") showError(`the server cannot draw a stream: ${message.message}`);
      else showError(`server: ${message.code}: ${message.message}`);
      break;
    default:
      break;
  }
}

function data(buffer) {
  const bytes = new Uint8Array(buffer);
  let parsed;
  try {
    parsed = parseDataFrame(bytes);
  } catch (e) {
    showError(`a binary message the page cannot read: ${e.message}`);
    return;
  }
  if (parsed.image) state.faces.get(parsed.image.stream)?.image(bytes.length, parsed.image);
  else state.faces.get(parsed.stream)?.packet(bytes.length, parsed.packet);
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  const url = `${scheme}//${location.host}/ws/${encodeURIComponent(room)}/view`;
  const socket = new WebSocket(url);
  socket.binaryType = "arraybuffer";
  state.socket = socket;
  setStatus(`connecting to ${url}…`);
  socket.onopen = () => {
    const size = state.mode === "frame" ? CANVAS_SIZE : undefined;
    socket.send(JSON.stringify(viewerHello({ token: token || undefined, mode: state.mode, size })));
  };
  socket.onmessage = (e) => (typeof e.data === "string" ? control(e.data) : data(e.data));
  socket.onclose = (e) => {
    if (state.socket !== socket) return;
    state.ready = false;
    clearFaces();
    const delay = reconnectDelay(state.attempts);
    state.attempts += 1;
    const why = e.reason ? `: ${e.reason}` : e.code === 1006 ? " (the connection failed)" : ` (code ${e.code})`;
    setStatus(`disconnected${why}; reconnecting in ${(delay / 1000).toFixed(1)} s (attempt ${state.attempts})`);
    if (e.reason) {
      dismissNotice();
      state.notice = showError(`the server closed the connection: ${e.reason}`);
    }
    else if (!state.everReady && state.attempts === 1) explainRefusal();
    setTimeout(connect, delay);
  };
}

/**
 * A browser does not show why an upgrade was refused (404 no_room, 403 bad_origin): the first
 * failed connection asks the room list whether the room is there, and says what it found.
 */
async function explainRefusal() {
  try {
    const response = await fetch("/api/rooms");
    if (!response.ok) throw new Error(`${response.status} ${response.statusText}`);
    const listed = (await response.json()).some((r) => r.room === room);
    if (listed) showError(`room ${room} exists but refused this page's connection (see the server's allowed_origins)`);
    else if (token) showError(`room ${room} refused the connection: it does not exist, or the token is not its view token`);
    else showError(`room ${room} is not among the server's public rooms: it does not exist, or it is private (add ?token=VIEW_TOKEN)`);
  } catch (e) {
    showError(`cannot reach the server: GET /api/rooms: ${e.message}`);
  }
}

function switchMode(mode) {
  if (state.mode === mode) return;
  state.mode = mode;
  ui.mode.textContent = mode;
  // The faces are made again, in the new mode, from the room message of a new socket.
  state.socket?.close();
}

// A restored WebGL2 context has nothing drawn: every face draws again.
onContextRestored(() => {
  for (const face of state.faces.values()) face.dirty = true;
});

function animate(now) {
  for (const face of state.faces.values()) {
    face.render();
    face.updateOverlay(now);
  }
  requestAnimationFrame(animate);
}

ui.peris.addEventListener("change", () => setPeris(ui.peris.checked));
ui.split.addEventListener("change", () => setSplit(ui.split.checked));

function setPeris(on) {
  state.peris = on;
  ui.peris.checked = on;
  for (const f of state.faces.values()) f.dirty = true;
}

function setSplit(on) {
  state.split = on;
  ui.split.checked = on;
  for (const f of state.faces.values()) f.setSplit(on);
}

document.title = `facecast · ${room}`;
$("room").textContent = room;
ui.mode.textContent = state.mode;
if (state.mode === "frame") {
  ui.peris.disabled = ui.split.disabled = true;
}
connect();
requestAnimationFrame(animate);

/**
 * For tests only (tests/browser.rs drives it through the DevTools protocol); not an API.
 * `streams()` the faces shown; `vertices(id)` the deformed positions (3 per position) of the
 * frame `frameNumber(id)` shows; `setPeris`, `setSplit`; `pause(true)` holds each face at its
 * current frame; `pixels(id)` draws the face now and reads its canvas (RGBA, bottom row first);
 * `inject(id, bytes)` feeds a packet to a face's decoder, `faceError(id)` the error it shows;
 * `dropConnection()` closes the socket (the page reconnects); `loseContext(ms)` loses the WebGL2
 * context for `ms`, `context()` says whether it is lost and how many times it came back.
 */
window.facecastTest = {
  get ready() {
    return state.ready;
  },
  mode: () => state.mode,
  errors: () => [...state.errors],
  streams: () =>
    [...state.faces.values()].map((f) => ({
      stream: f.stream,
      name: f.name,
      model: f.modelName,
      drawn: !!f.renderer && !!f.shown,
      frame: (f.shown ?? f.frame)?.number ?? null,
      stats: f.stats.summary(performance.now()),
    })),
  frameNumber: (id) => state.faces.get(id)?.shown?.number ?? null,
  vertices: (id) => state.faces.get(id)?.positions?.slice() ?? null,
  setPeris,
  setSplit,
  pause: (on) => (state.paused = on),
  /** Closes the socket as a network failure would; the page reconnects. */
  dropConnection: () => state.socket?.close(),
  /** Loses the page's WebGL2 context as a GPU reset would, restored `afterMs` later. */
  loseContext: (afterMs = 300) => loseContextForTests(afterMs),
  /** `{lost, generation}`: whether the context is lost, and how many times it came back. */
  context: contextState,
  /** Hands `bytes` (an array of numbers) to stream `id`'s decoder as if the server had sent them. */
  inject: (id, bytes) => state.faces.get(id)?.packet(bytes.length, Uint8Array.from(bytes)),
  /** The error shown on face `id`, or null. */
  faceError: (id) => {
    const face = state.faces.get(id);
    return face && !face.error.hidden ? face.error.textContent : null;
  },
  pixels: (id) => {
    const face = state.faces.get(id);
    if (face && state.mode === "frame") {
      const { width, height } = face.canvas;
      return { width, height, data: face.canvas.getContext("2d").getImageData(0, 0, width, height).data };
    }
    if (!face?.renderer) return null;
    face.dirty = true;
    face.render();
    return { width: face.canvas.width, height: face.canvas.height, data: face.renderer.readPixels() };
  },
};
