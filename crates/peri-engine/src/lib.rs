//! # peri-engine
//!
//! The face engine of facecast. This first part holds **PERIs**, partial expression ratio images
//! (`shared/reference/peri-method.md`): building a ratio image from a neutral and an expressive
//! image, and composing a texture from the PERIs a FAP frame makes visible, with the front/side blend
//! by head yaw; and the face model's mesh and feature points. The FAP-driven deformation covers the
//! translational FAPs; a CPU renderer draws the result. The model loader's folder format and the
//! `facecast render` command are still to come.
//!
//! The engine does no network I/O and reads no files: callers hand it textures and frames.
//!
//! ## Layout
//! - [`deform`]: [`DeformationBasis`], the sparse per-FAP displacement basis (translational FAPs).
//! - [`model`]: [`FaceModel`] (a mesh with MPEG-4 feature points, checked) and its FAPU; an OBJ
//!   parser.
//! - [`render`]: the CPU renderer (half-space rasteriser, z-buffer, perspective-correct bilinear
//!   texturing, Lambert lighting), deterministic.
//! - [`texture`]: [`Texture`] (8-bit sRGB) and [`Rect`].
//! - [`color`]: sRGB ↔ linear light, exactly invertible on 8-bit values.
//! - [`peri`]: [`Peri`], [`RatioImage`], the builder and the composer.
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
