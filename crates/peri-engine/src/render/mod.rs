//! A CPU renderer: the deformed mesh, textured and lit, into an RGB image.
//!
//! Half-space rasterisation in exact integer arithmetic (1/256-pixel corners) with a top-left fill
//! rule, so that shared edges are drawn once and no pixel falls between two triangles; a depth
//! buffer; perspective-correct texture coordinates; bilinear texture sampling in linear light; and
//! Lambert lighting from one directional light plus ambient, computed per corner (Gouraud) on
//! normals recomputed from the deformed positions.
//!
//! How it goes fast (`raster.rs`, `linear.rs`): each row of a triangle is one span whose ends are
//! walked down the rows exactly (no pixel of the bounding box is tested); the attributes are planes
//! over the screen, evaluated at the span's first pixel and stepped along it; the depth is `1 / w`,
//! interpolated with the attributes (it orders surfaces as the NDC depth does, being an affine
//! function of it, and is more precise in `f32`); the perspective divide, texel positions and
//! bilinear weights are computed four pixels at a time, one SIMD lane each; and the texture is
//! decoded to linear light once, laid out so that a bilinear sample is four loads. [`Renderer`]
//! keeps that texture and the buffers between frames; [`render`] is the one-shot form.
//!
//! Everything is plain `f32`/integer arithmetic in a fixed order (no fused multiply-adds, no
//! platform-dependent NaN handling), so the same inputs give the same pixels on any machine. With
//! several threads each draws whole bands of rows, and nothing a pixel's value depends on changes
//! with the split: the pixels are the same for any number of threads.
//!
//! Triangles with a corner behind the near plane are skipped rather than clipped: a face seen from
//! in front never has one.

mod linear;
pub mod pick;
mod raster;
#[cfg(test)]
mod reference;

use glam::{Mat4, Vec2, Vec3, Vec4};

use crate::color::float_tables;
use crate::model::Mesh;
use crate::texture::{Rect, Texture};
use linear::LinearTexture;
use raster::{BAND_ROWS, Corner, Rows, Scene};

/// Where the camera is and what it sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The eye.
    pub eye: Vec3,
    /// The point looked at.
    pub target: Vec3,
    /// Which way is up.
    pub up: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Near and far planes, model units.
    pub near: f32,
    /// Far plane.
    pub far: f32,
}

impl Camera {
    /// The matrix from model space to clip space (right-handed, depth −1..1 from near to far).
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let f = (self.target - self.eye).normalize_or(Vec3::NEG_Z);
        let s = f.cross(self.up).normalize_or(Vec3::X);
        let u = s.cross(f);
        let view = Mat4::from_cols(
            Vec4::new(s.x, u.x, -f.x, 0.0),
            Vec4::new(s.y, u.y, -f.y, 0.0),
            Vec4::new(s.z, u.z, -f.z, 0.0),
            Vec4::new(-s.dot(self.eye), -u.dot(self.eye), f.dot(self.eye), 1.0),
        );
        let t = 1.0 / (self.fov_y * 0.5).tan();
        let (n, fa) = (self.near, self.far);
        let proj = Mat4::from_cols(
            Vec4::new(t / aspect, 0.0, 0.0, 0.0),
            Vec4::new(0.0, t, 0.0, 0.0),
            Vec4::new(0.0, 0.0, (fa + n) / (n - fa), -1.0),
            Vec4::new(0.0, 0.0, 2.0 * fa * n / (n - fa), 0.0),
        );
        proj * view
    }

    /// A camera `distance` in front of `target` (on +z, the face's forward), looking back at it.
    pub fn facing(target: Vec3, distance: f32, fov_y: f32) -> Self {
        Camera {
            eye: target + Vec3::Z * distance,
            target,
            up: Vec3::Y,
            fov_y,
            near: distance * 0.05,
            far: distance * 20.0,
        }
    }
}

/// Light and background.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// Direction the light travels (it shines along this vector).
    pub direction: Vec3,
    /// Ambient share, 0..=1; the rest is diffuse.
    pub ambient: f32,
    /// Background colour (sRGB).
    pub background: [u8; 3],
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting { direction: Vec3::new(-0.3, -0.4, -1.0), ambient: 0.35, background: [40, 44, 52] }
    }
}

/// Renders `mesh` with its positions replaced by `positions` (the deformed ones), textured with
/// `texture`, into a `width × height` image.
///
/// This decodes `texture` to linear light on every call; to draw many frames with one texture, keep
/// a [`Renderer`], which gives the same pixels.
pub fn render(
    mesh: &Mesh,
    positions: &[Vec3],
    texture: &Texture,
    camera: &Camera,
    lighting: &Lighting,
    size: (u32, u32),
) -> Texture {
    Renderer::new(texture).render(mesh, positions, camera, lighting, size)
}

/// A renderer for many frames with one texture: the texture is decoded to linear light once, and
/// the depth buffer and per-vertex work are kept between frames.
///
/// With [`Renderer::set_threads`] it splits each frame into bands of rows drawn on several threads;
/// the pixels are the same whatever the number of threads.
#[derive(Debug)]
pub struct Renderer {
    texture: LinearTexture,
    threads: usize,
    normals: Vec<Vec3>,
    corners: Vec<Corner>,
    depth: Vec<f32>,
}

