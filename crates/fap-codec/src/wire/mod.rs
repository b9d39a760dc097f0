//! facecast's stream format: one small packet per frame, key packets a late joiner can start from
//! and delta packets between them; lossless by default, quantised on request.
//!
//! `docs/wire-format.md` specifies it to the bit, with a worked example; the browser viewer decodes
//! exactly that. The design in one paragraph: each packet is range-coded on its own with binary
//! adaptive contexts. A fixed-probability first decision says key or delta. Key packets carry the
//! version, quantiser, frame rate, sequence number and time, and reset every context. Delta
//! packets code the sequence number and time as differences from their predictions (usually zero),
//! the mask as toggles, FAP1/FAP2 as "unchanged" or new fields, and every low-level FAP as the
//! residual against a predictor chosen per FAP from its own history and from the FAPs that move
//! with it (left/right and inner/outer lip pairs).

mod coder;
mod decoder;
mod encoder;
mod error;
mod file;
mod predictor;
mod range_coder;
mod syntax;

pub use decoder::{MAX_PACKET_LEN, PacketHeader, PacketHeaderReader, WireDecoder, is_key_packet};
pub use encoder::{WireEncoder, WireOptions};
pub use error::{WireEncodeError, WireError, WireErrorKind};
pub use file::{MAGIC, MAX_NAME_LEN, StreamFile, StreamFileDecoder, decode_file, encode_file, put_varint};

#[cfg(test)]
mod tests;
