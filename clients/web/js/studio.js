// The FAP studio (/studio): sliders for the FAPs by group, expression and viseme pickers with
// their intensity, the head's rotation (FAP48–50, group 7); the face drawn here as the viewer
// draws it. It joins a room as a participant (/ws/{room}/participant, with the room's join
// token) and publishes what it shows as `.fap` text (fap-text.js; docs/protocol.md, "Data:
// participant to server"), shows the other participants' faces from the packets the same socket
// brings, and records what it published as a .fap file to download.

import { emptyFrame, parseDataFrame } from "./wire.js";
import { deform } from "./deform.js";
import { animatedPart, loadModel, periExponents } from "./model.js";
import { FaceRenderer, Orbit, onContextRestored, softwareRenderer } from "./render.js";
import { Face, errorShower, parseControl } from "./face.js";
import { fapText, isRefusal, participantHello } from "./protocol.js";
import { fapFile, frameLines, headerLine } from "./fap-text.js";
import { reconnectDelay } from "./reconnect.js";
import { Camera } from "./camera.js";
import { MEASURED, StillWindow, clampFaps, makeNeutral, measureFaps, toFaceSpace }
  from "./face-fap.js";
import { OneEuroBank } from "./one-euro.js";

const FPS = 25;
const FRAME_MS = 1000 / FPS;
/** A still face is published once a second (it is still there); a moving one at FPS. */
const IDLE_MS = 1000;

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const ui = {
  form: $("join"), room: $("room"), token: $("token"), name: $("name"), status: $("status"), errors: $("errors"),
  faps: $("faps"), grid: $("grid"), canvas: $("own-canvas"), overlay: $("own-overlay"), ownName: $("own-name"),
  expression: $("expression"), expressionIntensity: $("expression-intensity"), expressionValue: $("expression-value"),
  viseme: $("viseme"), visemeBlend: $("viseme-blend"), visemeValue: $("viseme-value"),
  reset: $("reset"), record: $("record"), download: $("download"), peris: $("peris"), link: $("link"),
  camera: $("camera"), calibrate: $("calibrate"), cameraOverlay: $("camera-overlay"),
  cameraView: $("camera-view"), cameraCanvas: $("camera-canvas"), cameraStatus: $("camera-status"),
  euroCutoff: $("euro-cutoff"), euroCutoffValue: $("euro-cutoff-value"), euroBeta: $("euro-beta"),
  euroBetaValue: $("euro-beta-value"), euroOn: $("euro-on"),
  studio: document.querySelector("main.studio"),
};

const state = {
  table: null, // GET /api/faps
  frame: emptyFrame(), // what the page shows and publishes (numbers set when published)
  sliders: new Map(), // FAP number → range input
  changed: true, // the frame differs from the last one published
  redraw: true, // the own face needs drawing (the frame, the camera or the PERIs toggle moved)
  model: null,
  renderer: null,
  positions: null,
  socket: null,
  joined: false,
  attempts: 0,
  wanted: null, // {room, token, name} once the form was sent
  published: 0,
  lastNumber: -1,
  lastSent: -Infinity,
  startedAt: 0,
  sentHeader: false,
  recording: null, // frames published while recording
  recorded: [],
  faces: new Map(), // the others: stream id → Face
  view: { mode: "fap", peris: true, split: false, paused: false }, // what the others' faces follow
  errors: [],
  cam: null, // the camera's state while it is on (below)
  drawMs: null, // the own face's draw time until the GPU finished it, ms (a moving mean)
  drawStarted: null, // when the own face's last draw began, until the GPU has finished it
  nextDrawAt: 0, // while the camera runs, the own face draws again no sooner (ownDrawAllowed)
  software: false, // whether WebGL is a software renderer here
  camera: null, // the Camera, made at its first use
};

const showError = errorShower(ui.errors, state.errors);

// ---- controls ----

function option(select, value, text) {
  const o = document.createElement("option");
  o.value = value;
  o.textContent = text;
  select.append(o);
}

