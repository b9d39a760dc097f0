//! Live Link Face's UDP packets (version 6), as the iPhone app sends them to its targets.
//!
//! All numbers are big-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 1 | version, 6 |
//! | 4 + n | device id: length `n` (i32), then `n` bytes of UTF-8 |
//! | 4 + n | subject name: the same |
//! | 4, 4 | frame time: frame number (i32), sub-frame (f32) |
//! | 4, 4 | frame rate: numerator, denominator (i32) |
//! | 1 | value count: 61 |
//! | 4 × count | f32 values: the 52 blendshapes in [`Blendshape`] order, then head yaw, pitch, roll, left eye yaw, pitch, roll, right eye yaw, pitch, roll (radians) |
//!
//! When no face is tracked the packet ends after the subject name (or says count 0). A packet
//! with 52..=60 values has no rotations; values past the 61st are ignored (a later version's).

use std::fmt;

use fap_codec::FrameRate;

use crate::arkit::{ArkitPose, BLENDSHAPE_COUNT, Blendshape, Rotation};

/// The packet version this reader knows.
pub const VERSION: u8 = 6;
/// The longest device id or subject name accepted, in bytes.
pub const MAX_NAME_BYTES: usize = 256;
/// The value count a full packet has: 52 blendshapes and 9 angles.
pub const VALUE_COUNT: usize = BLENDSHAPE_COUNT + 9;

/// A datagram that is not a Live Link Face packet: the byte offset and what was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PacketError {
    /// Where in the datagram.
    pub offset: usize,
    /// What was expected, and what was found.
    pub message: String,
}

impl fmt::Display for PacketError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "byte {}: {}", self.offset, self.message)
    }
}

impl std::error::Error for PacketError {}

/// One packet.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveLinkPacket {
    /// The sending device's id.
    pub device_id: String,
    /// The subject name set in the app (`iPhone` unless changed).
    pub subject: String,
    /// The frame; `None` in a packet that says no face is tracked.
    pub frame: Option<LiveLinkFrame>,
}

/// The tracked part of a packet.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveLinkFrame {
    /// The frame number at `rate`.
    pub number: i32,
    /// The fraction of a frame, 0..1.
    pub subframe: f32,
    /// The frame rate the number counts at.
    pub rate: FrameRate,
    /// The face; `None` when the packet has frame time but count 0.
    pub pose: Option<ArkitPose>,
}

impl LiveLinkPacket {
    /// The tracked face, if any.
    pub fn pose(&self) -> Option<&ArkitPose> {
        self.frame.as_ref().and_then(|f| f.pose.as_ref())
    }
}

