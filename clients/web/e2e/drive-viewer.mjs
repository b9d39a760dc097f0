// Drives the viewer in headless Chromium for tests/browser.rs and prints one JSON object of what
// it measured (the Rust test asserts on it):
//   node drive-viewer.mjs CHROMIUM URL ROOM OUT_DIR [PERIOD:FROM:TO] [leave]
// With `leave` it prints a line LEAVE near the end and waits for a line on stdin (the test stops
// the publisher then), then checks that the face goes.
// Screenshots go to OUT_DIR. With PERIOD:FROM:TO the PERI check holds a frame whose number modulo
// PERIOD lies in FROM..=TO (a looping sample's frames where its expression is on).

import { writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { FACE_PIXELS, drive, waitForViewer as waitFor } from "./cdp.mjs";

const [chromium, url, room, out, hold = "1:0:0", leave] = process.argv.slice(2);
const [period, from, to] = hold.split(":").map(Number);
mkdirSync(out, { recursive: true });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// In-page helpers: how many pixels differ from the background, and where two captures differ.
const HELPERS = `
window.__count = (p) => ${FACE_PIXELS}(p).face;
window.__diff = (a, b) => { const h = a.height, w = a.width; let upper = 0, lower = 0, sum = 0;
  for (let y = 0; y < h; y++) for (let x = 0; x < w; x++) { const i = 4 * (y * w + x);
    const d = Math.abs(a.data[i] - b.data[i]) + Math.abs(a.data[i + 1] - b.data[i + 1]) + Math.abs(a.data[i + 2] - b.data[i + 2]);
    if (d > 6) { sum += d; if (y >= h / 2) upper++; else lower++; } }
  return { upper, lower, sum }; };  // readPixels rows run bottom up: y >= h/2 is the top half
`;

await drive(chromium, 1280, 900, async (page, result) => {
  await page.navigate(`${url}/rooms/${room}`);
  await waitFor(page, "the test hook", "!!window.facecastTest && facecastTest.ready");
  result.mode = await page.evaluate("facecastTest.mode()");
  const stream = await waitFor(page, "a drawn face past frame 40", "(facecastTest.streams().find(s => s.drawn && s.frame >= 40) || {}).stream");
  await page.evaluate(HELPERS);
  await sleep(1500); // let the overlay's two-second figures fill
  writeFileSync(join(out, "viewer.png"), await page.screenshot());
  result.streams = await page.evaluate("facecastTest.streams()");
  const first = `facecastTest.pixels(${stream})`;
  result.nonBlank = await page.evaluate(`__count(window.__a = ${first})`);
  await sleep(400);
  result.changed = await page.evaluate(`__diff(__a, ${first})`);
  // Hold one frame, then draw it with and without PERIs.
  await waitFor(page, `a frame in ${hold}`, `(n => n !== null && n % ${period} >= ${from} && n % ${period} <= ${to})(facecastTest.frameNumber(${stream}))`);
  await page.evaluate("facecastTest.pause(true)");
  await sleep(100);
  result.frameNumber = await page.evaluate(`facecastTest.frameNumber(${stream})`);
  result.vertices = await page.evaluate(`Array.from(facecastTest.vertices(${stream}))`);
  await page.evaluate(`window.__on = ${first}`);
  await page.evaluate("facecastTest.setPeris(false)");
  result.frameNumberAfter = await page.evaluate(`facecastTest.frameNumber(${stream})`);
  result.periDiff = await page.evaluate(`__diff(__on, ${first})`);
  writeFileSync(join(out, "viewer-no-peris.png"), await page.screenshot());
  // The orbit camera: a drag across the held face turns it (and dragging back restores it).
  const box = await page.evaluate(`(() => { const r = document.querySelector("figure.face canvas").getBoundingClientRect();
    return [r.left + r.width / 2, r.top + r.height / 2]; })()`);
  await page.evaluate(`window.__still = ${first}`);
  const drag = async (dx) => {
    await page.mouse("mousePressed", box[0], box[1]);
    for (let k = 1; k <= 4; k++) await page.mouse("mouseMoved", box[0] + (dx * k) / 4, box[1]);
    await page.mouse("mouseReleased", box[0] + dx, box[1]);
  };
  await drag(80);
  result.orbitDiff = await page.evaluate(`__diff(__still, ${first})`);
  await drag(-80);
  await page.evaluate("facecastTest.setPeris(true); facecastTest.setSplit(true)");
  await page.evaluate(first);
  writeFileSync(join(out, "viewer-split.png"), await page.screenshot());
  result.errors = await page.evaluate("facecastTest.errors()");
  // A malformed packet (a key packet of syntax version 3) is shown on its face, not swallowed.
  await page.evaluate(`facecastTest.inject(${stream}, [255, 255, 255, 255, 255, 255, 255, 255])`);
  result.badPacketError = await page.evaluate(`facecastTest.faceError(${stream})`);
  writeFileSync(join(out, "viewer-bad-packet.png"), await page.screenshot());
  // The connection drops: the page reconnects (back-off from 0.5 s) and draws the face again.
  await page.evaluate("facecastTest.pause(false); facecastTest.dropConnection()");
  const dropped = Date.now();
  await waitFor(page, "the socket to close", "!facecastTest.ready", 5000);
  await waitFor(page, "the face after reconnecting", "facecastTest.ready && facecastTest.streams().some(s => s.drawn)", 20000);
  result.reconnectedAfterMs = Date.now() - dropped;
  // The WebGL2 context is lost (a GPU reset) and restored: the faces are built and drawn again.
  await page.evaluate(HELPERS);
  const drawnId = await page.evaluate("facecastTest.streams().find((s) => s.drawn).stream");
  await page.evaluate("facecastTest.loseContext(300)");
  result.lostContext = await page.evaluate("facecastTest.context()");
  await waitFor(page, "the context's restore", "(c => !c.lost && c.generation === 1)(facecastTest.context())", 20000);
  await sleep(300);
  result.afterContextLoss = await page.evaluate(`__count(facecastTest.pixels(${drawnId}))`);
  result.contextErrors = await page.evaluate("facecastTest.errors()");
  // The fallback: the server's frames.
  await page.navigate(`${url}/rooms/${room}?mode=frame`);
  await waitFor(page, "the frame-mode page", "!!window.facecastTest && facecastTest.ready && facecastTest.mode() === 'frame'");
  await waitFor(page, "a server-drawn frame", "facecastTest.streams().some(s => s.frame !== null)", 90000);
  await sleep(500);
  await page.evaluate(HELPERS);
  const id = await page.evaluate("facecastTest.streams()[0].stream");
  result.frameModeNonBlank = await page.evaluate(`__count(facecastTest.pixels(${id}))`);
  writeFileSync(join(out, "viewer-frame-mode.png"), await page.screenshot());
  result.frameModeErrors = await page.evaluate("facecastTest.errors()");
  // The publisher leaves: the driver says LEAVE, the test stops it and answers; the face goes.
  if (leave === "leave") {
    process.stdout.write("LEAVE\n");
    // The answer, or the end of stdin (the test is gone): either way, go on and finish.
    await new Promise((resolve) => {
      process.stdin.once("data", resolve);
      process.stdin.once("end", resolve);
    });
    const left = Date.now();
    await waitFor(page, "the face to leave", "facecastTest.streams().length === 0", 20000);
    result.leftAfterMs = Date.now() - left;
  }
  // A room that does not exist says so.
  await page.navigate(`${url}/rooms/nowhere`);
  result.noRoomError = await waitFor(page, "the missing room's message", "window.facecastTest && facecastTest.errors().join(' | ')", 20000);
});
