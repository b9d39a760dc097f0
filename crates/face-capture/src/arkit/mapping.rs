//! ARKit's blendshapes and rotations to FAPs: the measured table applied linearly.
//!
//! A blendshape weight is an activation in 0..=1; a FAP is a feature point's displacement in its
//! face's FAPU. `tools/arkit-map` measured, on a head that ships all 52 ARKit targets, how far each
//! target moves each FAP's feature point in that head's FAPU ([`ENTRIES`](super::table)); a pose
//! is then `FAP_f = Σ_b weight_b · value[b][f]`, rounded to whole units. Rotations are angles:
//! head yaw, pitch and roll go to FAP48–50 and the eyes' yaw and pitch to FAP23–26, in the
//! standard's angular unit (1e-5 rad). `docs/capture.md` has the table and how it was made.

use fap_codec::{FapFrame, FapMask, Fapu};

use super::blendshape::{BLENDSHAPE_COUNT, Blendshape};
use super::table::{ENTRIES, MEASURED_FAPU};

/// One unit of an angular FAP (AU) in radians.
const AU_RAD: f32 = 1e-5;

/// Eye yaw per unit of `eyeLookOut − eyeLookIn`, in radians: ARKit derives the eyeLook weights
/// from the eye's own rotation, and over both of `shared/samples/arkit/`'s takes the two are
/// linear (|r| > 0.999; slope 0.592 and 0.604). Used only where a source sends no eye angles.
pub const EYE_YAW_RAD_PER_LOOK: f32 = 0.60;

/// Eye pitch per unit of `eyeLookDown − eyeLookUp`, in radians (r > 0.995; slopes 0.480, 0.500).
pub const EYE_PITCH_RAD_PER_LOOK: f32 = 0.49;

/// A rotation in radians, in Live Link Face's convention: `yaw` negative turns toward the
/// face's own left, `pitch` positive turns down, `roll` positive tilts toward the face's left.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rotation {
    /// About the vertical axis.
    pub yaw: f32,
    /// About the ear-to-ear axis.
    pub pitch: f32,
    /// About the front-to-back axis.
    pub roll: f32,
}

/// What an ARKit tracker reports for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArkitPose {
    /// The 52 blendshape weights, indexed by [`Blendshape::index`].
    pub weights: [f32; BLENDSHAPE_COUNT],
    /// The head's rotation, where the source sends it.
    pub head: Option<Rotation>,
    /// The left eye's rotation (the face's own left), where the source sends it.
    pub left_eye: Option<Rotation>,
    /// The right eye's rotation, where the source sends it.
    pub right_eye: Option<Rotation>,
}

impl Default for ArkitPose {
    fn default() -> Self {
        ArkitPose::NEUTRAL
    }
}

impl ArkitPose {
    /// Every weight 0, no rotation.
    pub const NEUTRAL: ArkitPose =
        ArkitPose { weights: [0.0; BLENDSHAPE_COUNT], head: None, left_eye: None, right_eye: None };

    /// The weight of one blendshape.
    pub fn weight(&self, shape: Blendshape) -> f32 {
        self.weights[shape.index()]
    }

    /// Sets the weight of one blendshape.
    pub fn set(&mut self, shape: Blendshape, weight: f32) {
        self.weights[shape.index()] = weight;
    }

    /// This pose moved toward neutral: `t` 0 is the pose, 1 is neutral (weights and angles 0).
    pub fn toward_neutral(&self, t: f32) -> ArkitPose {
        let keep = (1.0 - t).clamp(0.0, 1.0);
        let scale =
            |r: Option<Rotation>| r.map(|r| Rotation { yaw: r.yaw * keep, pitch: r.pitch * keep, roll: r.roll * keep });
        ArkitPose {
            weights: self.weights.map(|w| w * keep),
            head: scale(self.head),
            left_eye: scale(self.left_eye),
            right_eye: scale(self.right_eye),
        }
    }
}

/// The FAPs the mapping sets in every frame: each FAP a table entry moves, the eyes' 23–26 and
/// the head's 48–50. A constant mask keeps a stream's packets small and its meaning steady
/// (a FAP at 0 says "neutral" rather than "not sent").
pub fn mapped_faps() -> FapMask {
    let mut mask = FapMask::EMPTY;
    for &(_, fap, _) in ENTRIES {
        mask.set(fap, true);
    }
    for fap in [23, 24, 25, 26, 48, 49, 50] {
        mask.set(fap, true);
    }
    mask
}

