//! ARKit's 52 face blendshapes, in the order Unreal's Live Link Face packets carry them.

use std::fmt;

/// How many blendshapes ARKit tracks.
pub const BLENDSHAPE_COUNT: usize = 52;

macro_rules! blendshapes {
    ($($variant:ident = $arkit:literal,)*) => {
        /// One of ARKit's face blendshapes (`ARFaceAnchor.BlendShapeLocation`): an activation in 0..=1.
        ///
        /// The discriminant is the index in Unreal's `EARFaceBlendShape` enum, the order of Live Link
        /// Face's UDP packets (its CSV takes swap `JawLeft`/`JawRight` and `MouthLeft`/`MouthRight`,
        /// which is why readers go by the column names). "Left" is the face's own left, as in ARKit.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        pub enum Blendshape {
            $(
                #[doc = concat!("`", $arkit, "`")]
                $variant,
            )*
        }

        impl Blendshape {
            /// All 52, in packet order.
            pub const ALL: [Blendshape; BLENDSHAPE_COUNT] = [$(Blendshape::$variant),*];

            /// ARKit's own name, `lowerCamelCase` (`jawOpen`).
            pub const fn arkit_name(self) -> &'static str {
                match self {
                    $(Blendshape::$variant => $arkit,)*
                }
            }

            /// The name as Unreal and Live Link Face's CSV spell it, `UpperCamelCase` (`JawOpen`).
            pub const fn unreal_name(self) -> &'static str {
                match self {
                    $(Blendshape::$variant => stringify!($variant),)*
                }
            }
        }
    };
}

blendshapes! {
    EyeBlinkLeft = "eyeBlinkLeft",
    EyeLookDownLeft = "eyeLookDownLeft",
    EyeLookInLeft = "eyeLookInLeft",
    EyeLookOutLeft = "eyeLookOutLeft",
    EyeLookUpLeft = "eyeLookUpLeft",
    EyeSquintLeft = "eyeSquintLeft",
    EyeWideLeft = "eyeWideLeft",
    EyeBlinkRight = "eyeBlinkRight",
    EyeLookDownRight = "eyeLookDownRight",
    EyeLookInRight = "eyeLookInRight",
    EyeLookOutRight = "eyeLookOutRight",
    EyeLookUpRight = "eyeLookUpRight",
    EyeSquintRight = "eyeSquintRight",
    EyeWideRight = "eyeWideRight",
    JawForward = "jawForward",
    JawLeft = "jawLeft",
    JawRight = "jawRight",
    JawOpen = "jawOpen",
    MouthClose = "mouthClose",
    MouthFunnel = "mouthFunnel",
    MouthPucker = "mouthPucker",
    MouthLeft = "mouthLeft",
    MouthRight = "mouthRight",
    MouthSmileLeft = "mouthSmileLeft",
    MouthSmileRight = "mouthSmileRight",
    MouthFrownLeft = "mouthFrownLeft",
    MouthFrownRight = "mouthFrownRight",
    MouthDimpleLeft = "mouthDimpleLeft",
    MouthDimpleRight = "mouthDimpleRight",
    MouthStretchLeft = "mouthStretchLeft",
    MouthStretchRight = "mouthStretchRight",
    MouthRollLower = "mouthRollLower",
    MouthRollUpper = "mouthRollUpper",
    MouthShrugLower = "mouthShrugLower",
    MouthShrugUpper = "mouthShrugUpper",
    MouthPressLeft = "mouthPressLeft",
    MouthPressRight = "mouthPressRight",
    MouthLowerDownLeft = "mouthLowerDownLeft",
    MouthLowerDownRight = "mouthLowerDownRight",
    MouthUpperUpLeft = "mouthUpperUpLeft",
    MouthUpperUpRight = "mouthUpperUpRight",
    BrowDownLeft = "browDownLeft",
    BrowDownRight = "browDownRight",
    BrowInnerUp = "browInnerUp",
    BrowOuterUpLeft = "browOuterUpLeft",
    BrowOuterUpRight = "browOuterUpRight",
    CheekPuff = "cheekPuff",
    CheekSquintLeft = "cheekSquintLeft",
    CheekSquintRight = "cheekSquintRight",
    NoseSneerLeft = "noseSneerLeft",
    NoseSneerRight = "noseSneerRight",
    TongueOut = "tongueOut",
}

impl Blendshape {
    /// The index in packet order, 0..52.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The blendshape named `name` in any of the spellings trackers use: ARKit's `jawOpen`,
    /// Unreal's `JawOpen`, or either in other letter case (VMC senders differ). `None` for others.
    pub fn from_name(name: &str) -> Option<Blendshape> {
        Blendshape::ALL.into_iter().find(|b| b.arkit_name().eq_ignore_ascii_case(name))
    }
}

impl fmt::Display for Blendshape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.arkit_name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_order_is_unreal_s_and_names_round_trip() {
        assert_eq!(Blendshape::ALL.len(), BLENDSHAPE_COUNT);
        assert_eq!(Blendshape::JawLeft.index(), 15);
        assert_eq!(Blendshape::JawOpen.index(), 17);
        assert_eq!(Blendshape::TongueOut.index(), 51);
        for (i, b) in Blendshape::ALL.into_iter().enumerate() {
            assert_eq!(b.index(), i);
            assert_eq!(Blendshape::from_name(b.arkit_name()), Some(b));
            assert_eq!(Blendshape::from_name(b.unreal_name()), Some(b));
            assert_eq!(Blendshape::from_name(&b.arkit_name().to_ascii_uppercase()), Some(b));
        }
        assert_eq!(Blendshape::from_name("HeadYaw"), None);
    }
}
