//! What a viewer sees while the tracker has no face: the last face held, then eased to neutral.
//!
//! Trackers lose the face for a frame or two all the time (a hand, a turn, a blink of the
//! camera), and for longer when the performer looks away. Snapping to neutral at once makes the
//! face flicker; holding forever leaves it frozen mid-word. So a gap holds the last tracked pose
//! for [`GapPolicy::hold_us`], then moves it linearly to neutral over [`GapPolicy::ease_us`],
//! and it stays neutral until the face is back, which shows at once. Live Link takes (lost-face
//! rows, dropped frames) and the bridges (no packet, or a no-face packet) share this policy.

use crate::arkit::ArkitPose;

/// How long a lost face is held, and how long it takes to ease to neutral afterwards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GapPolicy {
    /// The last pose stays this long (µs).
    pub hold_us: u64,
    /// Then it eases to neutral over this long (µs).
    pub ease_us: u64,
}

impl Default for GapPolicy {
    fn default() -> Self {
        GapPolicy::STANDARD
    }
}

impl GapPolicy {
    /// Hold 500 ms, ease over 500 ms: a lost frame or two never shows, a look away settles in 1 s.
    pub const STANDARD: GapPolicy = GapPolicy { hold_us: 500_000, ease_us: 500_000 };

    /// The pose to show `since_us` after the last tracked `last` pose.
    pub fn pose(&self, last: &ArkitPose, since_us: u64) -> ArkitPose {
        if since_us <= self.hold_us {
            *last
        } else if self.ease_us > 0 && since_us < self.hold_us + self.ease_us {
            last.toward_neutral((since_us - self.hold_us) as f32 / self.ease_us as f32)
        } else {
            last.toward_neutral(1.0)
        }
    }

    /// Whether a gap of `since_us` has reached neutral: nothing changes after this.
    pub fn is_settled(&self, since_us: u64) -> bool {
        since_us >= self.hold_us.saturating_add(self.ease_us)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arkit::Blendshape;

    #[test]
    fn holds_then_eases_then_settles() {
        let mut last = ArkitPose::NEUTRAL;
        last.set(Blendshape::JawOpen, 0.8);
        let p = GapPolicy::STANDARD;
        assert_eq!(p.pose(&last, 0), last);
        assert_eq!(p.pose(&last, 500_000), last);
        let mid = p.pose(&last, 750_000).weight(Blendshape::JawOpen);
        assert!((mid - 0.4).abs() < 1e-6, "{mid}");
        assert_eq!(p.pose(&last, 1_000_000).weight(Blendshape::JawOpen), 0.0);
        assert!(!p.is_settled(999_999));
        assert!(p.is_settled(1_000_000));
    }
}
