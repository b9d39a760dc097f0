//! Per-frame composition: the texture multiplied, in linear light, by every active PERI inside its
//! rectangle (products where they overlap); nothing outside the rectangles is touched.
//!
//! Equation (4): `B′ = B · R^(F/Fmax)`. Equation (5), for a PERI with a side view:
//! `B′ = B · R_front^(w_front · F/Fmax) · R_side^(w_side · F/Fmax)` with the weights of
//! [`view_weights`](super::view_weights). [`Blend::Linear`] offers `B · (1 + (F/Fmax)(R − 1))`
//! instead, which meets the same two end points.

use fap_codec::FapFrame;

use super::ratio::{LOG_SCALE, MAX_LOG};
use super::{Peri, head_yaw, view_weights};
use crate::color::{ENCODE_MAX, fixed_tables};
use crate::texture::Texture;

/// How a ratio is scaled by the strength `s = F / Fmax`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Blend {
    /// `R^s`: the paper's form; log-contrast grows linearly with F.
    #[default]
    Exponent,
    /// `1 + s (R − 1)`.
    Linear,
}

/// Number of distinct stored log ratios.
const LOG_VALUES: usize = 2 * MAX_LOG as usize + 1;

/// Reusable per-frame state: a gain per texture pixel (1 outside the work in progress) and a table
/// of scaled ratios per stored log value.
#[derive(Debug, Default)]
pub struct Composer {
    gain: Vec<f32>,
    table: Vec<f32>,
    side_table: Vec<f32>,
    /// Each PERI's exponents (front, side) and blend at the last composition (zeros and the
    /// default blend when it is off).
    last: Vec<Option<(f32, f32, Blend)>>,
    /// The rectangles whose pixels the last composition may have changed.
    changed: Vec<crate::texture::Rect>,
}

impl Composer {
    /// A composer; its buffers grow to the texture on first use.
    pub fn new() -> Self {
        Composer::default()
    }

    /// The rectangles the last [`Composer::compose`] may have changed: those of the PERIs whose
    /// strength, head-yaw weights or blend differ from the call before (all of them on the first
    /// call, or when the texture or the PERI list changed size).
    pub fn changed(&self) -> &[crate::texture::Rect] {
        &self.changed
    }

