//! # fap-codec
//!
//! MPEG-4 Facial Animation Parameters (FAPs) for facecast: the data model, every real-world `.fap`
//! text dialect, the standard's FBA bitstream and facecast's compact stream format.
//!
//! The crate is sans-I/O: decoders are fed bytes, encoders return bytes, and nothing here opens a
//! file, a socket or knows about an async runtime.
//!
//! ## Layout
//! - [`model`]: the 68-FAP table, [`Fapu`], visemes and expressions, [`FapFrame`] and [`FapMask`].
//! - [`text`]: the `.fap` text format in its reference/Xface/VREng and Greta dialects, with a push
//!   parser that can be fed a socket's chunks.
//! - [`fba`]: the MPEG-4 FBA bitstream (FAPs), an encoder and a push decoder.
//! - [`push`]: [`FrameDecoder`], the interface all three push decoders share.
//! - [`wire`]: facecast's stream format (key and delta packets, range-coded) and its `.fcs` file.
//!
//! ```
//! use fap_codec::text;
//!
//! let src = "2.1 demo 25 1\n0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n0 120\n";
//! let file = text::parse(src.as_bytes(), &text::ParseOptions::default()).unwrap();
//! assert_eq!(file.frames[0].get(3), Some(120)); // open_jaw
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod fba;
pub mod model;
pub mod push;
pub mod text;
pub mod wire;

#[doc(hidden)]
pub mod fuzz_checks;

pub use model::fapu::Fapu;
pub use model::feature_point::FeaturePoint;
pub use model::frame::{FapFrame, FapMask, FrameRate, MAX_FAP_VALUE};
pub use model::high_level::{Expression, Viseme};
pub use model::table::{FAP_COUNT, FAP_TABLE, FBA_WIDEST_RANGE_STEPS, FapInfo, FapUnit, fap_info, fap_limit};
pub use push::FrameDecoder;
