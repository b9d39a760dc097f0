//! The VMC protocol's face: OSC messages over UDP, as VSeeFace, Warudo, iFacialMocap's bridge and
//! the other VMC senders send them.
//!
//! `/VMC/Ext/Blend/Val (name: s, value: f)` sets one blendshape; `/VMC/Ext/Blend/Apply` applies
//! what was set, and is where a frame ends. Names are ARKit's 52 in either case style
//! (`jawOpen`, `JawOpen`) or VRM's presets, 0.x (`A`, `Blink_L`, `Joy`, …) and 1.0 (`aa`,
//! `blinkLeft`, `happy`, …). `/VMC/Ext/Bone/Pos (name: s, position: 3 f, rotation: 4 f)` for
//! the `Head`, `LeftEye` and `RightEye` bones gives their rotations. Messages come alone or in
//! bundles; everything else is counted as ignored.
//!
//! VRM presets are not ARKit shapes, so they go where the standard has a place for them: the
//! vowels to FAP1 (the strongest vowel's viseme blended with silence by its weight), the emotions
//! to FAP2 (the two strongest, each with its intensity), blinks and looks to the ARKit shapes
//! that mean the same (`eyeBlink*`, `eyeLook*`).

use std::fmt;

use fap_codec::{Expression, FapFrame, Viseme};
use rosc::{OscMessage, OscPacket, OscType};

use crate::arkit::{ArkitPose, Blendshape, Rotation, mapping};

/// The deepest bundle nesting accepted (senders nest none or one).
pub const MAX_BUNDLE_DEPTH: usize = 8;
/// The most messages one datagram may hold.
pub const MAX_MESSAGES: usize = 4096;

/// A datagram that is not OSC, or a VMC message with the wrong arguments.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VmcError {
    /// The OSC address of the message at fault; empty where the datagram is not OSC at all.
    pub address: String,
    /// What was expected, and what was found.
    pub message: String,
}

impl fmt::Display for VmcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.address.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "{}: {}", self.address, self.message)
        }
    }
}

impl std::error::Error for VmcError {}

/// VRM's expression presets, 0.x and 1.0 names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Preset {
    /// A vowel, as an MPEG-4 viseme number.
    Vowel(u8),
    /// An emotion, as an MPEG-4 expression number.
    Emotion(u8),
    /// ARKit shapes that mean the same.
    Shapes(&'static [Blendshape]),
    /// `Neutral`: nothing to move.
    Neutral,
}

fn preset(name: &str) -> Option<Preset> {
    use Blendshape::*;
    let lower = name.to_ascii_lowercase();
    Some(match lower.as_str() {
        "a" | "aa" => Preset::Vowel(10),
        "i" | "ih" => Preset::Vowel(12),
        "u" | "ou" => Preset::Vowel(14),
        "e" | "ee" => Preset::Vowel(11),
        "o" | "oh" => Preset::Vowel(13),
        "joy" | "happy" | "fun" | "relaxed" => Preset::Emotion(1),
        "sorrow" | "sad" => Preset::Emotion(2),
        "angry" => Preset::Emotion(3),
        "surprised" => Preset::Emotion(6),
        "blink" => Preset::Shapes(&[EyeBlinkLeft, EyeBlinkRight]),
        "blink_l" | "blinkleft" => Preset::Shapes(&[EyeBlinkLeft]),
        "blink_r" | "blinkright" => Preset::Shapes(&[EyeBlinkRight]),
        "lookup" => Preset::Shapes(&[EyeLookUpLeft, EyeLookUpRight]),
        "lookdown" => Preset::Shapes(&[EyeLookDownLeft, EyeLookDownRight]),
        // The avatar looks to its own left: the left eye outward, the right eye inward.
        "lookleft" => Preset::Shapes(&[EyeLookOutLeft, EyeLookInRight]),
        "lookright" => Preset::Shapes(&[EyeLookInLeft, EyeLookOutRight]),
        "neutral" => Preset::Neutral,
        _ => return None,
    })
}

/// A VMC face after an `Apply`: the ARKit pose, and what VRM presets said.
#[derive(Clone, Debug, PartialEq)]
pub struct VmcFace {
    /// ARKit shapes (VRM blinks and looks included) and the bones' rotations.
    pub pose: ArkitPose,
    /// VRM vowel weights by viseme number (only the 5 vowels are nonzero).
    pub vowels: [f32; 15],
    /// VRM emotion weights by expression number.
    pub emotions: [f32; 7],
    /// Whether any VRM vowel or emotion preset has been received: the frame then carries FAP1/FAP2.
    pub high_level: bool,
}

