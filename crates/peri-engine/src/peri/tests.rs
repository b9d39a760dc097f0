//! The PERI properties the issue asks for, on synthetic images.

use fap_codec::FapFrame;

use super::builder::{BuildRegion, build_ratio};
use super::compose::{Blend, Composer};
use super::*;
use crate::color::{decode, encode};
use crate::texture::{Rect, Texture};

/// A skin-like gradient, so that every pixel differs.
fn skin(w: u32, h: u32) -> Texture {
    let mut t = Texture::filled(w, h, [0, 0, 0]);
    for y in 0..h {
        for x in 0..w {
            t.set(x, y, [(150 + x % 90) as u8, (100 + y % 80) as u8, (80 + (x + y) % 60) as u8]);
        }
    }
    t
}

fn uniform_ratio(rect: Rect, r: f32) -> RatioImage {
    RatioImage::from_ratios(rect.width, rect.height, &vec![r; rect.area()]).unwrap()
}

fn forehead(rect: Rect, ratio: RatioImage, side: Option<RatioImage>) -> Peri {
    let driving = (31..=36).map(|fap| DrivingFap { fap, sign: 1.0 }).collect();
    Peri::new("forehead", rect, ratio, side, driving, 200.0).unwrap()
}

fn raised_brows(value: i32) -> FapFrame {
    let mut f = FapFrame::default();
    for fap in 31..=36 {
        f.set(fap, value);
    }
    f
}

#[test]
fn f_zero_leaves_the_texture_bit_identical() {
    let base = skin(64, 48);
    let rect = Rect::new(10, 5, 30, 20);
    let peri = forehead(rect, uniform_ratio(rect, 0.6), None);
    let mut out = base.clone();
    // A frame with the brows raised first, so that the F = 0 frame must also undo it.
    Composer::new().compose(&base, &mut out, std::slice::from_ref(&peri), &raised_brows(200), Blend::Exponent);
    assert_ne!(out, base);
    let mut composer = Composer::new();
    composer.compose(&base, &mut out, std::slice::from_ref(&peri), &raised_brows(0), Blend::Exponent);
    assert_eq!(out, base);
    composer.compose(&base, &mut out, std::slice::from_ref(&peri), &raised_brows(-50), Blend::Linear);
    assert_eq!(out, base, "negative F clamps to 0");
}

#[test]
fn f_at_fmax_gives_b_times_r_in_linear_light_and_only_inside_the_rectangle() {
    let base = skin(64, 48);
    let rect = Rect::new(10, 5, 30, 20);
    let ratios: Vec<f32> = (0..rect.area()).map(|k| 0.5 + (k % 7) as f32 * 0.2).collect();
    let ratio = RatioImage::from_ratios(rect.width, rect.height, &ratios).unwrap();
    let peri = forehead(rect, ratio.clone(), None);
    for blend in [Blend::Exponent, Blend::Linear] {
        let mut out = base.clone();
        Composer::new().compose(&base, &mut out, std::slice::from_ref(&peri), &raised_brows(400), blend);
        for y in 0..48 {
            for x in 0..64 {
                let (b, o) = (base.get(x, y), out.get(x, y));
                if !rect.contains(x, y) {
                    assert_eq!(o, b, "({x}, {y}) is outside");
                    continue;
                }
                let r = ratio.ratio(x - rect.x, y - rect.y);
                for c in 0..3 {
                    let want = encode(decode(b[c]) * r);
                    assert!(want.abs_diff(o[c]) <= 1, "({x}, {y}) channel {c}: {} vs {want}", o[c]);
                }
            }
        }
    }
}

#[test]
fn half_strength_is_the_square_root_for_the_exponent_form() {
    let base = Texture::filled(8, 8, [200, 200, 200]);
    let rect = Rect::new(0, 0, 8, 8);
    let peri = forehead(rect, uniform_ratio(rect, 0.25), None);
    let mut out = base.clone();
    Composer::new().compose(&base, &mut out, std::slice::from_ref(&peri), &raised_brows(100), Blend::Exponent);
    assert_eq!(out.get(3, 3)[0], encode(decode(200) * 0.5));
    Composer::new().compose(&base, &mut out, std::slice::from_ref(&peri), &raised_brows(100), Blend::Linear);
    assert_eq!(out.get(3, 3)[0], encode(decode(200) * 0.625));
}