/// The table's entries the mapping applies, `(blendshape, FAP, the FAP's value at weight 1)`:
/// all but FAP23–26, which are how far the measured head's eye targets turn its eyeballs (a
/// property of that rig rather than of the tracker; gaze comes from angles, see [`fap_values`]).
pub fn applied_entries() -> impl Iterator<Item = &'static (Blendshape, u8, f32)> {
    ENTRIES.iter().filter(|&&(_, fap, _)| !(23..=26).contains(&fap))
}

/// The FAPU of the head the table was measured on (model units), for reference.
pub fn measured_fapu() -> Fapu {
    let [irisd, es, ens, mns, mw] = MEASURED_FAPU;
    Fapu { irisd, es, ens, mns, mw }
}

/// The FAP values of a pose, as floats (before rounding), indexed by FAP number − 1.
///
/// Weights are clamped to 0..=1, as ARKit defines them (trackers' filters overshoot by a little);
/// a non-finite weight or angle counts as 0. The eyes' FAP23–26 come from the eye rotations
/// where the pose has them, else from the eyeLook weights by [`EYE_YAW_RAD_PER_LOOK`] and
/// [`EYE_PITCH_RAD_PER_LOOK`]: what real ARKit takes show; the table's own FAP23–26 entries are
/// not [`applied_entries`].
pub fn fap_values(pose: &ArkitPose) -> [f32; fap_codec::FAP_COUNT] {
    let mut values = [0.0f32; fap_codec::FAP_COUNT];
    let weight = |b: Blendshape| {
        let w = pose.weight(b);
        if w.is_finite() { w.clamp(0.0, 1.0) } else { 0.0 }
    };
    let has_eye_angles = pose.left_eye.is_some() || pose.right_eye.is_some();
    for &(shape, fap, value) in applied_entries() {
        values[usize::from(fap - 1)] += weight(shape) * value;
    }
    let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
    let au = |rad: f32| finite(rad) / AU_RAD;
    if let Some(head) = pose.head {
        values[47] = au(head.pitch);
        values[48] = -au(head.yaw);
        values[49] = -au(head.roll);
    }
    if has_eye_angles {
        for (eye, yaw_fap, pitch_fap) in [(pose.left_eye, 23, 25), (pose.right_eye, 24, 26)] {
            if let Some(eye) = eye {
                values[yaw_fap - 1] = -au(eye.yaw);
                values[pitch_fap - 1] = au(eye.pitch);
            }
        }
    } else {
        use Blendshape::*;
        let look = |out: Blendshape, inward: Blendshape, down: Blendshape, up: Blendshape| {
            (weight(out) - weight(inward), weight(down) - weight(up))
        };
        // Looking out with the left eye turns it to the face's left (FAP23 positive); with the
        // right eye, to the face's right (FAP24 negative).
        let (l_out, l_down) = look(EyeLookOutLeft, EyeLookInLeft, EyeLookDownLeft, EyeLookUpLeft);
        let (r_out, r_down) = look(EyeLookOutRight, EyeLookInRight, EyeLookDownRight, EyeLookUpRight);
        values[22] = au(l_out * EYE_YAW_RAD_PER_LOOK);
        values[23] = -au(r_out * EYE_YAW_RAD_PER_LOOK);
        values[24] = au(l_down * EYE_PITCH_RAD_PER_LOOK);
        values[25] = au(r_down * EYE_PITCH_RAD_PER_LOOK);
    }
    values
}

