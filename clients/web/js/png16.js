// A decoder for the PERIs' ratio images: 16-bit greyscale PNGs (docs/model-format.md §4). A
// browser's <img> or canvas would hand back 8 bits a sample, which loses the ratio's precision,
// so the file is read here: chunks, zlib-inflated IDAT (DecompressionStream("deflate"), in every
// current browser and in node 18+), the five PNG row filters, big-endian samples.

const SIGNATURE = [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a];
const MAX_SIDE = 8192;

/** A PNG that is not a 16-bit grey image this decoder reads. */
export class PngError extends Error {
  constructor(message) {
    super(`ratio PNG: ${message}`);
    this.name = "PngError";
  }
}

async function inflate(bytes) {
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  try {
    return new Uint8Array(await new Response(stream).arrayBuffer());
  } catch (e) {
    throw new PngError(`the image data do not inflate: ${e.message}`);
  }
}

function paeth(a, b, c) {
  const p = a + b - c;
  const pa = Math.abs(p - a);
  const pb = Math.abs(p - b);
  const pc = Math.abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

/** Decodes a 16-bit grey, non-interlaced PNG: `{width, height, samples: Uint16Array}`. */
export async function decodeGrey16(bytes) {
  if (bytes.length < 8 || SIGNATURE.some((b, i) => bytes[i] !== b)) throw new PngError("not a PNG file");
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let pos = 8;
  let header = null;
  const parts = [];
  for (;;) {
    if (pos + 8 > bytes.length) throw new PngError(`cut short at byte ${pos}`);
    const length = view.getUint32(pos);
    const type = String.fromCharCode(...bytes.subarray(pos + 4, pos + 8));
    const data = bytes.subarray(pos + 8, pos + 8 + length);
    if (data.length !== length || pos + 12 + length > bytes.length) throw new PngError(`chunk ${type} cut short at byte ${pos}`);
    if (type === "IHDR") {
      const d = new DataView(data.buffer, data.byteOffset, data.byteLength);
      header = { width: d.getUint32(0), height: d.getUint32(4), depth: data[8], colour: data[9], interlace: data[12] };
      if (header.depth !== 16 || header.colour !== 0) {
        throw new PngError(`expected 16-bit greyscale, found bit depth ${header.depth}, colour type ${header.colour}`);
      }
      if (header.interlace !== 0) throw new PngError("interlaced images are not ratio images");
      if (!header.width || !header.height || header.width > MAX_SIDE || header.height > MAX_SIDE) {
        throw new PngError(`size ${header.width}×${header.height} out of range`);
      }
    } else if (type === "IDAT") {
      parts.push(data);
    } else if (type === "IEND") {
      break;
    }
    pos += 12 + length;
  }
  if (!header) throw new PngError("no IHDR chunk");
  const joined = new Uint8Array(parts.reduce((n, p) => n + p.length, 0));
  parts.reduce((at, p) => (joined.set(p, at), at + p.length), 0);
  const raw = await inflate(joined);
  const { width, height } = header;
  const stride = width * 2;
  if (raw.length < height * (stride + 1)) throw new PngError(`image data of ${raw.length} bytes, expected ${height * (stride + 1)}`);
  const rows = new Uint8Array(height * stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)];
    const src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const out = rows.subarray(y * stride, (y + 1) * stride);
    const up = y > 0 ? rows.subarray((y - 1) * stride, y * stride) : new Uint8Array(stride);
    for (let i = 0; i < stride; i++) {
      const a = i >= 2 ? out[i - 2] : 0;
      const b = up[i];
      const c = i >= 2 ? up[i - 2] : 0;
      let pred;
      switch (filter) {
        case 0: pred = 0; break;
        case 1: pred = a; break;
        case 2: pred = b; break;
        case 3: pred = (a + b) >> 1; break;
        case 4: pred = paeth(a, b, c); break;
        default: throw new PngError(`row ${y}: unknown filter ${filter}`);
      }
      out[i] = (src[i] + pred) & 0xff;
    }
  }
  const samples = new Uint16Array(width * height);
  for (let i = 0; i < samples.length; i++) samples[i] = (rows[2 * i] << 8) | rows[2 * i + 1];
  return { width, height, samples };
}

/**
 * A ratio image's log2 ratios (model-format.md §4: l = s − 32768, R = 2^(l / 1024), |l| ≤ 3072),
 * as a Float32Array of log2(R), checked against the size the summary gives.
 */
export async function decodeRatioImage(bytes, width, height) {
  const png = await decodeGrey16(bytes);
  if (png.width !== width || png.height !== height) {
    throw new PngError(`size ${png.width}×${png.height}, expected the rectangle's ${width}×${height}`);
  }
  const logs = new Float32Array(png.samples.length);
  for (let i = 0; i < logs.length; i++) {
    const l = png.samples[i] - 32768;
    if (Math.abs(l) > 3072) throw new PngError(`pixel (${i % width}, ${Math.floor(i / width)}): log ratio ${l} outside ±3072`);
    logs[i] = l / 1024;
  }
  return logs;
}
