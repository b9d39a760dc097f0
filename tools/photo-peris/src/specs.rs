//! The PERI library's table: which region, from which frames (or painted), laid out how, kept
//! where, driven by which FAPs. Why each FAP drives its PERI is in `assets/faces/*/README.md`.

/// Landmark sets the specs use (MediaPipe indices).
pub mod marks {
    /// The outer lip contour.
    pub const LIPS: &[usize] =
        &[61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146];
    /// The face's left eye contour (image right), and its right one.
    pub const EYE_L: &[usize] = &[263, 249, 390, 373, 374, 380, 381, 382, 362, 398, 384, 385, 386, 387, 388, 466];
    /// The face's right eye contour.
    pub const EYE_R: &[usize] = &[33, 7, 163, 144, 145, 153, 154, 155, 133, 173, 157, 158, 159, 160, 161, 246];
    /// The face's left brow, and its right one.
    pub const BROW_L: &[usize] = &[276, 283, 282, 295, 285, 300, 293, 334, 296, 336];
    /// The face's right brow.
    pub const BROW_R: &[usize] = &[46, 53, 52, 65, 55, 70, 63, 105, 66, 107];
    /// The inner ends of the brows and the bridge of the nose between them.
    pub const GLABELLA: &[usize] = &[55, 285, 8, 9, 168];
    /// The brows' upper edge from the face's right to its left, through the glabella.
    pub const BROW_TOP: &[usize] = &[70, 63, 105, 66, 107, 9, 336, 296, 334, 293, 300];
    /// The top of MediaPipe's face outline, from the face's right to its left (near the hairline).
    pub const FOREHEAD_TOP: &[usize] = &[54, 103, 67, 109, 10, 338, 297, 332, 284];
    /// Each eye's outer and inner corner: the face's left, and its right.
    pub const CORNERS_L: (usize, usize) = (263, 362);
    /// The face's right eye's outer and inner corner.
    pub const CORNERS_R: (usize, usize) = (33, 133);
}

/// Which side of the face a region is on: it is built on the view that sees that side best.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The face's left.
    Left,
    /// The face's right.
    Right,
    /// Across the middle: one PERI per view, each serving the side that view sees best.
    Middle,
}

/// How a region's rectangle is laid out around its landmarks.
#[derive(Clone, Copy, Debug)]
pub enum Layout {
    /// The landmarks' box, grown by this share of its size on every side.
    Around(&'static [usize], f32),
    /// Beside a corner landmark, away from the face's middle: `(corner, width, height, shift)` in
    /// units of the width of the eye on that side (corner to corner).
    Beside(usize, f32, f32, f32),
    /// From just above the brows ([`marks::BROW_TOP`]) to 0.88 of the way to the top of the face
    /// outline ([`marks::FOREHEAD_TOP`]).
    Forehead,
}

/// Where a PERI's expressive image comes from.
#[derive(Clone, Copy, Debug)]
pub enum Origin {
    /// A neutral and an expressive photographed frame (names in `tools/assets/landmarks/`).
    Photos(&'static str, &'static str),
    /// Furrows painted on the face's own texture ([`crate::painted`]): no photographed pair exists.
    PaintedForehead,
}

/// One PERI of the library.
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    /// Its name (with `_l`/`_r` added for a [`Side::Middle`] region on a texture of several views).
    pub name: &'static str,
    /// Its expressive image's origin.
    pub origin: Origin,
    /// The side it is on.
    pub side: Side,
    /// Its rectangle.
    pub layout: Layout,
    /// Contours geometry already shows there, kept at ratio 1.
    pub keep: &'static [&'static [usize]],
    /// A side view, synthesised from the front one: its log ratio times this gain
    /// ([`crate::painted::side_view`]).
    pub side_view: Option<f32>,
    /// Signed driving FAPs.
    pub driving: &'static [(u8, f32)],
    /// Fmax, FAP units.
    pub fmax: f32,
    /// Anchor feature points in order of preference: the first three the target face has in the
    /// view the PERI is built on are used.
    pub anchors: &'static [(u8, u8)],
    /// Why these FAPs and this Fmax drive it.
    pub why: &'static str,
}

/// How much deeper (in log ratio) the synthesised side view of a smile crease is than its front:
/// seen from the side the crease's far wall turns away from the camera and the fold reads darker.
pub const DIMPLE_SIDE_GAIN: f32 = 1.35;

