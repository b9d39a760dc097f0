// The stream format of docs/wire-format.md, decoded in the browser (and in node for the tests):
// the range decoder (§1), the packet syntax with its mask (§2), the prediction (§3) and the .fcs
// stream file (§4); and the two framings of docs/protocol.md around packets: the LEB128 stream
// tag and the header of an image data frame. Each step follows the document's pseudo-code; the
// shared test vectors (clients/web/test/vectors) hold it to the Rust codec byte for byte.

/** FAP groups 1..10 as [first, last] FAP numbers (wire-format.md §2, "Mask"). */
export const FAP_GROUPS = [[1, 2], [3, 18], [19, 30], [31, 38], [39, 42], [43, 47], [48, 50], [51, 60], [61, 64], [65, 68]];

/** QP(n), the FBA quantiser step of FAP n (index n − 1), from fap_table.tsv's quant_step column. */
export const QUANT_STEP = [
  1, 1, 4, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1, 128, 128, 128, 128, 1, 1, 1, 1, 2, 2, 2, 2,
  2, 2, 1, 1, 2, 2, 2, 2, 1, 1, 1, 1, 512, 170, 170, 170, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1,
];

/** Values are within ±2^20 (wire-format.md §4). */
export const MAX_FAP_VALUE = 1 << 20;
/** The longest packet a decoder accepts. */
export const MAX_PACKET_BYTES = 16384;
const MAX_NAME_BYTES = 4096;
const MAX_TIME_US = 1n << 62n;

/** FAP n's references (§3), index n; 0 = none. */
const REFERENCES = (() => {
  const t = Array.from({ length: 69 }, () => [0, 0]);
  for (const n of [7, 9, 11, 13, 20, 22, 24, 26, 28, 30, 32, 34, 36, 38, 40, 42, 62, 66, 68]) t[n] = [n - 1, 0];
  Object.assign(t, {
    8: [4, 0], 10: [5, 0], 51: [4, 0], 52: [5, 0], 53: [6, 0], 54: [53, 7], 55: [8, 51], 56: [55, 9],
    57: [10, 52], 58: [57, 11], 59: [12, 0], 60: [59, 13],
  });
  return t;
})();

/** A malformed packet or file: `offset` is the byte offset, `packet` the packet index where known. */
export class WireError extends Error {
  constructor(message, { offset = null, packet = null } = {}) {
    const where = [packet !== null ? `packet ${packet}` : null, offset !== null ? `byte ${offset}` : null]
      .filter(Boolean)
      .join(", ");
    super(where ? `${where}: ${message}` : message);
    this.name = "WireError";
    this.offset = offset;
    this.packet = packet;
  }
}

// ---- §1 the range decoder ----

/** An adaptive context: p0 (of 4096) that the next bit is 0, and its learning shift. */
function context(p0 = 2048) {
  return { p0, shift: 1 };
}

/** An Exp-Golomb context set: 24 length and 24 mantissa contexts. */
function egContexts() {
  return { len: Array.from({ length: 24 }, () => context()), mant: Array.from({ length: 24 }, () => context()) };
}

/** A signed-number context set. */
function signedContexts() {
  return { zero: context(), sign: context(), mag: egContexts() };
}

class RangeDecoder {
  constructor(packet) {
    this.bytes = packet;
    this.pos = 0;
    this.range = 0xffffffff;
    this.code = 0;
    for (let i = 0; i < 4; i++) this.code = ((this.code << 8) | this.nextByte()) >>> 0;
  }

  nextByte() {
    return this.pos < this.bytes.length ? this.bytes[this.pos++] : (this.pos++, 0);
  }

  normalize() {
    while (this.range < 0x1000000) {
      this.range = (this.range << 8) >>> 0;
      this.code = ((this.code << 8) | this.nextByte()) >>> 0;
    }
  }

