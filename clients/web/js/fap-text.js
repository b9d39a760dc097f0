// `.fap` text (docs/formats.md §1, the reference dialect) written from frames as wire.js holds
// them: what the FAP studio publishes (as `fap_text` messages, docs/protocol.md) and downloads.
// The output is byte for byte what fap-codec's text writer writes for the same frames
// (test/fap-text.test.mjs checks it on the vectors).

/** The header line: version, name (one token), frame rate, declared frame count. */
export function headerLine(name, fps, count) {
  const token = String(name).trim().split(/\s+/).filter(Boolean).join("_") || "facecast";
  return `2.1 ${token} ${fps} ${count}\n`;
}

/** One frame's two lines: its mask (68 entries) and its values (the reference dialect). */
export function frameLines(frame) {
  const mask = [];
  const values = [String(frame.number)];
  for (let n = 1; n <= 68; n++) {
    const set = frame.mask[n] ? 1 : 0;
    mask.push(set);
    if (!set) continue;
    if (n === 1) {
      const v = frame.viseme;
      values.push(v.select1, v.select2, v.blend, v.def ? 1 : 0);
    } else if (n === 2) {
      const e = frame.expression;
      values.push(e.select1, e.intensity1, e.select2, e.intensity2, e.init_face ? 1 : 0, e.def ? 1 : 0);
    } else {
      values.push(frame.values[n]);
    }
  }
  return `${mask.join(" ")}\n${values.join(" ")}\n`;
}

/**
 * A whole file: every frame, whose numbers must rise, under a header declaring one above the last
 * frame number (gaps count), so every number is below the count as Xface's reader needs
 * (docs/formats.md §1, "Writing").
 */
export function fapFile(name, fps, frames) {
  let last = -1;
  let body = "";
  for (const f of frames) {
    if (f.number <= last) throw new Error(`frame ${f.number} follows frame ${last}: frame numbers must rise`);
    last = f.number;
    body += frameLines(f);
  }
  return headerLine(name, fps, last + 1) + body;
}
