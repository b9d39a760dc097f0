//! FAPU: the face-specific units low-level FAP values are measured in.

use super::feature_point::FeaturePoint;
use super::table::FapUnit;

/// One angular unit in radians.
pub const ANGULAR_UNIT_RAD: f64 = 1e-5;

/// The five length units of one face, each a neutral-face distance divided by 1024.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fapu {
    /// Iris diameter / 1024.
    pub irisd: f64,
    /// Eye separation / 1024.
    pub es: f64,
    /// Eye–nose separation / 1024.
    pub ens: f64,
    /// Mouth–nose separation / 1024.
    pub mns: f64,
    /// Mouth width / 1024.
    pub mw: f64,
}

/// A feature point needed for the FAPU was not given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MissingFeaturePoint(pub FeaturePoint);

impl std::fmt::Display for MissingFeaturePoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "feature point {} is needed for the FAPU but the face does not define it", self.0)
    }
}

impl std::error::Error for MissingFeaturePoint {}

impl Fapu {
    /// The units from the five neutral distances (IRISD0, ES0, ENS0, MNS0, MW0), in model units.
    pub fn from_distances(irisd0: f64, es0: f64, ens0: f64, mns0: f64, mw0: f64) -> Self {
        Fapu { irisd: irisd0 / 1024.0, es: es0 / 1024.0, ens: ens0 / 1024.0, mns: mns0 / 1024.0, mw: mw0 / 1024.0 }
    }

    /// The units from the neutral face's feature points, as the standard defines them:
    /// IRISD0 = 3.1.y − 3.3.y, ES0 = 3.5.x − 3.6.x, ENS0 = 3.5.y − 9.15.y, MNS0 = 9.15.y − 2.2.y,
    /// MW0 = 8.3.x − 8.4.x. `point` returns a point's `[x, y, z]`, or `None` where the face lacks it.
    pub fn from_feature_points(point: impl Fn(FeaturePoint) -> Option<[f64; 3]>) -> Result<Self, MissingFeaturePoint> {
        let get = |g, i| {
            let fp = FeaturePoint::new(g, i);
            point(fp).ok_or(MissingFeaturePoint(fp))
        };
        let (p3_1, p3_3) = (get(3, 1)?, get(3, 3)?);
        let (p3_5, p3_6) = (get(3, 5)?, get(3, 6)?);
        let (p9_15, p2_2) = (get(9, 15)?, get(2, 2)?);
        let (p8_3, p8_4) = (get(8, 3)?, get(8, 4)?);
        Ok(Fapu::from_distances(
            p3_1[1] - p3_3[1],
            p3_5[0] - p3_6[0],
            p3_5[1] - p9_15[1],
            p9_15[1] - p2_2[1],
            p8_3[0] - p8_4[0],
        ))
    }

    /// The size of one unit of `unit` for this face (model units, or radians for AU; 0 for none).
    pub fn unit_size(&self, unit: FapUnit) -> f64 {
        match unit {
            FapUnit::None => 0.0,
            FapUnit::Mns => self.mns,
            FapUnit::Mw => self.mw,
            FapUnit::Irisd => self.irisd,
            FapUnit::Es => self.es,
            FapUnit::Ens => self.ens,
            FapUnit::Au => ANGULAR_UNIT_RAD,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xface_alice_units() {
        // Xface's alice.fdp stores ENS0=51 ES0=69 IRISD0=16 MNS0=30 MW0=50.
        let f = Fapu::from_distances(16.0, 69.0, 51.0, 30.0, 50.0);
        assert_eq!(f.unit_size(FapUnit::Irisd), 16.0 / 1024.0);
        assert_eq!(f.unit_size(FapUnit::Au), 1e-5);
        assert_eq!(f.unit_size(FapUnit::None), 0.0);
    }

    #[test]
    fn from_feature_points_follows_the_definitions() {
        let pts = |fp: FeaturePoint| -> Option<[f64; 3]> {
            Some(match (fp.group, fp.index) {
                (3, 1) => [3.0, 10.0, 0.0],
                (3, 3) => [3.0, 8.0, 0.0],
                (3, 5) => [3.0, 9.0, 0.0],
                (3, 6) => [-3.0, 9.0, 0.0],
                (9, 15) => [0.0, 4.0, 0.0],
                (2, 2) => [0.0, 1.0, 0.0],
                (8, 3) => [2.5, 0.0, 0.0],
                (8, 4) => [-2.5, 0.0, 0.0],
                _ => return None,
            })
        };
        let f = Fapu::from_feature_points(pts).unwrap();
        assert_eq!(f, Fapu::from_distances(2.0, 6.0, 5.0, 3.0, 5.0));
        let missing = Fapu::from_feature_points(|fp| if fp == FeaturePoint::new(8, 4) { None } else { pts(fp) });
        assert_eq!(missing, Err(MissingFeaturePoint(FeaturePoint::new(8, 4))));
    }
}
