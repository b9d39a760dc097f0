//! `GET /api/arkit`: face-capture's ARKit → FAP mapping, for pages that turn a tracker's
//! blendshapes into FAPs themselves (`clients/web/js/arkit.js`). Made once from the crate's
//! measured table, so no page carries a copy of it.

use face_capture::Blendshape;
use face_capture::arkit::mapping;
use serde::Serialize;

#[derive(Debug, Serialize)]
struct Table {
    /// The 52 names (ARKit's spelling) in packet order: an entry's `shape` indexes this list.
    blendshapes: Vec<&'static str>,
    /// `[shape, fap, value at weight 1]`: the entries the mapping applies.
    entries: Vec<(usize, u8, f32)>,
    /// The FAPs every mapped frame sets.
    mask: Vec<u8>,
    /// The most each of them may be (`fap_codec::fap_limit`), in `mask`'s order.
    limits: Vec<i32>,
    /// Eye yaw and pitch per unit of eyeLook, in radians, for poses without eye angles.
    eye_yaw_rad_per_look: f32,
    eye_pitch_rad_per_look: f32,
}

/// The mapping as JSON.
pub fn json() -> String {
    let mask = mapping::mapped_faps();
    let table = Table {
        blendshapes: Blendshape::ALL.iter().map(|b| b.arkit_name()).collect(),
        entries: mapping::applied_entries().map(|&(b, fap, v)| (b.index(), fap, v)).collect(),
        mask: mask.iter().collect(),
        limits: mask.iter().map(|fap| fap_codec::fap_limit(fap).unwrap_or(0)).collect(),
        eye_yaw_rad_per_look: mapping::EYE_YAW_RAD_PER_LOOK,
        eye_pitch_rad_per_look: mapping::EYE_PITCH_RAD_PER_LOOK,
    };
    serde_json::to_string(&table).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_names_every_shape_and_sets_the_rotations() {
        let t: serde_json::Value = serde_json::from_str(&json()).unwrap();
        assert_eq!(t["blendshapes"].as_array().unwrap().len(), 52);
        assert_eq!(t["blendshapes"][17], "jawOpen");
        let mask: Vec<u64> = t["mask"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        for fap in [3, 23, 24, 25, 26, 48, 49, 50] {
            assert!(mask.contains(&fap), "{fap}");
        }
        let entries = t["entries"].as_array().unwrap();
        assert_eq!(entries.len(), mapping::applied_entries().count());
        assert!(entries.iter().all(|e| !(23..=26).contains(&e[1].as_u64().unwrap())), "gaze is not the table's");
    }
}