function buildControls(table) {
  table.expressions.forEach((name, i) => option(ui.expression, i, `${i} ${name}`));
  table.visemes.forEach((v) => option(ui.viseme, v.viseme, `${v.viseme} ${v.name}${v.phonemes === "none" ? "" : ` (${v.phonemes})`}`));
  for (const group of table.groups.filter((g) => g.group >= 2)) {
    const details = document.createElement("details");
    details.open = group.group === 2 || group.group === 4 || group.group === 7;
    const summary = document.createElement("summary");
    summary.textContent = `${group.group} · ${group.name} (FAP${group.first}–${group.last})`;
    details.append(summary);
    for (const fap of table.faps.filter((f) => f.group === group.group)) details.append(slider(fap));
    ui.faps.append(details);
  }
}

function slider(fap) {
  const row = document.createElement("label");
  row.className = "fap";
  const name = document.createElement("span");
  name.textContent = `${fap.fap} ${fap.name}`;
  name.title = `${fap.unit}${fap.positive ? `, positive: ${fap.positive}` : ""}; the server accepts ±${fap.limit}`;
  const input = document.createElement("input");
  input.type = "range";
  input.min = -fap.slider;
  input.max = fap.slider;
  input.step = 1;
  input.value = 0;
  input.dataset.fap = fap.fap;
  const value = document.createElement("output");
  value.textContent = "0";
  input.addEventListener("input", () => setFap(fap.fap, Number(input.value)));
  input.addEventListener("dblclick", () => setFap(fap.fap, 0));
  row.append(name, input, value);
  state.sliders.set(fap.fap, { input, value });
  return row;
}

/** The controls moved: the frame is published at the next slot and drawn at the next paint. */
function frameChanged() {
  state.changed = true;
  state.redraw = true;
}

/** Sets FAP `n` (3..68) to `v`: in the mask while it is not 0. */
function setFap(n, v) {
  const s = state.sliders.get(n);
  if (!s) throw new Error(`FAP${n} has no slider`);
  const value = Math.max(Number(s.input.min), Math.min(Number(s.input.max), Math.round(v)));
  s.input.value = value;
  s.value.textContent = String(value);
  state.frame.values[n] = value;
  state.frame.mask[n] = value !== 0 ? 1 : 0;
  frameChanged();
}

/** FAP2: expression `select` (0..6) at `intensity` (0..63); neutral or 0 leaves the mask. */
function setExpression(select, intensity) {
  ui.expression.value = select;
  ui.expressionIntensity.value = intensity;
  ui.expressionValue.textContent = String(intensity);
  state.frame.expression = { select1: select, intensity1: intensity, select2: 0, intensity2: 0, init_face: false, def: false };
  state.frame.mask[2] = select !== 0 && intensity > 0 ? 1 : 0;
  frameChanged();
}

/** FAP1: viseme `select` (0..14) at `blend` (0..63, all of it on the viseme at 63). */
function setViseme(select, blend) {
  ui.viseme.value = select;
  ui.visemeBlend.value = blend;
  ui.visemeValue.textContent = String(blend);
  state.frame.viseme = { select1: select, select2: 0, blend, def: false };
  state.frame.mask[1] = select !== 0 && blend > 0 ? 1 : 0;
  frameChanged();
}

function resetAll() {
  for (const n of state.sliders.keys()) setFap(n, 0);
  setExpression(0, 0);
  setViseme(0, 0);
}

ui.expression.addEventListener("change", () => setExpression(Number(ui.expression.value), Number(ui.expressionIntensity.value)));
ui.expressionIntensity.addEventListener("input", () => setExpression(Number(ui.expression.value), Number(ui.expressionIntensity.value)));
ui.viseme.addEventListener("change", () => setViseme(Number(ui.viseme.value), Number(ui.visemeBlend.value)));
ui.visemeBlend.addEventListener("input", () => setViseme(Number(ui.viseme.value), Number(ui.visemeBlend.value)));
ui.reset.addEventListener("click", resetAll);
ui.peris.addEventListener("change", () => {
  state.view.peris = ui.peris.checked;
  state.redraw = true;
  for (const f of state.faces.values()) f.dirty = true;
});

// ---- recording ----

/** A recording starts with the face as it is: the current frame goes out at the next slot. */
function startRecording() {
  state.recording = [];
  state.changed = true;
  ui.record.textContent = "stop";
  ui.download.disabled = true;
}

