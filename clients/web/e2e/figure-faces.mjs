// Draws FAP frames on the studio's own face in headless Chromium for docs/figures/make.py:
//   node figure-faces.mjs CHROMIUM URL ROOM TOKEN OUT_DIR FRAMES_JSON
// FRAMES_JSON is a file of `[{"name": "laugh", "faps": [[4, -420], …]}, …]`. The page
// joins ROOM as "figures"; for each frame it zeroes every control, sets the frame's FAPs with the
// studio's own setFap (as the sliders do), waits for the page to draw, and writes OUT_DIR/NAME.png,
// the face's canvas alone. It prints one JSON line (cdp.mjs's drive) with each frame's FAPs as the
// page shows them, so a caller can check the page drew what it was asked to.

import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { drive, waitFor as waitForIn } from "./cdp.mjs";

const [chromium, url, room, token, out, framesFile] = process.argv.slice(2);
mkdirSync(out, { recursive: true });
const frames = JSON.parse(readFileSync(framesFile, "utf8"));
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const ERRORS = "window.facecastStudio ? facecastStudio.errors() : 'no test hook'";
const waitFor = (page, what, expression) => waitForIn(page, what, expression, ERRORS);

await drive(chromium, 900, 700, async (page, result) => {
  const query = new URLSearchParams({ room, token, name: "figures" });
  await page.navigate(`${url}/studio?${query}`);
  const ready = "!!window.facecastStudio && facecastStudio.ready";
  await waitFor(page, "the studio to join and draw", ready);
  const clip = await page.evaluate(`(() => { const r = document.getElementById("own-canvas")
    .getBoundingClientRect(); return { x: r.x, y: r.y, width: r.width, height: r.height }; })()`);
  result.frames = [];
  for (const { name, faps } of frames) {
    await page.evaluate("facecastStudio.resetAll()");
    for (const [n, v] of faps) await page.evaluate(`facecastStudio.setFap(${n}, ${v})`);
    await sleep(500);
    await page.evaluate("facecastStudio.pixels() && true");
    const shown = await page.evaluate("facecastStudio.frame()");
    writeFileSync(join(out, `${name}.png`), await page.screenshot(clip));
    result.frames.push({ name, shown });
  }
  result.errors = await page.evaluate("facecastStudio.errors()");
});
