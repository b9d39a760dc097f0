//! The face model: a mesh with MPEG-4 feature points, checked for what deformation and texturing
//! need, and its FAPU.

pub mod obj;
pub mod synthetic;

use std::collections::BTreeMap;
use std::fmt;

use fap_codec::{FAP_TABLE, FapMask, Fapu, FeaturePoint};
use glam::Vec3;

pub use obj::{Mesh, ObjError, Vertex, parse_obj};

/// A mesh and the positions that carry its MPEG-4 feature points.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceModel {
    /// The mesh.
    pub mesh: Mesh,
    /// Feature point → index into [`Mesh::positions`].
    pub feature_points: BTreeMap<FeaturePoint, u32>,
}

/// What is wrong with a face model.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// A feature point names a position the mesh does not have.
    VertexOutOfRange {
        /// The feature point.
        point: FeaturePoint,
        /// The position index given.
        vertex: u32,
        /// How many positions the mesh has.
        vertices: usize,
    },
    /// A FAP the model must animate moves a feature point the model does not define.
    MissingFeaturePoint {
        /// The FAP.
        fap: u8,
        /// The feature point it moves.
        point: FeaturePoint,
    },
    /// A texture coordinate outside 0..=1.
    UvOutOfRange {
        /// The vertex.
        vertex: u32,
        /// Its UV.
        uv: [f32; 2],
    },
    /// A triangle with (nearly) no area, or two equal corners.
    DegenerateTriangle {
        /// Its index.
        triangle: usize,
    },
    /// A FAPU distance is zero or negative: the feature points are not those of a neutral face.
    BadFapu(&'static str),
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::VertexOutOfRange { point, vertex, vertices } => {
                write!(f, "feature point {point}: expected a position index below {vertices}, found {vertex}")
            }
            ModelError::MissingFeaturePoint { fap, point } => write!(
                f,
                "FAP{fap} ({}) moves feature point {point}, which the model does not define",
                FAP_TABLE[usize::from(*fap) - 1].name
            ),
            ModelError::UvOutOfRange { vertex, uv } => {
                write!(f, "vertex {vertex}: expected a texture coordinate in 0..=1, found ({}, {})", uv[0], uv[1])
            }
            ModelError::DegenerateTriangle { triangle } => write!(f, "triangle {triangle} has no area"),
            ModelError::BadFapu(which) => {
                write!(f, "{which} is not positive: the feature points do not form a neutral face")
            }
        }
    }
}

impl std::error::Error for ModelError {}

impl FaceModel {
    /// A model, checked: feature points name existing vertices, UVs lie in 0..=1, no triangle is
    /// degenerate, and every FAP in `animated` (FAP3..=68) has its feature points.
    pub fn new(mesh: Mesh, feature_points: BTreeMap<FeaturePoint, u32>, animated: FapMask) -> Result<Self, ModelError> {
        let n = mesh.positions.len();
        for (&point, &vertex) in &feature_points {
            if vertex as usize >= n {
                return Err(ModelError::VertexOutOfRange { point, vertex, vertices: n });
            }
        }
        let outside = |uv: glam::Vec2| !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y);
        for (i, v) in mesh.vertices.iter().enumerate() {
            if let Some(uv) = v.uv.filter(|&uv| outside(uv)) {
                return Err(ModelError::UvOutOfRange { vertex: i as u32, uv: [uv.x, uv.y] });
            }
        }
        let scale = bounding_size(&mesh.positions);
        let position =
            |i: u32| mesh.vertices.get(i as usize).and_then(|v| mesh.positions.get(v.position as usize)).copied();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(position);
            let (Some(a), Some(b), Some(c)) = (a, b, c) else {
                return Err(ModelError::DegenerateTriangle { triangle: t });
            };
            // Area relative to the model's size, so that units do not matter.
            if (b - a).cross(c - a).length() <= 1e-10 * scale * scale {
                return Err(ModelError::DegenerateTriangle { triangle: t });
            }
        }
        for fap in animated.iter().filter(|&f| f >= 3) {
            for &point in FAP_TABLE[usize::from(fap) - 1].feature_points {
                if !feature_points.contains_key(&point) {
                    return Err(ModelError::MissingFeaturePoint { fap, point });
                }
            }
        }
        Ok(FaceModel { mesh, feature_points })
    }

    /// The position of a feature point, if the model defines it.
    pub fn point(&self, point: FeaturePoint) -> Option<Vec3> {
        self.feature_points.get(&point).map(|&v| self.mesh.positions[v as usize])
    }

    /// The model's FAPU, from its neutral feature points (IRISD0, ES0, ENS0, MNS0, MW0 / 1024).
    pub fn fapu(&self) -> Result<Fapu, ModelError> {
        let fapu =
            Fapu::from_feature_points(|p| self.point(p).map(|v| [f64::from(v.x), f64::from(v.y), f64::from(v.z)]))
                .map_err(|missing| ModelError::MissingFeaturePoint { fap: fapu_fap(missing.0), point: missing.0 })?;
        for (value, name) in [
            (fapu.irisd, "IRISD0 (3.1.y − 3.3.y)"),
            (fapu.es, "ES0 (3.5.x − 3.6.x)"),
            (fapu.ens, "ENS0 (3.5.y − 9.15.y)"),
            (fapu.mns, "MNS0 (9.15.y − 2.2.y)"),
            (fapu.mw, "MW0 (8.3.x − 8.4.x)"),
        ] {
            if value.is_nan() || value <= 0.0 {
                return Err(ModelError::BadFapu(name));
            }
        }
        Ok(fapu)
    }
}