function stopRecording() {
  state.recorded = state.recording ?? [];
  state.recording = null;
  ui.record.textContent = "record";
  ui.download.disabled = state.recorded.length === 0;
  ui.download.textContent = `download .fap (${state.recorded.length} frames)`;
}

function recordedText() {
  return fapFile(ui.name.value || "studio", FPS, state.recorded);
}

ui.record.addEventListener("click", () => (state.recording ? stopRecording() : startRecording()));
ui.download.addEventListener("click", () => {
  const blob = new Blob([recordedText()], { type: "text/plain" });
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = `${ui.name.value || "studio"}.fap`;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
});

// ---- the camera ----

/**
 * The One Euro filter runs on each FAP in the neutral face's own scale, so that one beta suits
 * them all: displacements in FAPU0 (value / 1024: a share of the mouth width, eye separation…),
 * angles in radians.
 */
const filterScale = (n) =>
  (state.table.faps.find((f) => f.fap === n)?.unit === "AU" ? 1e-5 : 1 / 1024);

function euroParams() {
  return { minCutoff: Number(ui.euroCutoff.value), beta: Number(ui.euroBeta.value), dCutoff: 1 };
}

function setCamera(on) {
  ui.camera.checked = on;
  if (on && !state.cam) {
    if (!state.table) return showError("the camera needs the FAP table (GET /api/faps)");
    state.cam = {
      still: new StillWindow(), neutral: null, filters: new OneEuroBank(euroParams()),
      scales: new Map(MEASURED.map((n) => [n, filterScale(n)])), faps: null, face: false,
    };
    state.camera ??= new Camera({
      overlay: ui.cameraCanvas, onFrame: cameraFrame, onError: cameraError,
    });
    state.camera.showOverlay = ui.cameraOverlay.checked;
    ui.calibrate.disabled = false;
    state.camera.start();
  } else if (!on && state.cam) {
    state.camera.stop();
    state.cam = null;
    ui.calibrate.disabled = true;
    for (const n of MEASURED) if (state.sliders.has(n)) setFap(n, 0);
  }
}

function cameraError(message) {
  showError(message);
  if (state.cam) setCamera(false);
}

/** The next still second is the neutral face (the FAPs are 0 until then). */
function calibrate() {
  if (!state.cam) return;
  state.cam.still.reset();
  state.cam.neutral = null;
}

function setOverlay(on) {
  ui.cameraOverlay.checked = on;
  ui.cameraView.hidden = !on;
  ui.studio.classList.toggle("with-camera", on);
  if (state.camera) {
    state.camera.showOverlay = on;
    if (on) state.camera.draw();
  }
}

function setFilter({
  minCutoff = Number(ui.euroCutoff.value), beta = Number(ui.euroBeta.value), on = ui.euroOn.checked,
}) {
  if (on !== ui.euroOn.checked) state.cam?.filters.reset();
  ui.euroOn.checked = on;
  ui.euroCutoff.value = minCutoff;
  ui.euroBeta.value = beta;
  ui.euroCutoffValue.textContent = String(minCutoff);
  ui.euroBetaValue.textContent = String(beta);
  state.cam?.filters.set(euroParams());
}

/** A tracked frame: the neutral face first, then the FAPs, filtered, into the published frame. */
function cameraFrame(landmarks, { t, width, height }) {
  const cam = state.cam;
  if (!cam) return;
  cam.face = !!landmarks;
  if (!landmarks) return;
  const points = toFaceSpace(landmarks, width, height);
  if (!cam.neutral) {
    const mean = cam.still.push(t, points);
    if (!mean) return;
    try {
      cam.neutral = makeNeutral(mean);
    } catch (e) {
      showError(`calibration: ${e.message}`);
      cam.still.reset();
      return;
    }
    cam.filters.reset();
  }
  const { values } = measureFaps(cam.neutral, points, state.table.faps);
  for (const n of MEASURED) {
    if (values[n] === undefined || !ui.euroOn.checked) continue;
    const k = cam.scales.get(n);
    values[n] = cam.filters.filter(n, values[n] * k, t) / k;
  }
  cam.faps = clampFaps(values, state.table.faps);
  // A constant mask while the camera runs: a FAP at 0 says "neutral", and packets stay small.
  for (const [n, v] of cam.faps) {
    state.frame.values[n] = v;
    state.frame.mask[n] = 1;
  }
  cam.slidersStale = true;
  frameChanged();
}

