// WebGL2 drawing of one face: the deformed mesh, the texture in linear light with the PERIs
// composed per fragment by equations (4) and (5) of peri-method.md (B′ = B · R_front^a_front ·
// R_side^a_side, products where PERIs overlap), Lambert light plus ambient per vertex as the
// engine's renderer has it, and an orbit camera (drag to turn, wheel to come closer).
//
// A page has one WebGL2 context, on a canvas of its own, and every face draws with it, then copies
// its image onto its own canvas (a 2D one). A browser keeps only so many contexts alive (Chromium
// 16, dropping the oldest), so a context per face would lose faces in a large room.

const MAX_PERIS = 16;

const VERTEX = `#version 300 es
in vec3 position;
in vec3 normal;
in vec2 uv;
uniform mat4 viewProjection;
uniform vec3 light;       // toward the light
uniform float ambient;
out vec2 texel;            // texture coordinate, y down (the texture's first row is its top)
out float shade;
void main() {
  texel = vec2(uv.x, 1.0 - uv.y);
  shade = ambient + (1.0 - ambient) * max(dot(normalize(normal), light), 0.0);
  gl_Position = viewProjection * vec4(position, 1.0);
}`;

const FRAGMENT = `#version 300 es
precision highp float;
in vec2 texel;
in float shade;
uniform sampler2D base;      // sRGB texture, sampled as linear light
uniform sampler2D ratios;    // the PERI atlas: log2 R per texel (R16F)
uniform vec2 textureSize;    // base texture in pixels
uniform vec2 atlasSize;
uniform int periCount;
uniform vec4 periRect[${MAX_PERIS}];    // x, y, width, height in texture pixels, y down
uniform vec4 periAtlas[${MAX_PERIS}];   // where the front and the side image lie in the atlas
uniform vec2 periPower[${MAX_PERIS}];   // a_front, a_side
out vec4 colour;
vec3 encode(vec3 c) {
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() {
  vec3 c = texture(base, texel).rgb;
  vec2 px = texel * textureSize;
  float logGain = 0.0;
  for (int i = 0; i < ${MAX_PERIS}; i++) {
    if (i >= periCount) break;
    vec2 local = px - periRect[i].xy;
    if (any(lessThan(local, vec2(0.0))) || any(greaterThanEqual(local, periRect[i].zw))) continue;
    logGain += periPower[i].x * texture(ratios, (periAtlas[i].xy + local) / atlasSize).r;
    if (periPower[i].y > 0.0) logGain += periPower[i].y * texture(ratios, (periAtlas[i].zw + local) / atlasSize).r;
  }
  c = min(c * exp2(logGain) * shade, vec3(1.0));
  colour = vec4(encode(c), 1.0);
}`;

/** WebGL2 is missing or failed: the caller falls back to server-drawn frames. */
export class RenderUnavailable extends Error {}

/**
 * The page's context, made on first use: `{canvas, gl, program, uniform(name), last, lost,
 * generation}`. When the browser loses it (a GPU reset, or too many contexts on the machine),
 * faces keep their last image and draw nothing; when it is restored the program is built again,
 * `generation` rises, and each face rebuilds its buffers and textures at its next draw.
 */
let shared = null;
const restoredListeners = [];

/** Calls `listener()` whenever the page's context comes back after a loss (redraw then). */
export function onContextRestored(listener) {
  restoredListeners.push(listener);
}

function buildProgram(gl) {
  const program = gl.createProgram();
  gl.attachShader(program, compile(gl, gl.VERTEX_SHADER, VERTEX));
  gl.attachShader(program, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT));
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new RenderUnavailable(`program: ${gl.getProgramInfoLog(program)}`);
  return program;
}

function sharedContext() {
  if (shared) return shared;
  const canvas = document.createElement("canvas");
  const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
  if (!gl) throw new RenderUnavailable("this browser has no WebGL2");
  const locations = new Map();
  const context = {
    canvas,
    gl,
    program: buildProgram(gl),
    uniform: (name) => {
      if (!locations.has(name)) locations.set(name, gl.getUniformLocation(context.program, name));
      return locations.get(name);
    },
    last: null,
    lost: false,
    generation: 0,
  };
  canvas.addEventListener("webglcontextlost", (e) => {
    e.preventDefault(); // asks for the restore
    context.lost = true;
  });
  canvas.addEventListener("webglcontextrestored", () => {
    locations.clear();
    context.program = buildProgram(gl);
    context.lost = false;
    context.last = null;
    context.generation += 1;
    for (const listener of restoredListeners) listener();
  });
  shared = context;
  return shared;
}

/** For tests: whether the page's context is lost now, and how many times it was restored. */
export function contextState() {
  const context = sharedContext();
  return { lost: context.lost, generation: context.generation };
}

