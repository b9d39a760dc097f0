// Opens a room of many faces for tests/browser_many.rs and prints one JSON object of what it saw:
//   node drive-many.mjs CHROMIUM URL ROOM COUNT OUT_DIR
// It waits for COUNT faces drawn, then counts the face pixels on each face's own canvas, as the
// page shows it (copied into a 2D canvas, whatever context the face's has; not the test hook's
// read of the drawing context), and takes a screenshot.

import { writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { FACE_PIXELS, drive, waitForViewer as waitFor } from "./cdp.mjs";

const [chromium, url, room, count, out] = process.argv.slice(2);
mkdirSync(out, { recursive: true });

/** Per face canvas on the page: its stream's name, how many pixels are the background colour and
 * how many are not (a lost context's canvas is transparent black: no background at all). */
const SHOWN = `[...document.querySelectorAll("figure.face")].map((f) => {
  const c = f.querySelector("canvas"); const copy = document.createElement("canvas");
  copy.width = c.width; copy.height = c.height; const g = copy.getContext("2d"); g.drawImage(c, 0, 0);
  return { name: f.querySelector("figcaption").textContent, ...${FACE_PIXELS}(g.getImageData(0, 0, c.width, c.height)) }; })`;

await drive(chromium, 1600, 1400, async (page, result) => {
  await page.navigate(`${url}/rooms/${room}`);
  const drawn = `facecastTest.streams().filter((s) => s.drawn).length`;
  await waitFor(page, `${count} faces drawn`, `facecastTest.ready && ${drawn} >= ${count}`, 120000);
  // Let every face paint once more after the last one loaded.
  await new Promise((r) => setTimeout(r, 500));
  result.streams = await page.evaluate(`facecastTest.streams().map((s) => ({ name: s.name, drawn: s.drawn, frame: s.frame }))`);
  result.shown = await page.evaluate(SHOWN);
  result.errors = await page.evaluate("facecastTest.errors()");
  writeFileSync(join(out, "many.png"), await page.screenshot());
});