  bit(ctx) {
    const bound = ((this.range >>> 12) * ctx.p0) >>> 0;
    let bit;
    if (this.code < bound) {
      this.range = bound;
      bit = 0;
    } else {
      this.code = (this.code - bound) >>> 0;
      this.range = (this.range - bound) >>> 0;
      bit = 1;
    }
    if (ctx.shift < 5) ctx.shift += 1;
    if (bit === 1) ctx.p0 -= ctx.p0 >> ctx.shift;
    else ctx.p0 += (4096 - ctx.p0) >> ctx.shift;
    this.normalize();
    return bit;
  }

  /** k (≤ 32) bits at even odds, most significant first, as a Number. */
  direct(k) {
    let value = 0;
    for (let i = 0; i < k; i++) {
      this.range = this.range >>> 1;
      let bit = 0;
      if (this.code >= this.range) {
        this.code = (this.code - this.range) >>> 0;
        bit = 1;
      }
      value = value * 2 + bit;
      this.normalize();
    }
    return value;
  }
}

/** eg(C, L) as a BigInt (lengths up to 64 bits). */
function eg(d, C, L) {
  let n = 1;
  while (n < L) {
    if (d.bit(C.len[Math.min(n - 1, 23)]) === 0) break;
    n += 1;
  }
  if (n === 1) return 0n;
  let m = BigInt(2 + d.bit(C.mant[Math.min(n, 23)]));
  const rest = n - 2;
  if (rest <= 32) {
    m = (m << BigInt(rest)) | BigInt(d.direct(rest));
  } else {
    m = (m << BigInt(rest - 32)) | BigInt(d.direct(rest - 32));
    m = (m << 32n) | BigInt(d.direct(32));
  }
  return m - 1n;
}

/** A magnitude beyond i64 is no number a sensible stream holds. */
const I64_MAX = (1n << 63n) - 1n;

/** The sign and magnitude of a number known to be non-zero, as a BigInt. */
function nonzero(d, sign, mag) {
  const negative = d.bit(sign);
  const m = eg(d, mag, 63) + 1n;
  if (m > I64_MAX) throw new Error("a number of sensible length, found a runaway length prefix");
  return negative ? -m : m;
}

function signed(d, S) {
  if (d.bit(S.zero) === 0) return 0n;
  return nonzero(d, S.sign, S.mag);
}

// ---- frames ----

/**
 * A decoded frame: `number`, `time` (µs, BigInt), `key` (it came in a key packet), `mask`
 * (Uint8Array(69), mask[n] = 1 if FAP n is set), `values` (Int32Array(69), by FAP number, 0 where
 * unset), `viseme` and `expression` (meaningful when mask[1], mask[2]).
 */
export function emptyFrame() {
  return {
    number: 0,
    time: 0n,
    key: false,
    mask: new Uint8Array(69),
    values: new Int32Array(69),
    viseme: { select1: 0, select2: 0, blend: 0, def: false },
    expression: { select1: 0, intensity1: 0, select2: 0, intensity2: 0, init_face: false, def: false },
  };
}

/** The FAP numbers set in a frame, ascending. */
export function maskList(frame) {
  const out = [];
  for (let n = 1; n <= 68; n++) if (frame.mask[n]) out.push(n);
  return out;
}

// ---- §2, §3 the packet syntax and the prediction ----

function newState() {
  return {
    haveKey: false,
    quant: 0,
    fpsNum: 25n,
    fpsDen: 1n,
    keySeq: 0,
    keyTime: 0n,
    prevSeq: 0,
    mask: new Uint8Array(69),
    viseme: emptyFrame().viseme,
    expression: emptyFrame().expression,
    lastResidualZero: new Uint8Array(69).fill(1),
    last: new Int32Array(69),
    beforeLast: new Int32Array(69),
    change: new Int32Array(69),
    scores: Array.from({ length: 69 }, () => [2, 3, 0, 0]),
    ctx: {
      seq: signedContexts(),
      time: signedContexts(),
      maskChanged: context(),
      groupToggled: Array.from({ length: 10 }, () => context()),
      toggle: Array.from({ length: 10 }, () => context()),
      hlSame: [context(), context()],
      hl: Array.from({ length: 7 }, () => egContexts()),
      def: [context(), context(), context()],
      valueZero: Array.from({ length: 69 }, () => Array.from({ length: 6 }, () => context())),
      valueSign: Array.from({ length: 69 }, () => context()),
      valueMag: Array.from({ length: 69 }, () => egContexts()),
    },
  };
}

