// A minimal DevTools-protocol client over --remote-debugging-pipe (file descriptors 3 and 4,
// NUL-separated JSON): enough to open a page, evaluate in it and take screenshots, with no npm
// package. Used by drive-viewer.mjs and drive-studio.mjs.

import { spawn } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

export const CHROMIUM_FLAGS = [
  "--headless",
  "--no-sandbox",
  "--use-angle=swiftshader",
  "--enable-unsafe-swiftshader",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  "--no-first-run",
  "--disable-quic",
  "--remote-debugging-pipe",
];

/**
 * An in-page function (source text) counting how many pixels of `{data}` (RGBA) differ from the
 * pages' background colour (40, 44, 52) by more than 24 levels summed, and how many do not:
 * `{face, background}`.
 */
export const FACE_PIXELS = `(p => { let face = 0, background = 0; for (let i = 0; i < p.data.length; i += 4) {
  if (Math.abs(p.data[i] - 40) + Math.abs(p.data[i + 1] - 44) + Math.abs(p.data[i + 2] - 52) > 24) face++; else background++; }
  return { face, background }; })`;

export async function launch(executable, extraFlags = []) {
  const profile = mkdtempSync(join(tmpdir(), "facecast-chromium-"));
  const flags = [...CHROMIUM_FLAGS, ...extraFlags, `--user-data-dir=${profile}`, "about:blank"];
  const child = spawn(executable, flags, {
    stdio: ["ignore", "ignore", "pipe", "pipe", "pipe"],
  });
  let stderr = "";
  child.stdio[2].on("data", (d) => (stderr = (stderr + d).slice(-4000)));
  const toBrowser = child.stdio[3];
  const fromBrowser = child.stdio[4];
  let nextId = 1;
  const waiting = new Map();
  const listeners = [];
  let buffer = "";
  fromBrowser.on("data", (chunk) => {
    buffer += chunk.toString("utf8");
    let end;
    while ((end = buffer.indexOf("\0")) >= 0) {
      const message = JSON.parse(buffer.slice(0, end));
      buffer = buffer.slice(end + 1);
      if (message.id && waiting.has(message.id)) {
        const { resolve, reject, method } = waiting.get(message.id);
        waiting.delete(message.id);
        if (message.error) reject(new Error(`${method}: ${message.error.message}`));
        else resolve(message.result);
      } else {
        listeners.forEach((l) => l(message));
      }
    }
  });
  const exited = new Promise((resolve) => child.on("exit", resolve));
  exited.then(() => {
    for (const { reject, method } of waiting.values()) reject(new Error(`${method}: chromium exited\n${stderr}`));
  });
  const send = (method, params = {}, sessionId) =>
    new Promise((resolve, reject) => {
      const id = nextId++;
      waiting.set(id, { resolve, reject, method });
      toBrowser.write(JSON.stringify({ id, method, params, ...(sessionId ? { sessionId } : {}) }) + "\0");
    });
  const close = async () => {
    try {
      await Promise.race([send("Browser.close"), new Promise((r) => setTimeout(r, 3000))]);
    } catch {
      // already gone
    }
    child.kill();
    await exited;
    // Chromium's helper processes may still be writing to the profile for a moment.
    try {
      rmSync(profile, { recursive: true, force: true, maxRetries: 10, retryDelay: 100 });
    } catch (e) {
      process.stderr.write(`left the profile ${profile}: ${e.message}\n`);
    }
  };
  return { send, close, onEvent: (l) => listeners.push(l), stderr: () => stderr };
}

/**
 * Polls `expression` in `page` every 100 ms until it is truthy, and returns it; after `timeoutMs`
 * throws, naming `what`, the value of `errorsExpression` (the page's own error list) and the
 * console.
 */
export async function waitFor(page, what, expression, errorsExpression, timeoutMs = 60000) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const value = await page.evaluate(expression).catch(() => null);
    if (value) return value;
    if (Date.now() > end) {
      const errors = await page.evaluate(errorsExpression).catch((e) => e.message);
      throw new Error(`timed out waiting for ${what}; page errors: ${JSON.stringify(errors)}; console: ${page.console.join(" | ")}`);
    }
    await new Promise((r) => setTimeout(r, 100));
  }
}

/** `waitFor` on the room page, naming its own error list (`window.facecastTest.errors()`). */
export function waitForViewer(page, what, expression, timeoutMs) {
  return waitFor(page, what, expression, "window.facecastTest ? facecastTest.errors() : 'no test hook'", timeoutMs);
}

/**
 * A page (tab) of `browser` with the methods the driver needs; with `newWindow`, in a window of
 * its own, so that it and the pages before it are all visible (a tab in front hides the others).
 */
export async function openPage(browser, width, height, { newWindow = false } = {}) {
  const { targetId } = await browser.send("Target.createTarget", { url: "about:blank", newWindow });
  const { sessionId } = await browser.send("Target.attachToTarget", { targetId, flatten: true });
  const send = (method, params) => browser.send(method, params, sessionId);
  const consoleLines = [];
  browser.onEvent((m) => {
    if (m.sessionId !== sessionId) return;
    if (m.method === "Runtime.consoleAPICalled") consoleLines.push(`${m.params.type}: ${m.params.args.map((a) => a.value ?? a.description).join(" ")}`);
    if (m.method === "Runtime.exceptionThrown") consoleLines.push(`exception: ${m.params.exceptionDetails.exception?.description ?? m.params.exceptionDetails.text}`);
  });
  await send("Runtime.enable");
  await send("Page.enable");
  await send("Emulation.setDeviceMetricsOverride", { width, height, deviceScaleFactor: 1, mobile: false });
  return {
    console: consoleLines,
    navigate: (url) => send("Page.navigate", { url }),
    /** Evaluates `expression` (awaiting a promise) and returns its value. */
    async evaluate(expression) {
      const r = await send("Runtime.evaluate", { expression, awaitPromise: true, returnByValue: true });
      if (r.exceptionDetails) throw new Error(`in the page: ${r.exceptionDetails.exception?.description ?? r.exceptionDetails.text}`);
      return r.result.value;
    },
    /** A mouse event at page coordinates (`type`: mousePressed, mouseMoved, mouseReleased). */
    mouse: (type, x, y) => send("Input.dispatchMouseEvent", { type, x, y, button: "left", buttons: type === "mouseReleased" ? 0 : 1, clickCount: 1 }),
    /** A PNG of the page, or of `clip` (`{x, y, width, height}` in CSS pixels) alone. */
    async screenshot(clip = null) {
      const params = { format: "png", ...(clip ? { clip: { ...clip, scale: 1 } } : {}) };
      return Buffer.from((await send("Page.captureScreenshot", params)).data, "base64");
    },
  };
}

/**
 * Runs a driver: launches `executable`, opens a page of `width` × `height`, and calls
 * `body(page, result, browser)`, which fills `result` (and may open more pages of `browser`);
 * then closes the browser and prints `result` as one JSON line, with `failure` set if `body`
 * threw (the Rust test reads that line). `result.console` is the first page's console.
 * `extraFlags` go to Chromium after the usual ones.
 */
export async function drive(executable, width, height, body, extraFlags = []) {
  const result = {};
  const browser = await launch(executable, extraFlags);
  try {
    const page = await openPage(browser, width, height);
    await body(page, result, browser);
    result.console = page.console;
  } catch (e) {
    result.failure = e.message;
  } finally {
    await browser.close();
  }
  process.stdout.write(JSON.stringify(result) + "\n");
}