/// The frame of a pose: [`mapped_faps`] set, each value [`fap_values`]' rounded to the nearest
/// unit and kept within [`fap_codec::fap_limit`], the widest range a standard FBA stream carries
/// (and the server accepts): the sum of several shapes at full weight can pass it, a face cannot.
pub fn frame(pose: &ArkitPose, number: u32, time_us: u64) -> FapFrame {
    let values = fap_values(pose);
    let mut frame = FapFrame { number, time_us, ..FapFrame::default() };
    for fap in mapped_faps().iter() {
        let limit = fap_codec::fap_limit(fap).unwrap_or(0) as f32;
        let v = values[usize::from(fap - 1)].round().clamp(-limit, limit);
        frame.mask.set(fap, true);
        frame.values[usize::from(fap - 1)] = v as i32;
    }
    frame
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neutral_is_all_zero_in_a_constant_mask() {
        let f = frame(&ArkitPose::NEUTRAL, 7, 280_000);
        assert_eq!(f.mask, mapped_faps());
        assert!(f.mask.iter().all(|fap| f.get(fap) == Some(0)));
        assert_eq!((f.number, f.time_us), (7, 280_000));
    }

    #[test]
    fn weights_are_linear_and_clamped() {
        let (shape, fap, value) = ENTRIES[0];
        let mut pose = ArkitPose::NEUTRAL;
        pose.set(shape, 0.5);
        let half = fap_values(&pose)[usize::from(fap - 1)];
        assert!((half - value * 0.5).abs() < 1e-3, "{half} vs {value}");
        pose.set(shape, 1.7);
        assert_eq!(fap_values(&pose)[usize::from(fap - 1)], value);
        pose.set(shape, f32::NAN);
        assert_eq!(fap_values(&pose)[usize::from(fap - 1)], 0.0);
    }

    #[test]
    fn rotations_follow_the_standard_s_directions() {
        let mut pose = ArkitPose::NEUTRAL;
        // Head turned to its left and down, tilted to its left; eyes turned left and down.
        pose.head = Some(Rotation { yaw: -0.1, pitch: 0.2, roll: 0.05 });
        pose.left_eye = Some(Rotation { yaw: -0.3, pitch: 0.1, roll: 0.0 });
        pose.right_eye = Some(Rotation { yaw: -0.25, pitch: 0.1, roll: 0.0 });
        let f = frame(&pose, 0, 0);
        assert_eq!(f.get(49), Some(10_000)); // head_yaw: positive is left
        assert_eq!(f.get(48), Some(20_000)); // head_pitch: positive is down
        assert_eq!(f.get(50), Some(-5_000)); // head_roll: positive is right
        assert_eq!(f.get(23), Some(30_000)); // yaw_l_eyeball: positive is left
        assert_eq!(f.get(24), Some(25_000));
        assert_eq!(f.get(25), Some(10_000)); // pitch_l_eyeball: positive is down
    }

    #[test]
    fn eye_look_weights_turn_the_eyes_without_eye_angles() {
        let mut pose = ArkitPose::NEUTRAL;
        pose.set(Blendshape::EyeLookOutLeft, 0.5);
        pose.set(Blendshape::EyeLookInRight, 0.5);
        pose.set(Blendshape::EyeLookDownLeft, 1.0);
        let f = frame(&pose, 0, 0);
        // Both eyes look to the face's left.
        assert_eq!(f.get(23), Some(30_000));
        assert_eq!(f.get(24), Some(30_000));
        assert_eq!(f.get(25), Some(49_000));
    }

    #[test]
    fn every_value_stays_within_what_an_fba_stream_carries() {
        let mut pose = ArkitPose::NEUTRAL;
        pose.weights = [1.0; BLENDSHAPE_COUNT];
        pose.head = Some(Rotation { yaw: 9.0, pitch: -9.0, roll: 9.0 });
        let f = frame(&pose, 0, 0);
        for fap in f.mask.iter() {
            let limit = fap_codec::fap_limit(fap).unwrap();
            assert!(f.get(fap).unwrap().abs() <= limit, "FAP{fap}");
        }
        assert_eq!(f.get(49), Some(-fap_codec::fap_limit(49).unwrap()));
    }

    #[test]
    fn toward_neutral_scales_everything() {
        let mut pose = ArkitPose::NEUTRAL;
        pose.set(Blendshape::JawOpen, 0.8);
        pose.head = Some(Rotation { yaw: 0.2, pitch: 0.0, roll: 0.0 });
        let half = pose.toward_neutral(0.5);
        assert!((half.weight(Blendshape::JawOpen) - 0.4).abs() < 1e-6);
        assert_eq!(half.head.map(|h| h.yaw), Some(0.1));
        assert_eq!(pose.toward_neutral(1.0).weight(Blendshape::JawOpen), 0.0);
    }
}
