//! `james-face CACHE_DIR OUT_DIR`: converts the fetched "james" scan (`tools/assets/fetch.sh`) into a
//! facecast face folder (`cargo run -p james-face --release -- target/assets-cache assets/faces/james`).
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1);
    let (Some(cache), Some(dir), None) = (args.next(), args.next(), args.next()) else {
        eprintln!("usage: james-face CACHE_DIR OUT_DIR   (e.g. target/assets-cache assets/faces/james)");
        return ExitCode::from(2);
    };
    let (cache, dir) = (PathBuf::from(cache), PathBuf::from(dir));
    let inputs = match james_face::Inputs::read(&cache) {
        Ok(i) => i,
        Err(e) => {
            eprintln!(
                "james-face: {}: {e} (run tools/assets/fetch.sh and tools/assets/landmarks.py first)",
                cache.display()
            );
            return ExitCode::FAILURE;
        }
    };
    let generated = match james_face::generate(&inputs) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("james-face: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = james_face::write(&dir, &generated) {
        eprintln!("james-face: {}: {e}", dir.display());
        return ExitCode::FAILURE;
    }
    let total: usize = generated.files.iter().map(|(_, b)| b.len()).sum();
    for (path, bytes) in &generated.files {
        println!("{:>9}  {}", bytes.len(), dir.join(path).display());
    }
    println!("{total:>9}  in all");
    ExitCode::SUCCESS
}