impl VmcFace {
    /// The face as a frame: the pose by [`mapping::frame`], with FAP1 and FAP2 from the presets
    /// when the sender uses them.
    pub fn frame(&self, number: u32, time_us: u64) -> FapFrame {
        let mut frame = mapping::frame(&self.pose, number, time_us);
        if self.high_level {
            let unit = |w: f32| (w.clamp(0.0, 1.0) * 63.0).round() as u8;
            let (vowel, weight) = strongest(&self.vowels);
            frame.mask.set(1, true);
            frame.viseme = Viseme { select1: vowel, select2: 0, blend: unit(weight), def: false };
            let (first, w1) = strongest(&self.emotions);
            let mut rest = self.emotions;
            rest[usize::from(first)] = 0.0;
            let (second, w2) = strongest(&rest);
            frame.mask.set(2, true);
            frame.expression = Expression {
                select1: first,
                intensity1: unit(w1),
                select2: second,
                intensity2: unit(w2),
                init_face: false,
                def: false,
            };
        }
        frame
    }
}

/// The index and value of the largest weight (0 and 0.0 when none is positive).
fn strongest(weights: &[f32]) -> (u8, f32) {
    let mut best = (0u8, 0.0f32);
    for (i, &w) in weights.iter().enumerate() {
        if w.is_finite() && w > best.1 {
            best = (i as u8, w);
        }
    }
    best
}

/// What one datagram did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VmcUpdate {
    /// The faces applied, in order (usually none or one).
    pub applied: Vec<VmcFace>,
    /// Blendshape names that are neither ARKit's nor VRM's.
    pub unknown_names: Vec<String>,
    /// Messages whose address this reader does not use.
    pub ignored: usize,
}

/// A VMC receiver's state: the values set since the sender began, applied at each `Apply`.
#[derive(Clone, Debug, Default)]
pub struct VmcReceiver {
    face: Option<VmcFace>,
}

impl VmcReceiver {
    /// A receiver that has seen nothing.
    pub fn new() -> Self {
        VmcReceiver::default()
    }

    /// Reads one datagram. Nothing of a datagram with an error is applied.
    pub fn datagram(&mut self, bytes: &[u8]) -> Result<VmcUpdate, VmcError> {
        check_nesting(bytes)?;
        let packet = match rosc::decoder::decode_udp(bytes) {
            Ok((_, packet)) => packet,
            Err(e) => return Err(VmcError { address: String::new(), message: format!("expected an OSC packet: {e}") }),
        };
        let mut messages = Vec::new();
        let mut stack = vec![packet];
        while let Some(packet) = stack.pop() {
            match packet {
                OscPacket::Message(m) => messages.push(m),
                OscPacket::Bundle(b) => stack.extend(b.content.into_iter().rev()),
            }
        }
        let mut face = self.face.clone().unwrap_or(VmcFace {
            pose: ArkitPose::NEUTRAL,
            vowels: [0.0; 15],
            emotions: [0.0; 7],
            high_level: false,
        });
        let mut update = VmcUpdate::default();
        for m in &messages {
            match m.addr.as_str() {
                "/VMC/Ext/Blend/Val" => {
                    let (name, value) = blend_value(m)?;
                    match (Blendshape::from_name(&name), preset(&name)) {
                        (Some(shape), _) => face.pose.set(shape, value),
                        (None, Some(Preset::Vowel(v))) => {
                            face.vowels[usize::from(v)] = value;
                            face.high_level = true;
                        }
                        (None, Some(Preset::Emotion(e))) => {
                            face.emotions[usize::from(e)] = value;
                            face.high_level = true;
                        }
                        (None, Some(Preset::Shapes(shapes))) => {
                            for &shape in shapes {
                                face.pose.set(shape, value);
                            }
                        }
                        (None, Some(Preset::Neutral)) => {}
                        (None, None) => {
                            if !update.unknown_names.contains(&name) && update.unknown_names.len() < 16 {
                                update.unknown_names.push(name);
                            }
                        }
                    }
                }
                "/VMC/Ext/Blend/Apply" => update.applied.push(face.clone()),
                "/VMC/Ext/Bone/Pos" => {
                    if let Some((bone, rotation)) = bone_rotation(m)? {
                        match bone {
                            Bone::Head => face.pose.head = Some(rotation),
                            Bone::LeftEye => face.pose.left_eye = Some(rotation),
                            Bone::RightEye => face.pose.right_eye = Some(rotation),
                        }
                    } else {
                        update.ignored += 1;
                    }
                }
                _ => update.ignored += 1,
            }
        }
        self.face = Some(face);
        Ok(update)
    }
}

