//! End-to-end tests of the `facecast` binary as a user runs it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn facecast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facecast")).args(args).output().expect("facecast runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn samples() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/samples/fap");
    if !dir.is_dir() {
        eprintln!("SKIPPED: {} is absent, real-file CLI tests do not run", dir.display());
        return Vec::new();
    }
    let mut out = Vec::new();
    for player in std::fs::read_dir(&dir).unwrap() {
        let player = player.unwrap().path();
        if player.is_dir() {
            for f in std::fs::read_dir(&player).unwrap() {
                let f = f.unwrap().path();
                if f.extension().is_some_and(|e| e == "fap") {
                    out.push(f);
                }
            }
        }
    }
    // A folder that is there but yields no file is a path or filter mistake, not a skip.
    assert!(!out.is_empty(), "{}: the folder exists but no player folder in it holds a .fap file", dir.display());
    out.sort();
    out
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facecast-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The frames a .fap file holds: (mask line count) = lines that are not comments, minus the header, / 2.
fn frame_count(path: &Path) -> u64 {
    let text = std::fs::read_to_string(path).unwrap();
    let lines = text.lines().filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#')).count();
    (lines as u64 - 1) / 2
}

#[test]
fn inspect_json_reports_frames_and_faps_of_every_sample() {
    for path in samples() {
        let o = facecast(&["fap", "inspect", path.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(v["frames"].as_u64(), Some(frame_count(&path)), "{}", path.display());
        for key in [
            "dialect",
            "version",
            "name",
            "fps",
            "faps_used",
            "text_bits_per_frame",
            "fba_bits_per_frame",
            "wire_bits_per_frame",
        ] {
            assert!(!v[key].is_null(), "{}: {key} missing", path.display());
        }
        // The FAP set: the union of the mask lines, read independently here.
        let text = std::fs::read_to_string(&path).unwrap();
        let mut used = std::collections::BTreeSet::new();
        let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#')).skip(1);
        while let (Some(mask), Some(_)) = (lines.next(), lines.next()) {
            for (i, t) in mask.split_whitespace().enumerate().take(68) {
                if t == "1" {
                    used.insert(i as u64 + 1);
                }
            }
        }
        let got: std::collections::BTreeSet<u64> =
            v["faps_used"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).collect();
        assert_eq!(got, used, "{}", path.display());
        let player = path.parent().unwrap().file_name().unwrap().to_str().unwrap();
        assert_eq!(v["dialect"], if player == "greta" { "greta" } else { "reference" });
    }
}

#[test]
fn every_sample_survives_fba_and_stream_round_trips_exactly() {
    let dir = temp_dir("roundtrip");
    for (i, path) in samples().iter().enumerate() {
        let p = path.to_str().unwrap();
        for ext in ["fba", "fcs"] {
            let mid = dir.join(format!("{i}.{ext}"));
            let back = dir.join(format!("{i}-{ext}.fap"));
            let o = facecast(&["fap", "convert", p, mid.to_str().unwrap()]);
            assert!(o.status.success(), "{p} -> {ext}: {}", stderr(&o));
            let o = facecast(&["fap", "convert", mid.to_str().unwrap(), back.to_str().unwrap()]);
            assert!(o.status.success(), "{ext} -> fap: {}", stderr(&o));
            let o = facecast(&["fap", "diff", p, back.to_str().unwrap()]);
            assert!(o.status.success(), "{p} via {ext}: {}", stdout(&o));
            assert!(stdout(&o).contains("every value is equal"), "{}", stdout(&o));
        }
    }
}

#[test]
fn diff_fails_beyond_the_tolerance_and_passes_within_it() {
    let dir = temp_dir("diff");
    let a = dir.join("a.fap");
    let b = dir.join("b.fap");
    let mask: String = (1..=68).map(|n| if n == 3 { "1" } else { "0" }).collect::<Vec<_>>().join(" ");
    std::fs::write(&a, format!("2.1 a 25 2\n{mask}\n0 100\n{mask}\n1 110\n")).unwrap();
    std::fs::write(&b, format!("2.1 b 25 2\n{mask}\n0 100\n{mask}\n1 113\n")).unwrap();
    let o = facecast(&["fap", "diff", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("FAP3") && stdout(&o).contains("open_jaw"), "{}", stdout(&o));
    let o = facecast(&["fap", "diff", a.to_str().unwrap(), b.to_str().unwrap(), "--tolerance", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
}

#[test]
fn quantised_conversion_stays_within_half_a_step() {
    let Some(path) = samples().into_iter().find(|p| p.to_string_lossy().contains("anger")) else { return };
    let dir = temp_dir("quant");
    let p = path.to_str().unwrap();
    for ext in ["fba", "fcs"] {
        let mid = dir.join(format!("q.{ext}"));
        let back = dir.join(format!("q-{ext}.fap"));
        assert!(facecast(&["fap", "convert", p, mid.to_str().unwrap(), "--quant", "2"]).status.success());
        assert!(facecast(&["fap", "convert", mid.to_str().unwrap(), back.to_str().unwrap()]).status.success());
        // The largest QP is 512 (tongue_roll); with --quant 2 every error is within 512.
        let o = facecast(&["fap", "diff", p, back.to_str().unwrap(), "--tolerance", "512"]);
        assert!(o.status.success(), "{ext}: {}", stdout(&o));
    }
}

#[test]
fn greta_dialect_output_reads_back_the_same() {
    let Some(path) = samples().into_iter().find(|p| p.to_string_lossy().contains("AU Interpolation")) else { return };
    let dir = temp_dir("greta");
    let out = dir.join("g.fap");
    let p = path.to_str().unwrap();
    assert!(facecast(&["fap", "convert", p, out.to_str().unwrap(), "--dialect", "greta"]).status.success());
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().nth(1).unwrap().split_whitespace().count(), 69);
    assert!(facecast(&["fap", "diff", p, out.to_str().unwrap()]).status.success());
}

#[test]
fn malformed_input_exits_2_with_one_located_line() {
    let dir = temp_dir("bad");
    let cases: [(&str, &[u8], &str); 6] = [
        ("mask.fap", b"2.1 x 25 1\n0 0 7\n0\n", "mask.fap:2:5: expected a mask entry 0 or 1, found '7'"),
        ("short.fap", b"2.1 x 25\n", "short.fap:1:5: expected a frame rate above 0"),
        ("header.fap", b"2.1 25\n", "header.fap:1:7: expected a header line"),
        ("cut.fcs", b"FCS1\x01x\x05\x01", "cut.fcs: byte 6"),
        ("bad.fba", b"\x00\x00\x01\xba\xff\xff", "bad.fba: byte"),
        ("missing.fap", b"", ""),
    ];
    for (name, bytes, expected) in cases {
        let path = dir.join(name);
        if name != "missing.fap" {
            std::fs::write(&path, bytes).unwrap();
        }
        let o = facecast(&["fap", "inspect", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}");
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

#[test]
fn convert_refuses_unknown_extensions_and_quant_for_text() {
    let dir = temp_dir("ext");
    let a = dir.join("a.fap");
    let mask: String = vec!["0"; 68].join(" ");
    std::fs::write(&a, format!("2.1 a 25 1\n{mask}\n0\n")).unwrap();
    let o = facecast(&["fap", "convert", a.to_str().unwrap(), dir.join("x.mp4").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(".fap, .fba or .fcs"));
    let o = facecast(&["fap", "convert", a.to_str().unwrap(), dir.join("x.fap").to_str().unwrap(), "--quant", "3"]);
    assert_eq!(o.status.code(), Some(2));
}

/// A reader that goes away early ends the program quietly: no panic, exit 0.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_facecast"))
        .args(["model", "inspect"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end at once, long before the child has loaded its face and prints: its
    // first write fails with EPIPE.
    drop(child.stdout.take());
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "exit {status}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A `.fap` numbered from 1 (as VREng writes them) converts to a header whose count is above every
/// frame number, keeping the numbers; `--renumber` starts them at 0, gaps kept; and `--renumber`
/// is refused for other outputs.
#[test]
fn convert_writes_a_count_above_every_frame_number_and_renumbers_on_request() {
    let dir = temp_dir("numbers");
    let a = dir.join("a.fap");
    let mask: String = vec!["0"; 68].join(" ");
    std::fs::write(&a, format!("2.1 a 10 3\n{mask}\n1\n{mask}\n2\n{mask}\n5\n")).unwrap();
    let read = |p: &Path| {
        let text = std::fs::read_to_string(p).unwrap();
        let header = text.lines().next().unwrap().to_string();
        let numbers: Vec<String> = text.lines().skip(2).step_by(2).map(str::to_string).collect();
        (header, numbers)
    };
    let kept = dir.join("kept.fap");
    assert!(facecast(&["fap", "convert", a.to_str().unwrap(), kept.to_str().unwrap()]).status.success());
    assert_eq!(read(&kept), ("2.1 a 10 6".to_string(), vec!["1".into(), "2".into(), "5".into()]));
    let from_zero = dir.join("zero.fap");
    let o = facecast(&["fap", "convert", a.to_str().unwrap(), from_zero.to_str().unwrap(), "--renumber"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&from_zero), ("2.1 a 10 5".to_string(), vec!["0".into(), "1".into(), "4".into()]));
    let o = facecast(&["fap", "convert", a.to_str().unwrap(), dir.join("x.fcs").to_str().unwrap(), "--renumber"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--renumber applies to .fap text output"), "{}", stderr(&o));
    let help = stdout(&facecast(&["fap", "convert", "--help"]));
    assert!(help.contains("--renumber") && help.contains("last number written + 1"), "{help}");
}
