//! Embeds the default face folder (`assets/faces/…`) in the binary: generates a table of
//! `(relative path, include_bytes!(…))` for every file of the folder, so `facecast` needs nothing
//! beside itself. The face is loaded and checked at run time by the same loader as `--model DIR`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The folder of the face used when no `--model` is given.
const DEFAULT_FACE: &str = "assets/faces/james";

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap()).join(DEFAULT_FACE);
    println!("cargo:rerun-if-changed={DEFAULT_FACE}");
    let mut files = Vec::new();
    collect(&root, &root, &mut files);
    assert!(
        files.iter().any(|(rel, _)| rel == "face.json"),
        "{}: the default face folder has no face.json (see docs/model-format.md)",
        root.display()
    );
    files.sort();
    let mut out = String::new();
    let name = DEFAULT_FACE.rsplit('/').next().unwrap();
    writeln!(out, "/// The embedded face's name.\npub const NAME: &str = {name:?};").unwrap();
    writeln!(out, "/// The embedded face's files, by path relative to its folder.").unwrap();
    writeln!(out, "pub const FILES: &[(&str, &[u8])] = &[").unwrap();
    for (rel, abs) in &files {
        writeln!(out, "    ({rel:?}, include_bytes!({:?})),", abs.display().to_string()).unwrap();
    }
    writeln!(out, "];").unwrap();
    let dest = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("default_face.rs");
    std::fs::write(dest, out).unwrap();
}

fn collect(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(root, &path, out);
        } else if path.file_name().is_some_and(|n| n != "README.md") {
            let rel = path.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            println!("cargo:rerun-if-changed={}", path.display());
            out.push((rel, path));
        }
    }
}
