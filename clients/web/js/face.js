// One stream's face on a page: its decoder, stats and overlay, and its model and WebGL2 renderer
// (fap mode) or the server's images (frame mode). The room page (viewer.js) and the FAP studio
// (studio.js) show every stream of a room with it.

import { WireDecoder } from "./wire.js";
import { deform } from "./deform.js";
import { animatedPart, loadModel, periExponents } from "./model.js";
import { FaceRenderer, Orbit, RenderUnavailable } from "./render.js";
import { StreamStats } from "./stats.js";

/**
 * A page's way of showing errors: `show(message, face)` logs the message, keeps it in `kept` (the
 * test hooks read it) and shows it on `face` when given, else in `box` (the last five), returning
 * the line it added there so that a passing condition can take it away.
 */
export function errorShower(box, kept) {
  return (message, face = null) => {
    console.error(message);
    kept.push(message);
    if (face) {
      face.error.textContent = message;
      face.error.hidden = false;
      return null;
    }
    const line = document.createElement("div");
    line.textContent = message;
    box.append(line);
    box.hidden = false;
    while (box.childElementCount > 5) box.firstElementChild.remove();
    return line;
  };
}

/** A control message (a text frame) as an object, or null once `showError` said it is not JSON. */
export function parseControl(text, showError) {
  try {
    return JSON.parse(text);
  } catch {
    showError(`the server sent a text message that is not JSON: ${text.slice(0, 80)}`);
    return null;
  }
}

/** A face's canvas is this many pixels square (two squares wide when split). */
export const CANVAS_SIZE = 384;

/** One stream's face: its decoder, its model and renderer (fap mode) or image (frame mode). */
export class Face {
  /**
   * `info` is the stream as the room message names it; `grid` the element the face joins; `view`
   * the page's settings, read at every draw ({mode, peris, split, paused}); `this.showError(message,
   * face)` shows an error (on the face when `face` is given); `onWebglFailure(message)` is called
   * when WebGL2 cannot draw (the page switches to server-drawn frames).
   */
  constructor({ stream, name, model }, { grid, view, showError, onWebglFailure = () => {} }) {
    this.view = view;
    this.showError = showError;
    this.onWebglFailure = onWebglFailure;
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
    grid.append(this.element);
    if (view.split) this.setSplit(true);
    if (view.mode === "fap") this.load();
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
        this.onWebglFailure(e.message);
      } else {
        this.showError(`face ${this.name}: model ${this.modelName}: ${e.message}`, this);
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
      this.showError(`face ${this.name}: stream ${this.stream}: ${e.message} (waiting for the next key packet)`, this);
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
      (e) => this.showError(`face ${this.name}: frame ${image.frame}: the image does not decode: ${e.message}`, this),
    );
  }

  /** Deforms and draws the newest frame if anything changed. */
  render() {
    if (!this.renderer || !this.dirty) return;
    this.dirty = false;
    if (this.frame && this.frame !== this.shown && !this.view.paused) {
      // What the face animates of the frame, deformed and composed as the engine does.
      this.animated = animatedPart(this.frame, this.model.animated);
      deform(this.model.basis, this.model.mesh.rest, this.animated, this.positions);
      this.shown = this.frame;
    }
    if (!this.shown) deform(this.model.basis, this.model.mesh.rest, emptyFrameLike(), this.positions);
    this.renderer.setPositions(this.positions);
    const exponents = this.shown ? periExponents(this.model.peris, this.animated) : this.model.peris.map(() => [0, 0]);
    this.renderer.draw(exponents, { peris: this.view.peris, split: this.view.split });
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
