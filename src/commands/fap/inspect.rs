//! `facecast fap inspect`.

use std::path::Path;
use std::process::ExitCode;

use fap_codec::text::{Dialect, LineEnding, Numbering};
use fap_codec::{FAP_COUNT, fap_info, wire};
use serde::Serialize;

use super::load::{self, Format, Rate};
use crate::out::outln;

#[derive(Debug, Serialize)]
struct FapRange {
    fap: u8,
    name: &'static str,
    min: i32,
    max: i32,
}

#[derive(Debug, Serialize)]
struct Report {
    file: String,
    format: &'static str,
    dialect: Option<&'static str>,
    line_ending: Option<&'static str>,
    version: Option<String>,
    name: String,
    fps: f64,
    frames: usize,
    declared_frames: Option<u64>,
    first_frame: Option<u32>,
    last_frame: Option<u32>,
    duration_s: f64,
    faps_used: Vec<u8>,
    fap_ranges: Vec<FapRange>,
    rounded_values: u64,
    text_bits_per_frame: f64,
    text_kbit_per_s: f64,
    fba_bits_per_frame: Option<f64>,
    fba_kbit_per_s: Option<f64>,
    fba_error: Option<String>,
    wire_bits_per_frame: f64,
    wire_kbit_per_s: f64,
    wire_key_packets: usize,
    file_bytes: usize,
    /// Live Link takes only.
    #[serde(skip_serializing_if = "Option::is_none")]
    take: Option<load::TakeInfo>,
}

pub fn run(path: &Path, json: bool) -> Result<ExitCode, String> {
    let loaded = load::load(path)?;
    let report = build(path, &loaded)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?);
    } else {
        print_text(&report);
    }
    Ok(ExitCode::SUCCESS)
}

fn build(path: &Path, l: &load::Loaded) -> Result<Report, String> {
    let fps = l.header.fps;
    let n = l.frames.len();
    let mut used = fap_codec::FapMask::EMPTY;
    let mut min = [i32::MAX; FAP_COUNT];
    let mut max = [i32::MIN; FAP_COUNT];
    for f in &l.frames {
        used = used.union(f.mask);
        for fap in f.mask.iter().filter(|&k| k >= 3) {
            let i = usize::from(fap) - 1;
            min[i] = min[i].min(f.values[i]);
            max[i] = max[i].max(f.values[i]);
        }
    }
    let fap_ranges = used
        .iter()
        .filter(|&k| k >= 3)
        .map(|k| {
            let i = usize::from(k) - 1;
            FapRange { fap: k, name: fap_info(k).map_or("", |f| f.name), min: min[i], max: max[i] }
        })
        .collect();

    let text_bytes = if l.format == Format::Text {
        l.size
    } else {
        load::encode(Format::Text, &l.header, &l.frames, Dialect::Reference, Numbering::Keep, 0)?.len()
    };
    let text = Rate::of(text_bytes, n, fps);
    let (fba, fba_error) = match load::encode(Format::Fba, &l.header, &l.frames, Dialect::Reference, Numbering::Keep, 0)
    {
        Ok(bytes) => (Some(Rate::of(bytes.len(), n, fps)), None),
        Err(e) => (None, Some(e)),
    };
    let mut encoder = wire::WireEncoder::new(fps, wire::WireOptions::default()).map_err(|e| e.to_string())?;
    let (mut wire_bytes, mut keys) = (0usize, 0usize);
    for f in &l.frames {
        let packet = encoder.encode(f).map_err(|e| format!("{}: {e}", path.display()))?;
        wire_bytes += packet.len();
        keys += usize::from(wire::is_key_packet(&packet));
    }
    let wire = Rate::of(wire_bytes, n, fps);
    let first = l.frames.first().map(|f| f.number);
    let last = l.frames.last().map(|f| f.number);
    let duration_s = match (first, last) {
        (Some(a), Some(b)) => f64::from(b - a + 1) / fps.as_f64(),
        _ => 0.0,
    };
    Ok(Report {
        file: path.display().to_string(),
        format: match l.format {
            Format::Text => "fap",
            Format::Fba => "fba",
            Format::Stream => "fcs",
            Format::LiveLink => "csv",
        },
        dialect: match l.format {
            Format::LiveLink => Some("livelink-csv"),
            _ => l.dialect.map(Dialect::name),
        },
        line_ending: l.line_ending.map(|e| match e {
            LineEnding::Lf => "lf",
            LineEnding::CrLf => "crlf",
        }),
        version: l.has_version.then(|| l.header.version.clone()),
        name: l.header.name.clone(),
        fps: fps.as_f64(),
        frames: n,
        declared_frames: (l.format == Format::Text).then_some(l.header.declared_frames),
        first_frame: first,
        last_frame: last,
        duration_s,
        faps_used: used.iter().collect(),
        fap_ranges,
        rounded_values: l.rounded_values,
        text_bits_per_frame: text.bits_per_frame,
        text_kbit_per_s: text.kbit_per_s,
        fba_bits_per_frame: fba.map(|r| r.bits_per_frame),
        fba_kbit_per_s: fba.map(|r| r.kbit_per_s),
        fba_error,
        wire_bits_per_frame: wire.bits_per_frame,
        wire_kbit_per_s: wire.kbit_per_s,
        wire_key_packets: keys,
        file_bytes: l.size,
        take: l.take.clone(),
    })
}