function invalid(expected, found) {
  return new Error(`expected ${expected}, found ${found}`);
}

/** A small field: eg with the length limit of max's bit length + 1, at most max. */
function field(d, C, max, name) {
  const maxLen = 32 - Math.clz32(max + 1);
  const v = eg(d, C, maxLen);
  if (v > BigInt(max)) throw invalid(name, v);
  return Number(v);
}

function codeMask(d, st) {
  const mask = st.mask.slice();
  if (d.bit(st.ctx.maskChanged) === 0) return mask;
  FAP_GROUPS.forEach(([first, last], g) => {
    if (d.bit(st.ctx.groupToggled[g]) === 1) {
      for (let n = first; n <= last; n++) if (d.bit(st.ctx.toggle[g]) === 1) mask[n] ^= 1;
    }
  });
  return mask;
}

function codeViseme(d, st) {
  const c = st.ctx;
  if (d.bit(c.hlSame[0]) === 0) return st.viseme;
  const select1 = field(d, c.hl[0], 14, "viseme_select1 in 0..=14");
  const select2 = field(d, c.hl[1], 14, "viseme_select2 in 0..=14");
  const blend = field(d, c.hl[2], 63, "viseme_blend in 0..=63");
  const def = d.bit(c.def[0]) === 1;
  return { select1, select2, blend, def };
}

function codeExpression(d, st) {
  const c = st.ctx;
  if (d.bit(c.hlSame[1]) === 0) return st.expression;
  const select1 = field(d, c.hl[3], 6, "expression_select1 in 0..=6");
  const intensity1 = field(d, c.hl[4], 63, "expression_intensity1 in 0..=63");
  const select2 = field(d, c.hl[5], 6, "expression_select2 in 0..=6");
  const intensity2 = field(d, c.hl[6], 63, "expression_intensity2 in 0..=63");
  const init_face = d.bit(c.def[1]) === 1;
  const def = d.bit(c.def[2]) === 1;
  return { select1, intensity1, select2, intensity2, init_face, def };
}

function codeValues(d, st, out) {
  const coded = new Uint8Array(69);
  const cands = [0, 0, 0, 0];
  for (let n = 3; n <= 68; n++) {
    if (!out.mask[n]) continue;
    // Candidates (§3): L, 2L − B, and L plus each usable reference's change.
    const L = st.last[n];
    const [r0, r1] = REFERENCES[n];
    cands[0] = L;
    cands[1] = 2 * L - st.beforeLast[n];
    cands[2] = L + st.change[r0];
    cands[3] = L + st.change[r1];
    const available = [true, true, r0 !== 0 && coded[r0] === 1, r1 !== 0 && coded[r1] === 1];
    const scores = st.scores[n];
    let k = 0;
    for (let j = 1; j < 4; j++) if (available[j] && scores[j] < scores[k]) k = j;
    const pred = cands[k];
    const q = st.quant === 0 ? 1 : QUANT_STEP[n - 1] * st.quant;
    const first = available[2] ? r0 : available[3] ? r1 : 0;
    const refState = first === 0 ? 0 : st.lastResidualZero[first] ? 1 : 2;
    const z = 3 * (st.lastResidualZero[n] ? 0 : 1) + refState;
    let r = 0;
    if (d.bit(st.ctx.valueZero[n][z]) === 1) {
      const big = nonzero(d, st.ctx.valueSign[n], st.ctx.valueMag[n]);
      if (big > 1n << 23n || big < -(1n << 23n)) throw invalid("a FAP residual below 2^23 steps", `${big} for FAP${n}`);
      r = Number(big);
    }
    let value = pred + r * q;
    if (Math.abs(value) > MAX_FAP_VALUE + q) throw invalid("a FAP value within ±2^20", `${value} for FAP${n}`);
    value = Math.min(Math.max(value, -MAX_FAP_VALUE), MAX_FAP_VALUE);
    st.lastResidualZero[n] = r === 0 ? 1 : 0;
    coded[n] = 1;
    // Record: the change, last and before-last, and every available candidate's score.
    st.change[n] = value - L;
    st.beforeLast[n] = L;
    st.last[n] = value;
    for (let j = 0; j < 4; j++) {
      if (!available[j]) continue;
      const e = Math.floor(Math.abs(value - cands[j]) / q);
      scores[j] = scores[j] - (scores[j] >> 2) + 16 * Math.min(e, 64);
    }
    out.values[n] = value;
  }
}

