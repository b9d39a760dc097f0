//! # peri-engine
//!
//! The face engine of facecast: a FAP frame in, a face out. A [`Face`] (mesh, texture, MPEG-4
//! feature points, rig and PERI library, loaded from the folder format of `docs/model-format.md`)
//! is moved by a [`DeformationBasis`] — every low-level FAP as a sparse displacement, then the jaw,
//! tongue, pupil, eyeball and head rotations — and its texture gains the skin changes geometry
//! cannot show from **PERIs**, partial expression ratio images (`shared/reference/peri-method.md`):
//! built from a neutral and an expressive image with the paper's five steps, composed by equations
//! (4) and (5) with the front/side blend by head yaw. A deterministic CPU renderer draws the result;
//! [`Player`] runs the three steps per frame.
//!
//! The engine does no network I/O. It reads files only through the face loader
//! ([`Face::load_dir`], or [`Face::load`] over any [`face::FaceFiles`]); everything else takes
//! bytes, textures and frames.
//!
//! ## Layout
//! - [`face`]: [`Face`], the folder format and its loader; ratio images as 16-bit PNGs.
//! - [`model`]: [`FaceModel`] (a mesh with MPEG-4 feature points, checked) and its FAPU; an OBJ
//!   parser; a synthetic flat face for tests and benchmarks.
//! - [`deform`]: [`DeformationBasis`], the sparse per-FAP displacement basis and the rig's
//!   rotations; viseme and expression profiles; the basis as bytes for the browser
//!   (`docs/basis-format.md`).
//! - [`peri`]: [`Peri`], [`RatioImage`], the builder, the composer and placement by anchors.
//! - [`render`]: the CPU renderer (half-space rasteriser, z-buffer, perspective-correct bilinear
//!   texturing, Lambert lighting), deterministic.
//! - [`play`]: [`Player`], deform → compose → render with buffers kept between frames.
//! - [`texture`]: [`Texture`] (8-bit sRGB) and [`Rect`].
//! - [`color`]: sRGB ↔ linear light, exactly invertible on 8-bit values.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod color;
pub mod deform;
pub mod face;
#[doc(hidden)]
pub mod fuzz_checks;
pub mod model;
pub mod peri;
pub mod play;
pub mod render;
pub mod texture;

pub use deform::DeformationBasis;
pub use face::{Face, FaceError};
pub use model::{FaceModel, Mesh, ModelError};
pub use peri::compose::{Blend, Composer};
pub use peri::{DrivingFap, Peri, PeriError, RatioImage};
pub use play::{DrawOptions, Player};
pub use texture::{Rect, Texture};
