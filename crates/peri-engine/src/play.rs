//! Playing a face: one [`FapFrame`] in, one image out — deformation, PERI composition and rendering
//! in the order the engine defines, with the buffers kept between frames.
//!
//! This is what `facecast render` does per frame, and what a server does for viewers that want
//! rendered frames.

use std::sync::Arc;

use fap_codec::FapFrame;
use glam::Vec3;

use crate::deform::DeformationBasis;
use crate::face::Face;
use crate::model::ModelError;
use crate::peri::compose::{Blend, Composer};
use crate::render::{Camera, Lighting, Renderer};
use crate::texture::Texture;

/// How to draw a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrawOptions {
    /// Output size, pixels.
    pub size: (u32, u32),
    /// Whether to compose the face's PERIs.
    pub peris: bool,
    /// How PERI ratios scale with F / Fmax.
    pub blend: Blend,
}

impl Default for DrawOptions {
    fn default() -> Self {
        DrawOptions { size: (512, 512), peris: true, blend: Blend::Exponent }
    }
}

/// A face ready to draw frames.
#[derive(Debug)]
pub struct Player {
    face: Arc<Face>,
    basis: DeformationBasis,
    peris: Vec<crate::peri::Peri>,
    composer: Composer,
    composed: Texture,
    /// Draws with the face's own texture.
    plain: Renderer,
    /// Draws with the composed texture, replaced each frame PERIs are drawn.
    with_peris: Renderer,
    positions: Vec<Vec3>,
    camera: Camera,
    lighting: Lighting,
}

impl Player {
    /// A player for `face`, framed by [`Player::framing`].
    pub fn new(face: Arc<Face>) -> Result<Self, ModelError> {
        let basis = face.basis()?;
        let camera = Player::framing(&face);
        let composed = face.texture.clone();
        let plain = Renderer::new(&face.texture);
        let with_peris = Renderer::new(&face.texture);
        Ok(Player {
            peris: face.peri_list(),
            face,
            basis,
            composer: Composer::new(),
            composed,
            plain,
            with_peris,
            positions: Vec::new(),
            camera,
            lighting: Lighting::default(),
        })
    }

    /// A camera in front of the face (+z) that shows its whole rest mesh with a margin, looking at
    /// the centre of its bounding box.
    pub fn framing(face: &Face) -> Camera {
        let points = &face.model.mesh.positions;
        let (lo, hi) =
            points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let (lo, hi) = if points.is_empty() { (Vec3::splat(-1.0), Vec3::ONE) } else { (lo, hi) };
        let centre = (lo + hi) * 0.5;
        let half = ((hi.x - lo.x).max(hi.y - lo.y) * 0.5).max(f32::MIN_POSITIVE);
        let fov = 0.5f32;
        // Room for a head turn: 12 % margin around the larger side.
        let distance = half * 1.12 / (fov * 0.5).tan() + (hi.z - centre.z);
        Camera::facing(centre, distance, fov)
    }

    /// The face.
    pub fn face(&self) -> &Face {
        &self.face
    }

    /// The camera frames are drawn with.
    pub fn camera(&self) -> Camera {
        self.camera
    }

    /// Replaces the camera.
    pub fn set_camera(&mut self, camera: Camera) {
        self.camera = camera;
    }

    /// `frame` restricted to the FAPs the face animates (the others are dropped).
    pub fn animated_part(&self, frame: &FapFrame) -> FapFrame {
        let mut f = *frame;
        for n in frame.mask.iter().filter(|&n| n >= 3 && !self.face.animates.contains(n)) {
            f.mask.set(n, false);
            f.values[usize::from(n) - 1] = 0;
        }
        f
    }

    /// Draws `frame`: deform, compose the PERIs it makes visible (unless `options.peris` is off),
    /// render.
    pub fn draw(&mut self, frame: &FapFrame, options: &DrawOptions) -> Texture {
        let frame = self.animated_part(frame);
        self.basis.deform(&self.face.model.mesh.positions, &frame, &mut self.positions);
        let mesh = &self.face.model.mesh;
        if options.peris && !self.peris.is_empty() {
            self.composer.compose(&self.face.texture, &mut self.composed, &self.peris, &frame, options.blend);
            self.with_peris.set_texture(&self.composed);
            self.with_peris.render(mesh, &self.positions, &self.camera, &self.lighting, options.size)
        } else {
            self.plain.render(mesh, &self.positions, &self.camera, &self.lighting, options.size)
        }
    }
}
