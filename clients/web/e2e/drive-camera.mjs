// Drives the studio's camera in headless Chromium for tests/browser_camera.rs and prints one JSON
// object of what it saw (the Rust test watches the studio's stream with its own viewer):
//   node drive-camera.mjs CHROMIUM URL ROOM TOKEN OUT_DIR CLIP.mjpeg [FRAMES [SECONDS]]
// Chromium's fake camera plays CLIP (looping, 30 frames a second); the page is
// /studio?room=ROOM&token=TOKEN&name=cam&camera=1, which joins and starts the camera at once.
// Once the studio has calibrated (the clip's first still second) it prints CALIBRATED, measures
// until the studio has published FRAMES more (default 90) or for SECONDS (default 45), whichever
// comes first (a slow machine tracks fewer frames a second): the tracker's rate and time per
// frame, the frames published; then
// turns the image + landmarks overlay on and leaves OUT_DIR/studio-camera.png.

import { writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { drive } from "./cdp.mjs";
import { fakeCameraFlags, openCalibratedStudio } from "./camera-studio.mjs";

const [chromium, url, room, token, out, clip, frames = "90", seconds = "45"] =
  process.argv.slice(2);
mkdirSync(out, { recursive: true });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const flags = fakeCameraFlags(clip);

await drive(chromium, 1400, 1000, async (page, result) => {
  await openCalibratedStudio(page, { url, room, token }, result);
  process.stdout.write("CALIBRATED\n");
  const COUNTS = "({ p: facecastStudio.published(), f: facecastStudio.camera().frames, "
    + "t: performance.now() })";
  const first = await page.evaluate(COUNTS);
  const samples = [];
  const end = Date.now() + Number(seconds) * 1000;
  let published = first.p;
  while (Date.now() < end && published - first.p < Number(frames)) {
    await sleep(500);
    published = await page.evaluate("facecastStudio.published()");
    samples.push(await page.evaluate(
      "(c => ({ fps: c.fps, trackMs: c.trackMs }))(facecastStudio.camera())"));
  }
  const last = await page.evaluate(COUNTS);
  const span = (last.t - first.t) / 1000;
  result.publishedPerSecond = (last.p - first.p) / span;
  result.trackedPerSecond = (last.f - first.f) / span;
  result.trackMs = samples.reduce((s, x) => s + x.trackMs, 0) / samples.length;
  result.camera = await page.evaluate("facecastStudio.camera()");
  await page.evaluate("facecastStudio.setOverlay(true)");
  await sleep(1500);
  writeFileSync(join(out, "studio-camera.png"), await page.screenshot());
  result.overlayPixels = await page.evaluate(`(() => {
    const c = document.getElementById("camera-canvas");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data; let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] + d[i + 1] + d[i + 2] > 60) n++;
    return n; })()`);
  result.errors = await page.evaluate("facecastStudio.errors()");
}, flags);
