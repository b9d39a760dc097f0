//! Epic's Live Link Face app: its CSV takes and its UDP packets.

pub mod csv;
pub mod packet;
