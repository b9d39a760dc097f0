//! `cargo run -p arkit-map [-- --anny DIR] [--out FILE] [--markdown FILE]`: measures the ARKit → FAP
//! table and writes `crates/face-capture/src/arkit/table.rs`.
#![forbid(unsafe_code)]

use arkit_map::{
    ANNY_VERSION, Input, TABLE_PATH, find_anny, installed_version, measure, render_markdown, render_table,
};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: arkit-map [--anny DIR] [--out FILE] [--markdown FILE]
  --anny DIR       the installed anny package folder (the one holding data/); default: $FACECAST_ANNY_DIR,
                   else python3's importlib.util.find_spec('anny') (pip install --no-deps anny==0.6.2)
  --out FILE       where to write the table (default: crates/face-capture/src/arkit/table.rs in the workspace)
  --markdown FILE  also write the markdown fragment docs/capture.md carries";

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (mut anny, mut out, mut markdown) = (None, None, None);
    while let Some(arg) = args.next() {
        let mut value = || args.next().map(PathBuf::from).ok_or(format!("{arg} needs a value\n{USAGE}"));
        match arg.as_str() {
            "--anny" => anny = Some(value()?),
            "--out" => out = Some(value()?),
            "--markdown" => markdown = Some(value()?),
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
    }
    let anny = find_anny(anny.as_deref())
        .ok_or(format!("anny is not installed: pip install --no-deps anny=={ANNY_VERSION}, or pass --anny DIR"))?;
    match installed_version(&anny) {
        Some(v) if v == ANNY_VERSION => println!("anny {v} at {}", anny.display()),
        Some(v) => return Err(format!("anny {v} at {}: the table is measured from {ANNY_VERSION}", anny.display())),
        None => {
            println!("anny at {} (no dist-info beside it to say its version; expected {ANNY_VERSION})", anny.display())
        }
    }
    let input = Input::load(&anny)?;
    let m = measure(&input)?;
    print!("{}", arkit_map::summary(&m, &input.mesh));
    let out = out.unwrap_or_else(|| arkit_map::workspace_root().join(TABLE_PATH));
    std::fs::write(&out, render_table(&m)).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("wrote {}", out.display());
    if let Some(path) = markdown {
        std::fs::write(&path, render_markdown(&m, &input.mesh)).map_err(|e| format!("{}: {e}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("arkit-map: {e}");
            ExitCode::FAILURE
        }
    }
}
