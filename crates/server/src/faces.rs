//! The face models the server renders with, by the names participants choose them by
//! (`Config::models`). A server started without faces relays `fap` streams only.

use std::collections::BTreeMap;
use std::sync::Arc;

use peri_engine::Face;

/// Face models by name.
#[derive(Clone, Debug, Default)]
pub struct Faces {
    faces: BTreeMap<String, Arc<Face>>,
}

impl Faces {
    /// No faces: the rendered viewer modes are refused.
    pub fn none() -> Self {
        Faces::default()
    }

    /// One face under `name`.
    pub fn single(name: impl Into<String>, face: Arc<Face>) -> Self {
        let mut faces = Faces::default();
        faces.insert(name, face);
        faces
    }

    /// Adds (or replaces) the face called `name`.
    pub fn insert(&mut self, name: impl Into<String>, face: Arc<Face>) {
        self.faces.insert(name.into(), face);
    }

    /// The face called `name`.
    pub fn get(&self, name: &str) -> Option<&Arc<Face>> {
        self.faces.get(name)
    }

    /// The names, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.faces.keys().map(String::as_str)
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }
}
