//! `facecast render`: a FAP file drawn on a face, as a PNG, an animated GIF or WebP, or a folder of
//! PNGs.

mod output;
mod webp;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use clap::Args;
use fap_codec::{FapFrame, fap_info};
use indicatif::{ProgressBar, ProgressStyle};
use peri_engine::{Blend, DrawOptions, Face, Player, Texture};

use super::face_arg;
use super::fap::load;
use output::{Output, OutputKind};

/// `facecast render` arguments.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The FAP file to draw (.fap text in any dialect, .fba, .fcs or a Live Link Face CSV take).
    pub input: PathBuf,
    /// Where to write, by extension: .png (one frame), .gif or .webp (an animation at the file's
    /// frame rate), or a folder (one PNG per frame, frame_00000.png …; created if missing).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Draw only the frame at this index (0-based, in file order). Default for .png: the most
    /// expressive frame (the largest sum of |FAP| values); for the others, every frame.
    #[arg(long)]
    pub frame: Option<usize>,
    /// Height (and width) of each view, pixels. Default 512 for .png, 256 for animations and folders.
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=4096))]
    pub size: Option<u32>,
    /// Leave the PERIs out: geometry only.
    #[arg(long, conflicts_with = "compare")]
    pub no_peri: bool,
    /// Two views side by side: left without PERIs, right with them (as the paper's figures).
    #[arg(long)]
    pub compare: bool,
    /// A face folder (docs/model-format.md); default: the embedded face.
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// How a PERI's ratio R follows its strength s = F/Fmax: `exponent` is the paper's B·R^s
    /// (equation 4), `linear` is B·(1 + s(R − 1)).
    #[arg(long, value_enum, default_value_t = BlendArg::Exponent)]
    pub blend: BlendArg,
}

/// `--blend`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BlendArg {
    /// B·R^(F/Fmax), equation (4).
    Exponent,
    /// B·(1 + (F/Fmax)(R − 1)).
    Linear,
}

pub fn run(args: RenderArgs) -> Result<ExitCode, String> {
    let kind = OutputKind::of(&args.out)?;
    let loaded = load::load(&args.input)?;
    let frames = loaded.frames;
    if frames.is_empty() {
        return Err(format!("{}: the file has no frames to draw", args.input.display()));
    }
    let face = face_arg::load_face(args.model.as_deref())?;
    let chosen: Vec<usize> = match args.frame {
        Some(i) if i >= frames.len() => {
            return Err(format!(
                "--frame {i}: expected an index below {} (the file has {} frames)",
                frames.len(),
                frames.len()
            ));
        }
        Some(i) => vec![i],
        None if kind == OutputKind::Png => {
            let i = most_expressive(&frames);
            eprintln!(
                "drawing frame {i} (frame number {}), the most expressive; --frame N picks another",
                frames[i].number
            );
            vec![i]
        }
        None => (0..frames.len()).collect(),
    };
    note_unanimated(&face, chosen.iter().map(|&i| &frames[i]));
    let size = args.size.unwrap_or(if kind == OutputKind::Png { 512 } else { 256 });
    let views = if args.compare { 2 } else { 1 };
    let fps = loaded.header.fps;
    let mut out = Output::create(kind, &args.out, (size * views, size), fps)?;

    let progress = if chosen.len() > 1 {
        let bar = ProgressBar::new(chosen.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:32}] {pos}/{len} frames, {elapsed} (eta {eta})")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar.set_message("rendering");
        bar
    } else {
        ProgressBar::hidden()
    };
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(chosen.len()).max(1);
    let mut players = (0..workers)
        .map(|_| Player::new(Arc::clone(&face)).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let view = |player: &mut Player, frame: &FapFrame| -> Texture {
        let blend = match args.blend {
            BlendArg::Exponent => Blend::Exponent,
            BlendArg::Linear => Blend::Linear,
        };
        let options = |peris| DrawOptions { size: (size, size), peris, blend };
        if args.compare {
            let without = player.draw(frame, &options(false));
            let with = player.draw(frame, &options(true));
            side_by_side(&without, &with)
        } else {
            player.draw(frame, &options(!args.no_peri))
        }
    };
    // Frames are drawn in batches across cores and written in order.
    for batch in chosen.chunks(workers * 4) {
        let images: Vec<Texture> = std::thread::scope(|s| {
            let handles: Vec<_> = players
                .iter_mut()
                .enumerate()
                .map(|(w, player)| {
                    let view = &view;
                    let frames = &frames;
                    s.spawn(move || {
                        batch
                            .iter()
                            .skip(w)
                            .step_by(workers)
                            .map(|&i| (i, view(player, &frames[i])))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            let mut all: Vec<(usize, Texture)> =
                handles.into_iter().flat_map(|h| h.join().expect("a render thread does not panic")).collect();
            all.sort_by_key(|(i, _)| *i);
            all.into_iter().map(|(_, t)| t).collect()
        });
        for (&i, image) in batch.iter().zip(&images) {
            out.push(&frames[i], i, image)?;
            progress.inc(1);
        }
    }
    progress.finish_and_clear();
    let written = out.finish()?;
    eprintln!("{written}");
    Ok(ExitCode::SUCCESS)
}

/// Says once which FAPs of the file the face does not animate.
fn note_unanimated<'a>(face: &Face, frames: impl Iterator<Item = &'a FapFrame>) {
    let used = frames.fold(fap_codec::FapMask::EMPTY, |m, f| m.union(f.mask));
    let missing: Vec<String> = used
        .iter()
        .filter(|&n| n >= 3 && !face.animates.contains(n))
        .map(|n| format!("FAP{n} {}", fap_info(n).map_or("?", |i| i.name)))
        .collect();
    if !missing.is_empty() {
        eprintln!("note: the face \"{}\" does not animate {}; ignored", face.manifest.name, missing.join(", "));
    }
}

/// The index of the frame with the largest sum of |value| over its low-level FAPs (head rotations
/// in AU excluded, which would dwarf the rest).
fn most_expressive(frames: &[FapFrame]) -> usize {
    let score = |f: &FapFrame| -> i64 {
        f.mask
            .iter()
            .filter(|&n| n >= 3 && !matches!(n, 23..=26 | 48..=50))
            .map(|n| i64::from(f.values[usize::from(n) - 1]).abs())
            .sum()
    };
    let mut best = 0;
    for (i, f) in frames.iter().enumerate() {
        if score(f) > score(&frames[best]) {
            best = i;
        }
    }
    best
}

fn side_by_side(left: &Texture, right: &Texture) -> Texture {
    let (w, h) = (left.width(), left.height());
    let mut pixels = Vec::with_capacity((2 * w * h) as usize);
    for y in 0..h as usize {
        pixels.extend_from_slice(&left.pixels()[y * w as usize..(y + 1) * w as usize]);
        pixels.extend_from_slice(&right.pixels()[y * w as usize..(y + 1) * w as usize]);
    }
    Texture::from_pixels(2 * w, h, pixels).expect("two views of one size")
}
