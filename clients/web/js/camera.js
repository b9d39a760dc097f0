// The studio's camera: the webcam's video (getUserMedia) and MediaPipe face mesh tracking it in
// the page, offline, from the files facecast serves (`/web/vendor/face_mesh/`, npm
// @mediapipe/face_mesh 0.4.1657299874: its PROVENANCE.md). It reports each tracked frame's
// landmarks (478, the irises included) and draws, on demand, the image with the landmarks over
// it. It touches the page only through the elements it is given (a <video> it creates, unattached,
// and the overlay canvas); what the landmarks mean is face-fap.js's business.

import { FEATURE_POINTS } from "./face-fap.js";

const BASE = "/web/vendor/face_mesh/";

/** Loads a classic script once per page (face_mesh.js defines the global `FaceMesh`). */
const scripts = new Map();
function loadScript(src) {
  if (!scripts.has(src)) {
    scripts.set(src, new Promise((resolve, reject) => {
      const s = document.createElement("script");
      s.src = src;
      s.onload = resolve;
      s.onerror = () => reject(new Error(`${src} did not load`));
      document.head.append(s);
    }));
  }
  return scripts.get(src);
}

const FEATURE_SET = new Set(Object.values(FEATURE_POINTS));

/** How long the tracking statistics look back, in ms. */
const STATS_MS = 2000;

export class Camera {
  /**
   * `overlay`: the canvas the image and landmarks are drawn on while `showOverlay`;
   * `onFrame(landmarks | null, {t, width, height, trackMs})` for each tracked frame (null: no
   * face found), t in seconds of the page's clock; `onError(message)`.
   */
  constructor({ overlay, onFrame, onError }) {
    Object.assign(this, { overlay, onFrame, onError });
    this.video = document.createElement("video");
    this.video.muted = true;
    this.video.playsInline = true;
    this.stream = null;
    this.mesh = null;
    this.running = false;
    this.showOverlay = false;
    this.tracked = []; // [{at, trackMs, face}] over the last STATS_MS
    this.frames = 0;
    this.lastLandmarks = null;
    this.held = false;
  }

  /** Opens the camera and starts tracking; resolves once the tracker has its models. */
  async start() {
    if (this.running) return;
    this.running = true;
    try {
      // The tracker first, then the camera: its first frames are tracked (and calibrate).
      if (!this.mesh) {
        await loadScript(`${BASE}face_mesh.js`);
        const mesh = new window.FaceMesh({ locateFile: (file) => `${BASE}${file}` });
        // The confidences stay at their defaults (0.5): in this version setting
        // minDetectionConfidence replaces the detector's options with that one field, and the
        // graph then fails ("options_.has_num_classes()", MediaPipe issue 3504).
        mesh.setOptions({ refineLandmarks: true, useCpuInference: true });
        mesh.onResults((r) => (this.results = r));
        await mesh.initialize();
        // One image first: the graph's first frame compiles and allocates (seconds on a
        // software renderer), which would otherwise eat the camera's first, calibrating second.
        const blank = document.createElement("canvas");
        Object.assign(blank, { width: 640, height: 480 });
        await mesh.send({ image: blank });
        this.mesh = mesh;
      }
      if (!this.running) return;
      this.stream = await navigator.mediaDevices.getUserMedia({
        video: { width: { ideal: 640 }, height: { ideal: 480 }, frameRate: { ideal: 30 } },
        audio: false,
      });
      this.video.srcObject = this.stream;
      await this.video.play();
      if (this.running) this.loop();
    } catch (e) {
      this.stop();
      this.onError(`the camera: ${e.message ?? e}`);
    }
  }

  /** Holds the last tracked frame (its landmarks and image stay; new frames are not tracked). */
  hold(on) {
    this.held = on;
  }

  stop() {
    this.running = false;
    this.stream?.getTracks().forEach((t) => t.stop());
    this.stream = null;
    this.video.srcObject = null;
    this.lastLandmarks = null;
  }

  /** Tracks each new video frame, one at a time (a frame that comes while busy is skipped). */
  async loop() {
    let lastTime = -1;
    while (this.running) {
      await new Promise((r) => (this.video.requestVideoFrameCallback
        ? this.video.requestVideoFrameCallback(() => r())
        : requestAnimationFrame(() => r())));
      const same = this.video.currentTime === lastTime;
      if (!this.running || this.held || this.video.readyState < 2 || same) continue;
      lastTime = this.video.currentTime;
      const started = performance.now();
      this.results = null;
      try {
        await this.mesh.send({ image: this.video });
      } catch (e) {
        this.onError(`the face tracker: ${e.message ?? e}`);
        this.stop();
        return;
      }
      const now = performance.now();
      const trackMs = now - started;
      const landmarks = this.results?.multiFaceLandmarks?.[0] ?? null;
      this.frames += 1;
      this.tracked.push({ at: now, trackMs, face: !!landmarks });
      while (this.tracked.length && now - this.tracked[0].at > STATS_MS) this.tracked.shift();
      this.lastLandmarks = landmarks;
      const { videoWidth: width, videoHeight: height } = this.video;
      if (this.showOverlay) this.draw(landmarks);
      this.onFrame(landmarks, { t: now / 1000, width, height, trackMs });
    }
  }

  /** Tracked frames per second, the mean tracking time (ms) and the share with a face. */
  stats() {
    const n = this.tracked.length;
    if (n < 2) return { fps: 0, trackMs: n ? this.tracked[0].trackMs : 0, faces: 0 };
    const span = (this.tracked[n - 1].at - this.tracked[0].at) / 1000;
    const sum = this.tracked.reduce((s, f) => s + f.trackMs, 0);
    return {
      fps: (n - 1) / span,
      trackMs: sum / n,
      faces: this.tracked.filter((f) => f.face).length / n,
    };
  }

  /** The camera image and the landmarks (feature points larger) on the overlay canvas. */
  draw(landmarks = this.lastLandmarks) {
    const c = this.overlay;
    const { videoWidth: w, videoHeight: h } = this.video;
    if (!w || !h) return;
    if (c.width !== w || c.height !== h) Object.assign(c, { width: w, height: h });
    const g = c.getContext("2d");
    g.drawImage(this.video, 0, 0, w, h);
    if (!landmarks) return;
    g.fillStyle = "rgba(120, 230, 255, 0.8)";
    for (const p of landmarks) g.fillRect(p.x * w - 0.75, p.y * h - 0.75, 1.5, 1.5);
    g.fillStyle = "rgb(255, 200, 60)";
    for (const i of FEATURE_SET) {
      const p = landmarks[i];
      if (p) g.fillRect(p.x * w - 2, p.y * h - 2, 4, 4);
    }
  }
}
