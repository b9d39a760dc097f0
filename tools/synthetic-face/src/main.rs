//! `synthetic-face DIR`: writes facecast's synthetic face folder into DIR
//! (`cargo run -p synthetic-face --release -- assets/faces/synthetic`).
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1);
    let (Some(dir), None) = (args.next(), args.next()) else {
        eprintln!("usage: synthetic-face DIR   (e.g. assets/faces/synthetic)");
        return ExitCode::from(2);
    };
    let dir = PathBuf::from(dir);
    let generated = synthetic_face::generate();
    if let Err(e) = synthetic_face::write(&dir, &generated) {
        eprintln!("synthetic-face: {}: {e}", dir.display());
        return ExitCode::FAILURE;
    }
    let total: usize = generated.files.iter().map(|(_, b)| b.len()).sum();
    for (path, bytes) in &generated.files {
        println!("{:>9}  {}", bytes.len(), dir.join(path).display());
    }
    println!("{total:>9}  in all");
    ExitCode::SUCCESS
}
