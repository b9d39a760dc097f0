//! MPEG-4 feature points (FDP points), named `group.index` as in the standard (`2.1`, `8.3`, …).

use std::fmt;

/// One MPEG-4 feature point, such as `9.15` (nose base) or `8.3` (left outer lip corner).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FeaturePoint {
    /// Feature-point group, 2..=11 for the 84 standard points.
    pub group: u8,
    /// Index inside the group, from 1.
    pub index: u8,
}

impl FeaturePoint {
    /// The point `group.index`.
    pub const fn new(group: u8, index: u8) -> Self {
        FeaturePoint { group, index }
    }

    /// Parses `"9.15"`; `None` for anything else.
    pub fn parse(text: &str) -> Option<Self> {
        let (g, i) = text.split_once('.')?;
        Some(FeaturePoint::new(g.parse().ok()?, i.parse().ok()?))
    }
}

impl fmt::Display for FeaturePoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.group, self.index)
    }
}
