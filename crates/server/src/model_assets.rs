//! The face models' assets for viewers that draw faces themselves (`fap` and `texture` modes), in
//! compact binary form (`docs/protocol.md`, "Face models"): the deformation basis
//! (`docs/basis-format.md`), the mesh, the texture as JPEG, and a JSON summary with the PERIs'
//! places. Each model's bytes are made once, on the blocking pool, at the first request, and kept.

use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

use peri_engine::{Face, Rect};
use serde::Serialize;

use crate::faces::Faces;
use crate::render::encode::{EncodeError, crop_rgb, encode_rgb};
use facecast_protocol::ImageFormat;

/// The magic of the mesh asset.
pub const MESH_MAGIC: [u8; 4] = *b"FCMS";

/// The assets one can ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Asset {
    /// `DeformationBasis::to_bytes`.
    Basis,
    /// The mesh: rest positions, drawn vertices with texture coordinates, triangles.
    Mesh,
    /// The texture, JPEG.
    Texture,
}

impl Asset {
    /// The asset a path names.
    pub fn parse(name: &str) -> Option<Asset> {
        match name {
            "basis" => Some(Asset::Basis),
            "mesh" => Some(Asset::Mesh),
            "texture" => Some(Asset::Texture),
            _ => None,
        }
    }

    /// Its content type.
    pub fn content_type(self) -> &'static str {
        match self {
            Asset::Basis | Asset::Mesh => "application/octet-stream",
            Asset::Texture => "image/jpeg",
        }
    }
}

/// One PERI as the summary lists it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct PeriSummary {
    /// Its name.
    pub name: String,
    /// Its rectangle in the texture: x, y, width, height (pixels, y down).
    pub rect: [u32; 4],
    /// The FAPs that drive it.
    pub faps: Vec<u8>,
    /// For each of `faps`, +1 or -1: the direction that makes the expression stronger.
    pub signs: Vec<f32>,
    /// The value of F (the mean of the signed FAPs) at which the full ratio shows.
    pub fmax: f32,
    /// Its frontal ratio image (`docs/model-format.md` §4: 16-bit grey PNG of log ratios).
    pub front: String,
    /// Its side-view ratio image, if it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub side: Option<String>,
}

/// Which of a PERI's ratio images.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeriView {
    /// The frontal one.
    Front,
    /// The side view.
    Side,
}

impl PeriView {
    /// The view a path names.
    pub fn parse(name: &str) -> Option<PeriView> {
        match name {
            "front" => Some(PeriView::Front),
            "side" => Some(PeriView::Side),
            _ => None,
        }
    }
}

/// `GET /api/models/{name}`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ModelSummary {
    /// The model's name.
    pub model: String,
    /// Rest positions in the mesh.
    pub positions: usize,
    /// Drawn vertices.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// The texture's width and height.
    pub texture: [u32; 2],
    /// The low-level FAPs (3..=68) the face animates: a viewer drops the others from a frame
    /// before deforming and composing, as the engine's player does.
    pub animates: Vec<u8>,
    /// The PERIs, in library order.
    pub peris: Vec<PeriSummary>,
    /// The engine's camera for this face (`Player::framing`), for viewers that draw it as the
    /// server's renderers and `facecast render` do.
    pub camera: CameraSummary,
    /// Where each asset is.
    pub assets: BTreeMap<&'static str, String>,
}

/// The camera a face is framed with: it looks along −z at `centre` from `distance` away, with a
/// vertical field of view of `fov` radians.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct CameraSummary {
    /// The point looked at, model units.
    pub centre: [f32; 3],
    /// From the eye to `centre`, model units.
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov: f32,
}

/// Why an asset could not be made.
#[derive(Debug)]
pub enum AssetError {
    /// The face has no deformation basis.
    Basis {
        /// The model.
        model: String,
        /// Why.
        cause: peri_engine::ModelError,
    },
    /// The texture would not encode.
    Texture {
        /// The model.
        model: String,
        /// Why.
        cause: EncodeError,
    },
}

impl std::fmt::Display for AssetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AssetError::Basis { model, cause } => write!(f, "model {model}: no deformation basis: {cause}"),
            AssetError::Texture { model, cause } => write!(f, "model {model}: texture: {cause}"),
        }
    }
}

impl std::error::Error for AssetError {}

#[derive(Debug)]
struct Made {
    basis: Vec<u8>,
    mesh: Vec<u8>,
    texture: Vec<u8>,
}

/// Every model's assets, made on first request.
#[derive(Debug)]
pub struct ModelAssets {
    faces: Faces,
    made: BTreeMap<String, OnceLock<Result<Arc<Made>, String>>>,
    jpeg_quality: u8,
}

impl ModelAssets {
    /// The assets of `faces`.
    pub fn new(faces: Faces, jpeg_quality: u8) -> Self {
        let made = faces.names().map(|n| (n.to_owned(), OnceLock::new())).collect();
        ModelAssets { faces, made, jpeg_quality }
    }

