// The CPU cost of a frame in the viewer, measured in node: deform.js on a served model (james by
// default) for the demo clips' frames, and the per-frame mesh work render.js does before upload
// (normals, the gather into drawn vertices). node bench-deform.mjs [SERVER_URL] [MODEL]
import { readFileSync } from "node:fs";
import { deform, parseBasis } from "../js/deform.js";
import { parseMesh } from "../js/model.js";
import { positionNormals } from "../js/render.js";
import { decodeStreamFile } from "../js/wire.js";

const [url = "http://127.0.0.1:8080", model = "default"] = process.argv.slice(2);
const get = async (asset) => new Uint8Array(await (await fetch(`${url}/api/models/${model}/${asset}`)).arrayBuffer());
const basis = parseBasis(await get("basis"));
const mesh = parseMesh(await get("mesh"));
const frames = ["demo-ada", "demo-ben", "demo-cleo", "raised-brows"].flatMap(
  (n) => decodeStreamFile(new Uint8Array(readFileSync(new URL(`../test/vectors/${n}.fcs`, import.meta.url)))).frames,
);
const out = new Float32Array(mesh.rest.length);
const normals = new Float32Array(mesh.rest.length);
const gathered = new Float32Array(mesh.vertexPosition.length * 6);

function time(what, run) {
  for (let k = 0; k < 200; k++) run(frames[k % frames.length]); // warm up
  const rounds = 5;
  const start = performance.now();
  for (let r = 0; r < rounds; r++) for (const f of frames) run(f);
  const ms = (performance.now() - start) / (rounds * frames.length);
  console.log(`${what}: ${ms.toFixed(3)} ms/frame (${rounds * frames.length} frames)`);
}

console.log(`model ${model}: ${mesh.rest.length / 3} positions, ${mesh.vertexPosition.length} vertices, ${mesh.triangles.length / 3} triangles; node ${process.version}`);
time("deform (basis-format.md §4)", (f) => deform(basis, mesh.rest, f, out));
time("normals + gather (render.js setPositions, CPU part)", () => {
  positionNormals(mesh, out, normals);
  const vp = mesh.vertexPosition;
  for (let v = 0; v < vp.length; v++) for (let c = 0; c < 3; c++) {
    gathered[6 * v + c] = out[3 * vp[v] + c];
    gathered[6 * v + 3 + c] = normals[3 * vp[v] + c];
  }
});