/// Reads one datagram.
pub fn parse(datagram: &[u8]) -> Result<LiveLinkPacket, PacketError> {
    let mut r = Reader { bytes: datagram, at: 0 };
    let version = r.u8("the version")?;
    if version != VERSION {
        return Err(PacketError { offset: 0, message: format!("expected packet version {VERSION}, found {version}") });
    }
    let device_id = r.string("the device id")?;
    let subject = r.string("the subject name")?;
    if r.at == datagram.len() {
        return Ok(LiveLinkPacket { device_id, subject, frame: None });
    }
    let number = r.i32("the frame number")?;
    let subframe_at = r.at;
    let subframe = r.f32("the sub-frame")?;
    if !(0.0..1.0).contains(&subframe) {
        return Err(PacketError {
            offset: subframe_at,
            message: format!("expected a sub-frame in 0..1, found {subframe}"),
        });
    }
    let rate_at = r.at;
    let (numerator, denominator) = (r.i32("the frame rate's numerator")?, r.i32("the frame rate's denominator")?);
    let rate = match (u32::try_from(numerator), u32::try_from(denominator)) {
        (Ok(n @ 1..=1000), Ok(d @ 1..)) if n / d <= 1000 => FrameRate { numerator: n, denominator: d },
        _ => {
            return Err(PacketError {
                offset: rate_at,
                message: format!(
                    "expected a frame rate of 1..=1000 over a positive denominator, found {numerator}/{denominator}"
                ),
            });
        }
    };
    let count_at = r.at;
    let count = usize::from(r.u8("the value count")?);
    if count != 0 && count < BLENDSHAPE_COUNT {
        return Err(PacketError {
            offset: count_at,
            message: format!("expected 0 or at least {BLENDSHAPE_COUNT} values (usually {VALUE_COUNT}), found {count}"),
        });
    }
    let expected_len = r.at + 4 * count;
    if datagram.len() != expected_len {
        return Err(PacketError {
            offset: datagram.len().min(expected_len),
            message: format!(
                "expected {count} values ending at byte {expected_len}, found a datagram of {} bytes",
                datagram.len()
            ),
        });
    }
    let pose = if count == 0 {
        None
    } else {
        let mut values = [0.0f32; VALUE_COUNT];
        for (i, v) in values.iter_mut().take(count.min(VALUE_COUNT)).enumerate() {
            let at = r.at;
            *v = r.f32("a value")?;
            if !v.is_finite() {
                return Err(PacketError {
                    offset: at,
                    message: format!("expected a finite number for value {i}, found {v}"),
                });
            }
        }
        let mut pose = ArkitPose::NEUTRAL;
        for shape in Blendshape::ALL {
            pose.set(shape, values[shape.index()]);
        }
        if count >= VALUE_COUNT {
            let rot = |i: usize| Rotation { yaw: values[i], pitch: values[i + 1], roll: values[i + 2] };
            pose.head = Some(rot(52));
            pose.left_eye = Some(rot(55));
            pose.right_eye = Some(rot(58));
        }
        Some(pose)
    };
    Ok(LiveLinkPacket { device_id, subject, frame: Some(LiveLinkFrame { number, subframe, rate, pose }) })
}

