//! `GET /api/faps`: the FAP table as the FAP studio page needs it to build its controls — every
//! FAP's name, unit, group, direction of positive motion, the range a slider should span and the
//! range the server accepts; the groups; the visemes and expressions of FAP1 and FAP2. Made once
//! from `fap-codec`'s tables, so the page never carries a copy of them.

use fap_codec::model::high_level::{EXPRESSIONS, VISEMES};
use fap_codec::model::table::FAP_GROUPS;
use fap_codec::{FAP_TABLE, FapUnit};
use serde::Serialize;

use crate::ingest::fap_limit;

/// A quarter turn in angular units (1e-5 rad): the most a head-rotation slider spans.
const QUARTER_TURN_AU: i32 = 157_080;

/// The groups' names (ISO/IEC 14496-2's FAP groups 1 to 10).
const GROUP_NAMES: [&str; 10] = [
    "visemes and expressions",
    "jaw, chin, inner lips, cornerlips, midlip",
    "eyeballs, pupils, eyelids",
    "eyebrows",
    "cheeks",
    "tongue",
    "head rotation",
    "outer lips",
    "nose",
    "ears",
];

#[derive(Debug, Serialize)]
struct Fap {
    fap: u8,
    name: &'static str,
    unit: &'static str,
    group: u8,
    /// Which way a positive value moves the feature (`up`, `down`, `left`, …), if it has one.
    positive: Option<&'static str>,
    /// What a slider spans: ± the table's I-frame range in units (a quarter turn for rotations).
    slider: i32,
    /// The most the server accepts (`out_of_range` beyond).
    limit: i32,
}

#[derive(Debug, Serialize)]
struct Group {
    group: u8,
    name: &'static str,
    first: u8,
    last: u8,
}

#[derive(Debug, Serialize)]
struct Viseme {
    viseme: u8,
    name: &'static str,
    phonemes: &'static str,
    examples: &'static str,
}

#[derive(Debug, Serialize)]
struct Table {
    faps: Vec<Fap>,
    groups: Vec<Group>,
    visemes: Vec<Viseme>,
    expressions: &'static [&'static str],
}

/// The table as JSON.
pub fn json() -> String {
    let faps = FAP_TABLE
        .iter()
        .filter(|info| info.number >= 3)
        .map(|info| {
            let limit = fap_limit(info.number).unwrap_or(0);
            let span = i32::from(info.i_range) * i32::from(info.quant_step);
            let slider = if info.unit == FapUnit::Au { QUARTER_TURN_AU } else { span };
            Fap {
                fap: info.number,
                name: info.name,
                unit: info.unit.abbreviation(),
                group: info.group,
                positive: info.positive_motion,
                slider: slider.min(limit),
                limit,
            }
        })
        .collect();
    let groups = FAP_GROUPS
        .iter()
        .zip(GROUP_NAMES)
        .enumerate()
        .map(|(i, (&(first, last), name))| Group { group: i as u8 + 1, name, first, last })
        .collect();
    let visemes = VISEMES
        .iter()
        .enumerate()
        .map(|(i, &(name, phonemes, examples))| Viseme { viseme: i as u8, name, phonemes, examples })
        .collect();
    let table = Table { faps, groups, visemes, expressions: &EXPRESSIONS };
    serde_json::to_string(&table).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_lists_every_low_level_fap_within_what_the_server_accepts() {
        let table: serde_json::Value = serde_json::from_str(&json()).unwrap();
        let faps = table["faps"].as_array().unwrap();
        assert_eq!(faps.len(), 66);
        let jaw = &faps[0];
        assert_eq!((jaw["fap"].as_u64(), jaw["name"].as_str()), (Some(3), Some("open_jaw")));
        assert_eq!((jaw["unit"].as_str(), jaw["positive"].as_str()), (Some("MNS"), Some("down")));
        assert_eq!(jaw["slider"], 4320);
        assert_eq!(jaw["limit"], 7440);
        let yaw = faps.iter().find(|f| f["name"] == "head_yaw").unwrap();
        assert_eq!(yaw["slider"], QUARTER_TURN_AU);
        for f in faps {
            assert!(f["slider"].as_i64().unwrap() <= f["limit"].as_i64().unwrap(), "{f}");
            assert!(f["slider"].as_i64().unwrap() > 0, "{f}");
        }
        assert_eq!(table["groups"][3]["name"], "eyebrows");
        assert_eq!((table["groups"][3]["first"].as_u64(), table["groups"][3]["last"].as_u64()), (Some(31), Some(38)));
        assert_eq!(table["visemes"][10]["name"], "aa");
        assert_eq!(table["expressions"][6], "surprise");
    }
}
