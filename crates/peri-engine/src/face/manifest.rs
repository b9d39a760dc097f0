//! `face.json`, as serde types: what the file says, before it is checked against the mesh and the
//! texture (`docs/model-format.md` §1–4). Unknown keys are refused, so a misspelt key is an error
//! with its line and column, not a silently ignored setting.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The `format` value this version reads and writes.
pub const FORMAT: &str = "facecast-face/1";

/// The whole manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// A short name.
    pub name: String,
    /// What it is and where it comes from.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The OBJ, relative to the folder.
    pub mesh: String,
    /// The texture (PNG or JPEG), relative to the folder.
    pub texture: String,
    /// Feature point name (`"2.1"`) → position index.
    pub feature_points: BTreeMap<String, u32>,
    /// The low-level FAPs the face animates; `None`: all of 3..=68.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub animates: Option<Vec<u8>>,
    /// FAPs confined to sets of positions.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub regions: Vec<RegionEntry>,
    /// The rotating parts.
    #[serde(default)]
    pub rig: RigEntry,
    /// The PERI library.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub peris: Vec<PeriEntry>,
}

impl Manifest {
    /// The manifest as `face.json` holds it: pretty JSON in the fields' order, two-space indents,
    /// arrays of plain numbers (position lists, pivots, rectangles) on one line, a final newline.
    /// Every writer of face folders uses it, so a folder rewritten by one tool (`facecast peri
    /// build`) keeps the layout another wrote.
    pub fn to_json(&self) -> String {
        // Serialised straight from the struct (not through `serde_json::Value`, which would widen
        // every f32 to its f64 digits), then each array of plain numbers joined onto one line.
        let text = serde_json::to_string_pretty(self).expect("a manifest is plain data and always serialises");
        let mut out = String::with_capacity(text.len());
        let mut rest = text.as_str();
        while let Some(open) = rest.find('[') {
            out.push_str(&rest[..open]);
            let after = &rest[open + 1..];
            let inner = after.find(']').map(|c| &after[..c]);
            match inner {
                Some(inner)
                    if !inner.trim().is_empty()
                        && inner.chars().all(|c| c.is_ascii_digit() || "+-.eE,".contains(c) || c.is_whitespace()) =>
                {
                    let items: Vec<&str> = inner.split(',').map(str::trim).collect();
                    out.push('[');
                    out.push_str(&items.join(", "));
                    out.push(']');
                    rest = &after[inner.len() + 1..];
                }
                _ => {
                    out.push('[');
                    rest = after;
                }
            }
        }
        out.push_str(rest);
        out.push('\n');
        out
    }
}

/// A region: FAPs that move only these positions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionEntry {
    /// `upper_lip`, `lower_lip`, …
    pub name: String,
    /// The FAPs confined to it.
    pub faps: Vec<u8>,
    /// Its position indices.
    pub vertices: Vec<u32>,
}

/// A rotating part: a pivot and the positions that turn about it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartEntry {
    /// The pivot, model units.
    pub pivot: [f32; 3],
    /// Position indices.
    pub vertices: Vec<u32>,
}

/// The head: its neck pivot and, optionally, which positions it carries (absent: all).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadEntry {
    /// The neck pivot, model units.
    pub pivot: [f32; 3],
    /// Position indices; `None`: every position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertices: Option<Vec<u32>>,
}

/// The rig: every part optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigEntry {
    /// What `open_jaw` turns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jaw: Option<PartEntry>,
    /// What FAP48–50 turn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub head: Option<HeadEntry>,
    /// The left eyeball (FAP23, 25).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eye_l: Option<PartEntry>,
    /// The right eyeball (FAP24, 26).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eye_r: Option<PartEntry>,
    /// The left pupil's positions (FAP29).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pupil_l: Vec<u32>,
    /// The right pupil's positions (FAP30).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pupil_r: Vec<u32>,
    /// The tongue's positions (FAP47).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tongue: Vec<u32>,
}

/// Where a PERI's ratio images come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PeriSource {
    /// Built from photographs of a real face.
    Photo,
    /// Made by a program.
    Synthetic,
}

impl PeriSource {
    /// `photo` or `synthetic`.
    pub fn as_str(self) -> &'static str {
        match self {
            PeriSource::Photo => "photo",
            PeriSource::Synthetic => "synthetic",
        }
    }
}

/// One driving FAP.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivingEntry {
    /// 3..=68.
    pub fap: u8,
    /// 1 or −1.
    pub sign: f32,
}

/// One PERI of the library.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeriEntry {
    /// Unique within the face.
    pub name: String,
    /// `photo` or `synthetic`.
    pub source: PeriSource,
    /// `[x, y, width, height]` in texture pixels of the build texture.
    pub rect: [u32; 4],
    /// The frontal ratio image (16-bit grey PNG).
    pub front: String,
    /// The side-view ratio image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side: Option<String>,
    /// Where the side view came from, when not from the same source as the front (a photographed
    /// front with a synthesised side).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side_source: Option<PeriSource>,
    /// The FAPs whose signed mean is F.
    pub driving: Vec<DrivingEntry>,
    /// F at which the full ratio shows.
    pub fmax: f32,
    /// Feature point → its position in the build texture, pixels.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub anchors: BTreeMap<String, [f32; 2]>,
}
