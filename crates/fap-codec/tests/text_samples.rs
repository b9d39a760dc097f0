//! The text reader on real files written by Xface, VREng and Greta.

mod common;

use fap_codec::FrameDecoder;
use fap_codec::text::{self, Dialect, LineEnding, ParseOptions, TextDecoder, WriteOptions};

fn frame_lines(bytes: &[u8]) -> usize {
    let content = bytes
        .split(|&b| b == b'\n')
        .filter(|l| {
            let t = String::from_utf8_lossy(l);
            let t = t.trim();
            !t.is_empty() && !t.starts_with('#')
        })
        .count();
    (content - 1) / 2
}

#[test]
fn every_sample_parses_with_the_right_frame_count() {
    let Some(files) = common::sample_files() else { return };
    for path in &files {
        let bytes = std::fs::read(path).unwrap();
        let file = text::parse(&bytes, &ParseOptions::default()).unwrap_or_else(|e| panic!("{}:{e}", path.display()));
        assert_eq!(file.frames.len(), frame_lines(&bytes), "{}", path.display());
        assert_eq!(file.frames.len() as u64, file.header.declared_frames, "{}", path.display());
        let player = path.parent().unwrap().file_name().unwrap().to_str().unwrap();
        let expect = if player == "greta" { Dialect::Greta } else { Dialect::Reference };
        assert_eq!(file.dialect, expect, "{}", path.display());
    }
}

#[test]
fn xface_files_are_crlf_with_a_windows_path_name() {
    let Some(files) = common::samples_of("xface") else { return };
    for path in files {
        let file = text::parse(&std::fs::read(&path).unwrap(), &ParseOptions::default()).unwrap();
        assert_eq!(file.line_ending, LineEnding::CrLf);
        assert!(file.header.name.contains('\\'), "{}", file.header.name);
        assert_eq!(file.header.fps.to_string(), "25");
        let first = &file.frames[0];
        assert_eq!(first.number, 0);
        assert!(first.mask.contains(3) && !first.mask.contains(1), "open_jaw set, no viseme");
    }
}

#[test]
fn greta_name_keeps_its_space_and_fap1_is_one_integer() {
    let Some(files) = common::samples_of("greta") else { return };
    for path in files {
        let file = text::parse(&std::fs::read(&path).unwrap(), &ParseOptions::default()).unwrap();
        assert_eq!(file.dialect, Dialect::Greta);
        if path.to_string_lossy().contains("AU Interpolation") {
            assert_eq!(file.header.name, "AU Interpolation_2.fap");
        } else {
            assert!(file.frames[0].mask.contains(1));
            assert_eq!(file.frames[0].viseme.select1, 0);
        }
    }
}

#[test]
fn byte_at_a_time_equals_whole_on_every_sample() {
    let Some(files) = common::sample_files() else { return };
    for path in files {
        let bytes = std::fs::read(&path).unwrap();
        let whole = text::parse(&bytes, &ParseOptions::default()).unwrap();
        let mut d = TextDecoder::new(ParseOptions::default());
        let (frames, end) = d.decode_chunks(bytes.chunks(1));
        end.unwrap();
        assert_eq!(frames, whole.frames, "{}", path.display());
        assert_eq!(d.header(), Some(&whole.header));
    }
}

/// The header count and frame numbers of written text.
fn count_and_numbers(written: &str) -> (u64, Vec<u32>) {
    let file = text::parse(written.as_bytes(), &ParseOptions::default()).unwrap();
    (file.header.declared_frames, file.frames.iter().map(|f| f.number).collect())
}

/// Every sample, written back in its dialect, declares a count above each of its frame numbers
/// (Xface's reader stores frame `n` at index `n` of `count`) and reads back to the same frames with
/// the same numbers. VREng files numbered from 1 are the case that used to break: their count was
/// the number of frames, one short of the last number.
#[test]
fn every_sample_written_back_declares_a_count_above_every_number_and_round_trips() {
    let Some(files) = common::sample_files() else { return };
    let mut from_one = Vec::new();
    for path in &files {
        let file = text::parse(&std::fs::read(path).unwrap(), &ParseOptions::default()).unwrap();
        let options = WriteOptions { dialect: file.dialect, ..WriteOptions::default() };
        let written = text::write(&file.header, &file.frames, &options).unwrap();
        let (count, numbers) = count_and_numbers(&written);
        assert!(
            numbers.iter().all(|&n| u64::from(n) < count),
            "{}: numbers {numbers:?}, count {count}",
            path.display()
        );
        assert_eq!(count, u64::from(*numbers.last().unwrap()) + 1, "{}", path.display());
        let back = text::parse(written.as_bytes(), &ParseOptions::default()).unwrap();
        assert_eq!(back.frames, file.frames, "{}", path.display());
        if file.frames[0].number > 0 {
            from_one.push(path.display().to_string());
        }
    }
    // Which samples exercised the fix; the writer's unit tests cover an inline file numbered from 1.
    eprintln!("samples not numbered from 0: {}", if from_one.is_empty() { "none".into() } else { from_one.join(", ") });
}

/// The shared VREng samples are numbered from 0; VREng also writes files numbered from 1. Each
/// sample, moved to start at 1, must be written with a count one above its last number and read
/// back to the same frames; `Numbering::FromZero` gives back the sample's own numbers.
#[test]
fn vreng_samples_numbered_from_one_are_written_so_xface_can_index_them() {
    let Some(files) = common::samples_of("vreng") else { return };
    for path in files {
        let file = text::parse(&std::fs::read(&path).unwrap(), &ParseOptions::default()).unwrap();
        let mut from_one = file.frames.clone();
        for f in &mut from_one {
            f.number += 1;
            f.time_us = file.header.fps.frame_time_us(u64::from(f.number));
        }
        let written = text::write(&file.header, &from_one, &WriteOptions::default()).unwrap();
        let (count, numbers) = count_and_numbers(&written);
        assert_eq!(count, from_one.len() as u64 + 1, "{}", path.display());
        assert!(numbers.iter().all(|&n| u64::from(n) < count), "{}", path.display());
        assert_eq!(text::parse(written.as_bytes(), &ParseOptions::default()).unwrap().frames, from_one);
        let options = WriteOptions { numbering: text::Numbering::FromZero, ..WriteOptions::default() };
        let renumbered = text::write(&file.header, &from_one, &options).unwrap();
        assert_eq!(text::parse(renumbered.as_bytes(), &ParseOptions::default()).unwrap().frames, file.frames);
    }
}

/// A scratch folder holding one file that is not a `.fap` (removed when dropped).
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("fap-codec-{name}-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("xface")).unwrap();
        std::fs::write(dir.join("xface").join("anger.FAP.txt"), "2.1 x 25 0\n").unwrap();
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
#[should_panic(expected = "holds no .fap file (a path or filter mistake); it holds: [xface/anger.FAP.txt]")]
fn a_samples_folder_without_fap_files_fails_instead_of_passing_on_nothing() {
    let scratch = Scratch::new("no-fap");
    common::fap_files_in(&scratch.0);
}

#[test]
#[should_panic(expected = "no .fap file of player 'xfase'; the players there: [xface]")]
fn a_misspelt_player_fails_instead_of_passing_on_nothing() {
    let scratch = Scratch::new("misspelt");
    std::fs::write(scratch.0.join("xface").join("anger.fap"), "2.1 x 25 0\n").unwrap();
    common::fap_files_of(&scratch.0, "xfase");
}
