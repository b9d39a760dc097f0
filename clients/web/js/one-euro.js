// The One Euro filter (Casiez, Roussel & Vogel, "1€ Filter: A Simple Speed-based Low-pass Filter
// for Noisy Input in Interactive Systems", CHI 2012): a first-order low-pass filter whose cutoff
// rises with the signal's speed, so a still signal loses its jitter and a fast one keeps up.
//   cutoff = minCutoff + beta · |dx/dt, low-passed at dCutoff|
//   alpha = 1 / (1 + 1 / (2π · cutoff · Δt))
// Pure: no page, no clock of its own (the caller passes each sample's time in seconds).

/** The smoothing factor of a first-order low-pass at `cutoff` Hz for a step of `dt` seconds. */
export function smoothingFactor(dt, cutoff) {
  const r = 2 * Math.PI * cutoff * dt;
  return r / (r + 1);
}

/** One scalar signal's filter. */
export class OneEuroFilter {
  /**
   * `minCutoff` (Hz): the cutoff of a still signal (lower: less jitter, more lag); `beta` (per
   * unit of the signal's speed): how fast the cutoff rises with speed (higher: less lag when it
   * moves); `dCutoff` (Hz): the cutoff of the speed's own filter.
   */
  constructor({ minCutoff = 1, beta = 0, dCutoff = 1 } = {}) {
    this.minCutoff = minCutoff;
    this.beta = beta;
    this.dCutoff = dCutoff;
    this.reset();
  }

  /** Forgets the past: the next sample passes unfiltered. */
  reset() {
    this.x = null;
    this.dx = 0;
    this.t = null;
  }

  /** The filtered value of sample `x` taken at `t` seconds. */
  filter(x, t) {
    if (this.x === null || !(t >= this.t)) {
      // The first sample, or one from before the last (a clock that restarted): start here.
      this.x = x;
      this.dx = 0;
      this.t = t;
      return x;
    }
    if (t === this.t) return this.x; // a second sample at the same time changes nothing
    const dt = t - this.t;
    const dx = (x - this.x) / dt;
    this.dx += smoothingFactor(dt, this.dCutoff) * (dx - this.dx);
    const cutoff = this.minCutoff + this.beta * Math.abs(this.dx);
    this.x += smoothingFactor(dt, cutoff) * (x - this.x);
    this.t = t;
    return this.x;
  }
}

/** A filter per named channel (e.g. per FAP), sharing the parameters, which may change live. */
export class OneEuroBank {
  constructor(params = {}) {
    this.params = { minCutoff: 1, beta: 0, dCutoff: 1, ...params };
    this.filters = new Map();
  }

  /** New parameters for every channel (the state is kept: no jump). */
  set(params) {
    Object.assign(this.params, params);
    for (const f of this.filters.values()) Object.assign(f, this.params);
  }

  reset() {
    for (const f of this.filters.values()) f.reset();
  }

  /** Channel `key`'s filtered value of `x` at `t` seconds. */
  filter(key, x, t) {
    let f = this.filters.get(key);
    if (!f) {
      f = new OneEuroFilter(this.params);
      this.filters.set(key, f);
    }
    return f.filter(x, t);
  }
}
