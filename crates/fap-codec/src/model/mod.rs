//! The MPEG-4 FAP data model: the FAP table, FAPU, visemes and expressions, and [`FapFrame`].

pub mod fapu;
pub mod feature_point;
pub mod frame;
pub mod high_level;
pub mod table;
