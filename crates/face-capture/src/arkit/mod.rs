//! ARKit's face tracking: the 52 blendshapes and their mapping to FAPs.

mod blendshape;
pub mod mapping;
mod table;

pub use blendshape::{BLENDSHAPE_COUNT, Blendshape};
pub use mapping::{ArkitPose, Rotation};
