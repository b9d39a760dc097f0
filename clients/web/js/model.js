// A face model as the server serves it (docs/protocol.md, "Face models"): the summary, the FCMS
// mesh, the deformation basis (docs/basis-format.md), the texture and the PERIs' ratio images.
// Loaded once per model name by whoever asks first (loadModel keeps the promise).

import { parseBasis } from "./deform.js";
import { decodeRatioImage } from "./png16.js";

/** A mesh asset that is not the FCMS layout. */
export class MeshError extends Error {
  constructor(offset, message) {
    super(`mesh byte ${offset}: ${message}`);
    this.name = "MeshError";
  }
}

/**
 * Reads the FCMS mesh: `{rest: Float32Array (3 per position), vertexPosition: Uint32Array,
 * uv: Float32Array (2 per drawn vertex, OBJ's (0, 0) bottom-left), triangles: Uint32Array}`.
 */
export function parseMesh(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let pos = 0;
  const need = (n, what) => {
    if (pos + n > bytes.length) throw new MeshError(pos, `expected ${what}, found the end`);
  };
  const count = (size, what) => {
    need(4, `the count of ${what}`);
    const n = view.getUint32(pos, true);
    if (n * size > bytes.length - pos - 4) throw new MeshError(pos, `${n} ${what} do not fit in the bytes left`);
    pos += 4;
    return n;
  };
  need(8, "the header");
  if (String.fromCharCode(...bytes.subarray(0, 4)) !== "FCMS") throw new MeshError(0, "expected the magic FCMS");
  if (view.getUint16(4, true) !== 1) throw new MeshError(4, `expected version 1, found ${view.getUint16(4, true)}`);
  pos = 8;
  const P = count(12, "positions");
  const rest = new Float32Array(3 * P);
  for (let i = 0; i < 3 * P; i++, pos += 4) rest[i] = view.getFloat32(pos, true);
  const V = count(12, "vertices");
  const vertexPosition = new Uint32Array(V);
  const uv = new Float32Array(2 * V);
  for (let v = 0; v < V; v++, pos += 12) {
    vertexPosition[v] = view.getUint32(pos, true);
    if (vertexPosition[v] >= P) throw new MeshError(pos, `vertex ${v} names position ${vertexPosition[v]} of ${P}`);
    uv[2 * v] = view.getFloat32(pos + 4, true);
    uv[2 * v + 1] = view.getFloat32(pos + 8, true);
  }
  const T = count(12, "triangles");
  const triangles = new Uint32Array(3 * T);
  for (let i = 0; i < 3 * T; i++, pos += 4) {
    triangles[i] = view.getUint32(pos, true);
    if (triangles[i] >= V) throw new MeshError(pos, `triangle corner names vertex ${triangles[i]} of ${V}`);
  }
  if (pos !== bytes.length) throw new MeshError(pos, `expected the end, found ${bytes.length - pos} more bytes`);
  return { rest, vertexPosition, uv, triangles };
}

/** A fetch that names the URL and the server's error message when it fails. */
async function fetchOk(url) {
  let response;
  try {
    response = await fetch(url);
  } catch (e) {
    throw new Error(`${url}: ${e.message}`);
  }
  if (!response.ok) {
    let detail = response.statusText;
    try {
      detail = (await response.json()).message ?? detail;
    } catch {
      // not a JSON error body
    }
    throw new Error(`${url}: ${response.status} ${detail}`);
  }
  return response;
}

const bytesOf = async (url) => new Uint8Array(await (await fetchOk(url)).arrayBuffer());

/**
 * The camera's aim: the summary's `camera` (the engine's Player::framing, from the face's feature
 * points) where the server sends one; otherwise (a server without it) an estimate: the box of the
 * positions the FAPs move, grown by half, with room above, which sits lower and further than the
 * engine's.
 */
export function framing(rest, basis, camera = undefined) {
  if (camera && camera.centre?.length === 3 && camera.distance > 0 && camera.fov > 0) {
    return { centre: [...camera.centre], distance: camera.distance, fov: camera.fov };
  }
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  const take = (i) => {
    for (let c = 0; c < 3; c++) {
      lo[c] = Math.min(lo[c], rest[3 * i + c]);
      hi[c] = Math.max(hi[c], rest[3 * i + c]);
    }
  };
  for (let n = 1; n <= 68; n++) basis.fap[n].index.forEach(take);
  if (lo[0] === Infinity) for (let i = 0; i < rest.length / 3; i++) take(i);
  const size = [0, 1, 2].map((c) => Math.max(hi[c] - lo[c], 1e-6));
  const centre = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2 + size[1] * 0.1, (lo[2] + hi[2]) / 2];
  const half = Math.max(size[0], size[1]) * 0.5 * 1.5;
  const fov = 0.5;
  return { centre, distance: half / Math.tan(fov / 2) + (hi[2] - centre[2]), fov };
}