/** For tests: loses the page's context as a GPU reset would, and restores it `afterMs` later. */
export function loseContextForTests(afterMs) {
  const extension = sharedContext().gl.getExtension("WEBGL_lose_context");
  if (!extension) throw new Error("no WEBGL_lose_context here");
  extension.loseContext();
  setTimeout(() => extension.restoreContext(), afterMs);
}

/**
 * Whether the page's WebGL is drawn by a software renderer (SwiftShader, llvmpipe: a machine
 * without a usable GPU, a VM, a blocklisted driver), where a face costs a good part of a core.
 */
export function softwareRenderer() {
  try {
    const { gl } = sharedContext();
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    return /swiftshader|llvmpipe|softpipe|software/i.test(name);
  } catch {
    return false;
  }
}

/** Whether faces can be drawn here: WebGL2, and the shaders build. */
export function webgl2Available() {
  try {
    sharedContext();
    return true;
  } catch {
    return false;
  }
}

function compile(gl, type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new RenderUnavailable(`shader: ${gl.getShaderInfoLog(shader)}`);
  return shader;
}

/** Packs the PERIs' ratio images into one atlas, a texel of log 0 around each. */
function packAtlas(peris, maxWidth) {
  const places = [];
  let x = 1;
  let y = 1;
  let rowHeight = 0;
  let width = 1;
  const place = (w, h) => {
    if (x + w + 1 > maxWidth) {
      x = 1;
      y += rowHeight + 1;
      rowHeight = 0;
    }
    const at = [x, y];
    x += w + 1;
    rowHeight = Math.max(rowHeight, h);
    width = Math.max(width, x);
    return at;
  };
  for (const p of peris) {
    const [, , w, h] = p.rect;
    places.push([...place(w, h), ...(p.side ? place(w, h) : [-1, -1])]);
  }
  const height = y + rowHeight + 1;
  const data = new Float32Array(width * height);
  peris.forEach((p, k) => {
    const [, , w, h] = p.rect;
    const put = (logs, ax, ay) => {
      for (let j = 0; j < h; j++) data.set(logs.subarray(j * w, (j + 1) * w), (ay + j) * width + ax);
    };
    put(p.front, places[k][0], places[k][1]);
    if (p.side) put(p.side, places[k][2], places[k][3]);
  });
  return { width, height, data, places };
}

function perspective(fov, aspect, near, far) {
  const t = 1 / Math.tan(fov / 2);
  return [t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
}

function multiply(a, b) {
  const out = new Array(16).fill(0);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) out[c * 4 + r] += a[k * 4 + r] * b[c * 4 + k];
  return out;
}

function lookAt(eye, target) {
  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const norm = (v) => {
    const l = Math.hypot(...v) || 1;
    return v.map((c) => c / l);
  };
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const f = norm(sub(target, eye));
  const s = norm(cross(f, [0, 1, 0]));
  const u = cross(s, f);
  return [s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0, -dot(s, eye), -dot(u, eye), dot(f, eye), 1];
}

/** Area-weighted normals per position from the deformed triangles, as the engine's renderer. */
export function positionNormals(mesh, positions, out) {
  out.fill(0);
  const { triangles, vertexPosition } = mesh;
  for (let t = 0; t < triangles.length; t += 3) {
    const a = 3 * vertexPosition[triangles[t]];
    const b = 3 * vertexPosition[triangles[t + 1]];
    const c = 3 * vertexPosition[triangles[t + 2]];
    const ux = positions[b] - positions[a], uy = positions[b + 1] - positions[a + 1], uz = positions[b + 2] - positions[a + 2];
    const vx = positions[c] - positions[a], vy = positions[c + 1] - positions[a + 1], vz = positions[c + 2] - positions[a + 2];
    const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    out[a] += nx;
    out[a + 1] += ny;
    out[a + 2] += nz;
    out[b] += nx;
    out[b + 1] += ny;
    out[b + 2] += nz;
    out[c] += nx;
    out[c + 1] += ny;
    out[c + 2] += nz;
  }
  return out;
}

/** The orbit camera: yaw and pitch about the framing's centre, and a distance scale. */
export class Orbit {
  constructor(element, onChange) {
    this.yaw = 0;
    this.pitch = 0;
    this.zoom = 1;
    let drag = null;
    element.addEventListener("pointerdown", (e) => {
      drag = [e.clientX, e.clientY];
      element.setPointerCapture(e.pointerId);
    });
    element.addEventListener("pointermove", (e) => {
      if (!drag) return;
      this.yaw -= (e.clientX - drag[0]) * 0.01;
      this.pitch = Math.max(-1.4, Math.min(1.4, this.pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      onChange();
    });
    element.addEventListener("pointerup", () => (drag = null));
    element.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.zoom = Math.max(0.3, Math.min(4, this.zoom * Math.exp(e.deltaY * 0.001)));
      onChange();
    }, { passive: false });
  }
}

