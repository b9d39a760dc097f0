//! `mediapipe-face CACHE DIR [LANDMARKS]`: writes the `mediapipe` face folder into DIR from the
//! cache `tools/assets/landmarks.py` fills (`CACHE/geometry_pipeline_metadata_landmarks.binarypb`,
//! `CACHE/astronaut.png`) and the photo's landmarks (default `tools/assets/landmarks/astronaut.json`):
//! `cargo run -p mediapipe-face --release -- target/assets-cache assets/faces/mediapipe`.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let (cache, dir, landmarks) = match args.as_slice() {
        [c, d] => (c, d, mediapipe_face::default_landmarks()),
        [c, d, l] => (c, d, l.clone()),
        _ => {
            eprintln!(
                "usage: mediapipe-face CACHE DIR [LANDMARKS]   (e.g. target/assets-cache assets/faces/mediapipe)"
            );
            return ExitCode::from(2);
        }
    };
    let sources = match mediapipe_face::Sources::read(cache, &landmarks) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("mediapipe-face: {e} (run tools/assets/landmarks.py first, see tools/assets/README.md)");
            return ExitCode::FAILURE;
        }
    };
    let generated = match mediapipe_face::generate(&sources) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("mediapipe-face: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = mediapipe_face::write(dir, &generated) {
        eprintln!("mediapipe-face: {}: {e}", dir.display());
        return ExitCode::FAILURE;
    }
    for (path, bytes) in &generated.files {
        println!("{:>9}  {}", bytes.len(), dir.join(path).display());
    }
    println!("crop of the photo: left {}, top {}, side {} px", generated.crop[0], generated.crop[1], generated.crop[2]);
    for (side, e) in ["left", "right"].iter().zip(&generated.eyes.eyes) {
        println!(
            "{side} eyeball: centre ({:.3}, {:.3}, {:.3}), radius {:.3} cm, pole {:.3} cm behind the photo's eye, \
             {} of its positions pushed behind it",
            e.centre.x, e.centre.y, e.centre.z, e.radius, e.below_front, e.pushed
        );
    }
    println!("iris colour {:?}", generated.eyes.iris_rgb);
    for (name, index) in &generated.feature_points {
        println!("{name:>5} -> {index}");
    }
    ExitCode::SUCCESS
}
