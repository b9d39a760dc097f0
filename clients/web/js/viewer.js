// The room page (/rooms/{room}): one WebSocket to /ws/{room}/view, one face per stream in a grid.
// In fap mode (the default) each stream's packets are decoded here (wire.js), the face deformed
// here (deform.js) and drawn with its PERIs (render.js); without WebGL2, or with ?mode=frame,
// the server draws the frames and the page shows its images. docs/web-viewer.md has the map.

import { WireDecoder, parseDataFrame } from "./wire.js";
import { deform } from "./deform.js";
import { animatedPart, loadModel, periExponents } from "./model.js";
import { FaceRenderer, Orbit, RenderUnavailable } from "./render.js";
import { StreamStats } from "./stats.js";
import { reconnectDelay } from "./reconnect.js";

const params = new URLSearchParams(location.search);
const room = decodeURIComponent(location.pathname.replace(/^\/rooms\//, "").replace(/\/$/, ""));
const token = params.get("token");
const CANVAS_SIZE = 384;

const $ = (id) => document.getElementById(id);
const ui = { grid: $("grid"), status: $("status"), errors: $("errors"), peris: $("peris"), split: $("split"), mode: $("mode") };

function webgl2Available() {
  try {
    return !!document.createElement("canvas").getContext("webgl2");
  } catch {
    return false;
  }
}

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
};

/** Shows an error on the page (and keeps it for the test hook); `face` scopes it to one face. */
function showError(message, face = null) {
  console.error(message);
  state.errors.push(message);
  if (face) {
    face.error.textContent = message;
    face.error.hidden = false;
    return;
  }
  const line = document.createElement("div");
  line.textContent = message;
  ui.errors.append(line);
  ui.errors.hidden = false;
  while (ui.errors.childElementCount > 5) ui.errors.firstElementChild.remove();
}

function setStatus(text) {
  ui.status.textContent = text;
}

/** One stream's face: its decoder, its model and renderer (fap mode) or image (frame mode). */
class Face {
  constructor({ stream, name, model }) {
    this.stream = stream;
    this.name = name;
    this.modelName = model;
    this.decoder = new WireDecoder();
    this.stats = new StreamStats();
    this.frame = null; // the newest decoded frame
    this.shown = null; // the frame the positions are of
    this.dirty = false;
    this.renderer = null;
    this.model = null;
    this.positions = null;
    this.element = document.createElement("figure");
    this.element.className = "face";
    this.canvas = document.createElement("canvas");
    this.canvas.width = this.canvas.height = CANVAS_SIZE;
    const caption = document.createElement("figcaption");
    caption.textContent = name;
    this.overlay = document.createElement("div");
    this.overlay.className = "overlay";
    this.error = document.createElement("div");
    this.error.className = "face-error";
    this.error.hidden = true;
    this.element.append(this.canvas, this.overlay, this.error, caption);
    ui.grid.append(this.element);
    if (state.split) this.setSplit(true);
    if (state.mode === "fap") this.load();
  }

  async load() {
    try {
      this.model = await loadModel(this.modelName);
      if (this.left) return;
      this.renderer = new FaceRenderer(this.canvas, this.model);
      this.renderer.orbit = new Orbit(this.canvas, () => (this.dirty = true));
      this.positions = new Float32Array(this.model.mesh.rest.length);
      this.dirty = true;
    } catch (e) {
      if (e instanceof RenderUnavailable) {
        showError(`WebGL2 failed (${e.message}); switching to server-drawn frames`);
        switchMode("frame");
      } else {
        showError(`face ${this.name}: model ${this.modelName}: ${e.message}`, this);
      }
    }
  }

  packet(bytes, packet) {
    this.stats.bytes(bytes);
    // After an error (or before the first key packet) deltas cannot be decoded: skip to a key.
    if (!this.decoder.synced && !isKeyPacket(packet)) {
      this.stats.lost();
      return;
    }
    try {
      const frame = this.decoder.decode(packet);
      this.stats.frame(frame);
      this.frame = frame;
      this.dirty = true;
      if (this.packetError) {
        // The stream is back at a key packet; an error of the model stays shown.
        this.error.hidden = true;
        this.packetError = false;
      }
    } catch (e) {
      this.stats.lost();
      this.packetError = true;
      showError(`face ${this.name}: stream ${this.stream}: ${e.message} (waiting for the next key packet)`, this);
    }
  }

  image(bytes, image) {
    this.stats.bytes(bytes);
    if (image.kind !== "frame") return;
    this.stats.frame({ number: image.frame, time: null });
    this.frame = { number: image.frame };
    const blob = new Blob([image.bytes], { type: image.format });
    createImageBitmap(blob).then(
      (bitmap) => {
        const ctx = this.canvas.getContext("2d");
        ctx.drawImage(bitmap, 0, 0, this.canvas.width, this.canvas.height);
        bitmap.close();
      },
      (e) => showError(`face ${this.name}: frame ${image.frame}: the image does not decode: ${e.message}`, this),
    );
  }

  /** Deforms and draws the newest frame if anything changed. */
  render() {
    if (!this.renderer || !this.dirty) return;
    this.dirty = false;
    if (this.frame && this.frame !== this.shown && !state.paused) {
      // What the face animates of the frame, deformed and composed as the engine does.
      this.animated = animatedPart(this.frame, this.model.animated);
      deform(this.model.basis, this.model.mesh.rest, this.animated, this.positions);
      this.shown = this.frame;
    }
    if (!this.shown) deform(this.model.basis, this.model.mesh.rest, emptyFrameLike(), this.positions);
    this.renderer.setPositions(this.positions);
    const exponents = this.shown ? periExponents(this.model.peris, this.animated) : this.model.peris.map(() => [0, 0]);
    this.renderer.draw(exponents, { peris: state.peris, split: state.split });
  }

  /** Split view: the canvas becomes two squares wide, without PERIs on the left. */
  setSplit(on) {
    this.element.classList.toggle("split", on);
    this.canvas.width = on ? 2 * CANVAS_SIZE : CANVAS_SIZE;
    this.dirty = true;
  }

  updateOverlay(now) {
    const s = this.stats.summary(now);
    const frame = this.frame ? `frame ${this.frame.number}` : "waiting for a key packet";
    const latency = s.latency === null ? "latency n/a" : `latency ${Math.round(s.latency)} ms`;
    this.overlay.textContent = `${s.fps.toFixed(1)} fps · ${s.kbps.toFixed(2)} kbit/s · ${latency} · drops ${s.drops} · ${frame}`;
  }

  leave() {
    this.left = true;
    this.renderer?.dispose();
    this.element.remove();
  }
}

function emptyFrameLike() {
  return { mask: new Uint8Array(69), values: new Int32Array(69), viseme: {}, expression: {} };
}

/** Whether a packet's first decision is the key flag set (wire-format.md §2: p0 = 4032 of 4096). */
function isKeyPacket(packet) {
  const code = ((packet[0] << 24) | ((packet[1] ?? 0) << 16) | ((packet[2] ?? 0) << 8) | (packet[3] ?? 0)) >>> 0;
  return code >= ((0xffffffff >>> 12) * 4032) >>> 0;
}

function addFace(stream) {
  if (state.faces.has(stream.stream)) return;
  state.faces.set(stream.stream, new Face(stream));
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

function control(text) {
  let message;
  try {
    message = JSON.parse(text);
  } catch {
    showError(`the server sent a text message that is not JSON: ${text.slice(0, 80)}`);
    return;
  }
  switch (message.type) {
    case "room":
      state.attempts = 0;
      state.ready = state.everReady = true;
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
    const hello = { type: "hello", mode: state.mode };
    if (state.mode === "frame") Object.assign(hello, { size: CANVAS_SIZE });
    if (token) hello.token = token;
    socket.send(JSON.stringify(hello));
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
    if (e.reason) showError(`the server closed the connection: ${e.reason}`);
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
  // A canvas that had a WebGL context cannot give a 2D one: the faces are made again.
  state.socket?.close();
}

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
 * `dropConnection()` closes the socket (the page reconnects).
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
