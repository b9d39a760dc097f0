//! A [`DeformationBasis`] as bytes, for the browser viewer: `docs/basis-format.md` is the
//! specification, byte by byte, and how a consumer applies it.
//!
//! Everything `deform()` needs besides the rest positions and the high-level profile tables
//! ([`super::high_level`]) is in the bytes: the per-FAP entries, the jaw, the head, the eyeballs,
//! the pupils and the tongue. Little-endian; numbers are `f32` (stored bit for bit, so a basis read
//! back deforms exactly as the one written); indices and counts are `u32`.
//!
//! [`DeformationBasis::from_bytes`] checks everything and never panics: every count must fit in the
//! bytes that remain (so a hostile file cannot make it allocate more than about its own size),
//! every index must be below the position count, every number must be finite.

use std::fmt;

use glam::{Vec2, Vec3};

use super::{DeformationBasis, Jaw, Pupil, Tongue, lip_weights, translational};
use fap_codec::FAP_COUNT;

/// The first four bytes of a basis.
pub const MAGIC: [u8; 4] = *b"FCDB";
/// The format version this code writes and reads.
pub const VERSION: u16 = 1;

/// Why bytes are not a basis: where, and what the format wanted there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BasisError {
    /// The bytes end at `offset`, where `expected` should begin or continue.
    Truncated {
        /// Byte offset of the field that is cut short.
        offset: usize,
        /// The field.
        expected: &'static str,
    },
    /// The field at `offset` holds a value the format does not allow.
    Invalid {
        /// Byte offset of the field.
        offset: usize,
        /// What the format allows there.
        expected: &'static str,
        /// What the bytes hold.
        found: String,
    },
    /// The count at `offset` promises more entries than the remaining bytes can hold.
    TooMany {
        /// Byte offset of the count.
        offset: usize,
        /// What is counted.
        expected: &'static str,
        /// The count.
        count: u32,
        /// The most entries the remaining bytes could hold.
        room: usize,
    },
    /// Bytes remain after the last section.
    TrailingBytes {
        /// Where the basis ended.
        offset: usize,
        /// How many bytes follow.
        count: usize,
    },
}

impl fmt::Display for BasisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BasisError::Truncated { offset, expected } => {
                write!(f, "basis byte {offset}: expected {expected}, found the end of the bytes")
            }
            BasisError::Invalid { offset, expected, found } => {
                write!(f, "basis byte {offset}: expected {expected}, found {found}")
            }
            BasisError::TooMany { offset, expected, count, room } => write!(
                f,
                "basis byte {offset}: expected a count of {expected} the remaining bytes can hold (at most {room}), \
                 found {count}"
            ),
            BasisError::TrailingBytes { offset, count } => {
                write!(f, "basis byte {offset}: expected the end of the basis, found {count} more bytes")
            }
        }
    }
}

impl std::error::Error for BasisError {}

/// Bytes of one entry in a FAP's list: position, displacement.
const FAP_ENTRY: usize = 16;
/// Bytes of one pupil position: position, offset.
const PUPIL_ENTRY: usize = 12;
/// Bytes of one listed position.
const INDEX: usize = 4;

