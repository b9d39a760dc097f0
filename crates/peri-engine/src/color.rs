//! sRGB ↔ linear light, exactly invertible on 8-bit values.
//!
//! PERIs multiply *illumination*, so composition works in linear light: decode sRGB to linear, scale,
//! encode back. The encoder is a table built from the midpoints between decoded values, so
//! `encode(decode(v)) == v` for every 8-bit `v`: a pixel whose ratio is 1 comes back bit-identical.

use std::sync::OnceLock;

/// Resolution of the linear → sRGB table.
const ENCODE_STEPS: usize = 1 << 16;

/// The sRGB transfer function, 8-bit value to linear light in 0..=1.
pub fn srgb_to_linear_exact(v: u8) -> f32 {
    let c = f64::from(v) / 255.0;
    let l = if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) };
    l as f32
}

struct Tables {
    decode: [f32; 256],
    /// `decode` in 0..=65535 fixed point, the encode table's index scale.
    decode16: [u32; 256],
    encode: Vec<u8>,
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut decode = [0f32; 256];
        for (v, d) in decode.iter_mut().enumerate() {
            *d = srgb_to_linear_exact(v as u8);
        }
        // encode[i] is the 8-bit value whose decoded linear value is nearest to i / (STEPS - 1).
        let mut encode = vec![0u8; ENCODE_STEPS];
        let mut v = 0usize;
        for (i, e) in encode.iter_mut().enumerate() {
            let x = i as f32 / (ENCODE_STEPS - 1) as f32;
            while v < 255 && x > (decode[v] + decode[v + 1]) / 2.0 {
                v += 1;
            }
            *e = v as u8;
        }
        let decode16 = decode.map(|d| (d * (ENCODE_STEPS - 1) as f32).round() as u32);
        Tables { decode, decode16, encode }
    })
}

/// 8-bit sRGB to linear light (table lookup).
#[inline]
pub fn decode(v: u8) -> f32 {
    tables().decode[usize::from(v)]
}

/// Linear light (clamped to 0..=1) to the nearest 8-bit sRGB value (table lookup).
#[inline]
pub fn encode(l: f32) -> u8 {
    encode_with(&tables().encode, l)
}

/// Fixed-point decode (linear light × 65535) and the encode table indexed on that scale, for loops
/// that scale many pixels: integer arithmetic throughout.
pub(crate) fn fixed_tables() -> (&'static [u32; 256], &'static [u8]) {
    let t = tables();
    (&t.decode16, &t.encode)
}

/// The float decode table and the encode table, fetched once by loops over many pixels (each
/// `decode`/`encode` call checks the lazily built tables).
pub(crate) fn float_tables() -> (&'static [f32; 256], &'static [u8]) {
    let t = tables();
    (&t.decode, &t.encode)
}

/// Encodes with tables from [`float_tables`].
#[inline]
pub(crate) fn encode_with(encode: &[u8], l: f32) -> u8 {
    encode[((l.clamp(0.0, 1.0) * (ENCODE_STEPS - 1) as f32 + 0.5) as usize).min(ENCODE_STEPS - 1)]
}

/// The largest index into the fixed-point encode table.
pub(crate) const ENCODE_MAX: u64 = (ENCODE_STEPS - 1) as u64;

/// Relative luminance (Rec. 709 / sRGB primaries) of a linear RGB pixel.
#[inline]
pub fn luminance(rgb: [f32; 3]) -> f32 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_8_bit_value_survives_decode_then_encode() {
        for v in 0..=255u8 {
            assert_eq!(encode(decode(v)), v, "{v}");
        }
        assert_eq!(encode(-1.0), 0);
        assert_eq!(encode(2.0), 255);
    }

    #[test]
    fn the_fixed_point_tables_agree_with_the_float_ones() {
        let (d16, enc) = fixed_tables();
        for v in 0..=255u8 {
            assert_eq!(enc[d16[usize::from(v)] as usize], v);
        }
    }

    #[test]
    fn decode_follows_the_srgb_curve() {
        assert_eq!(decode(0), 0.0);
        assert!((decode(255) - 1.0).abs() < 1e-6);
        assert!((decode(188) - 0.5029).abs() < 1e-3);
    }
}
