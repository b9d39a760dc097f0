//! A complete face: the checked [`FaceModel`], its texture, regions, rig and PERI library, loaded
//! from the folder format of `docs/model-format.md` (OBJ + texture + `face.json` + ratio PNGs).
//!
//! Reading goes through [`FaceFiles`], so the same loader reads a folder on disk ([`DirFiles`]) or
//! files already in memory ([`MemoryFiles`]: the face embedded in the `facecast` binary). The engine
//! opens no file except through these (and [`DirFiles::write_all`], which the face tools write
//! their folders with).

mod error;
mod load;
pub mod manifest;
pub mod ratio_png;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use fap_codec::{FapMask, FeaturePoint};
use glam::Vec2;

pub use error::FaceError;
pub use manifest::{Manifest, PeriSource};

use crate::deform::{DeformationBasis, RegionMap, Rig};
use crate::model::{FaceModel, ModelError};
use crate::peri::Peri;
use crate::peri::placement::Anchor;
use crate::texture::Texture;

/// The manifest's file name inside a face folder.
pub const MANIFEST: &str = "face.json";
/// The largest manifest read, bytes.
pub const MAX_MANIFEST_BYTES: u64 = 16 << 20;
/// The largest OBJ read, bytes.
pub const MAX_MESH_BYTES: u64 = 256 << 20;
/// The largest texture or ratio-image file read, bytes.
pub const MAX_IMAGE_BYTES: u64 = 256 << 20;
/// The widest or tallest texture or ratio image.
pub const MAX_IMAGE_SIDE: u32 = 8192;
/// The most PERIs a face may have.
pub const MAX_PERIS: usize = 256;

/// Where a face's files come from.
pub trait FaceFiles {
    /// The bytes of `path` (relative, `/`-separated), refusing more than `limit` bytes.
    fn read(&self, path: &str, limit: u64) -> Result<Vec<u8>, FaceError>;
    /// How to name `path` in messages (the folder joined with it, for files on disk).
    fn display(&self, path: &str) -> String;
}

/// A face folder on disk.
#[derive(Clone, Debug)]
pub struct DirFiles(pub PathBuf);

impl DirFiles {
    /// Writes `files` (`(relative path, bytes)`) into the folder, creating it and the subfolders
    /// they name, replacing files of the same names: how the face tools write their folders.
    pub fn write_all(&self, files: &[(String, Vec<u8>)]) -> std::io::Result<()> {
        for (path, bytes) in files {
            let to = self.0.join(path);
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent)?;
            }
            std::fs::write(to, bytes)?;
        }
        Ok(())
    }
}

impl FaceFiles for DirFiles {
    fn read(&self, path: &str, limit: u64) -> Result<Vec<u8>, FaceError> {
        use std::io::Read;
        let file = self.display(path);
        let f = std::fs::File::open(self.0.join(path))
            .map_err(|e| FaceError::Io { file: file.clone(), message: e.to_string() })?;
        let mut bytes = Vec::new();
        f.take(limit + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| FaceError::Io { file: file.clone(), message: e.to_string() })?;
        if bytes.len() as u64 > limit {
            return Err(FaceError::TooLarge { file, limit });
        }
        Ok(bytes)
    }

    fn display(&self, path: &str) -> String {
        self.0.join(path).display().to_string()
    }
}

/// A face's files in memory, by relative path, and a name for messages (`embedded:synthetic`).
#[derive(Clone, Copy, Debug)]
pub struct MemoryFiles<'a> {
    /// Shown before each path in messages.
    pub label: &'a str,
    /// `(relative path, bytes)`.
    pub files: &'a [(&'a str, &'a [u8])],
}

impl FaceFiles for MemoryFiles<'_> {
    fn read(&self, path: &str, limit: u64) -> Result<Vec<u8>, FaceError> {
        let file = self.display(path);
        let (_, bytes) = self
            .files
            .iter()
            .find(|(p, _)| *p == path)
            .ok_or_else(|| FaceError::Io { file: file.clone(), message: "no such file".into() })?;
        if bytes.len() as u64 > limit {
            return Err(FaceError::TooLarge { file, limit });
        }
        Ok(bytes.to_vec())
    }

    fn display(&self, path: &str) -> String {
        format!("{}/{path}", self.label)
    }
}

/// A region of the face: FAPs that move only these positions.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Its name.
    pub name: String,
    /// The FAPs confined to it.
    pub faps: Vec<u8>,
    /// Its position indices.
    pub positions: Vec<u32>,
}