/// Writes a packet as the app does (61 values when the pose has its rotations, else 52), for
/// tests, benchmarks and tools that play takes to a bridge.
pub fn encode(packet: &LiveLinkPacket) -> Vec<u8> {
    let mut out = Vec::with_capacity(300);
    out.push(VERSION);
    for s in [&packet.device_id, &packet.subject] {
        out.extend_from_slice(&(s.len() as i32).to_be_bytes());
        out.extend_from_slice(s.as_bytes());
    }
    if let Some(frame) = &packet.frame {
        out.extend_from_slice(&frame.number.to_be_bytes());
        out.extend_from_slice(&frame.subframe.to_be_bytes());
        out.extend_from_slice(&(frame.rate.numerator as i32).to_be_bytes());
        out.extend_from_slice(&(frame.rate.denominator as i32).to_be_bytes());
        match &frame.pose {
            None => out.push(0),
            Some(pose) => {
                let zero = Rotation::default();
                let rotations = [pose.head, pose.left_eye, pose.right_eye];
                let full = rotations.iter().any(Option::is_some);
                out.push(if full { VALUE_COUNT as u8 } else { BLENDSHAPE_COUNT as u8 });
                for w in pose.weights {
                    out.extend_from_slice(&w.to_be_bytes());
                }
                if full {
                    for r in rotations {
                        let r = r.unwrap_or(zero);
                        for v in [r.yaw, r.pitch, r.roll] {
                            out.extend_from_slice(&v.to_be_bytes());
                        }
                    }
                }
            }
        }
    }
    out
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], PacketError> {
        let bytes = self.bytes.get(self.at..self.at + N).ok_or_else(|| PacketError {
            offset: self.at,
            message: format!("expected {what} ({N} bytes), found the datagram's end after {} bytes", self.bytes.len()),
        })?;
        self.at += N;
        Ok(bytes.try_into().unwrap_or([0; N]))
    }

    fn u8(&mut self, what: &str) -> Result<u8, PacketError> {
        Ok(self.take::<1>(what)?[0])
    }

    fn i32(&mut self, what: &str) -> Result<i32, PacketError> {
        Ok(i32::from_be_bytes(self.take(what)?))
    }

    fn f32(&mut self, what: &str) -> Result<f32, PacketError> {
        Ok(f32::from_be_bytes(self.take(what)?))
    }

    fn string(&mut self, what: &str) -> Result<String, PacketError> {
        let at = self.at;
        let len = self.i32(what)?;
        let len = usize::try_from(len).ok().filter(|&l| l <= MAX_NAME_BYTES).ok_or_else(|| PacketError {
            offset: at,
            message: format!("expected the length of {what}, 0..={MAX_NAME_BYTES}, found {len}"),
        })?;
        let bytes = self.bytes.get(self.at..self.at + len).ok_or_else(|| PacketError {
            offset: self.at,
            message: format!(
                "expected {what} of {len} bytes, found the datagram's end after {} bytes",
                self.bytes.len()
            ),
        })?;
        let text = std::str::from_utf8(bytes).map_err(|e| PacketError {
            offset: self.at + e.valid_up_to(),
            message: format!("expected {what} in UTF-8, found a byte that is not"),
        })?;
        self.at += len;
        Ok(text.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> LiveLinkPacket {
        let mut pose = ArkitPose::NEUTRAL;
        pose.set(Blendshape::JawOpen, 0.5);
        pose.set(Blendshape::JawLeft, 0.25);
        pose.head = Some(Rotation { yaw: 0.1, pitch: -0.2, roll: 0.3 });
        pose.left_eye = Some(Rotation { yaw: -0.1, pitch: 0.05, roll: 0.0 });
        pose.right_eye = Some(Rotation { yaw: -0.12, pitch: 0.05, roll: 0.0 });
        LiveLinkPacket {
            device_id: "E2D1A6E8-1C1B-4E1A-9A2B-1234567890AB".into(),
            subject: "iPhone".into(),
            frame: Some(LiveLinkFrame {
                number: 1234,
                subframe: 0.5,
                rate: FrameRate::per_second(60),
                pose: Some(pose),
            }),
        }
    }

    #[test]
    fn a_full_packet_round_trips_and_has_the_app_s_size() {
        let packet = sample();
        let bytes = encode(&packet);
        assert_eq!(bytes.len(), 1 + 4 + 36 + 4 + 6 + 16 + 1 + 61 * 4);
        assert_eq!(bytes[0], 6);
        // JawLeft is value 15 in packet order: 0.25 big-endian.
        let at = 1 + 4 + 36 + 4 + 6 + 17 + 15 * 4;
        assert_eq!(&bytes[at..at + 4], &0.25f32.to_be_bytes());
        assert_eq!(parse(&bytes).unwrap(), packet);
    }

    #[test]
    fn no_face_packets() {
        let mut packet = sample();
        packet.frame = None;
        assert_eq!(parse(&encode(&packet)).unwrap().pose(), None);
        let mut packet = sample();
        packet.frame.as_mut().unwrap().pose = None;
        let parsed = parse(&encode(&packet)).unwrap();
        assert!(parsed.frame.is_some() && parsed.pose().is_none());
    }

    #[test]
    fn malformed_datagrams_say_where() {
        let bytes = encode(&sample());
        for cut in [0, 1, 3, 10, 45, 60, bytes.len() - 1] {
            let e = parse(&bytes[..cut]);
            // Cutting right after the subject name leaves a valid no-face packet.
            if cut == 1 + 4 + 36 + 4 + 6 {
                assert!(e.is_ok());
            } else {
                assert!(e.is_err(), "cut {cut}");
            }
        }
        let mut v5 = bytes.clone();
        v5[0] = 5;
        assert_eq!(parse(&v5).unwrap_err().offset, 0);
        let mut long_name = bytes.clone();
        long_name[1..5].copy_from_slice(&i32::MAX.to_be_bytes());
        assert_eq!(parse(&long_name).unwrap_err().offset, 1);
        let mut nan = bytes.clone();
        let at = bytes.len() - 4;
        nan[at..].copy_from_slice(&f32::NAN.to_be_bytes());
        let e = parse(&nan).unwrap_err();
        assert_eq!(e.offset, at, "{e}");
        let mut extra = bytes;
        extra.push(0);
        assert!(parse(&extra).unwrap_err().message.contains("ending at byte"));
    }
}