/** How often the sliders show the camera's FAPs, ms (each update lays the controls out). */
const CAMERA_SLIDERS_MS = 250;

function showCameraFaps(now) {
  const cam = state.cam;
  if (!cam?.slidersStale || now - (cam.slidersAt ?? 0) < CAMERA_SLIDERS_MS) return;
  for (const [n, v] of cam.faps) {
    const s = state.sliders.get(n);
    if (s) {
      s.input.value = v;
      s.value.textContent = String(v);
    }
  }
  cam.slidersStale = false;
  cam.slidersAt = now;
}

function cameraStatus() {
  if (!state.cam) return "off";
  const { fps, trackMs } = state.camera.stats();
  const tracking = `${fps.toFixed(1)} frames/s tracked, ${trackMs.toFixed(1)} ms each`;
  if (!state.camera.mesh) return "starting: the camera and the face tracker…";
  if (!state.cam.face) return `no face in view · ${tracking}`;
  if (!state.cam.neutral) {
    const m = state.cam.still.motion;
    const motion = m === null ? "" : ` (motion ${m.toFixed(3)})`;
    return `calibrating: hold a neutral face still for 1 s${motion}`;
  }
  return `tracking · ${tracking}`;
}

ui.camera.addEventListener("change", () => setCamera(ui.camera.checked));
ui.calibrate.addEventListener("click", calibrate);
ui.cameraOverlay.addEventListener("change", () => setOverlay(ui.cameraOverlay.checked));
ui.euroCutoff.addEventListener("input", () => setFilter({}));
ui.euroBeta.addEventListener("input", () => setFilter({}));
ui.euroOn.addEventListener("change", () => {
  state.cam?.filters.reset();
  setFilter({});
});

// ---- the socket ----

function join(wanted) {
  state.wanted = wanted;
  const url = new URL(location.href);
  url.searchParams.set("room", wanted.room);
  url.searchParams.set("name", wanted.name);
  history.replaceState(null, "", url.pathname + url.search); // the token stays out of the address
  ui.link.innerHTML = "";
  const watch = document.createElement("a");
  watch.href = `/rooms/${encodeURIComponent(wanted.room)}`;
  watch.textContent = `watch room ${wanted.room}`;
  watch.target = "_blank";
  ui.link.append(watch);
  state.socket?.close();
  connect();
}

function connect() {
  const { room, token, name } = state.wanted;
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  const socket = new WebSocket(`${scheme}//${location.host}/ws/${encodeURIComponent(room)}/participant`);
  socket.binaryType = "arraybuffer";
  state.socket = socket;
  ui.status.textContent = `joining room ${room} as ${name}…`;
  socket.onopen = () => socket.send(JSON.stringify(participantHello({ name, token })));
  socket.onmessage = (e) => (typeof e.data === "string" ? control(e.data) : data(e.data));
  socket.onclose = (e) => {
    if (state.socket !== socket) return;
    const wasJoined = state.joined;
    state.joined = false;
    clearFaces();
    ui.overlay.textContent = "not joined";
    // A refusal (wrong token, name taken) does not get better by retrying.
    if (isRefusal(e.code)) {
      ui.status.textContent = `refused: ${e.reason || `code ${e.code}`}`;
      return;
    }
    const delay = reconnectDelay(state.attempts);
    state.attempts += 1;
    const why = e.reason ? `: ${e.reason}` : e.code === 1006 ? " (the connection failed)" : ` (code ${e.code})`;
    ui.status.textContent = `${wasJoined ? "disconnected" : "could not join"}${why}; trying again in ${(delay / 1000).toFixed(1)} s`;
    setTimeout(() => state.socket === socket && connect(), delay);
  };
}

