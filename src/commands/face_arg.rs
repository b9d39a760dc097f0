//! `--model DIR`: the face a command works on, or the one embedded in the binary.

use std::path::Path;
use std::sync::Arc;

use peri_engine::Face;
use peri_engine::face::MemoryFiles;

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/default_face.rs"));
}

/// The name under which the embedded face appears in messages.
pub fn embedded_label() -> String {
    format!("embedded:{}", embedded::NAME)
}

/// Loads the face folder `model`, or the embedded default face.
pub fn load_face(model: Option<&Path>) -> Result<Arc<Face>, String> {
    let face = match model {
        Some(dir) => {
            if !dir.is_dir() {
                return Err(format!(
                    "{}: expected a face folder (with face.json), found no such folder",
                    dir.display()
                ));
            }
            Face::load_dir(dir)
        }
        None => {
            let label = embedded_label();
            Face::load(&MemoryFiles { label: &label, files: embedded::FILES })
        }
    };
    face.map(Arc::new).map_err(|e| e.to_string())
}
