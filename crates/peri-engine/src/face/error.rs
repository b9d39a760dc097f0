//! What can be wrong with a face folder, and where.

use std::fmt;

use crate::model::{ModelError, ObjError};

use super::ratio_png::RatioPngError;

/// A face that could not be loaded: the file, and where in it.
#[derive(Clone, Debug, PartialEq)]
pub enum FaceError {
    /// The file could not be read.
    Io {
        /// The file.
        file: String,
        /// The system's reason.
        message: String,
    },
    /// The file is larger than a face file may be.
    TooLarge {
        /// The file.
        file: String,
        /// The limit, bytes.
        limit: u64,
    },
    /// `face.json` is not valid JSON, or does not have the manifest's shape.
    Json {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde found.
        message: String,
    },
    /// A manifest value that is out of range or inconsistent.
    Manifest {
        /// The file.
        file: String,
        /// Where in the manifest (`peris[1].driving[0].fap`).
        path: String,
        /// What was expected and found.
        message: String,
    },
    /// The OBJ does not parse.
    Obj {
        /// The file.
        file: String,
        /// Line, column and message.
        error: ObjError,
    },
    /// The texture does not decode, or is too large.
    Image {
        /// The file.
        file: String,
        /// What the decoder said.
        message: String,
    },
    /// A ratio image does not decode or holds a ratio out of range.
    Ratio {
        /// The file.
        file: String,
        /// What is wrong.
        error: RatioPngError,
    },
    /// The mesh and its feature points do not make a usable face.
    Model {
        /// The file at fault (the mesh or the manifest).
        file: String,
        /// What is wrong.
        error: ModelError,
    },
    /// A PERI does not fit its images, or cannot be placed on this face.
    Peri {
        /// The manifest.
        file: String,
        /// `peris[i]`.
        path: String,
        /// What is wrong.
        message: String,
    },
}

impl FaceError {
    pub(crate) fn peri(file: &str, index: usize, name: &str, e: impl fmt::Display) -> FaceError {
        FaceError::Peri { file: file.to_string(), path: format!("peris[{index}] ({name})"), message: e.to_string() }
    }
}

impl fmt::Display for FaceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FaceError::Io { file, message } => write!(f, "{file}: {message}"),
            FaceError::TooLarge { file, limit } => {
                write!(f, "{file}: larger than the {limit} bytes a face file may have")
            }
            FaceError::Json { file, line, column, message } => write!(f, "{file}:{line}:{column}: {message}"),
            FaceError::Manifest { file, path, message } => write!(f, "{file}: {path}: {message}"),
            FaceError::Obj { file, error } => write!(f, "{file}:{error}"),
            FaceError::Image { file, message } => write!(f, "{file}: {message}"),
            FaceError::Ratio { file, error } => write!(f, "{file}: {error}"),
            FaceError::Model { file, error } => write!(f, "{file}: {error}"),
            FaceError::Peri { file, path, message } => write!(f, "{file}: {path}: {message}"),
        }
    }
}

impl std::error::Error for FaceError {}