fn blend_value(m: &OscMessage) -> Result<(String, f32), VmcError> {
    match m.args.as_slice() {
        [OscType::String(name), value] => {
            let v = match value {
                OscType::Float(f) => *f,
                OscType::Double(d) => *d as f32,
                OscType::Int(i) => *i as f32,
                _ => return Err(bad(m, "expected (name: string, value: float)")),
            };
            if !v.is_finite() {
                return Err(bad(m, &format!("expected a finite value for '{name}', found {v}")));
            }
            Ok((name.clone(), v))
        }
        _ => Err(bad(m, "expected (name: string, value: float)")),
    }
}

enum Bone {
    Head,
    LeftEye,
    RightEye,
}

/// A bone's local rotation, from Unity's left-handed frame (x right, y up, z forward, as the
/// avatar sees it) to Live Link Face's angles; `None` for bones other than the head and eyes.
fn bone_rotation(m: &OscMessage) -> Result<Option<(Bone, Rotation)>, VmcError> {
    let [OscType::String(name), rest @ ..] = m.args.as_slice() else {
        return Err(bad(m, "expected (name: string, 7 floats)"));
    };
    let bone = match name.as_str() {
        "Head" => Bone::Head,
        "LeftEye" => Bone::LeftEye,
        "RightEye" => Bone::RightEye,
        _ => return Ok(None),
    };
    let mut v = [0.0f32; 7];
    if rest.len() != 7 {
        return Err(bad(m, &format!("expected 7 floats after '{name}' (position, rotation), found {}", rest.len())));
    }
    for (slot, arg) in v.iter_mut().zip(rest) {
        *slot = match arg {
            OscType::Float(f) if f.is_finite() => *f,
            _ => return Err(bad(m, &format!("expected 7 finite floats after '{name}'"))),
        };
    }
    let [x, y, z, w] = [v[3], v[4], v[5], v[6]];
    let n = (x * x + y * y + z * z + w * w).sqrt();
    if !(0.5..=2.0).contains(&n) {
        return Err(bad(m, &format!("expected a unit quaternion for '{name}', found length {n}")));
    }
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    // Unity applies Z, then X, then Y (yaw about y, pitch about x, roll about z).
    let pitch = (2.0 * (w * x - y * z)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * y + x * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let roll = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (x * x + z * z));
    // Unity: positive yaw turns toward +x (the avatar's right), positive pitch looks down,
    // positive roll tilts toward the avatar's left: Live Link's directions, none flips.
    Ok(Some((bone, Rotation { yaw, pitch, roll })))
}

fn bad(m: &OscMessage, message: &str) -> VmcError {
    VmcError { address: m.addr.clone(), message: message.to_string() }
}

