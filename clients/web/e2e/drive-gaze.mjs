// Turns the eyes of the studio's own face in headless Chromium for tests/browser_studio.rs and
// prints one JSON object of what it saw:
//   node drive-gaze.mjs CHROMIUM URL ROOM TOKEN OUT_DIR
// It joins ROOM as "studio", waits for its face to be drawn, measures the gaze (gaze.mjs) and
// takes a screenshot of the eyes turned to the face's left into OUT_DIR/gaze.png.

import { writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { FACE_PIXELS, drive, waitFor as waitForIn } from "./cdp.mjs";
import { GAZE } from "./gaze.mjs";

const [chromium, url, room, token, out] = process.argv.slice(2);
mkdirSync(out, { recursive: true });

const waitFor = (page, what, expression, timeoutMs) => waitForIn(page, what, expression,
  "window.facecastStudio ? facecastStudio.errors() : 'no test hook'", timeoutMs);

await drive(chromium, 1400, 1000, async (page, result) => {
  const query = new URLSearchParams({ room, token, name: "studio" });
  await page.navigate(`${url}/studio?${query}`);
  const ready = "!!window.facecastStudio && facecastStudio.ready";
  await waitFor(page, "the studio to join and draw", ready);
  result.ownPixels = await page.evaluate(`${FACE_PIXELS}(facecastStudio.pixels()).face`);
  result.gaze = await page.evaluate(GAZE);
  const look = (v) => `(S => { S.setFap(23, ${v}); S.setFap(24, ${v}); return S.pixels().width; })`
    + "(facecastStudio)";
  await page.evaluate(look(30000));
  writeFileSync(join(out, "gaze.png"), await page.screenshot());
  await page.evaluate(look(0));
  result.errors = await page.evaluate("facecastStudio.errors()");
});