/// A FAP whose unit needs `point` (for the error message when a FAPU point is missing).
fn fapu_fap(point: FeaturePoint) -> u8 {
    FAP_TABLE.iter().find(|f| f.feature_points.contains(&point)).map_or(3, |f| f.number)
}

fn bounding_size(points: &[Vec3]) -> f32 {
    let (lo, hi) =
        points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    if points.is_empty() { 1.0 } else { (hi - lo).max_element().max(f32::MIN_POSITIVE) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat "face": the FAPU feature points on a plane (+x is the face's own left), and a quad
    /// behind them.
    fn flat_face() -> (String, BTreeMap<FeaturePoint, u32>) {
        let points: [(u8, u8, [f32; 3]); 8] = [
            (3, 1, [3.0, 10.4, 0.0]),
            (3, 3, [3.0, 9.6, 0.0]),
            (3, 5, [3.0, 10.0, 0.0]),
            (3, 6, [-3.0, 10.0, 0.0]),
            (9, 15, [0.0, 5.0, 0.0]),
            (2, 2, [0.0, 2.0, 0.0]),
            (8, 3, [2.5, 1.5, 0.0]),
            (8, 4, [-2.5, 1.5, 0.0]),
        ];
        let mut text = String::from("v -10 -10 0\nv 10 -10 0\nv 10 20 0\nv -10 20 0\n");
        for (_, _, p) in &points {
            text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
        }
        text += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
        let fps = points.iter().enumerate().map(|(i, (g, k, _))| (FeaturePoint::new(*g, *k), 4 + i as u32)).collect();
        (text, fps)
    }

    #[test]
    fn fapu_comes_from_the_neutral_feature_points() {
        let (text, fps) = flat_face();
        let model = FaceModel::new(parse_obj(&text).unwrap(), fps, FapMask::EMPTY).unwrap();
        let f = model.fapu().unwrap();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        assert!(close(f.irisd * 1024.0, 0.8) && close(f.es * 1024.0, 6.0) && close(f.ens * 1024.0, 5.0));
        assert!(close(f.mns * 1024.0, 3.0) && close(f.mw * 1024.0, 5.0), "{f:?}");
    }

    #[test]
    fn a_model_whose_eyes_are_swapped_has_no_fapu() {
        let (text, mut fps) = flat_face();
        let (l, r) = (fps[&FeaturePoint::new(3, 5)], fps[&FeaturePoint::new(3, 6)]);
        fps.insert(FeaturePoint::new(3, 5), r);
        fps.insert(FeaturePoint::new(3, 6), l);
        let model = FaceModel::new(parse_obj(&text).unwrap(), fps, FapMask::EMPTY).unwrap();
        assert!(matches!(model.fapu(), Err(ModelError::BadFapu(_))));
    }

    #[test]
    fn bad_models_are_refused_with_the_reason() {
        let (text, fps) = flat_face();
        let mesh = parse_obj(&text).unwrap();
        let mut animated = FapMask::EMPTY;
        animated.set(3, true); // open_jaw moves 2.1, which the flat face lacks
        assert_eq!(
            FaceModel::new(mesh.clone(), fps.clone(), animated),
            Err(ModelError::MissingFeaturePoint { fap: 3, point: FeaturePoint::new(2, 1) })
        );
        let mut far = fps.clone();
        far.insert(FeaturePoint::new(2, 1), 99);
        assert!(matches!(
            FaceModel::new(mesh.clone(), far, FapMask::EMPTY),
            Err(ModelError::VertexOutOfRange { vertex: 99, .. })
        ));
        let mut uv = mesh.clone();
        uv.vertices[1].uv = Some(glam::Vec2::new(1.5, 0.0));
        assert!(matches!(FaceModel::new(uv, fps.clone(), FapMask::EMPTY), Err(ModelError::UvOutOfRange { .. })));
        let mut flat = mesh;
        flat.triangles.push([0, 1, 1]);
        assert_eq!(FaceModel::new(flat, fps, FapMask::EMPTY), Err(ModelError::DegenerateTriangle { triangle: 2 }));
    }
}
