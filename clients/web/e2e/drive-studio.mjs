// Drives the FAP studio in headless Chromium for tests/browser_studio.rs and prints one JSON
// object of what it saw (the Rust test asserts on it, and watches the room with its own viewer):
//   node drive-studio.mjs CHROMIUM URL ROOM TOKEN OUT_DIR [PEER [BROWS]]
// It joins ROOM as "studio", waits for the other participant PEER (default "peer") to be drawn,
// records, raises the brows with the sliders (FAP31–36 to BROWS, default 600, by their input
// events, as a person's drag sends them), picks the expression joy at intensity 40, stops
// recording, and takes screenshots into OUT_DIR. It prints a line MOVED once the controls are set.
// docs/figures/studio.png is its studio.png against `facecast serve`'s demo room, PEER ada,
// BROWS 250.

import { writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { FACE_PIXELS, drive, waitFor as waitForIn } from "./cdp.mjs";
import { GAZE } from "./gaze.mjs";

const [chromium, url, room, token, out, peer = "peer", brows = "600"] = process.argv.slice(2);
mkdirSync(out, { recursive: true });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const waitFor = (page, what, expression, timeoutMs) =>
  waitForIn(page, what, expression, "window.facecastStudio ? facecastStudio.errors() : 'no test hook'", timeoutMs);

/** Moves the slider of FAP `n` to `value` the way the browser reports a drag: value, then `input`. */
const slide = (n, value) => `(() => { const s = document.querySelector('input[data-fap="${n}"]');
  if (!s) throw new Error("no slider for FAP${n}"); s.value = ${value}; s.dispatchEvent(new Event("input")); return Number(s.value); })()`;

/** Picks option `value` of the select `id` and moves the range `range` to `level`, as a person. */
const pick = (id, value, range, level) => `(() => { const s = document.getElementById("${id}"); s.value = "${value}";
  s.dispatchEvent(new Event("change")); const r = document.getElementById("${range}"); r.value = ${level};
  r.dispatchEvent(new Event("input")); return [s.value, r.value]; })()`;

const COUNT = `(p => ${FACE_PIXELS}(p).face)`;

await drive(chromium, 1400, 1000, async (page, result) => {
  const query = new URLSearchParams({ room, token, name: "studio" });
  await page.navigate(`${url}/studio?${query}`);
  await waitFor(page, "the studio to join and draw", "!!window.facecastStudio && facecastStudio.ready");
  result.sliders = await page.evaluate("document.querySelectorAll('input[data-fap]').length");
  result.others = await waitFor(page, "the peer's face", `(o => o.some(f => f.name === ${JSON.stringify(peer)} && f.frame !== null) && o)(facecastStudio.others())`);
  result.ownPixels = await page.evaluate(`${COUNT}(facecastStudio.pixels())`);
  await page.evaluate("facecastStudio.record(true)");
  // The recording's first frame is the face before the change.
  await waitFor(page, "the recording's first frame", "facecastStudio.recording() >= 1");
  result.slid = [];
  for (const n of [31, 32, 33, 34, 35, 36]) result.slid.push(await page.evaluate(slide(n, Number(brows))));
  result.picked = await page.evaluate(pick("expression", 1, "expression-intensity", 40));
  process.stdout.write("MOVED\n");
  await sleep(1500);
  result.frame = await page.evaluate("facecastStudio.frame()");
  result.raisedPixels = await page.evaluate(`${COUNT}(facecastStudio.pixels())`);
  writeFileSync(join(out, "studio.png"), await page.screenshot());
  await page.evaluate("facecastStudio.record(false)");
  result.recorded = await page.evaluate("facecastStudio.recordedText()");
  result.downloadLabel = await page.evaluate("document.getElementById('download').textContent");
  result.published = await page.evaluate("facecastStudio.published()");
  result.gaze = await page.evaluate(GAZE);
  result.errors = await page.evaluate("facecastStudio.errors()");
  // A wrong token is refused with the server's reason, and the page says so.
  await page.navigate(`${url}/studio?${new URLSearchParams({ room, token: "wrong", name: "intruder" })}`);
  result.refusal = await waitFor(page, "the refusal", "(t => t.startsWith('refused') && t)(document.getElementById('status').textContent)", 20000);
});
