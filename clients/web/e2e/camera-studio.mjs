// The studio on Chromium's fake camera, for the camera's drivers (drive-camera.mjs, the test's;
// bench-camera.mjs, the benchmark's): the flags that make Chromium play a clip as the webcam,
// and the studio opened with ?camera=1 up to its calibration.

import { waitFor as waitForIn } from "./cdp.mjs";

/** Chromium's flags for a fake camera playing `clip` (an MJPEG file, looping at 30 frames/s). */
export function fakeCameraFlags(clip) {
  return [
    "--use-fake-ui-for-media-stream",
    "--use-fake-device-for-media-stream",
    `--use-file-for-fake-video-capture=${clip}`,
    "--autoplay-policy=no-user-gesture-required",
    // A headless page counts as a background one, whose work Chromium puts last: not these.
    "--disable-renderer-backgrounding",
    "--disable-background-timer-throttling",
    "--disable-backgrounding-occluded-windows",
  ];
}

/** `waitFor` on the studio, naming its own error list. */
export const waitForStudio = (page, what, expression, timeoutMs) => waitForIn(page, what,
  expression, "window.facecastStudio ? facecastStudio.errors() : 'no test hook'", timeoutMs);

/**
 * Opens /studio?room=ROOM&token=TOKEN&name=cam&camera=1 on `page` and waits until it has joined,
 * its tracker runs and it has calibrated; notes in `result` how long each took (ms from the
 * navigation), the neutral face's FAPU0 and whether WebGL is a software renderer.
 */
export async function openCalibratedStudio(page, { url, room, token }, result) {
  const query = new URLSearchParams({ room, token, name: "cam", camera: "1" });
  const opened = Date.now();
  await page.navigate(`${url}/studio?${query}`);
  await waitForStudio(page, "the studio to join and draw",
    "!!window.facecastStudio && facecastStudio.ready");
  await waitForStudio(page, "the camera and its tracker to start",
    "facecastStudio.camera().started", 60000);
  result.startedMs = Date.now() - opened;
  await waitForStudio(page, "the calibration", "facecastStudio.camera().calibrated", 30000);
  result.calibratedMs = Date.now() - opened;
  result.fapu0 = await page.evaluate("facecastStudio.camera().fapu0");
  result.software = await page.evaluate("facecastStudio.camera().software");
}