/** Loads a model's assets from the server at `base` (an origin, "" for the page's own). */
export async function fetchModel(name, base = "") {
  const api = `${base}/api/models/${encodeURIComponent(name)}`;
  const summary = await (await fetchOk(api)).json();
  const [meshBytes, basisBytes, textureBlob] = await Promise.all([
    bytesOf(base + summary.assets.mesh),
    bytesOf(base + summary.assets.basis),
    fetchOk(base + summary.assets.texture).then((r) => r.blob()),
  ]);
  const mesh = parseMesh(meshBytes);
  let basis;
  try {
    basis = parseBasis(basisBytes);
  } catch (e) {
    throw new Error(`${summary.assets.basis}: ${e.message}`);
  }
  if (basis.positions * 3 !== mesh.rest.length || summary.positions * 3 !== mesh.rest.length) {
    throw new Error(`model ${name}: the basis has ${basis.positions} positions, the mesh ${mesh.rest.length / 3}, the summary ${summary.positions}`);
  }
  const texture = await createImageBitmap(textureBlob, { imageOrientation: "none", colorSpaceConversion: "none", premultiplyAlpha: "none" });
  const peris = await Promise.all(
    summary.peris.map(async (p) => {
      const [, , w, h] = p.rect;
      const ratio = async (url) => {
        try {
          return await decodeRatioImage(await bytesOf(base + url), w, h);
        } catch (e) {
          throw new Error(`${url}: ${e.message}`);
        }
      };
      return { ...p, front: await ratio(p.front), side: p.side ? await ratio(p.side) : null };
    }),
  );
  const animated = new Uint8Array(69);
  (summary.animates ?? Array.from({ length: 66 }, (_, k) => k + 3)).forEach((n) => (animated[n] = 1));
  return { name, summary, mesh, basis, texture, peris, animated, framing: framing(mesh.rest, basis, summary.camera) };
}

/**
 * The frame restricted to the FAPs the face animates (`animated[n]` = 1), as the engine's
 * Player::animated_part: the other low-level FAPs leave the mask and read 0; FAP1 and FAP2 stay.
 */
export function animatedPart(frame, animated) {
  const mask = frame.mask.slice();
  const values = frame.values.slice();
  for (let n = 3; n <= 68; n++) {
    if (mask[n] && !animated[n]) {
      mask[n] = 0;
      values[n] = 0;
    }
  }
  return { ...frame, mask, values };
}

const cache = new Map();

/** The model `name`, fetched once per page however many streams show it. */
export function loadModel(name, base = "") {
  const key = `${base}|${name}`;
  if (!cache.has(key)) {
    const promise = fetchModel(name, base);
    promise.catch(() => cache.delete(key)); // a failed load may be retried by the next stream
    cache.set(key, promise);
  }
  return cache.get(key);
}

/**
 * PERI strengths and equation (5)'s view weights for a frame, as the engine computes them
 * (peri/mod.rs: F = the mean of the signed driving FAPs of the frame as sent, F/Fmax clamped to
 * 0..=1; head yaw from FAP49, side weight |θ| / 90° clamped): per PERI [a_front, a_side], the
 * exponents of R_front and R_side in B′ = B · R_front^a_front · R_side^a_side.
 */
export function periExponents(peris, frame) {
  const f = Math.fround;
  const yaw = f((frame.mask[49] ? frame.values[49] : 0) * 1e-5);
  const side = Math.min(Math.max(f(Math.abs(yaw) / f(Math.PI / 2)), 0), 1);
  const front = f(1 - side);
  return peris.map((p) => {
    if (!p.faps.length) return [0, 0];
    let sum = 0;
    p.faps.forEach((n, k) => (sum = f(sum + f(p.signs[k] * (frame.mask[n] ? frame.values[n] : 0)))));
    const s = Math.min(Math.max(f(f(sum / p.faps.length) / p.fmax), 0), 1);
    if (s === 0) return [0, 0];
    return p.side ? [f(s * front), f(s * side)] : [s, 0];
  });
}