    /// Writes into `out` the rectangles of every PERI, from `base` multiplied by the PERIs active in
    /// `frame`. `out` must otherwise hold `base` (start from a clone and keep composing into it):
    /// only PERI rectangles are written, inactive ones too, so last frame's wrinkles go away.
    /// PERIs whose rectangle does not fit `base` are skipped.
    ///
    /// Afterwards [`Composer::changed`] lists the rectangles of the PERIs whose strength (or blend)
    /// differs from the previous call's: outside them `out` is as the previous call left it.
    pub fn compose(&mut self, base: &Texture, out: &mut Texture, peris: &[Peri], frame: &FapFrame, blend: Blend) {
        let (w, h) = (base.width(), base.height());
        if (out.width(), out.height()) != (w, h) {
            *out = base.clone();
            self.last.clear();
        }
        if self.last.len() != peris.len() {
            self.last = vec![None; peris.len()];
        }
        self.changed.clear();
        if self.gain.len() != w as usize * h as usize {
            self.gain = vec![1.0; w as usize * h as usize];
        }
        let (front_w, side_w) = view_weights(head_yaw(frame));
        let fits = |p: &&Peri| p.rect.fits(w, h);
        // Gains: products over every active PERI; and which PERIs differ from the last call.
        for (peri, last) in peris.iter().zip(&mut self.last) {
            let s = peri.strength(frame);
            let now = match (&peri.side, s) {
                // Off is off, whatever the blend.
                (_, 0.0) => (0.0, 0.0, Blend::default()),
                (Some(_), _) => (s * front_w, s * side_w, blend),
                (None, _) => (s, 0.0, blend),
            };
            let fit = fits(&peri);
            if *last != Some(now) && fit {
                self.changed.push(peri.rect);
            }
            *last = Some(now);
            let (a_front, a_side, _) = now;
            if s == 0.0 || !fit {
                continue;
            }
            fill_table(&mut self.table, a_front, blend);
            let r = peri.rect;
            match &peri.side {
                Some(side) if a_side > 0.0 => {
                    fill_table(&mut self.side_table, a_side, blend);
                    for j in 0..r.height as usize {
                        let row = (r.y as usize + j) * w as usize + r.x as usize;
                        let src = j * r.width as usize;
                        for i in 0..r.width as usize {
                            let f = peri.front.logs()[src + i];
                            let s = side.logs()[src + i];
                            self.gain[row + i] *= self.table[index(f)] * self.side_table[index(s)];
                        }
                    }
                }
                _ => {
                    for j in 0..r.height as usize {
                        let row = (r.y as usize + j) * w as usize + r.x as usize;
                        let logs = &peri.front.logs()[j * r.width as usize..(j + 1) * r.width as usize];
                        for (g, &l) in self.gain[row..row + r.width as usize].iter_mut().zip(logs) {
                            *g *= self.table[index(l)];
                        }
                    }
                }
            }
        }
        // Every rectangle: out = base × gain. A pixel in two rectangles is written twice with the
        // same full product, so the gains are reset only afterwards.
        let (decode16, encode) = fixed_tables();
        for peri in peris.iter().filter(fits) {
            let r = peri.rect;
            for j in 0..r.height {
                let row = (r.y + j) as usize * w as usize + r.x as usize;
                let gains = &self.gain[row..row + r.width as usize];
                let src = &base.pixels()[row..row + r.width as usize];
                for ((o, s), &g) in out.row_mut(r.x, r.y + j, r.width).iter_mut().zip(src).zip(gains) {
                    if g == 1.0 {
                        *o = *s;
                        continue;
                    }
                    // Fixed point: the gain to 1/4096 (at most 15×, beyond any sensible product),
                    // linear light to 1/65535, one integer product per channel.
                    let g12 = u64::from((g.clamp(0.0, 15.0) * 4096.0 + 0.5) as u32);
                    let e = |c: u8| {
                        encode[((u64::from(decode16[usize::from(c)]) * g12 + 2048) >> 12).min(ENCODE_MAX) as usize]
                    };
                    *o = [e(s[0]), e(s[1]), e(s[2])];
                }
            }
        }
        for peri in peris.iter().filter(fits) {
            let r = peri.rect;
            for j in 0..r.height {
                let row = (r.y + j) as usize * w as usize + r.x as usize;
                self.gain[row..row + r.width as usize].fill(1.0);
            }
        }
    }
}

#[inline]
fn index(log: i16) -> usize {
    (i32::from(log) + i32::from(MAX_LOG)) as usize
}

/// `table[log + MAX_LOG]` = the factor a stored log ratio contributes at strength `a`.
///
/// For the exponent form, `2^(a·m/1024)` with `m = 64·hi + lo` is `2^(a·hi/16) · 2^(a·lo/1024)`: two
/// small tables of `exp2` (97 and 64 entries) and one product per entry, instead of 6 145 `exp2`
/// calls per PERI per frame.
fn fill_table(table: &mut Vec<f32>, a: f32, blend: Blend) {
    table.resize(LOG_VALUES, 1.0);
    match blend {
        Blend::Exponent => {
            let lo: [f32; 64] = std::array::from_fn(|l| (a * l as f32 / LOG_SCALE).exp2());
            let hi_count = LOG_VALUES.div_ceil(64);
            let first = -i32::from(MAX_LOG);
            for h in 0..hi_count {
                let start = first + 64 * h as i32;
                let hi = (a * start as f32 / LOG_SCALE).exp2();
                for (l, &lf) in lo.iter().enumerate() {
                    let k = 64 * h + l;
                    if k < LOG_VALUES {
                        table[k] = hi * lf;
                    }
                }
            }
        }
        Blend::Linear => {
            for (k, t) in table.iter_mut().enumerate() {
                let log2 = (k as f32 - f32::from(MAX_LOG)) / LOG_SCALE;
                *t = 1.0 + a * (log2.exp2() - 1.0);
            }
        }
    }
}