#[test]
fn overlapping_peris_multiply() {
    let base = Texture::filled(20, 10, [180, 160, 140]);
    let a = Rect::new(0, 0, 12, 10);
    let b = Rect::new(8, 0, 12, 10);
    let peris = [forehead(a, uniform_ratio(a, 0.5), None), forehead(b, uniform_ratio(b, 0.8), None)];
    let mut out = base.clone();
    Composer::new().compose(&base, &mut out, &peris, &raised_brows(200), Blend::Exponent);
    let c = |g: f32| encode(decode(180) * g);
    assert_eq!(out.get(2, 5)[0], c(0.5));
    assert_eq!(out.get(10, 5)[0], c(0.4));
    assert_eq!(out.get(15, 5)[0], c(0.8));
}

#[test]
fn yaw_zero_uses_only_the_front_view_and_ninety_degrees_only_the_side() {
    let base = Texture::filled(10, 10, [120, 120, 120]);
    let rect = Rect::new(2, 2, 6, 6);
    let peri = forehead(rect, uniform_ratio(rect, 2.0), Some(uniform_ratio(rect, 0.5)));
    let mut frame = raised_brows(200);
    let mut out = base.clone();
    let mut composer = Composer::new();
    composer.compose(&base, &mut out, std::slice::from_ref(&peri), &frame, Blend::Exponent);
    assert_eq!(out.get(4, 4)[0], encode(decode(120) * 2.0));
    frame.set(49, 157_080); // 90° in AU
    composer.compose(&base, &mut out, std::slice::from_ref(&peri), &frame, Blend::Exponent);
    assert_eq!(out.get(4, 4)[0], encode(decode(120) * 0.5));
    frame.set(49, -78_540); // −45°: half of each, 2^0.5 · 0.5^0.5 = 1
    composer.compose(&base, &mut out, std::slice::from_ref(&peri), &frame, Blend::Exponent);
    assert_eq!(out.get(4, 4), base.get(4, 4));
    assert_eq!(view_weights(0.0), (1.0, 0.0));
    assert_eq!(view_weights(std::f32::consts::PI), (0.0, 1.0));
}

#[test]
fn strength_is_the_clamped_mean_of_the_signed_driving_faps() {
    let rect = Rect::new(0, 0, 2, 2);
    let driving = vec![DrivingFap { fap: 37, sign: 1.0 }, DrivingFap { fap: 31, sign: -1.0 }];
    let glabella = Peri::new("glabella", rect, uniform_ratio(rect, 0.7), None, driving, 100.0).unwrap();
    let mut f = FapFrame::default();
    f.set(37, 60);
    f.set(31, -40);
    assert!((glabella.strength(&f) - 0.5).abs() < 1e-6);
    f.set(37, 500);
    assert_eq!(glabella.strength(&f), 1.0);
    assert_eq!(glabella.strength(&FapFrame::default()), 0.0);
    assert_eq!(
        Peri::new("x", rect, uniform_ratio(rect, 1.0), None, vec![DrivingFap { fap: 2, sign: 1.0 }], 1.0),
        Err(PeriError::BadDrivingFap(2))
    );
    assert_eq!(Peri::new("x", rect, uniform_ratio(rect, 1.0), None, vec![], 0.0), Err(PeriError::BadFmax(0.0)));
    let wrong = uniform_ratio(Rect::new(0, 0, 3, 2), 1.0);
    assert!(matches!(Peri::new("x", rect, wrong, None, vec![], 1.0), Err(PeriError::SizeMismatch { .. })));
}