/** One face drawn onto one canvas, with the page's context (its buffers and textures there). */
export class FaceRenderer {
  constructor(canvas, model) {
    const context = sharedContext();
    if (model.peris.length > MAX_PERIS) throw new Error(`model ${model.name}: ${model.peris.length} PERIs, at most ${MAX_PERIS} drawn`);
    const target = canvas.getContext("2d");
    if (!target) throw new Error("the face's canvas gives no 2D context");
    this.context = context;
    this.gl = context.gl;
    this.uniform = context.uniform;
    this.target = target;
    this.canvas = canvas;
    this.model = model;
    const { mesh } = model;
    const vertices = mesh.vertexPosition.length;
    this.vertexPositions = new Float32Array(3 * vertices);
    this.vertexNormals = new Float32Array(3 * vertices);
    this.normals = new Float32Array(mesh.rest.length);
    this.atlas = packAtlas(model.peris, this.gl.getParameter(this.gl.MAX_TEXTURE_SIZE));
    this.orbit = { yaw: 0, pitch: 0, zoom: 1 };
    this.generation = -1;
    if (!context.lost) this.build();
  }

  /** Makes this face's buffers and textures in the context (again, after a restore). */
  build() {
    const { gl, program } = this.context;
    const { mesh, texture } = this.model;
    this.generation = this.context.generation;
    this.vao = gl.createVertexArray();
    gl.bindVertexArray(this.vao);
    const buffer = (name, data, size, usage) => {
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, data, usage);
      const loc = gl.getAttribLocation(program, name);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
      return b;
    };
    this.positionBuffer = buffer("position", this.vertexPositions, 3, gl.DYNAMIC_DRAW);
    this.normalBuffer = buffer("normal", this.vertexNormals, 3, gl.DYNAMIC_DRAW);
    this.uvBuffer = buffer("uv", mesh.uv, 2, gl.STATIC_DRAW);
    const index = gl.createBuffer();
    this.indexBuffer = index;
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, index);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, mesh.triangles, gl.STATIC_DRAW);
    gl.bindVertexArray(null);

    this.base = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, this.base);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 4);
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.SRGB8_ALPHA8, gl.RGBA, gl.UNSIGNED_BYTE, texture);
    // Bilinear from the full-size texture, as the engine samples it, and no mipmaps: a face's
    // texture packs thin painted strips (the mouth's cavity, teeth and tongue, the eyeballs' tile)
    // under the photo, and a stretched cavity triangle would pick a level where they run together.
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);

    const atlas = this.atlas;
    this.ratios = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, this.ratios);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.R16F, atlas.width, atlas.height, 0, gl.RED, gl.FLOAT, atlas.data);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  }

  /** Whether the context can draw this face now, rebuilding it after a restore. */
  usable() {
    if (this.context.lost) return false;
    if (this.generation !== this.context.generation) this.build();
    return true;
  }

  /** Takes deformed positions (3 per position) for the next draws. */
  setPositions(positions) {
    const { mesh } = this.model;
    positionNormals(mesh, positions, this.normals);
    const vp = mesh.vertexPosition;
    for (let v = 0; v < vp.length; v++) {
      const p = 3 * vp[v];
      this.vertexPositions[3 * v] = positions[p];
      this.vertexPositions[3 * v + 1] = positions[p + 1];
      this.vertexPositions[3 * v + 2] = positions[p + 2];
      this.vertexNormals[3 * v] = this.normals[p];
      this.vertexNormals[3 * v + 1] = this.normals[p + 1];
      this.vertexNormals[3 * v + 2] = this.normals[p + 2];
    }
    // Lost: kept for the rebuild, which uploads them.
    if (!this.usable()) return;
    const gl = this.gl;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.positionBuffer);
    gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.vertexPositions);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.normalBuffer);
    gl.bufferSubData(gl.ARRAY_BUFFER, 0, this.vertexNormals);
  }

  /**
   * Draws with `exponents` (periExponents' [a_front, a_side] per PERI). With `split`, the left
   * half without PERIs and the right half with them; with `fence`, a fence after it, flushed,
   * for `drawFinished()`.
   */
  draw(exponents, { peris: periOn = true, split = false, fence = false } = {}) {
    // While the context is lost the canvas keeps its last image.
    if (!this.usable()) return;
    const gl = this.gl;
    const w = this.canvas.width;
    const h = this.canvas.height;
    const drawn = this.context.canvas;
    if (drawn.width !== w || drawn.height !== h) {
      drawn.width = w;
      drawn.height = h;
    }
    gl.viewport(0, 0, w, h);
    gl.clearColor(40 / 255, 44 / 255, 52 / 255, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    // Back faces are not drawn, as in the engine's renderer: a face's two-sided parts (the mouth's
    // cavity) and the folds lip FAPs make rely on it.
    gl.enable(gl.CULL_FACE);
    gl.cullFace(gl.BACK);
    gl.frontFace(gl.CCW);
    gl.useProgram(this.context.program);
    gl.bindVertexArray(this.vao);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.base);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, this.ratios);
    gl.uniform1i(this.uniform("base"), 0);
    gl.uniform1i(this.uniform("ratios"), 1);
    const { texture, peris } = this.model;
    gl.uniform2f(this.uniform("textureSize"), texture.width, texture.height);
    gl.uniform2f(this.uniform("atlasSize"), this.atlas.width, this.atlas.height);
    if (peris.length) {
      gl.uniform4fv(this.uniform("periRect"), new Float32Array(peris.flatMap((p) => p.rect)));
      gl.uniform4fv(this.uniform("periAtlas"), new Float32Array(this.atlas.places.flat()));
      gl.uniform2fv(this.uniform("periPower"), new Float32Array(exponents.flat()));
    }
    const l = [0.3, 0.4, 1];
    const ll = Math.hypot(...l);
    gl.uniform3f(this.uniform("light"), l[0] / ll, l[1] / ll, l[2] / ll);
    gl.uniform1f(this.uniform("ambient"), 0.35);
    const halves = split ? [[0, false], [1, true]] : [[0, periOn]];
    for (const [k, withPeris] of halves) {
      const vw = split ? Math.floor(w / 2) : w;
      gl.viewport(k * vw, 0, vw, h);
      gl.uniformMatrix4fv(this.uniform("viewProjection"), false, this.viewProjection(vw / h));
      gl.uniform1i(this.uniform("periCount"), withPeris ? peris.length : 0);
      gl.drawElements(gl.TRIANGLES, this.model.mesh.triangles.length, gl.UNSIGNED_INT, 0);
    }
    gl.bindVertexArray(null);
    this.target.drawImage(drawn, 0, 0);
    this.context.last = this;
    if (this.fenceSync) gl.deleteSync(this.fenceSync);
    this.fenceSync = null;
    if (fence) {
      this.fenceSync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
      gl.flush();
    }
  }

  /**
   * Whether the GPU has finished this face's last `draw()` made with `fence` (true where the
   * context cannot tell, or the draw asked for no fence):
   * a page that draws often (the studio's camera) waits for it rather than queue more work on a
   * slow renderer. WebGL updates the answer between tasks, so ask it in the next frame.
   */
  drawFinished() {
    const { gl, fenceSync } = this;
    if (!fenceSync || !this.usable()) return true;
    if (gl.getSyncParameter(fenceSync, gl.SYNC_STATUS) !== gl.SIGNALED) return false;
    gl.deleteSync(fenceSync);
    this.fenceSync = null;
    return true;
  }

  viewProjection(aspect) {
    const { centre, distance, fov } = this.model.framing;
    const { yaw, pitch, zoom } = this.orbit;
    const d = distance * zoom;
    const eye = [
      centre[0] + d * Math.sin(yaw) * Math.cos(pitch),
      centre[1] + d * Math.sin(pitch),
      centre[2] + d * Math.cos(yaw) * Math.cos(pitch),
    ];
    // The engine frames a square; a wider view keeps the height, a narrower one the width.
    const vfov = aspect >= 1 ? fov : 2 * Math.atan(Math.tan(fov / 2) / aspect);
    return new Float32Array(multiply(perspective(vfov, aspect, d * 0.05, d * 10), lookAt(eye, centre)));
  }

  /** The pixels of this face's last `draw()` as RGBA rows, bottom row first (for tests): call it
   * right after drawing, before another face draws. */
  readPixels() {
    if (this.context.lost) throw new Error("readPixels: the WebGL2 context is lost");
    if (this.context.last !== this) throw new Error("readPixels: another face drew last; draw this one first");
    const gl = this.gl;
    const out = new Uint8Array(this.canvas.width * this.canvas.height * 4);
    gl.readPixels(0, 0, this.canvas.width, this.canvas.height, gl.RGBA, gl.UNSIGNED_BYTE, out);
    return out;
  }

  /** Frees this face's buffers and textures (the page's context and program stay). */
  dispose() {
    if (this.context.lost || this.generation !== this.context.generation) return; // gone with the context
    const gl = this.gl;
    gl.deleteTexture(this.base);
    gl.deleteTexture(this.ratios);
    for (const b of [this.positionBuffer, this.normalBuffer, this.uvBuffer, this.indexBuffer]) gl.deleteBuffer(b);
    gl.deleteVertexArray(this.vao);
    if (this.context.last === this) this.context.last = null;
  }
}
