// Drives the viewer across a server restart for tests/browser_restart.rs and prints one JSON
// object of what it saw:
//   node drive-restart.mjs CHROMIUM URL OUT_DIR
// It opens the demo room, waits for its three faces, prints a line RESTART (the test then stops
// the server with SIGTERM and starts a new one on the same address), and waits for the page to
// come back by itself with the new server's faces. Every status line the page shows is logged by
// a MutationObserver, so a short outage cannot slip between two polls. Screenshots go to OUT_DIR.

import { writeFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { drive, waitForViewer as waitFor } from "./cdp.mjs";

const [chromium, url, out] = process.argv.slice(2);
mkdirSync(out, { recursive: true });

const DRAWN = "facecastTest.streams().filter((s) => s.drawn).map((s) => s.name).sort()";

/** Logs every text of the page's status line with the time it appeared. */
const WATCH_STATUS = `(() => { const el = document.getElementById("status"); window.__statuses = [];
  const note = () => window.__statuses.push({ at: Date.now(), text: el.textContent });
  note(); new MutationObserver(note).observe(el, { childList: true, characterData: true, subtree: true }); })()`;

const DOWN = `(window.__statuses.find((s) => s.text.startsWith("disconnected")) || {}).at`;

await drive(chromium, 1200, 900, async (page, result) => {
  await page.navigate(`${url}/rooms/demo`);
  await waitFor(page, "the demo's three faces", `facecastTest.ready && ${DRAWN}.length === 3`);
  result.before = await page.evaluate(DRAWN);
  await page.evaluate(WATCH_STATUS);
  writeFileSync(join(out, "before.png"), await page.screenshot());
  process.stdout.write("RESTART\n");
  // The old server's close, then the page by itself on the new server, all three faces drawn.
  await waitFor(page, "the server's close", `!!${DOWN}`, 30000);
  await waitFor(page, "the faces after the restart", `facecastTest.ready && ${DRAWN}.length === 3`, 60000);
  result.back = Date.now();
  result.down = await page.evaluate(DOWN);
  result.after = await page.evaluate(DRAWN);
  result.statuses = await page.evaluate("window.__statuses.map((s) => s.text)");
  result.errors = await page.evaluate("facecastTest.errors()");
  // The line saying why the connection was lost goes once the room is back.
  result.shownErrors = await page.evaluate(`(b => b.hidden ? "" : b.textContent)(document.getElementById("errors"))`);
  // The faces move on the new server.
  const frames = `facecastTest.streams().map((s) => s.frame)`;
  const first = await page.evaluate(frames);
  await waitFor(page, "the faces to move", `(f => f.some((n, i) => n !== ${JSON.stringify(first)}[i]))(${frames})`, 20000);
  writeFileSync(join(out, "after.png"), await page.screenshot());
});