const DIMPLE_L_ANCHORS: &[(u8, u8)] = &[(8, 3), (2, 4), (5, 1), (3, 11), (3, 7), (8, 1), (9, 15), (2, 1)];
const DIMPLE_R_ANCHORS: &[(u8, u8)] = &[(8, 4), (2, 5), (5, 2), (3, 12), (3, 8), (8, 1), (9, 15), (2, 1)];

/// The library, in the order it is written.
pub const SPECS: &[Spec] = &[
    Spec {
        name: "forehead",
        origin: Origin::PaintedForehead,
        side: Side::Middle,
        layout: Layout::Forehead,
        keep: &[marks::BROW_L, marks::BROW_R],
        side_view: None,
        driving: &[(31, 1.0), (32, 1.0), (33, 1.0), (34, 1.0), (35, 1.0), (36, 1.0)],
        fmax: 150.0,
        anchors: &[(4, 1), (4, 2), (11, 1), (4, 3), (4, 4), (4, 5), (4, 6), (3, 11), (3, 12), (3, 7), (3, 8)],
        why: "Surprise raises the inner, middle and outer brows (FAP31–36) and the forehead skin folds above them; F is the mean of the six, and at 150 (a clear raise, as in a surprise) the furrows show in full.",
    },
    Spec {
        name: "glabella",
        origin: Origin::Photos("wolfgang-0", "wolfgang-20"),
        side: Side::Middle,
        layout: Layout::Around(marks::GLABELLA, 0.3),
        keep: &[marks::EYE_L, marks::EYE_R, marks::BROW_L, marks::BROW_R],
        side_view: None,
        driving: &[(31, -1.0), (32, -1.0), (37, 1.0), (38, 1.0)],
        fmax: 80.0,
        anchors: &[(4, 1), (4, 2), (9, 15), (3, 1), (3, 2), (4, 3), (4, 4), (3, 11), (3, 12), (3, 7), (3, 8)],
        why: "Frown lines come when the inner brows are pulled down (−FAP31, −FAP32) and together (FAP37, FAP38), as in anger or concentration; full at 80.",
    },
    Spec {
        name: "canthus_l",
        origin: Origin::Photos("single_face-9", "single_face-40"),
        side: Side::Left,
        layout: Layout::Beside(263, 0.92, 1.03, -0.11),
        keep: &[marks::EYE_L],
        side_view: None,
        driving: &[(41, 1.0), (59, 1.0)],
        fmax: 100.0,
        anchors: &[(3, 7), (3, 11), (4, 5), (3, 1), (3, 3)],
        why: "Crow's feet come with a true smile, which lifts the cheek (FAP41) and the outer lip corner (FAP59) on that side; full at 100.",
    },
    Spec {
        name: "canthus_r",
        origin: Origin::Photos("single_face-9", "single_face-40"),
        side: Side::Right,
        layout: Layout::Beside(33, 0.92, 1.03, -0.11),
        keep: &[marks::EYE_R],
        side_view: None,
        driving: &[(42, 1.0), (60, 1.0)],
        fmax: 100.0,
        anchors: &[(3, 8), (3, 12), (4, 6), (3, 2), (3, 4)],
        why: "The same on the face's right: FAP42 and FAP60; full at 100.",
    },
    Spec {
        name: "dimple_l",
        origin: Origin::Photos("wolfgang-245", "wolfgang-305"),
        side: Side::Left,
        layout: Layout::Beside(291, 1.03, 1.83, 0.34),
        keep: &[marks::LIPS],
        side_view: Some(DIMPLE_SIDE_GAIN),
        driving: &[(59, 1.0), (53, 1.0)],
        fmax: 110.0,
        anchors: DIMPLE_L_ANCHORS,
        why: "The smile crease beside the mouth deepens as the lip corner is raised (FAP59) and stretched (FAP53); full at 110.",
    },
    Spec {
        name: "dimple_r",
        origin: Origin::Photos("wolfgang-245", "wolfgang-305"),
        side: Side::Right,
        layout: Layout::Beside(61, 1.03, 1.83, 0.34),
        keep: &[marks::LIPS],
        side_view: Some(DIMPLE_SIDE_GAIN),
        driving: &[(60, 1.0), (54, 1.0)],
        fmax: 110.0,
        anchors: DIMPLE_R_ANCHORS,
        why: "The same on the face's right: FAP60 and FAP54; full at 110.",
    },
];
