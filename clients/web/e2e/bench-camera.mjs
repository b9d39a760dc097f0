// The webcam benchmark and the README's figure, in headless Chromium with its fake camera:
//   node bench-camera.mjs CHROMIUM URL ROOM TOKEN OUT_DIR CLIP.mjpeg [SECONDS]
// The studio (/studio?room=ROOM&token=TOKEN&name=cam&camera=1) tracks CLIP (looping, 30 frames
// a second); once calibrated it publishes SECONDS (default 15) with the One Euro filter off, then
// SECONDS with it on (its default parameters), recording each as OUT_DIR/webcam-raw.fap and
// webcam-smoothed.fap (the studio's record button: the frames it published) and measuring, per
// phase, the frames tracked and published per second, the tracker's time per frame and the own
// face's draw time. Then a room viewer watches (a second page, frame mode: the server draws),
// the studio holds the clip's smile, and OUT_DIR/webcam.png is the studio with the image +
// landmarks overlay on, next to that viewer (docs/figures/webcam.png is one, at 3/4 size).
// Prints one JSON object.
// The commands around it are in docs/benchmarks.md ("The webcam").

import { writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { drive, openPage, waitForViewer } from "./cdp.mjs";
import { fakeCameraFlags, openCalibratedStudio } from "./camera-studio.mjs";

const [chromium, url, room, token, out, clip, seconds = "15"] = process.argv.slice(2);
mkdirSync(out, { recursive: true });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const flags = fakeCameraFlags(clip);

/** One phase: the filter on or off for SECONDS; what it published, and how fast. */
async function phase(page, smooth, name) {
  await page.evaluate(`facecastStudio.setFilter({ on: ${smooth} })`);
  await page.evaluate("facecastStudio.record(true)");
  const COUNTS = "({ p: facecastStudio.published(), f: facecastStudio.camera().frames, "
    + "t: performance.now() })";
  const first = await page.evaluate(COUNTS);
  const samples = [];
  const end = Date.now() + Number(seconds) * 1000;
  while (Date.now() < end) {
    await sleep(500);
    samples.push(await page.evaluate(
      "(c => ({ trackMs: c.trackMs, drawMs: c.drawMs }))(facecastStudio.camera())"));
  }
  const last = await page.evaluate(COUNTS);
  await page.evaluate("facecastStudio.record(false)");
  writeFileSync(join(out, `${name}.fap`), await page.evaluate("facecastStudio.recordedText()"));
  const span = (last.t - first.t) / 1000;
  const median = (key) => {
    const v = samples.map((s) => s[key]).filter((x) => x !== null).sort((a, b) => a - b);
    return v.length ? v[Math.floor(v.length / 2)] : null;
  };
  return {
    publishedPerSecond: (last.p - first.p) / span,
    trackedPerSecond: (last.f - first.f) / span,
    trackMs: median("trackMs"),
    drawMs: median("drawMs"),
  };
}

/** Two PNGs side by side (the taller sets the height), drawn by the browser itself. */
async function sideBySide(page, left, right) {
  await page.navigate("about:blank");
  await sleep(200);
  const data = await page.evaluate(`(async () => {
    const load = (b64) => new Promise((resolve, reject) => {
      const i = new Image(); i.onload = () => resolve(i); i.onerror = reject;
      i.src = "data:image/png;base64," + b64; });
    const [a, b] = await Promise.all([load("${left.toString("base64")}"),
      load("${right.toString("base64")}")]);
    const c = document.createElement("canvas");
    c.width = a.width + b.width; c.height = Math.max(a.height, b.height);
    const g = c.getContext("2d"); g.fillStyle = "#1e2127"; g.fillRect(0, 0, c.width, c.height);
    g.drawImage(a, 0, 0); g.drawImage(b, a.width, 0);
    return c.toDataURL("image/png").split(",")[1]; })()`);
  return Buffer.from(data, "base64");
}

await drive(chromium, 1280, 900, async (page, result, browser) => {
  await openCalibratedStudio(page, { url, room, token }, result);
  result.raw = await phase(page, false, "webcam-raw");
  result.smoothed = await phase(page, true, "webcam-smoothed");

  const viewer = await openPage(browser, 560, 900, { newWindow: true });
  // frame mode: the server draws the face (the engine), and this page shows its images.
  await viewer.navigate(`${url}/rooms/${room}?mode=frame`);
  await waitForViewer(viewer, "the viewer to show the studio's face",
    "window.facecastTest && facecastTest.streams().some((f) => f.frame !== null)",
    60000);
  await page.evaluate("facecastStudio.setOverlay(true)");
  await sleep(2000);
  // The figure in the clip's smile: the page holds the tracked frame as soon as the outer
  // corners are stretched (polled by the page itself, no round trip), and the studio's face and
  // the viewer's catch up with that frame.
  // (Unsmoothed: with both pages sharing the machine a few frames of the smile are tracked.)
  await page.evaluate("facecastStudio.setFilter({ on: false })");
  await page.evaluate(`new Promise((resolve, reject) => {
    const end = performance.now() + 30000;
    const poll = () => {
      const faps = facecastStudio.camera().faps ?? [];
      const stretch = faps.filter(([n]) => n === 53 || n === 54).reduce((s, [, v]) => s + v, 0);
      if (stretch > 350) { facecastStudio.holdCamera(true); resolve(stretch); }
      else if (performance.now() > end) reject(new Error("no smile in 30 s"));
      else setTimeout(poll, 20);
    };
    poll(); })`);
  await sleep(3000);
  const studioShot = await page.screenshot();
  const viewerShot = await viewer.screenshot();
  await page.evaluate("facecastStudio.holdCamera(false)");
  writeFileSync(join(out, "webcam.png"), await sideBySide(viewer, studioShot, viewerShot));
  result.errors = await page.evaluate("facecastStudio.errors()");
}, flags);
