//! FAP1 (viseme) and FAP2 (expression) as low-level FAP profiles.
//!
//! MPEG-4 leaves what a viseme or an expression looks like to the player. These tables are
//! facecast's: each viseme and expression is a small set of low-level FAP values (in FAP units) that
//! make its mouth shape or facial expression on a face whose FAPU are right. A frame's profile is
//! `P(select1)·blend/63 + P(select2)·(1 − blend/63)` for visemes and
//! `P(select1)·intensity1/63 + P(select2)·intensity2/63` for expressions, and the frame's own FAP3–68
//! values are added on top ([`effective_frame`]).

use fap_codec::{FAP_COUNT, FapFrame};

type Profile = &'static [(u8, i32)];

/// Mouth shapes, indexed by viseme number (`fap_codec::model::high_level::VISEMES`). open_jaw (3),
/// the inner lip middles (4, 5), the corners' stretch (6, 7) and protrusion (16, 17), and the
/// tongue tip (44, 45) and body (46).
pub const VISEME_PROFILES: [Profile; 15] = [
    &[],                                                         // sil
    &[(4, 60), (5, 60), (16, 30), (17, 30), (51, 40), (52, 40)], // PP: lips pressed
    &[(3, 80), (5, 120), (52, 100), (17, 20)],                   // FF: lower lip to the teeth
    &[(3, 150), (45, 100)],                                      // TH: tongue between the teeth
    &[(3, 150), (44, 150)],                                      // DD: tongue tip up
    &[(3, 200), (46, 150)],                                      // kk: tongue body up
    &[(3, 120), (6, -100), (7, -100), (16, 150), (17, 150)],     // CH: lips rounded forward
    &[(3, 60), (6, 80), (7, 80)],                                // SS: teeth close, lips spread
    &[(3, 150), (44, 120)],                                      // nn
    &[(3, 150), (6, -80), (7, -80), (16, 100), (17, 100)],       // RR
    &[(3, 500), (6, 50), (7, 50)],                               // aa: wide open
    &[(3, 300), (6, 120), (7, 120)],                             // E
    &[(3, 200), (6, 150), (7, 150)],                             // ih
    &[(3, 400), (6, -150), (7, -150), (16, 100), (17, 100)],     // oh
    &[(3, 200), (6, -250), (7, -250), (16, 200), (17, 200)],     // ou: small round mouth
];

/// Facial expressions, indexed by expression number (neutral, joy, sadness, anger, fear, disgust,
/// surprise), at full intensity.
pub const EXPRESSION_PROFILES: [Profile; 7] = [
    &[],
    // joy: corners up and out, cheeks lifted, eyes narrowed a little
    &[
        (12, 120),
        (13, 120),
        (59, 120),
        (60, 120),
        (6, 100),
        (7, 100),
        (53, 100),
        (54, 100),
        (41, 80),
        (42, 80),
        (19, 20),
        (20, 20),
    ],
    // sadness: inner brows up, outer down, corners down, lids heavy
    &[(31, 100), (32, 100), (35, -50), (36, -50), (12, -80), (13, -80), (59, -80), (60, -80), (19, 80), (20, 80)],
    // anger: inner brows down and squeezed, lips pressed
    &[(31, -120), (32, -120), (33, -60), (34, -60), (37, 80), (38, 80), (4, 40), (5, 40)],
    // fear: brows up, eyes wide, mouth open and stretched
    &[
        (31, 150),
        (32, 150),
        (33, 150),
        (34, 150),
        (35, 150),
        (36, 150),
        (19, -100),
        (20, -100),
        (3, 150),
        (6, 80),
        (7, 80),
    ],
    // disgust: upper lip raised, brows lowered, cheeks up
    &[(4, -80), (51, -80), (31, -60), (32, -60), (41, 60), (42, 60)],
    // surprise: brows high, eyes wide, jaw dropped
    &[(31, 250), (32, 250), (33, 250), (34, 250), (35, 250), (36, 250), (19, -150), (20, -150), (3, 350)],
];

/// The frame with its viseme and expression turned into low-level values: the profiles, blended by
/// their weights, plus the frame's own FAP3–68 values. FAP1 and FAP2 leave the mask.
pub fn effective_frame(frame: &FapFrame) -> FapFrame {
    if !frame.mask.contains(1) && !frame.mask.contains(2) {
        return *frame;
    }
    let mut add = [0f32; FAP_COUNT];
    let mut touched = fap_codec::FapMask::EMPTY;
    let mut apply = |profile: Profile, weight: f32| {
        for &(n, v) in profile {
            add[usize::from(n) - 1] += v as f32 * weight;
            touched.set(n, true);
        }
    };
    if frame.mask.contains(1) {
        let v = frame.viseme;
        let (w1, w2) = v.weights();
        apply(VISEME_PROFILES[usize::from(v.select1.min(14))], w1);
        apply(VISEME_PROFILES[usize::from(v.select2.min(14))], w2);
    }
    if frame.mask.contains(2) {
        let e = frame.expression;
        let (w1, w2) = e.weights();
        apply(EXPRESSION_PROFILES[usize::from(e.select1.min(6))], w1);
        apply(EXPRESSION_PROFILES[usize::from(e.select2.min(6))], w2);
    }
    let mut out = *frame;
    out.mask.set(1, false);
    out.mask.set(2, false);
    for n in touched.iter() {
        let i = usize::from(n) - 1;
        let own = frame.get(n).unwrap_or(0);
        out.set(n, own + add[i].round() as i32);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use fap_codec::{Expression, Viseme};

    #[test]
    fn a_viseme_blend_weighs_both_profiles_and_low_level_faps_add_on_top() {
        let mut f = FapFrame::default();
        f.mask.set(1, true);
        f.viseme = Viseme { select1: 10, select2: 0, blend: 63, def: false }; // all "aa"
        f.set(3, 20);
        let e = effective_frame(&f);
        assert_eq!(e.get(3), Some(520));
        assert!(!e.mask.contains(1));
        f.viseme.blend = 0; // all "sil"
        assert_eq!(effective_frame(&f).get(3), Some(20));
        f.viseme = Viseme { select1: 10, select2: 14, blend: 21, def: false }; // 1/3 aa, 2/3 ou
        assert_eq!(effective_frame(&f).get(3), Some(20 + (500.0 / 3.0 + 200.0 * 2.0 / 3.0f32).round() as i32));
    }

    #[test]
    fn expressions_add_by_intensity() {
        let mut f = FapFrame::default();
        f.mask.set(2, true);
        f.expression = Expression { select1: 6, intensity1: 63, select2: 1, intensity2: 0, ..Expression::default() };
        assert_eq!(effective_frame(&f).get(31), Some(250));
        f.expression.intensity2 = 63; // surprise and full joy together
        assert_eq!(effective_frame(&f).get(12), Some(120));
        assert_eq!(effective_frame(&FapFrame::default()), FapFrame::default());
    }

    #[test]
    fn profiles_name_low_level_faps_only() {
        for p in VISEME_PROFILES.iter().chain(EXPRESSION_PROFILES.iter()) {
            assert!(p.iter().all(|&(n, _)| (3..=68).contains(&n)));
        }
    }
}