/**
 * One stream's decoder: feed it the stream's packets in order. After an error it wants a key
 * packet again, as the Rust decoder does.
 */
export class WireDecoder {
  constructor() {
    this.st = newState();
    this.packets = 0;
  }

  /** Whether it has had a key packet since the start or the last error. */
  get synced() {
    return this.st.haveKey;
  }

  /** The key packet's frame rate as [numerator, denominator] (Numbers), or null before one. */
  get fps() {
    return this.st.haveKey ? [Number(this.st.fpsNum), Number(this.st.fpsDen)] : null;
  }

  /** Decodes one packet (a Uint8Array) into a frame; throws a WireError if it is malformed. */
  decode(packet) {
    const index = this.packets++;
    if (packet.length > MAX_PACKET_BYTES) {
      this.st.haveKey = false;
      throw new WireError(`a packet of at most ${MAX_PACKET_BYTES} bytes, found ${packet.length}`, { packet: index });
    }
    try {
      return this.packet(new RangeDecoder(packet));
    } catch (e) {
      this.st.haveKey = false;
      throw e instanceof WireError ? e : new WireError(e.message, { packet: index });
    }
  }

  packet(d) {
    let st = this.st;
    const out = emptyFrame();
    const key = d.bit(context(4032)) === 1;
    if (key) {
      const version = d.direct(2);
      if (version !== 0) throw invalid("syntax version 0", version);
      const quant = d.direct(5);
      const E = egContexts();
      const num = eg(d, E, 33);
      const den = eg(d, E, 33);
      if (num >= 1n << 32n || den >= 1n << 32n) throw invalid("a frame rate fraction of 32-bit numbers", `${num}/${den}`);
      if (num === 0n || den === 0n) throw invalid("a frame rate above 0", `${num}/${den}`);
      const seq = d.direct(32);
      const time = eg(d, E, 63);
      if (time >= MAX_TIME_US) throw invalid("a time below 2^62 µs", time);
      this.st = st = newState();
      Object.assign(st, { haveKey: true, quant, fpsNum: num, fpsDen: den, keySeq: seq, keyTime: time, prevSeq: seq });
      out.number = seq;
      out.time = time;
      out.key = true;
    } else {
      if (!st.haveKey) throw new Error("no key frame: a delta packet before any key packet");
      const expected = BigInt(st.prevSeq) + 1n;
      const seq = expected + signed(d, st.ctx.seq);
      if (seq <= BigInt(st.prevSeq) || seq > 0xffffffffn) throw invalid("a sequence number above the previous one", seq);
      const elapsed = (seq - BigInt(st.keySeq)) & 0xffffffffn;
      const predicted = st.keyTime + (elapsed * st.fpsDen * 1000000n) / st.fpsNum;
      const time = predicted + signed(d, st.ctx.time);
      if (time < 0n || time >= MAX_TIME_US) throw invalid("a time in 0..2^62 µs", time);
      st.prevSeq = Number(seq);
      out.number = Number(seq);
      out.time = time;
    }
    out.mask = codeMask(d, st);
    if (out.mask[1]) st.viseme = out.viseme = codeViseme(d, st);
    if (out.mask[2]) st.expression = out.expression = codeExpression(d, st);
    codeValues(d, st, out);
    st.mask = out.mask.slice();
    return out;
  }
}

// ---- LEB128 and the framings of docs/protocol.md ----