/// A neutral face and the same face smiling: darker creases across the region, and lips that differ.
fn dimple_pair() -> (Texture, Texture, BuildRegion) {
    let neutral = skin(80, 60);
    let mut smiling = neutral.clone();
    for y in 10..50 {
        for x in 10..70 {
            let p = neutral.get(x, y);
            let crease = if x % 9 < 2 { 0.7 } else { 0.95 };
            smiling.set(x, y, p.map(|c| encode(decode(c) * crease)));
        }
    }
    let lips = Rect::new(30, 25, 20, 10);
    for y in lips.y..lips.y + lips.height {
        for x in lips.x..lips.x + lips.width {
            smiling.set(x, y, [200, 60, 70]);
        }
    }
    (neutral, smiling, BuildRegion { rect: Rect::new(10, 10, 60, 40), keep: vec![lips], ring: 2 })
}

#[test]
fn a_built_peri_has_ratio_one_on_its_border_and_exactly_one_on_the_copied_lips() {
    let (neutral, smiling, region) = dimple_pair();
    let ratio = build_ratio(&neutral, &smiling, &region).unwrap();
    let (w, h) = (ratio.width(), ratio.height());
    for y in 0..h {
        for x in 0..w {
            let border = x < region.ring || y < region.ring || x >= w - region.ring || y >= h - region.ring;
            if border {
                assert!((ratio.ratio(x, y) - 1.0).abs() <= 0.01, "border ({x}, {y}): {}", ratio.ratio(x, y));
            }
            let (tx, ty) = (x + region.rect.x, y + region.rect.y);
            if region.keep[0].contains(tx, ty) {
                assert_eq!(ratio.logs()[(y * w + x) as usize], 0, "lips ({tx}, {ty})");
            }
        }
    }
    // Inside, away from the seams, the creases show: ratio 0.7 on a crease column, 0.95 beside it.
    let at = |tx: u32, ty: u32| ratio.ratio(tx - region.rect.x, ty - region.rect.y);
    assert!((at(18, 17) - 0.7).abs() < 0.02, "{}", at(18, 17));
    assert!((at(21, 17) - 0.95).abs() < 0.02, "{}", at(21, 17));
}

#[test]
fn seams_are_smoothed_on_the_neutral_side_only() {
    let neutral = Texture::filled(30, 30, [100, 100, 100]);
    let mut expressive = neutral.clone();
    let keep = Rect::new(10, 10, 10, 10);
    for y in 10..20 {
        for x in 10..20 {
            expressive.set(x, y, [200, 200, 200]);
        }
    }
    let region = BuildRegion { rect: Rect::new(0, 0, 30, 30), keep: vec![keep], ring: 1 };
    let ratio = build_ratio(&neutral, &expressive, &region).unwrap();
    // Just outside the copied block the neutral was blurred brighter, so the ratio dips below 1 ...
    assert!(ratio.ratio(9, 15) < 0.99, "{}", ratio.ratio(9, 15));
    // ... far from every seam it is untouched, and the copied block itself is exactly 1.
    assert_eq!(ratio.ratio(5, 25), 1.0);
    assert_eq!(ratio.ratio(10, 15), 1.0);
}

#[test]
fn bad_build_inputs_are_errors() {
    let (neutral, smiling, mut region) = dimple_pair();
    let small = skin(10, 10);
    assert!(matches!(build_ratio(&small, &smiling, &region), Err(PeriError::ImageSizes { .. })));
    region.keep.push(Rect::new(70, 50, 20, 20));
    assert!(matches!(build_ratio(&neutral, &smiling, &region), Err(PeriError::RectOutside { .. })));
    assert!(matches!(RatioImage::from_ratios(2, 1, &[1.0, -1.0]), Err(PeriError::BadRatio { x: 1, y: 0, .. })));
    assert!(matches!(RatioImage::from_ratios(2, 1, &[1.0]), Err(PeriError::SizeMismatch { .. })));
    assert!(matches!(RatioImage::from_logs(1, 1, vec![4000]), Err(PeriError::BadRatio { .. })));
}