fn print_text(r: &Report) {
    outln!("file       {}", r.file);
    match (r.dialect, r.line_ending, &r.take) {
        (Some(d), Some(e), _) => outln!("format     .fap text, {d} dialect, {} line ends", e.to_uppercase()),
        (_, _, Some(t)) => {
            let assumed = if t.timecode_rate_assumed { " (assumed: the take is too short to show it)" } else { "" };
            outln!("format     Live Link Face CSV take ({} column)", t.count_column);
            outln!("timecode   {} fps{assumed}", t.timecode_rate);
        }
        _ => outln!("format     .{}", r.format),
    }
    if let Some(v) = &r.version {
        outln!("version    {v}");
    }
    outln!("name       {}", r.name);
    outln!("fps        {}", r.fps);
    let declared = match r.declared_frames {
        Some(d) if d as usize != r.frames => format!(" (the header declares {d})"),
        _ => String::new(),
    };
    let numbers = match (r.first_frame, r.last_frame) {
        (Some(a), Some(b)) => format!(", numbered {a}..={b}"),
        _ => String::new(),
    };
    outln!("frames     {}{numbers}{declared}", r.frames);
    outln!("duration   {:.3} s", r.duration_s);
    if let Some(t) = &r.take {
        outln!(
            "rows       {}: {} with the face lost, {} frames dropped (held, then eased to neutral)",
            t.rows,
            t.lost_rows,
            t.dropped_frames
        );
        if t.skipped_frames > 0 {
            outln!("           {} of those not written: the face was neutral by then", t.skipped_frames);
        }
        let said = |b: bool| if b { "recorded" } else { "0 in every row (not recorded)" };
        outln!("rotations  head {}, eyes {}", said(t.head_rotation), said(t.eye_rotation));
    }
    let list: Vec<String> = r.faps_used.iter().map(u8::to_string).collect();
    outln!("faps used  {} : {}", r.faps_used.len(), list.join(" "));
    if r.rounded_values > 0 {
        outln!("note       {} non-integral values were rounded to whole FAP units", r.rounded_values);
    }
    outln!("ranges");
    for f in &r.fap_ranges {
        outln!("  FAP{:<3} {:<22} {:>8} .. {}", f.fap, f.name, f.min, f.max);
    }
    outln!("size                    bits/frame   kbit/s");
    outln!("  text                  {:>10.1} {:>8.3}", r.text_bits_per_frame, r.text_kbit_per_s);
    match (r.fba_bits_per_frame, r.fba_kbit_per_s, &r.fba_error) {
        (Some(b), Some(k), _) => outln!("  .fba lossless         {b:>10.1} {k:>8.3}"),
        (_, _, Some(e)) => outln!("  .fba lossless         not representable: {e}"),
        _ => {}
    }
    outln!(
        "  stream lossless       {:>10.1} {:>8.3}   ({} key packet{})",
        r.wire_bits_per_frame,
        r.wire_kbit_per_s,
        r.wire_key_packets,
        if r.wire_key_packets == 1 { "" } else { "s" }
    );
}