impl DeformationBasis {
    /// The basis as bytes (`docs/basis-format.md`).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.0.extend_from_slice(&MAGIC);
        w.u16(VERSION);
        w.u16(0);
        w.u32(self.position_count);
        for list in &self.entries {
            w.len(list.len());
            for &(i, d) in list {
                w.u32(i);
                w.vec3(d);
            }
        }
        match &self.jaw {
            None => w.u8(0),
            Some(jaw) => {
                w.u8(1);
                w.vec3(jaw.pivot);
                w.vec3(jaw.chin);
                w.f32(jaw.mns);
                w.indices(&jaw.positions);
            }
        }
        match &self.head {
            None => w.u8(0),
            Some((pivot, None)) => {
                w.u8(1);
                w.vec3(*pivot);
            }
            Some((pivot, Some(list))) => {
                w.u8(2);
                w.vec3(*pivot);
                w.indices(list);
            }
        }
        for eye in &self.eyes {
            match eye {
                None => w.u8(0),
                Some((centre, list)) => {
                    w.u8(1);
                    w.vec3(*centre);
                    w.indices(list);
                }
            }
        }
        for pupil in &self.pupils {
            match pupil {
                None => w.u8(0),
                Some(pupil) => {
                    w.u8(1);
                    w.f32(pupil.radius);
                    w.f32(pupil.growth);
                    w.f32(pupil.limit);
                    w.len(pupil.positions.len());
                    for &(i, o) in &pupil.positions {
                        w.u32(i);
                        w.f32(o.x);
                        w.f32(o.y);
                    }
                }
            }
        }
        match &self.tongue {
            None => w.u8(0),
            Some(tongue) => {
                w.u8(1);
                w.u32(tongue.tip);
                w.u32(tongue.body);
                w.indices(&tongue.left);
                w.indices(&tongue.right);
            }
        }
        w.0
    }

    /// A basis from bytes [`to_bytes`](Self::to_bytes) wrote, checked field by field.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, BasisError> {
        let mut r = Reader { bytes, at: 0, positions: 0 };
        let at = r.at;
        let magic: [u8; 4] = r.take("the magic \"FCDB\"")?;
        if magic != MAGIC {
            return Err(BasisError::Invalid {
                offset: at,
                expected: "the magic \"FCDB\"",
                found: format!("{:02x?}", magic),
            });
        }
        let at = r.at;
        let version = r.u16("the format version")?;
        if version != VERSION {
            return Err(BasisError::Invalid { offset: at, expected: "format version 1", found: version.to_string() });
        }
        let at = r.at;
        let reserved = r.u16("the reserved field")?;
        if reserved != 0 {
            return Err(BasisError::Invalid {
                offset: at,
                expected: "a reserved field of 0",
                found: reserved.to_string(),
            });
        }
        let at = r.at;
        r.positions = r.u32("the position count")?;
        if r.positions as usize > crate::model::obj::MAX_VERTICES {
            return Err(BasisError::Invalid {
                offset: at,
                expected: "a position count of at most 4 000 000 (a face mesh's limit)",
                found: r.positions.to_string(),
            });
        }
        let mut entries = Vec::with_capacity(FAP_COUNT);
        for n in 1..=FAP_COUNT as u8 {
            let at = r.at;
            let count = r.count(FAP_ENTRY, "a FAP's entries (16 bytes each)")?;
            if count > 0 && !translational(n) {
                return Err(BasisError::Invalid {
                    offset: at,
                    expected: "no entries for a FAP the basis does not blend (1, 2, 3, 23-26, 29, 30, 47-50)",
                    found: format!("{count} entries for FAP{n}"),
                });
            }
            let mut list = Vec::with_capacity(count);
            for _ in 0..count {
                list.push((r.index("an entry's position")?, r.vec3("an entry's displacement")?));
            }
            entries.push(list);
        }
        let jaw = match r.flag(1, "the jaw's flag (0 or 1)")? {
            0 => None,
            _ => {
                let pivot = r.vec3("the jaw's pivot")?;
                let chin = r.vec3("the chin relative to the jaw's pivot")?;
                let mns = r.number("the jaw's MNS")?;
                let positions = r.indices("the jaw's positions")?;
                Some(Jaw { pivot, positions, chin, mns })
            }
        };
        let head = match r.flag(2, "the head's kind (0, 1 or 2)")? {
            0 => None,
            1 => Some((r.vec3("the head's pivot")?, None)),
            _ => Some((r.vec3("the head's pivot")?, Some(r.indices("the head's positions")?))),
        };
        let mut eyes = [None, None];
        for eye in &mut eyes {
            if r.flag(1, "an eyeball's flag (0 or 1)")? == 1 {
                *eye = Some((r.vec3("an eyeball's centre")?, r.indices("an eyeball's positions")?));
            }
        }
        let mut pupils = [None, None];
        for pupil in &mut pupils {
            if r.flag(1, "a pupil's flag (0 or 1)")? == 1 {
                let radius = r.at_least(0.0, "a pupil's radius, finite and not negative")?;
                let growth = r.at_least(0.0, "a pupil's growth, finite and not negative")?;
                let limit = r.at_least(radius, "a pupil's widest radius, finite and not below its radius")?;
                let count = r.count(PUPIL_ENTRY, "a pupil's positions (12 bytes each)")?;
                let mut positions = Vec::with_capacity(count);
                for _ in 0..count {
                    let i = r.index("a pupil position")?;
                    let (x, y) = (r.number("a pupil position's x offset")?, r.number("a pupil position's y offset")?);
                    positions.push((i, Vec2::new(x, y)));
                }
                *pupil = Some(Pupil { positions, radius, growth, limit });
            }
        }
        let tongue = match r.flag(1, "the tongue's flag (0 or 1)")? {
            0 => None,
            _ => {
                let tip = r.index("the tongue's tip (6.1)")?;
                let body = r.index("the tongue's body (6.2)")?;
                let left = r.indices("the tongue's left side")?;
                let right = r.indices("the tongue's right side")?;
                Some(Tongue { tip, body, left, right })
            }
        };
        if r.at != bytes.len() {
            return Err(BasisError::TrailingBytes { offset: r.at, count: bytes.len() - r.at });
        }
        let lips = lip_weights(&entries);
        Ok(DeformationBasis { position_count: r.positions, entries, lips, jaw, head, eyes, pupils, tongue })
    }
}

struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// A count; a basis holds fewer than 2³² of anything (its indices are `u32`).
    fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    fn vec3(&mut self, v: Vec3) {
        self.f32(v.x);
        self.f32(v.y);
        self.f32(v.z);
    }
    fn indices(&mut self, list: &[u32]) {
        self.len(list.len());
        for &i in list {
            self.u32(i);
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    /// The position count, once read: every index must be below it.
    positions: u32,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self, expected: &'static str) -> Result<[u8; N], BasisError> {
        let field = self.bytes.get(self.at..).and_then(|rest| rest.get(..N));
        let field = field.ok_or(BasisError::Truncated { offset: self.at, expected })?;
        let mut out = [0; N];
        out.copy_from_slice(field);
        self.at += N;
        Ok(out)
    }

    fn u16(&mut self, expected: &'static str) -> Result<u16, BasisError> {
        self.take(expected).map(u16::from_le_bytes)
    }

    fn u32(&mut self, expected: &'static str) -> Result<u32, BasisError> {
        self.take(expected).map(u32::from_le_bytes)
    }

    /// A byte from 0 to `max`.
    fn flag(&mut self, max: u8, expected: &'static str) -> Result<u8, BasisError> {
        let at = self.at;
        let [v] = self.take(expected)?;
        if v > max {
            return Err(BasisError::Invalid { offset: at, expected, found: v.to_string() });
        }
        Ok(v)
    }

    /// A finite `f32`.
    fn number(&mut self, expected: &'static str) -> Result<f32, BasisError> {
        self.at_least(f32::NEG_INFINITY, expected)
    }

    /// A finite `f32` not below `least`.
    fn at_least(&mut self, least: f32, expected: &'static str) -> Result<f32, BasisError> {
        let at = self.at;
        let v = f32::from_bits(self.u32(expected)?);
        if !v.is_finite() || v < least {
            return Err(BasisError::Invalid { offset: at, expected, found: format!("{v}") });
        }
        Ok(v)
    }

    fn vec3(&mut self, expected: &'static str) -> Result<Vec3, BasisError> {
        Ok(Vec3::new(self.number(expected)?, self.number(expected)?, self.number(expected)?))
    }

    /// A position index, below the position count.
    fn index(&mut self, expected: &'static str) -> Result<u32, BasisError> {
        let at = self.at;
        let i = self.u32(expected)?;
        if i >= self.positions {
            return Err(BasisError::Invalid {
                offset: at,
                expected: "a position index below the position count",
                found: format!("{i} (of {}) for {expected}", self.positions),
            });
        }
        Ok(i)
    }

    /// A count of entries of `entry` bytes each, which the remaining bytes can hold.
    fn count(&mut self, entry: usize, expected: &'static str) -> Result<usize, BasisError> {
        let at = self.at;
        let count = self.u32(expected)?;
        let room = (self.bytes.len() - self.at) / entry;
        match usize::try_from(count) {
            Ok(n) if n <= room => Ok(n),
            _ => Err(BasisError::TooMany { offset: at, expected, count, room }),
        }
    }

    /// A count and that many position indices.
    fn indices(&mut self, expected: &'static str) -> Result<Vec<u32>, BasisError> {
        let count = self.count(INDEX, expected)?;
        let mut list = Vec::with_capacity(count);
        for _ in 0..count {
            list.push(self.index(expected)?);
        }
        Ok(list)
    }
}

#[cfg(test)]
mod tests;