function control(text) {
  const message = parseControl(text, showError);
  if (!message) return;
  switch (message.type) {
    case "room":
      state.joined = true;
      state.attempts = 0;
      state.sentHeader = false; // each socket is a new text input on the server
      state.startedAt = performance.now();
      state.lastNumber = -1;
      state.changed = true;
      clearFaces();
      message.streams.forEach(addFace);
      ui.ownName.textContent = `${state.wanted.name} (you, stream ${message.you})`;
      ui.status.textContent = `in room ${message.room} as ${state.wanted.name}: ${message.streams.length} other participant(s), ${message.viewers} viewer(s)`;
      break;
    case "joined":
      addFace(message);
      break;
    case "left":
      state.faces.get(message.stream)?.leave();
      state.faces.delete(message.stream);
      break;
    case "error":
      showError(`server: ${message.code}: ${message.message}`);
      break;
    default:
      break;
  }
}

function data(buffer) {
  const bytes = new Uint8Array(buffer);
  try {
    const parsed = parseDataFrame(bytes);
    if (!parsed.image) state.faces.get(parsed.stream)?.packet(bytes.length, parsed.packet);
  } catch (e) {
    showError(`a binary message the page cannot read: ${e.message}`);
  }
}

function addFace(info) {
  if (state.faces.has(info.stream)) return;
  state.faces.set(info.stream, new Face(info, { grid: ui.grid, view: state.view, showError }));
}

function clearFaces() {
  for (const f of state.faces.values()) f.leave();
  state.faces.clear();
}

/** Publishes the current frame if it changed (or a second passed), numbered by the clock. */
function publish(now) {
  if (!state.joined || state.socket?.readyState !== WebSocket.OPEN) return;
  if (!state.changed && now - state.lastSent < IDLE_MS) return;
  // One frame per 40 ms slot of the clock at most: a change within the slot waits for the next.
  const number = Math.floor((now - state.startedAt) / FRAME_MS);
  if (number <= state.lastNumber) return;
  const frame = { ...state.frame, number, mask: state.frame.mask.slice(), values: state.frame.values.slice() };
  let text = frameLines(frame);
  if (!state.sentHeader) {
    // The declared count of a live stream is not known; the server does not go by it.
    text = headerLine(state.wanted.name, FPS, 0) + text;
    state.sentHeader = true;
  }
  state.socket.send(JSON.stringify(fapText(text)));
  state.lastNumber = number;
  state.lastSent = now;
  state.changed = false;
  state.published += 1;
  state.recording?.push(frame);
}

// ---- drawing ----

async function loadOwnFace() {
  try {
    state.model = await loadModel("default");
    state.renderer = new FaceRenderer(ui.canvas, state.model);
    state.software = softwareRenderer();
    state.renderer.orbit = new Orbit(ui.canvas, () => (state.redraw = true));
    state.positions = new Float32Array(state.model.mesh.rest.length);
    state.redraw = true;
  } catch (e) {
    showError(`the studio cannot draw its face: ${e.message}`);
  }
}

function drawOwn() {
  if (!state.renderer) return;
  const animated = animatedPart(state.frame, state.model.animated);
  deform(state.model.basis, state.model.mesh.rest, animated, state.positions);
  state.renderer.setPositions(state.positions);
  // With the camera on, the next draw waits for this one to be done on the GPU (ownDrawAllowed).
  state.renderer.draw(periExponents(state.model.peris, animated),
    { peris: state.view.peris, fence: !!state.cam });
}

// A restored WebGL2 context has nothing drawn: the studio's face and the others draw again.
onContextRestored(() => {
  state.redraw = true;
  for (const f of state.faces.values()) f.dirty = true;
});

/**
 * While the camera runs, the own face draws only once the GPU has finished its last draw (a
 * fence), so that its work never queues up before the tracker's own image upload and read-back;
 * on a software renderer (a face takes about 250 ms of SwiftShader) also no more than twice a
 * second, so that the tracker keeps most of the machine. On a GPU it redraws at every frame.
 */
const CAMERA_SOFTWARE_DRAW_MS = 500;

