// render.js draws as the engine's renderer does (crates/peri-engine/src/render): back faces culled
// (counter-clockwise in model space is the front) and the base texture sampled bilinearly from its
// full size, without mipmaps. Checked on a recording stand-in for WebGL2, since node has none: the
// james face's two-sided mouth cavity and its thin painted strips (cavity, teeth, tongue, eyeball
// tile) drew folds and streaks in the browser that the engine's image does not have.
import { test } from "node:test";
import assert from "node:assert/strict";

/** A WebGL2 stand-in: every constant a distinct number, every call recorded as [name, ...args]. */
function recordingGl() {
  const calls = [];
  const constants = new Map();
  const state = { boundTexture: null };
  const gl = new Proxy(
    {},
    {
      get(_, name) {
        if (typeof name !== "string") return undefined;
        if (/^[A-Z0-9_]+$/.test(name)) {
          if (!constants.has(name)) constants.set(name, 0x10000 + constants.size);
          return constants.get(name);
        }
        return (...args) => {
          calls.push([name, ...args]);
          if (name === "bindTexture") state.boundTexture = args[1];
          if (name === "texParameteri") calls[calls.length - 1].push(state.boundTexture);
          if (name.startsWith("create")) return { made: name, id: calls.length };
          if (name === "getParameter") return 4096;
          if (name === "getShaderParameter" || name === "getProgramParameter") return true;
          if (name === "getAttribLocation") return 0;
          if (name === "getExtension") return null;
          if (name === "getUniformLocation") return { uniform: args[1] };
          return undefined;
        };
      },
    },
  );
  return { gl, calls, constant: (name) => gl[name] };
}

test("a face draws with back faces culled and its texture without mipmaps, as the engine", async () => {
  const { gl, calls, constant } = recordingGl();
  globalThis.document = {
    createElement: () => ({ width: 0, height: 0, getContext: () => gl, addEventListener() {} }),
  };
  const { FaceRenderer } = await import("../js/render.js");
  const canvas = { width: 64, height: 64, getContext: () => ({ drawImage() {} }) };
  const model = {
    name: "one triangle",
    mesh: {
      rest: new Float32Array([0, 0, 0, 1, 0, 0, 0, 1, 0]),
      vertexPosition: new Uint32Array([0, 1, 2]),
      uv: new Float32Array([0, 0, 1, 0, 0, 1]),
      triangles: new Uint32Array([0, 1, 2]),
    },
    texture: { width: 1024, height: 817 },
    peris: [],
    framing: { centre: [0, 0, 0], distance: 5, fov: 0.5 },
  };
  const face = new FaceRenderer(canvas, model);
  face.setPositions(model.mesh.rest);
  face.draw([]);

  const draw = calls.findIndex(([name]) => name === "drawElements");
  assert.ok(draw >= 0, "the face was drawn");
  const before = calls.slice(0, draw);
  const last = (name) => before.filter(([n]) => n === name).at(-1);
  const culling = before.filter(([n, cap]) => (n === "enable" || n === "disable") && cap === constant("CULL_FACE")).at(-1);
  assert.deepEqual(culling?.slice(0, 2), ["enable", constant("CULL_FACE")], "back faces are culled, as the engine culls them");
  assert.notEqual(last("cullFace")?.[1], constant("FRONT"), "the back faces go, not the front");
  assert.notEqual(last("cullFace")?.[1], constant("FRONT_AND_BACK"));
  assert.notEqual(last("frontFace")?.[1], constant("CW"), "counter-clockwise is the front, as in the engine");

  // The base texture: the one the sRGB image was uploaded to.
  const upload = calls.findIndex(([n, , , format]) => n === "texImage2D" && format === constant("SRGB8_ALPHA8"));
  assert.ok(upload >= 0, "the base texture is uploaded as sRGB");
  const base = calls.slice(0, upload).filter(([n]) => n === "bindTexture").at(-1)[2];
  const minFilter = calls.filter(([n, , p, , bound]) => n === "texParameteri" && p === constant("TEXTURE_MIN_FILTER") && bound === base);
  assert.deepEqual(minFilter.map((c) => c[3]), [constant("LINEAR")], "the base texture minifies bilinearly from level 0");
  assert.ok(!calls.some(([n]) => n === "generateMipmap"), "no mipmaps: the painted strips would run together");
});
