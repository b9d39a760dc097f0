//! `facecast fap diff`.

use std::path::Path;
use std::process::ExitCode;

use fap_codec::{FAP_COUNT, FapFrame, fap_info};

use super::load;
use crate::out::outln;

/// The largest difference in each high-level field or low-level FAP, over all frames.
#[derive(Debug)]
struct Differences {
    /// Per FAP number − 1; FAP1 and FAP2 hold their largest field difference.
    largest: [i64; FAP_COUNT],
    /// Frames at which each FAP's largest difference first occurs.
    at: [u32; FAP_COUNT],
    mask_mismatches: Vec<u32>,
    number_mismatches: usize,
}

impl Default for Differences {
    fn default() -> Self {
        Differences { largest: [0; FAP_COUNT], at: [0; FAP_COUNT], mask_mismatches: Vec::new(), number_mismatches: 0 }
    }
}

fn field_diff(a: &FapFrame, b: &FapFrame, fap: u8) -> i64 {
    let d = |x: u8, y: u8| (i64::from(x) - i64::from(y)).abs();
    let bd = |x: bool, y: bool| i64::from(x != y);
    match fap {
        1 => {
            let (x, y) = (a.viseme, b.viseme);
            d(x.select1, y.select1).max(d(x.select2, y.select2)).max(d(x.blend, y.blend)).max(bd(x.def, y.def))
        }
        2 => {
            let (x, y) = (a.expression, b.expression);
            d(x.select1, y.select1)
                .max(d(x.intensity1, y.intensity1))
                .max(d(x.select2, y.select2))
                .max(d(x.intensity2, y.intensity2))
                .max(bd(x.init_face, y.init_face))
                .max(bd(x.def, y.def))
        }
        n => {
            let i = usize::from(n) - 1;
            (i64::from(a.values[i]) - i64::from(b.values[i])).abs()
        }
    }
}

pub fn run(a: &Path, b: &Path, tolerance: f64) -> Result<ExitCode, String> {
    if tolerance.is_nan() || tolerance < 0.0 {
        return Err(format!("--tolerance: expected a number ≥ 0, found {tolerance}"));
    }
    let fa = load::load(a)?;
    let fb = load::load(b)?;
    let mut d = Differences::default();
    for (x, y) in fa.frames.iter().zip(&fb.frames) {
        if x.number != y.number {
            d.number_mismatches += 1;
        }
        if x.mask != y.mask {
            d.mask_mismatches.push(x.number);
        }
        for fap in x.mask.union(y.mask).iter() {
            let diff = if x.mask.contains(fap) && y.mask.contains(fap) { field_diff(x, y, fap) } else { 0 };
            let i = usize::from(fap) - 1;
            if diff > d.largest[i] {
                d.largest[i] = diff;
                d.at[i] = x.number;
            }
        }
    }
    let mut ok = true;
    if fa.frames.len() != fb.frames.len() {
        outln!("frame count differs: {} has {}, {} has {}", a.display(), fa.frames.len(), b.display(), fb.frames.len());
        ok = false;
    }
    if d.number_mismatches > 0 {
        outln!("frame numbers differ in {} frames", d.number_mismatches);
        ok = false;
    }
    if let Some(first) = d.mask_mismatches.first() {
        outln!("masks differ in {} frames (first at frame {first})", d.mask_mismatches.len());
        ok = false;
    }
    let mut worst = 0i64;
    let mut rows = Vec::new();
    for fap in 1..=FAP_COUNT as u8 {
        let i = usize::from(fap) - 1;
        if d.largest[i] > 0 {
            worst = worst.max(d.largest[i]);
            let over = d.largest[i] as f64 > tolerance;
            ok &= !over;
            rows.push(format!(
                "  FAP{:<3} {:<22} {:>8}  (frame {}){}",
                fap,
                fap_info(fap).map_or("", |f| f.name),
                d.largest[i],
                d.at[i],
                if over { "  over tolerance" } else { "" }
            ));
        }
    }
    let compared = fa.frames.len().min(fb.frames.len());
    if rows.is_empty() {
        outln!("{compared} frames compared: every value is equal");
    } else {
        outln!("{compared} frames compared: largest difference {worst}; per FAP:");
        for r in rows {
            outln!("{r}");
        }
    }
    outln!("{}", if ok { "within tolerance" } else { "NOT within tolerance" });
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