/// Walks the bundle structure without recursion, so that a datagram of nested bundles cannot
/// take the OSC decoder deeper than [`MAX_BUNDLE_DEPTH`].
fn check_nesting(bytes: &[u8]) -> Result<(), VmcError> {
    let mut stack = vec![(bytes, 0usize)];
    let mut messages = 0usize;
    let fail = |message: String| Err(VmcError { address: String::new(), message });
    while let Some((packet, depth)) = stack.pop() {
        if !packet.starts_with(b"#bundle\0") {
            messages += 1;
            if messages > MAX_MESSAGES {
                return fail(format!("expected at most {MAX_MESSAGES} messages in a datagram"));
            }
            continue;
        }
        if depth == MAX_BUNDLE_DEPTH {
            return fail(format!("expected bundles nested at most {MAX_BUNDLE_DEPTH} deep"));
        }
        let mut rest = packet.get(16..).unwrap_or(&[]);
        while rest.len() >= 4 {
            let size = u32::from_be_bytes([rest[0], rest[1], rest[2], rest[3]]) as usize;
            let Some(element) = rest.get(4..4 + size) else { break };
            stack.push((element, depth + 1));
            rest = &rest[4 + size..];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosc::{OscBundle, OscTime, encoder};

    fn val(name: &str, v: f32) -> OscPacket {
        OscPacket::Message(OscMessage {
            addr: "/VMC/Ext/Blend/Val".into(),
            args: vec![OscType::String(name.into()), OscType::Float(v)],
        })
    }

    fn apply() -> OscPacket {
        OscPacket::Message(OscMessage { addr: "/VMC/Ext/Blend/Apply".into(), args: vec![] })
    }

    fn bundle(content: Vec<OscPacket>) -> Vec<u8> {
        let b = OscPacket::Bundle(OscBundle { timetag: OscTime { seconds: 0, fractional: 1 }, content });
        encoder::encode(&b).unwrap()
    }

    #[test]
    fn values_apply_at_apply_in_bundles_or_alone() {
        let mut rx = VmcReceiver::new();
        let u = rx.datagram(&bundle(vec![val("JawOpen", 0.5), val("eyeBlinkLeft", 1.0), apply()])).unwrap();
        assert_eq!(u.applied.len(), 1);
        assert_eq!(u.applied[0].pose.weight(Blendshape::JawOpen), 0.5);
        assert_eq!(u.applied[0].pose.weight(Blendshape::EyeBlinkLeft), 1.0);
        // Single messages; values persist until changed.
        let u = rx.datagram(&encoder::encode(&val("jawopen", 0.25)).unwrap()).unwrap();
        assert!(u.applied.is_empty());
        let u = rx.datagram(&encoder::encode(&apply()).unwrap()).unwrap();
        assert_eq!(u.applied[0].pose.weight(Blendshape::JawOpen), 0.25);
        assert_eq!(u.applied[0].pose.weight(Blendshape::EyeBlinkLeft), 1.0);
        assert!(!u.applied[0].high_level);
    }

    #[test]
    fn vrm_presets_go_to_visemes_expressions_and_shapes() {
        let mut rx = VmcReceiver::new();
        let u = rx
            .datagram(&bundle(vec![
                val("A", 0.8),
                val("O", 0.2),
                val("Joy", 1.0),
                val("Blink_L", 1.0),
                val("Fancy", 1.0),
                apply(),
            ]))
            .unwrap();
        assert_eq!(u.unknown_names, vec!["Fancy".to_string()]);
        let face = &u.applied[0];
        assert_eq!(face.pose.weight(Blendshape::EyeBlinkLeft), 1.0);
        let f = face.frame(3, 0);
        assert!(f.mask.contains(1) && f.mask.contains(2));
        assert_eq!((f.viseme.select1, f.viseme.select2, f.viseme.blend), (10, 0, 50));
        assert_eq!((f.expression.select1, f.expression.intensity1), (1, 63));
    }

    #[test]
    fn bad_arguments_and_deep_bundles_are_errors() {
        let mut rx = VmcReceiver::new();
        let m = OscPacket::Message(OscMessage { addr: "/VMC/Ext/Blend/Val".into(), args: vec![OscType::Float(1.0)] });
        let e = rx.datagram(&encoder::encode(&m).unwrap()).unwrap_err();
        assert_eq!(e.address, "/VMC/Ext/Blend/Val");
        assert!(rx.datagram(b"not osc").is_err());
        let mut nested = apply();
        for _ in 0..20 {
            nested =
                OscPacket::Bundle(OscBundle { timetag: OscTime { seconds: 0, fractional: 1 }, content: vec![nested] });
        }
        let e = rx.datagram(&encoder::encode(&nested).unwrap()).unwrap_err();
        assert!(e.message.contains("nested"), "{e}");
    }

    #[test]
    fn head_bone_rotation_becomes_live_link_angles() {
        let mut rx = VmcReceiver::new();
        // 0.2 rad about +y in Unity: the avatar turns to its right.
        let (s, c) = (0.1f32.sin(), 0.1f32.cos());
        let bone = OscPacket::Message(OscMessage {
            addr: "/VMC/Ext/Bone/Pos".into(),
            args: vec![
                OscType::String("Head".into()),
                OscType::Float(0.0),
                OscType::Float(1.5),
                OscType::Float(0.0),
                OscType::Float(0.0),
                OscType::Float(s),
                OscType::Float(0.0),
                OscType::Float(c),
            ],
        });
        let u = rx.datagram(&bundle(vec![bone, apply()])).unwrap();
        let head = u.applied[0].pose.head.unwrap();
        assert!((head.yaw - 0.2).abs() < 1e-5 && head.pitch.abs() < 1e-6, "{head:?}");
        // Turned to its right: FAP49 (positive is left) negative.
        assert!(mapping::frame(&u.applied[0].pose, 0, 0).get(49).unwrap() < 0);
    }
}