/** Whether the own face may draw now; notes when the GPU finished the last draw. */
function ownDrawAllowed(now) {
  if (!state.cam) return true;
  if (state.drawStarted !== null) {
    if (!state.renderer.drawFinished()) return false;
    const ms = now - state.drawStarted;
    state.drawMs = state.drawMs === null ? ms : 0.8 * state.drawMs + 0.2 * ms;
    state.nextDrawAt = state.drawStarted + (state.software ? CAMERA_SOFTWARE_DRAW_MS : 0);
    state.drawStarted = null;
  }
  return now >= state.nextDrawAt;
}

function animate(now) {
  publish(now);
  showCameraFaps(now);
  if (state.redraw && state.renderer && ownDrawAllowed(now)) {
    drawOwn();
    state.drawStarted = now;
    state.redraw = false;
  }
  if (now - (state.statusAt ?? 0) > 250) {
    ui.cameraStatus.textContent = cameraStatus();
    state.statusAt = now;
  }
  ui.overlay.textContent = state.joined
    ? `publishing · ${state.published} frames sent · frame ${state.lastNumber}${state.recording ? ` · recording ${state.recording.length}` : ""}`
    : "not joined";
  for (const face of state.faces.values()) {
    face.render();
    face.updateOverlay(now);
  }
  requestAnimationFrame(animate);
}

ui.form.addEventListener("submit", (e) => {
  e.preventDefault();
  join({ room: ui.room.value.trim(), token: ui.token.value.trim(), name: ui.name.value.trim() });
});

async function start() {
  ui.room.value = params.get("room") ?? "demo";
  ui.name.value = params.get("name") ?? "studio";
  ui.token.value = params.get("token") ?? "";
  try {
    const response = await fetch("/api/faps");
    if (!response.ok) throw new Error(`${response.status} ${response.statusText}`);
    state.table = await response.json();
    buildControls(state.table);
  } catch (e) {
    showError(`GET /api/faps: ${e.message}: the studio has no FAP table to build its sliders from`);
  }
  await loadOwnFace();
  requestAnimationFrame(animate);
  if (params.get("token") && params.get("room")) join({ room: ui.room.value, token: ui.token.value, name: ui.name.value });
  if (params.get("camera") === "1") setCamera(true);
}

start();

/**
 * For tests only (tests/browser_studio.rs drives it through the DevTools protocol); not an API.
 * `setFap(n, v)`, `setExpression`, `setViseme` move the controls as a person would; `frame()`
 * is what the page shows; `published()` how many frames it sent; `record(on)`, `recording()`
 * (its frames so far, or null) and `recordedText()` the .fap file the download button gives;
 * `others()` the other faces; `setCamera(on)`, `calibrate()`, `setOverlay(on)`,
 * `setFilter({minCutoff, beta, on})` as the camera's controls do, `holdCamera(on)` holds the
 * last tracked frame (for figures), and `camera()` its state: whether
 * it runs and is calibrated, the neutral face's FAPU0, the last FAPs it measured, its tracking
 * rate and time per frame.
 */
window.facecastStudio = {
  get ready() {
    return state.joined && !!state.renderer;
  },
  errors: () => [...state.errors],
  setFap,
  setExpression,
  setViseme,
  resetAll,
  frame: () => ({ mask: [...state.frame.mask], values: [...state.frame.values], number: state.lastNumber }),
  published: () => state.published,
  record: (on) => (on ? startRecording() : stopRecording()),
  recording: () => state.recording?.length ?? null,
  recordedText,
  others: () => [...state.faces.values()].map((f) => ({ stream: f.stream, name: f.name, frame: f.frame?.number ?? null })),
  setCamera,
  calibrate,
  setOverlay,
  setFilter,
  holdCamera: (on) => state.camera?.hold(on),
  camera: () => ({
    on: !!state.cam,
    started: !!state.camera?.mesh && !!state.cam,
    face: state.cam?.face ?? false,
    calibrated: !!state.cam?.neutral,
    motion: state.cam?.still.motion ?? null,
    fapu0: state.cam?.neutral?.fapu0 ?? null,
    faps: state.cam?.faps ?? null,
    frames: state.camera?.frames ?? 0,
    drawMs: state.drawMs,
    software: state.software,
    ...(state.camera ? state.camera.stats() : {}),
  }),
  pixels: () => {
    drawOwn();
    return { width: ui.canvas.width, height: ui.canvas.height, data: state.renderer.readPixels() };
  },
};
