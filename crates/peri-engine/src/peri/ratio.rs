//! Ratio images, stored compactly as 16-bit base-2 log ratios.

use super::PeriError;

/// Fixed-point scale of a stored log ratio: `log2(R) × 1024`.
pub const LOG_SCALE: f32 = 1024.0;
/// The largest ratio stored; smaller ones are clamped to its inverse. A ratio image brightens or
/// darkens skin by at most 8×, which leaves room for deep wrinkles and keeps noise in dark pixels
/// from blowing up.
pub const MAX_RATIO: f32 = 8.0;
/// `log2(MAX_RATIO) × LOG_SCALE`.
pub const MAX_LOG: i16 = 3 * 1024;

/// A ratio image: one illumination ratio per pixel, `R = 2^(log / 1024)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RatioImage {
    width: u32,
    height: u32,
    log: Vec<i16>,
}

impl RatioImage {
    /// A ratio image from ratios (row-major); each is clamped to `1/8..=8` and rounded to
    /// 1/1024 of an octave. Non-finite or non-positive ratios are an error.
    pub fn from_ratios(width: u32, height: u32, ratios: &[f32]) -> Result<Self, PeriError> {
        if ratios.len() != width as usize * height as usize {
            return Err(PeriError::SizeMismatch { expected: (width, height), found: ratios.len() });
        }
        let mut log = Vec::with_capacity(ratios.len());
        for (i, &r) in ratios.iter().enumerate() {
            if !(r.is_finite() && r > 0.0) {
                let (x, y) = (i as u32 % width.max(1), i as u32 / width.max(1));
                return Err(PeriError::BadRatio { x, y, value: r });
            }
            log.push(encode_log(r));
        }
        Ok(RatioImage { width, height, log })
    }

    /// A ratio image from stored log ratios; values beyond ±3 octaves are an error.
    pub fn from_logs(width: u32, height: u32, log: Vec<i16>) -> Result<Self, PeriError> {
        if log.len() != width as usize * height as usize {
            return Err(PeriError::SizeMismatch { expected: (width, height), found: log.len() });
        }
        if let Some(i) = log.iter().position(|v| v.unsigned_abs() > MAX_LOG as u16) {
            let (x, y) = (i as u32 % width, i as u32 / width);
            return Err(PeriError::BadRatio { x, y, value: ratio_of(log[i]) });
        }
        Ok(RatioImage { width, height, log })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The stored log ratios, row-major.
    pub fn logs(&self) -> &[i16] {
        &self.log
    }

    /// The ratio at `(x, y)`.
    pub fn ratio(&self, x: u32, y: u32) -> f32 {
        ratio_of(self.log[y as usize * self.width as usize + x as usize])
    }
}

/// `log2(r) × 1024`, rounded, with `r` clamped to `1/8..=8`.
pub(crate) fn encode_log(r: f32) -> i16 {
    let l = (r.log2() * LOG_SCALE).round();
    l.clamp(-f32::from(MAX_LOG), f32::from(MAX_LOG)) as i16
}

fn ratio_of(log: i16) -> f32 {
    (f32::from(log) / LOG_SCALE).exp2()
}
