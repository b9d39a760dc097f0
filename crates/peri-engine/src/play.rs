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
use crate::texture::{Rect, Texture};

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

    /// A camera in front of the face (+z) framing the face itself, as a portrait: the box of its
    /// feature points on the face's surface (the tongue, 6.x, and the neck pivot, 7.1, lie inside
    /// the head and are left out), grown by half, with room above for the forehead. A face
    /// without such points is framed by its whole mesh.
    pub fn framing(face: &Face) -> Camera {
        let surface: Vec<Vec3> = face
            .model
            .feature_points
            .iter()
            .filter(|(p, _)| !matches!(p.group, 6 | 7))
            .map(|(_, &v)| face.model.mesh.positions[v as usize])
            .collect();
        let points = if surface.len() >= 2 { &surface } else { &face.model.mesh.positions };
        let (lo, hi) =
            points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let (lo, hi) = if points.is_empty() { (Vec3::splat(-1.0), Vec3::ONE) } else { (lo, hi) };
        let size = (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
        // The feature points stop at the brows: shift up by a tenth of their height for the forehead.
        let centre = Vec3::new((lo.x + hi.x) * 0.5, (lo.y + hi.y) * 0.5 + size.y * 0.1, (lo.z + hi.z) * 0.5);
        let half = size.x.max(size.y) * 0.5 * 1.5;
        let fov = 0.5f32;
        let distance = half / (fov * 0.5).tan() + (hi.z - centre.z);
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

    /// The face's texture with the PERIs `frame` makes visible composed in (what a viewer that does its
    /// own geometry needs), and the rectangles that changed since the last call of this or
    /// [`Player::draw`] with PERIs: only they need sending again.
    pub fn compose(&mut self, frame: &FapFrame, blend: Blend) -> (&Texture, &[Rect]) {
        let frame = self.animated_part(frame);
        self.composer.compose(&self.face.texture, &mut self.composed, &self.peris, &frame, blend);
        // The renderer's copy follows, so that `draw` stays right after a `compose`.
        self.with_peris.update_texture(&self.composed, self.composer.changed().iter().copied());
        (&self.composed, self.composer.changed())
    }

    /// Draws `frame`: deform, compose the PERIs it makes visible (unless `options.peris` is off),
    /// render.
    pub fn draw(&mut self, frame: &FapFrame, options: &DrawOptions) -> Texture {
        let frame = self.animated_part(frame);
        self.basis.deform(&self.face.model.mesh.positions, &frame, &mut self.positions);
        let mesh = &self.face.model.mesh;
        if options.peris && !self.peris.is_empty() {
            self.composer.compose(&self.face.texture, &mut self.composed, &self.peris, &frame, options.blend);
            // Only the rectangles whose PERIs changed need decoding again.
            self.with_peris.update_texture(&self.composed, self.composer.changed().iter().copied());
            self.with_peris.render(mesh, &self.positions, &self.camera, &self.lighting, options.size)
        } else {
            self.plain.render(mesh, &self.positions, &self.camera, &self.lighting, options.size)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn player() -> Player {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/faces/synthetic");
        Player::new(Arc::new(Face::load_dir(dir).unwrap())).unwrap()
    }

    fn options(peris: bool) -> DrawOptions {
        DrawOptions { size: (96, 96), peris, ..DrawOptions::default() }
    }

    #[test]
    fn a_neutral_frame_looks_the_same_with_and_without_peris() {
        let mut p = player();
        let neutral = FapFrame::default();
        assert_eq!(p.draw(&neutral, &options(true)), p.draw(&neutral, &options(false)));
        let mut frown = FapFrame::default();
        for (fap, v) in [(31, -80), (32, -80), (37, 80), (38, 80)] {
            frown.set(fap, v);
        }
        assert_ne!(p.draw(&frown, &options(true)), p.draw(&frown, &options(false)), "the glabella PERI shows");
        // And goes away again: composition rewrites its rectangles every frame.
        assert_eq!(p.draw(&neutral, &options(true)), p.draw(&neutral, &options(false)));
    }

    #[test]
    fn compose_names_the_rectangles_that_changed_and_draw_stays_right() {
        let mut p = player();
        let all: Vec<Rect> = p.peris.iter().map(|q| q.rect).collect();
        let neutral = FapFrame::default();
        // The first composition may have changed every rectangle; the same frame again, none.
        assert_eq!(p.compose(&neutral, Blend::Exponent).1, all.as_slice());
        assert!(p.compose(&neutral, Blend::Exponent).1.is_empty());
        // A frown: the glabella's rectangle only, and the texture differs from the plain one there only.
        let mut frown = FapFrame::default();
        for (fap, v) in [(31, -80), (32, -80), (37, 80), (38, 80)] {
            frown.set(fap, v);
        }
        let glabella = p.peris.iter().find(|q| q.name == "glabella").unwrap().rect;
        let base = p.face.clone();
        let base = &base.texture;
        let (texture, changed) = p.compose(&frown, Blend::Exponent);
        assert_eq!(changed, [glabella]);
        for y in 0..base.height() {
            for x in 0..base.width() {
                if !glabella.contains(x, y) {
                    assert_eq!(texture.get(x, y), base.get(x, y), "({x}, {y}) outside the glabella changed");
                }
            }
        }
        assert_ne!(texture, base);
        // A smile, then the same smile with the head turned: only the PERIs with a side view change.
        let mut smile = FapFrame::default();
        for (fap, v) in [(41, 80), (42, 80), (53, 60), (54, 60), (59, 110), (60, 110)] {
            smile.set(fap, v);
        }
        p.compose(&smile, Blend::Exponent);
        smile.set(49, 30_000);
        let sided: Vec<Rect> = p.peris.iter().filter(|q| q.side.is_some()).map(|q| q.rect).collect();
        assert!(!sided.is_empty());
        assert_eq!(p.compose(&smile, Blend::Exponent).1, sided.as_slice());
        // Drawing after composing gives what a fresh player draws.
        let drawn = p.draw(&frown, &options(true));
        assert_eq!(drawn, player().draw(&frown, &options(true)));
        assert_eq!(p.draw(&neutral, &options(true)), player().draw(&neutral, &options(true)));
    }

    #[test]
    fn the_camera_frames_the_face_centred() {
        let p = player();
        let nose = p.face().model.point(fap_codec::FeaturePoint::new(9, 15)).unwrap();
        let clip = p.camera().view_projection(1.0) * nose.extend(1.0);
        let (x, y) = (clip.x / clip.w, clip.y / clip.w);
        assert!(x.abs() < 0.05 && y.abs() < 0.5, "the nose base at ({x}, {y}) in NDC");
    }

    #[test]
    fn faps_the_face_does_not_animate_are_dropped() {
        let mut p = player();
        let mut face = (*p.face).clone();
        face.animates.set(3, false);
        p.face = Arc::new(face);
        let mut frame = FapFrame::default();
        frame.set(3, 400);
        frame.set(4, 20);
        let part = p.animated_part(&frame);
        assert_eq!((part.get(3), part.get(4)), (None, Some(20)));
    }
}