impl Renderer {
    /// A renderer drawing with `texture` (sRGB), on the calling thread only.
    pub fn new(texture: &Texture) -> Self {
        Renderer {
            texture: LinearTexture::new(texture),
            threads: 1,
            normals: Vec::new(),
            corners: Vec::new(),
            depth: Vec::new(),
        }
    }

    /// Replaces the texture.
    pub fn set_texture(&mut self, texture: &Texture) {
        self.texture.set(texture);
    }

    /// Takes the pixels of `rects` from `texture`, the rest staying as they are: the same as
    /// [`Renderer::set_texture`] when `texture` differs from the last one set only there (a
    /// texture of another size is set whole).
    pub fn update_texture(&mut self, texture: &Texture, rects: impl IntoIterator<Item = Rect>) {
        for rect in rects {
            self.texture.update(texture, rect);
        }
    }

    /// Draws each frame on `threads` threads (the calling one and `threads − 1` scoped ones); 0
    /// counts as 1. The pixels do not depend on it.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// The number of threads a frame is drawn on.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Renders `mesh` with its positions replaced by `positions`, into a `width × height` image:
    /// the same pixels as [`render`] with this renderer's texture.
    pub fn render(
        &mut self,
        mesh: &Mesh,
        positions: &[Vec3],
        camera: &Camera,
        lighting: &Lighting,
        (width, height): (u32, u32),
    ) -> Texture {
        let len = width as usize * height as usize;
        if len == 0 {
            return Texture::from_pixels(width, height, Vec::new()).expect("the pixel count is width × height");
        }
        // The background: one row, then copies of it.
        let mut pixels = Vec::with_capacity(len);
        pixels.resize(width as usize, lighting.background);
        while pixels.len() < len {
            pixels.extend_from_within(..(len - pixels.len()).min(pixels.len()));
        }
        self.depth.clear();
        self.depth.resize(len, f32::NEG_INFINITY);
        let aspect = width as f32 / height as f32;
        let view_proj = camera.view_projection(aspect);
        position_normals_into(mesh, positions, &mut self.normals);
        let light = -lighting.direction.normalize_or_zero();
        let screen = (width as f32, height as f32);
        let normals = &self.normals;
        let texels = self.texture.size();
        // Lighting per corner (Gouraud), interpolated with the texture coordinates.
        self.corners.clear();
        self.corners.extend(mesh.vertices.iter().map(|vert| {
            let Some(&p) = positions.get(vert.position as usize) else { return Corner::SKIP };
            let clip = view_proj * p.extend(1.0);
            let uv = vert.uv.unwrap_or(Vec2::ZERO);
            let n = normals.get(vert.position as usize).copied().unwrap_or(Vec3::Z);
            let shade = lighting.ambient + (1.0 - lighting.ambient) * n.dot(light).max(0.0);
            Corner::new(clip, uv, shade, camera.near, screen, texels)
        }));
        let (_, encode) = float_tables();
        let encode = encode.try_into().expect("the encode table has ENCODE_MAX + 1 entries");
        let scene = Scene {
            corners: &self.corners,
            triangles: &mesh.triangles,
            texture: self.texture.view(),
            encode,
            width,
            height,
        };
        // Bands of rows, dealt round the workers.
        let workers = self.threads.min(height.div_ceil(BAND_ROWS) as usize).max(1);
        let band_count = height.div_ceil(BAND_ROWS) as usize;
        let mut shares: Vec<Rows<'_>> = (0..workers)
            .map(|worker| Rows {
                rows: (0..height).map(|_| None).collect(),
                mine: (0..band_count).map(|band| band % workers == worker).collect(),
            })
            .collect();
        for (y, row) in pixels.chunks_mut(width as usize).zip(self.depth.chunks_mut(width as usize)).enumerate() {
            shares[(y / BAND_ROWS as usize) % workers].rows[y] = Some(row);
        }
        let (first, rest) = shares.split_first_mut().expect("at least one worker");
        if rest.is_empty() {
            raster::draw(&scene, first);
        } else {
            std::thread::scope(|s| {
                for share in rest {
                    s.spawn(|| raster::draw(&scene, share));
                }
                raster::draw(&scene, first);
            });
        }
        drop(shares);
        Texture::from_pixels(width, height, pixels).expect("the pixel count is width × height")
    }
}

/// Area-weighted normals per position, from the (deformed) triangles.
pub fn position_normals(mesh: &Mesh, positions: &[Vec3]) -> Vec<Vec3> {
    let mut normals = Vec::new();
    position_normals_into(mesh, positions, &mut normals);
    normals
}

/// [`position_normals`] into a buffer kept between frames.
fn position_normals_into(mesh: &Mesh, positions: &[Vec3], normals: &mut Vec<Vec3>) {
    normals.clear();
    normals.resize(positions.len(), Vec3::ZERO);
    for tri in &mesh.triangles {
        let idx = tri.map(|v| mesh.vertices.get(v as usize).map(|v| v.position as usize));
        let [Some(i), Some(j), Some(k)] = idx else { continue };
        let (Some(&a), Some(&b), Some(&c)) = (positions.get(i), positions.get(j), positions.get(k)) else { continue };
        let n = (b - a).cross(c - a);
        for p in [i, j, k] {
            normals[p] += n;
        }
    }
    for n in normals.iter_mut() {
        *n = n.normalize_or(Vec3::Z);
    }
}

#[cfg(test)]
mod tests;