    /// The models' names.
    pub fn names(&self) -> Vec<String> {
        self.faces.names().map(str::to_owned).collect()
    }

    /// The summary of `model`.
    pub fn summary(&self, model: &str) -> Option<ModelSummary> {
        let face = self.faces.get(model)?;
        let mesh = &face.model.mesh;
        let assets =
            ["basis", "mesh", "texture"].into_iter().map(|a| (a, format!("/api/models/{model}/{a}"))).collect();
        Some(ModelSummary {
            model: model.to_owned(),
            positions: mesh.positions.len(),
            vertices: mesh.vertices.len(),
            triangles: mesh.triangles.len(),
            texture: [face.texture.width(), face.texture.height()],
            animates: face.animates.iter().filter(|&n| n >= 3).collect(),
            peris: face
                .peris
                .iter()
                .map(|p| {
                    let Rect { x, y, width, height } = p.peri.rect;
                    let url = |view: &str| format!("/api/models/{model}/peris/{}/{view}", p.peri.name);
                    PeriSummary {
                        name: p.peri.name.clone(),
                        rect: [x, y, width, height],
                        faps: p.peri.driving.iter().map(|d| d.fap).collect(),
                        signs: p.peri.driving.iter().map(|d| d.sign).collect(),
                        fmax: p.peri.fmax,
                        front: url("front"),
                        side: p.peri.side.as_ref().map(|_| url("side")),
                    }
                })
                .collect(),
            camera: {
                let c = peri_engine::Player::framing(face);
                CameraSummary { centre: c.target.to_array(), distance: c.eye.distance(c.target), fov: c.fov_y }
            },
            assets,
        })
    }

    /// The bytes of one asset (`None`: no such model). Blocking on the first call per model:
    /// call it off the async threads.
    pub fn bytes(&self, model: &str, asset: Asset) -> Option<Result<Vec<u8>, String>> {
        let face = self.faces.get(model)?;
        let cell = self.made.get(model)?;
        let made = cell.get_or_init(|| make(model, face, self.jpeg_quality).map(Arc::new).map_err(|e| e.to_string()));
        Some(made.as_ref().map_err(Clone::clone).map(|m| match asset {
            Asset::Basis => m.basis.clone(),
            Asset::Mesh => m.mesh.clone(),
            Asset::Texture => m.texture.clone(),
        }))
    }
}

impl ModelAssets {
    /// One PERI's ratio image as a 16-bit grey PNG (`None`: no such model, PERI or view).
    pub fn peri_png(&self, model: &str, peri: &str, view: PeriView) -> Option<Vec<u8>> {
        let face = self.faces.get(model)?;
        let p = face.peris.iter().find(|p| p.peri.name == peri)?;
        let ratio = match view {
            PeriView::Front => &p.peri.front,
            PeriView::Side => p.peri.side.as_ref()?,
        };
        Some(peri_engine::face::ratio_png::encode(ratio))
    }
}

fn make(model: &str, face: &Face, jpeg_quality: u8) -> Result<Made, AssetError> {
    let basis = face.basis().map_err(|cause| AssetError::Basis { model: model.to_owned(), cause })?.to_bytes();
    let t = &face.texture;
    let rgb = crop_rgb(t, Rect::new(0, 0, t.width(), t.height()));
    let mut texture = Vec::new();
    encode_rgb(&rgb, t.width(), t.height(), ImageFormat::Jpeg, jpeg_quality, &mut texture)
        .map_err(|cause| AssetError::Texture { model: model.to_owned(), cause })?;
    Ok(Made { basis, mesh: mesh_bytes(face), texture })
}

/// The mesh asset (`docs/protocol.md`): little-endian, `FCMS`, version 1, then the rest positions
/// (x, y, z f32), the drawn vertices (position index u32, u, v f32 with (0, 0) bottom-left; 0, 0
/// where the model has none) and the triangles (three vertex indices u32, counter-clockwise), each
/// list a u32 count first.
pub fn mesh_bytes(face: &Face) -> Vec<u8> {
    let mesh = &face.model.mesh;
    let mut out =
        Vec::with_capacity(8 + 12 + mesh.positions.len() * 12 + mesh.vertices.len() * 12 + mesh.triangles.len() * 12);
    out.extend_from_slice(&MESH_MAGIC);
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    let count =
        |out: &mut Vec<u8>, n: usize| out.extend_from_slice(&u32::try_from(n).unwrap_or(u32::MAX).to_le_bytes());
    count(&mut out, mesh.positions.len());
    for p in &mesh.positions {
        for c in p.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    count(&mut out, mesh.vertices.len());
    for v in &mesh.vertices {
        out.extend_from_slice(&v.position.to_le_bytes());
        let uv = v.uv.map_or([0.0, 0.0], |uv| uv.to_array());
        for c in uv {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    count(&mut out, mesh.triangles.len());
    for t in &mesh.triangles {
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}
