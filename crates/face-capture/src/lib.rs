//! # face-capture
//!
//! Live face capture to MPEG-4 FAPs: what face trackers people own report, turned into
//! [`FapFrame`](fap_codec::FapFrame)s by the standard's definitions.
//!
//! The crate is sans-I/O: parsers are given bytes (a file's, a datagram's) and return poses and
//! frames; the binary's `fap` commands and bridges own the files and sockets.
//!
//! ## Layout
//! - [`arkit`]: ARKit's 52 [`Blendshape`]s, an [`ArkitPose`] (weights and rotations) and
//!   [`arkit::mapping`], the table measured by `tools/arkit-map` that turns a pose into FAPs.
//! - [`livelink`]: Epic's Live Link Face app: [`livelink::csv`] reads its CSV takes,
//!   [`livelink::packet`] its UDP packets.
//! - [`vmc`]: the VMC protocol's blendshape messages (OSC over UDP), ARKit and VRM names.
//! - [`GapPolicy`]: what a lost face shows (held, then eased to neutral).
//!
//! ```
//! use face_capture::{ArkitPose, Blendshape, arkit::mapping};
//!
//! let mut pose = ArkitPose::NEUTRAL;
//! pose.set(Blendshape::JawOpen, 0.6);
//! let frame = mapping::frame(&pose, 0, 0);
//! assert!(frame.get(3).unwrap() > 0); // open_jaw
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod arkit;
#[doc(hidden)]
pub mod fuzz_checks;
mod gap;
pub mod livelink;
pub mod vmc;

pub use arkit::{ArkitPose, BLENDSHAPE_COUNT, Blendshape, Rotation};
pub use gap::GapPolicy;
