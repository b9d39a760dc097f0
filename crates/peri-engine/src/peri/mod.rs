//! Partial expression ratio images: per-region illumination ratios (forehead wrinkles, frown lines,
//! crow's feet, dimples) whose visibility follows FAP values.
//!
//! - [`ratio`]: [`RatioImage`], ratios stored as 16-bit log ratios.
//! - [`builder`]: the paper's five steps, from a neutral and an expressive image in texture space.
//! - [`compose`]: equations (4) and (5) of `shared/reference/peri-method.md`, in linear light, only
//!   inside PERI rectangles.
//! - [`placement`]: a PERI moved onto another face's texture by an affine fit of its anchor feature
//!   points.
//! - [`warp`]: a photograph aligned to a face's texture by a piecewise affine warp through
//!   corresponding landmarks, the builder's input.

pub mod builder;
pub mod compose;
pub mod placement;
pub mod ratio;
pub mod warp;

use std::fmt;

use fap_codec::{FAP_COUNT, FapFrame};

use crate::texture::Rect;
pub use ratio::RatioImage;

/// One FAP that drives a PERI, counted with a sign (the glabella PERI is driven by *lowered* inner
/// brows, that is by −FAP31 and −FAP32).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrivingFap {
    /// The FAP, 3..=68.
    pub fap: u8,
    /// +1 or −1: the direction that makes the expression stronger.
    pub sign: f32,
}

/// A partial expression ratio image and what drives it.
#[derive(Clone, Debug, PartialEq)]
pub struct Peri {
    /// A name such as `forehead` or `dimple_l`.
    pub name: String,
    /// Where it applies, in texture pixels; the ratio images have this size.
    pub rect: Rect,
    /// The frontal ratio image.
    pub front: RatioImage,
    /// The side-view partner, blended in by head yaw (equation 5).
    pub side: Option<RatioImage>,
    /// The FAPs whose mean is F.
    pub driving: Vec<DrivingFap>,
    /// The value of F at which the full ratio shows.
    pub fmax: f32,
}

/// What is wrong with a PERI or its inputs.
#[derive(Clone, Debug, PartialEq)]
pub enum PeriError {
    /// A buffer does not hold `width × height` values.
    SizeMismatch {
        /// The size expected.
        expected: (u32, u32),
        /// The number of values found.
        found: usize,
    },
    /// A ratio that is not a positive finite number, or a stored log ratio beyond ±3 octaves.
    BadRatio {
        /// Column.
        x: u32,
        /// Row.
        y: u32,
        /// The value.
        value: f32,
    },
    /// A rectangle that does not fit the image it refers to.
    RectOutside {
        /// The rectangle.
        rect: Rect,
        /// The image size.
        size: (u32, u32),
    },
    /// The two build images differ in size.
    ImageSizes {
        /// Neutral image size.
        neutral: (u32, u32),
        /// Expressive image size.
        expressive: (u32, u32),
    },
    /// Fmax must be a positive finite number.
    BadFmax(f32),
    /// Driving FAPs must be low-level FAPs (3..=68).
    BadDrivingFap(u8),
}

impl fmt::Display for PeriError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PeriError::SizeMismatch { expected, found } => {
                write!(f, "expected {}×{} values, found {found}", expected.0, expected.1)
            }
            PeriError::BadRatio { x, y, value } => {
                write!(f, "pixel ({x}, {y}): expected a ratio in 1/8..=8, found {value}")
            }
            PeriError::RectOutside { rect, size } => {
                write!(f, "rectangle {rect} does not fit a {}×{} image", size.0, size.1)
            }
            PeriError::ImageSizes { neutral, expressive } => write!(
                f,
                "the neutral image is {}×{} but the expressive one is {}×{}",
                neutral.0, neutral.1, expressive.0, expressive.1
            ),
            PeriError::BadFmax(v) => write!(f, "expected Fmax above 0, found {v}"),
            PeriError::BadDrivingFap(n) => write!(f, "expected a low-level driving FAP (3..=68), found FAP{n}"),
        }
    }
}

impl std::error::Error for PeriError {}

impl Peri {
    /// A PERI, checked: the ratio images have the rectangle's size, Fmax is positive, the driving FAPs
    /// are low-level ones.
    pub fn new(
        name: &str,
        rect: Rect,
        front: RatioImage,
        side: Option<RatioImage>,
        driving: Vec<DrivingFap>,
        fmax: f32,
    ) -> Result<Self, PeriError> {
        for r in std::iter::once(&front).chain(side.as_ref()) {
            if (r.width(), r.height()) != (rect.width, rect.height) {
                return Err(PeriError::SizeMismatch { expected: (rect.width, rect.height), found: r.logs().len() });
            }
        }
        if !(fmax.is_finite() && fmax > 0.0) {
            return Err(PeriError::BadFmax(fmax));
        }
        if let Some(d) = driving.iter().find(|d| !(3..=FAP_COUNT as u8).contains(&d.fap)) {
            return Err(PeriError::BadDrivingFap(d.fap));
        }
        Ok(Peri { name: name.to_string(), rect, front, side, driving, fmax })
    }

    /// F / Fmax for this frame, clamped to 0..=1. F is the mean of the signed driving FAP values;
    /// a FAP the frame does not set counts as 0 (neutral).
    pub fn strength(&self, frame: &FapFrame) -> f32 {
        if self.driving.is_empty() {
            return 0.0;
        }
        let sum: f32 = self.driving.iter().map(|d| d.sign * frame.get(d.fap).unwrap_or(0) as f32).sum();
        let f = sum / self.driving.len() as f32;
        (f / self.fmax).clamp(0.0, 1.0)
    }
}

/// Head yaw in radians from FAP49 (AU = 1e-5 rad), 0 when the frame does not set it.
pub fn head_yaw(frame: &FapFrame) -> f32 {
    frame.get(49).unwrap_or(0) as f32 * 1e-5
}

/// Equation (5)'s weights `(front, side)` for a head yaw: linear in the angle, `side = |θ| / 90°`
/// clamped to 0..=1. (Our choice; `cos²/sin²` would be a smooth alternative.) The sign of θ does not
/// matter: a left and a right PERI each have their own side view.
pub fn view_weights(yaw: f32) -> (f32, f32) {
    let side = (yaw.abs() / std::f32::consts::FRAC_PI_2).clamp(0.0, 1.0);
    (1.0 - side, side)
}

#[cfg(test)]
mod tests;