/** Reads an unsigned LEB128 number of at most `maxBytes` bytes at `offset`: [value, next offset]. */
export function readVarint(bytes, offset, maxBytes = 5) {
  let value = 0;
  for (let i = 0; i < maxBytes; i++) {
    if (offset + i >= bytes.length) throw new WireError("a LEB128 number, found the end", { offset: offset + i });
    const b = bytes[offset + i];
    value += (b & 0x7f) * 2 ** (7 * i);
    if ((b & 0x80) === 0) return [value, offset + i + 1];
  }
  throw new WireError(`a LEB128 number of at most ${maxBytes} bytes`, { offset });
}

// A stream id: LEB128 of at most 5 bytes and at most 2^32 - 1, as the Rust readers take it.
function readStreamId(bytes, offset) {
  const [value, next] = readVarint(bytes, offset);
  if (value > 0xffffffff) {
    throw new WireError(`a stream id of at most 2^32 - 1, found ${value}`, { offset });
  }
  return [value, next];
}

/**
 * A server-to-client binary frame (protocol.md, "Data"): `{stream, packet}` for a packet, or
 * `{image: {stream, kind, format, frame, x, y, width, height, bytes}}` for tag 0.
 */
export function parseDataFrame(bytes) {
  const [tag, at] = readStreamId(bytes, 0);
  if (tag !== 0) return { stream: tag, packet: bytes.subarray(at) };
  const [stream, p] = readStreamId(bytes, at);
  if (bytes.length < p + 14) throw new WireError("an image header of 14 bytes after the stream id", { offset: p });
  const view = new DataView(bytes.buffer, bytes.byteOffset + p, 14);
  const kind = view.getUint8(0);
  const format = view.getUint8(1);
  if (kind < 1 || kind > 3) throw new WireError(`an image kind 1, 2 or 3, found ${kind}`, { offset: p });
  if (format < 1 || format > 3) throw new WireError(`an image format 1, 2 or 3, found ${format}`, { offset: p + 1 });
  return {
    image: {
      stream,
      kind: ["", "frame", "texture_key", "texture_patch"][kind],
      format: ["", "image/jpeg", "image/webp", "image/png"][format],
      frame: view.getUint32(2, true),
      x: view.getUint16(6, true),
      y: view.getUint16(8, true),
      width: view.getUint16(10, true),
      height: view.getUint16(12, true),
      bytes: bytes.subarray(p + 14),
    },
  };
}

/** A whole .fcs stream file (§4): `{name, frames}`; throws a WireError naming the offset. */
export function decodeStreamFile(bytes) {
  const magic = String.fromCharCode(...bytes.subarray(0, 4));
  if (magic !== "FCS1") throw new WireError(`the magic "FCS1", found ${JSON.stringify(magic)}`, { offset: 0 });
  const [nameLen, at] = readVarint(bytes, 4, 3);
  if (nameLen > MAX_NAME_BYTES) throw new WireError(`a name of at most ${MAX_NAME_BYTES} bytes, found ${nameLen}`, { offset: 4 });
  if (at + nameLen > bytes.length) throw new WireError("the stream name, found the end", { offset: at });
  const name = new TextDecoder("utf-8", { fatal: true }).decode(bytes.subarray(at, at + nameLen));
  const decoder = new WireDecoder();
  const frames = [];
  let pos = at + nameLen;
  for (let index = 0; pos < bytes.length; index++) {
    const [len, start] = readVarint(bytes, pos, 3);
    if (len > MAX_PACKET_BYTES) throw new WireError(`a packet of at most ${MAX_PACKET_BYTES} bytes, found ${len}`, { offset: pos, packet: index });
    if (start + len > bytes.length) throw new WireError("a whole packet, found the end", { offset: start, packet: index });
    try {
      frames.push(decoder.decode(bytes.subarray(start, start + len)));
    } catch (e) {
      throw new WireError(e.message.replace(/^packet \d+: /, ""), { offset: start, packet: index });
    }
    pos = start + len;
  }
  return { name, frames };
}
