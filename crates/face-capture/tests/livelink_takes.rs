//! The Live Link Face CSV reader on real takes (`../shared/samples/arkit/`): frames, rates, lost
//! rows, and the mapping's FAPs moving with the blendshapes that drive them.

use std::path::PathBuf;

use face_capture::livelink::csv;
use face_capture::{Blendshape, GapPolicy};

fn take(name: &str) -> Option<Vec<u8>> {
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/samples/arkit")).join(name);
    match std::fs::read(&path) {
        Ok(bytes) => Some(bytes),
        Err(_) => {
            eprintln!("SKIPPED: {} is absent, real-take tests do not run", path.display());
            None
        }
    }
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// Over the tracked rows: the FAP's values and the blendshape's weights.
fn series(t: &csv::LiveLinkTake, fap: u8, shape: Blendshape) -> (Vec<f64>, Vec<f64>) {
    let made = t.frames(&GapPolicy::STANDARD);
    let (mut f, mut w) = (Vec::new(), Vec::new());
    for row in &t.rows {
        if let Some(pose) = &row.pose {
            let frame = &made.frames[row.number as usize];
            assert_eq!(frame.number, row.number);
            f.push(f64::from(frame.get(fap).unwrap()));
            w.push(f64::from(pose.weight(shape)));
        }
    }
    (f, w)
}

#[test]
fn s07_is_a_30_hz_take_under_a_60_fps_timecode() {
    let Some(bytes) = take("S07-001.csv") else { return };
    let t = csv::parse(&bytes).unwrap();
    assert_eq!(t.count_column, "BlendShapeCount");
    assert_eq!((t.timecode_rate, t.timecode_rate_assumed), (60, false));
    assert_eq!(t.fps, fap_codec::FrameRate::per_second(30));
    assert_eq!(t.rows.len(), 2028);
    assert_eq!(t.lost_rows(), 0);
    assert!(!t.head_rotation && t.eye_rotation);
    let made = t.frames(&GapPolicy::STANDARD);
    // Two gaps of 4 timecode frames: one 30 Hz frame dropped at each.
    assert_eq!((made.dropped, made.skipped), (2, 0));
    assert_eq!(made.frames.len(), 2028 + 2);
    assert!(made.frames.windows(2).all(|w| w[1].number == w[0].number + 1));
    assert_eq!(made.frames[0].time_us, 0);
    assert_eq!(made.frames[30].time_us, 1_000_000);
}

#[test]
fn apfel_s_lost_rows_hold_the_face_then_ease_to_neutral() {
    let Some(bytes) = take("apfel.csv") else { return };
    let t = csv::parse(&bytes).unwrap();
    assert_eq!(t.rows.len(), 1926);
    assert_eq!(t.lost_rows(), 35);
    assert_eq!(t.fps, fap_codec::FrameRate::per_second(30));
    let made = t.frames(&GapPolicy::STANDARD);
    assert_eq!((made.lost, made.skipped), (35, 0));
    // The longest run of lost rows (lines 579–586, 8 frames = 267 ms) is shorter than the hold:
    // every lost frame shows the last tracked face.
    for (i, row) in t.rows.iter().enumerate() {
        if row.pose.is_none() {
            let before = t.rows[..i].iter().rev().find(|r| r.pose.is_some()).unwrap();
            let (a, b) = (&made.frames[row.number as usize], &made.frames[before.number as usize]);
            assert_eq!(a.values, b.values, "line {}", row.line);
        }
    }
}

#[test]
fn jaw_and_lids_follow_their_blendshapes_over_whole_takes() {
    for name in ["S07-001.csv", "apfel.csv"] {
        let Some(bytes) = take(name) else { return };
        let t = csv::parse(&bytes).unwrap();
        for (fap, shape, what) in [
            (3, Blendshape::JawOpen, "open_jaw / jawOpen"),
            (19, Blendshape::EyeBlinkLeft, "close_t_l_eyelid / eyeBlinkLeft"),
            (20, Blendshape::EyeBlinkRight, "close_t_r_eyelid / eyeBlinkRight"),
        ] {
            let (f, w) = series(&t, fap, shape);
            let r = correlation(&f, &w);
            assert!(r >= 0.9, "{name}: {what}: r = {r:.3}");
            eprintln!("{name}: {what}: r = {r:.3}");
        }
    }
}