/// One PERI of a face's library, placed on this face, with where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct LibraryPeri {
    /// The PERI, on this face's texture.
    pub peri: Peri,
    /// Photographs or a program.
    pub source: PeriSource,
    /// Its frontal ratio image, relative to the folder.
    pub front_file: String,
    /// Its side-view ratio image.
    pub side_file: Option<String>,
    /// Where the side view came from (the front's source unless the manifest says otherwise).
    pub side_source: Option<PeriSource>,
    /// Its anchors in its build texture.
    pub anchors: Vec<Anchor>,
    /// Whether loading resampled it onto this face (its anchors did not already match).
    pub placed: bool,
}

/// A loaded, checked face.
#[derive(Clone, Debug)]
pub struct Face {
    /// The manifest as read.
    pub manifest: Manifest,
    /// Mesh and feature points.
    pub model: FaceModel,
    /// The texture, 8-bit sRGB.
    pub texture: Texture,
    /// The FAPs it animates.
    pub animates: FapMask,
    /// Regions.
    pub regions: Vec<Region>,
    /// Rotating parts.
    pub rig: Rig,
    /// The PERI library, placed on this face.
    pub peris: Vec<LibraryPeri>,
}

impl Face {
    /// Loads and checks the face folder at `dir`.
    pub fn load_dir(dir: impl AsRef<Path>) -> Result<Face, FaceError> {
        Face::load(&DirFiles(dir.as_ref().to_path_buf()))
    }

    /// Loads and checks a face from `files` (its `face.json` and what that names).
    pub fn load(files: &dyn FaceFiles) -> Result<Face, FaceError> {
        load::load(files)
    }

    /// The FAPs each region confines, for [`DeformationBasis::new`].
    pub fn region_map(&self) -> RegionMap {
        let mut map = RegionMap::new();
        for r in &self.regions {
            for &fap in &r.faps {
                map.insert(fap, r.positions.clone());
            }
        }
        map
    }

    /// The deformation basis of this face.
    pub fn basis(&self) -> Result<DeformationBasis, ModelError> {
        DeformationBasis::new(&self.model, &self.region_map(), &self.rig)
    }

    /// The PERIs alone, in library order.
    pub fn peri_list(&self) -> Vec<Peri> {
        self.peris.iter().map(|p| p.peri.clone()).collect()
    }

    /// Where feature point `point` lies in the texture, in pixels (`(0, 0)` top-left): the texture
    /// coordinate of the first drawn vertex at its position.
    pub fn texture_point(&self, point: FeaturePoint) -> Option<[f32; 2]> {
        let position = *self.model.feature_points.get(&point)?;
        texture_point(&self.model, &self.texture, position)
    }
}

pub(crate) fn texture_point(model: &FaceModel, texture: &Texture, position: u32) -> Option<[f32; 2]> {
    let uv: Vec2 = model.mesh.vertices.iter().find(|v| v.position == position)?.uv?;
    Some([uv.x * texture.width() as f32, (1.0 - uv.y) * texture.height() as f32])
}

/// A texture as an 8-bit RGB PNG (what a face folder's `texture` holds).
pub fn texture_png(texture: &Texture) -> Vec<u8> {
    use image::ImageEncoder;
    let bytes: Vec<u8> = texture.pixels().iter().flatten().copied().collect();
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Best,
        image::codecs::png::FilterType::Adaptive,
    )
    .write_image(&bytes, texture.width(), texture.height(), image::ExtendedColorType::Rgb8)
    .expect("encoding into memory cannot fail for a well-sized buffer");
    out
}

/// Decodes a PNG or JPEG into an 8-bit sRGB texture, refusing images wider or taller than
/// [`MAX_IMAGE_SIDE`].
pub fn decode_image(bytes: &[u8]) -> Result<Texture, String> {
    let mut reader =
        image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| e.to_string())?;
    if !matches!(reader.format(), Some(image::ImageFormat::Png | image::ImageFormat::Jpeg)) {
        return Err("expected a PNG or JPEG image".into());
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| e.to_string())?.into_rgb8();
    let (w, h) = decoded.dimensions();
    let pixels = decoded.pixels().map(|p| p.0).collect();
    Texture::from_pixels(w, h, pixels).ok_or_else(|| "the decoded size does not match its pixels".into())
}
