// ARKit's 52 blendshapes (and head and eye angles) to FAPs, by the table GET /api/arkit serves:
// face-capture's mapping (crates/face-capture/src/arkit/mapping.rs) in the same f32 arithmetic,
// so that a page turns a tracker's blendshapes into exactly the frame the Rust bridges send.
// Checked on test/vectors/arkit.json, which the Rust mapping writes.

import { emptyFrame } from "./wire.js";

const AU_RAD = Math.fround(1e-5);
const f = Math.fround;

// Rust's f32::round: half away from zero.
function roundHalfAway(x) {
  return x < 0 ? -Math.round(-x) : Math.round(x);
}

function finite(x) {
  return Number.isFinite(x) ? f(x) : 0;
}

function au(rad) {
  return f(finite(rad) / AU_RAD);
}

// The FAP values of a pose, before rounding, indexed by FAP number - 1.
// pose: { weights: 52 numbers in packet order,
//         head, leftEye, rightEye: {yaw, pitch, roll} or null }
export function arkitValues(table, pose) {
  const values = new Float32Array(68);
  const weight = (i) => {
    const w = pose.weights[i];
    return Number.isFinite(w) ? f(Math.min(1, Math.max(0, f(w)))) : 0;
  };
  const hasEyes = Boolean(pose.leftEye || pose.rightEye);
  // The served entries are those the mapping applies (no measured eyeball turns: gaze comes
  // from the angles or the eyeLook weights, below).
  for (const [shape, fap, value] of table.entries) {
    values[fap - 1] = f(values[fap - 1] + f(weight(shape) * f(value)));
  }
  if (pose.head) {
    values[47] = au(pose.head.pitch);
    values[48] = -au(pose.head.yaw);
    values[49] = -au(pose.head.roll);
  }
  if (hasEyes) {
    for (const [eye, yawFap, pitchFap] of [[pose.leftEye, 23, 25], [pose.rightEye, 24, 26]]) {
      if (!eye) continue;
      values[yawFap - 1] = -au(eye.yaw);
      values[pitchFap - 1] = au(eye.pitch);
    }
  } else {
    const index = (name) => table.blendshapes.indexOf(name);
    const look = (side) => [
      f(weight(index(`eyeLookOut${side}`)) - weight(index(`eyeLookIn${side}`))),
      f(weight(index(`eyeLookDown${side}`)) - weight(index(`eyeLookUp${side}`))),
    ];
    const [lOut, lDown] = look("Left");
    const [rOut, rDown] = look("Right");
    const yaw = f(table.eye_yaw_rad_per_look);
    const pitch = f(table.eye_pitch_rad_per_look);
    values[22] = au(f(lOut * yaw));
    values[23] = -au(f(rOut * yaw));
    values[24] = au(f(lDown * pitch));
    values[25] = au(f(rDown * pitch));
  }
  return values;
}

// The frame of a pose, as wire.js decodes frames: every FAP of table.mask set, each value
// rounded and kept within table.limits (by FAP number: the widest range an FBA stream carries).
// timeUs is a BigInt, as wire.js's time.
export function arkitFrame(table, pose, number = 0, timeUs = 0n) {
  const raw = arkitValues(table, pose);
  const frame = { ...emptyFrame(), number, time: timeUs };
  for (const [i, fap] of table.mask.entries()) {
    const limit = table.limits[i];
    frame.mask[fap] = 1;
    frame.values[fap] = Math.min(limit, Math.max(-limit, roundHalfAway(raw[fap - 1])));
  }
  return frame;
}
