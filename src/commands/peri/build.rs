//! `facecast peri build`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::out::outln;
use clap::{Args, ValueEnum};
use fap_codec::FeaturePoint;
use peri_engine::face::manifest::{DrivingEntry, PeriEntry};
use peri_engine::face::{MANIFEST, Manifest, PeriSource, decode_image, ratio_png};
use peri_engine::peri::builder::{BuildRegion, build_ratio};
use peri_engine::{Face, RatioImage, Rect, Texture};

/// `facecast peri build` arguments.
#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The face folder to add the PERI to (face.json is rewritten).
    #[arg(long, value_name = "DIR")]
    pub model: PathBuf,
    /// The PERI's name: letters, digits, '_' and '-' (forehead, dimple_l, …).
    #[arg(long)]
    pub name: String,
    /// The neutral face, as a PNG or JPEG aligned to the face's texture (same size).
    #[arg(long, value_name = "IMAGE")]
    pub neutral: PathBuf,
    /// The expressive face, aligned the same way.
    #[arg(long, value_name = "IMAGE")]
    pub expressive: PathBuf,
    /// Step 1, the region: X,Y,WIDTH,HEIGHT in texture pixels, a little larger than the feature.
    #[arg(long, value_name = "X,Y,W,H", value_parser = parse_rect)]
    pub rect: Rect,
    /// Step 2, a part geometry already shows (lips, an eye) copied from the expressive image so
    /// its ratio is exactly 1: X,Y,WIDTH,HEIGHT; repeat for several.
    #[arg(long, value_name = "X,Y,W,H", value_parser = parse_rect)]
    pub keep: Vec<Rect>,
    /// Step 3, the width of the border ring copied from the expressive image, pixels.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub ring: u32,
    /// The FAPs whose signed mean is F, e.g. 31,32,33 or -31,-32 (a minus: the FAP's negative
    /// direction strengthens the expression, as lowered brows do for frown lines).
    #[arg(long, value_name = "FAPS", allow_hyphen_values = true, value_parser = parse_driving)]
    pub driving: Driving,
    /// F at which the full ratio shows, in FAP units.
    #[arg(long)]
    pub fmax: f32,
    /// A side view of the neutral face, for the front/side blend by head yaw (needs --side-expressive).
    #[arg(long, value_name = "IMAGE", requires = "side_expressive")]
    pub side_neutral: Option<PathBuf>,
    /// A side view of the expressive face.
    #[arg(long, value_name = "IMAGE", requires = "side_neutral")]
    pub side_expressive: Option<PathBuf>,
    /// Feature points that anchor the PERI for placement on other faces, e.g. 4.1,4.3,3.5.
    /// Default: the face's feature points within the region grown by half its size.
    #[arg(long, value_name = "POINTS", value_delimiter = ',')]
    pub anchors: Vec<String>,
    /// Where the images come from.
    #[arg(long, value_enum, default_value_t = SourceArg::Photo)]
    pub source: SourceArg,
    /// Replace a PERI of the same name instead of refusing.
    #[arg(long)]
    pub replace: bool,
}

/// `--source`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SourceArg {
    /// Photographs of a real face.
    Photo,
    /// Images made by a program.
    Synthetic,
}

/// Signed driving FAPs.
#[derive(Clone, Debug, PartialEq)]
pub struct Driving(pub Vec<DrivingEntry>);

fn parse_rect(text: &str) -> Result<Rect, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Option<Vec<u32>> = parts.iter().map(|p| p.parse().ok()).collect();
    match numbers.as_deref() {
        Some(&[x, y, w, h]) if w > 0 && h > 0 => Ok(Rect::new(x, y, w, h)),
        _ => Err(format!("expected X,Y,WIDTH,HEIGHT (four whole numbers, sizes above 0), found '{text}'")),
    }
}

fn parse_driving(text: &str) -> Result<Driving, String> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim) {
        let (sign, digits) = match part.strip_prefix('-') {
            Some(rest) => (-1.0, rest),
            None => (1.0, part.strip_prefix('+').unwrap_or(part)),
        };
        let fap: u8 = digits
            .strip_prefix("FAP")
            .unwrap_or(digits)
            .parse()
            .ok()
            .filter(|n| (3..=68).contains(n))
            .ok_or_else(|| format!("expected FAP numbers in 3..=68 with an optional '-', found '{part}'"))?;
        out.push(DrivingEntry { fap, sign });
    }
    Ok(Driving(out))
}

fn read_image(path: &Path, size: (u32, u32)) -> Result<Texture, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let image = decode_image(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    if (image.width(), image.height()) != size {
        return Err(format!(
            "{}: expected the face texture's size {}×{} (the image must be aligned to texture space), found {}×{}",
            path.display(),
            size.0,
            size.1,
            image.width(),
            image.height()
        ));
    }
    Ok(image)
}

pub fn run(args: BuildArgs) -> Result<ExitCode, String> {
    if args.name.is_empty() || !args.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(format!("--name: expected letters, digits, '_' or '-', found '{}'", args.name));
    }
    if !(args.fmax.is_finite() && args.fmax > 0.0) {
        return Err(format!("--fmax: expected a positive number, found {}", args.fmax));
    }
    let face = Face::load_dir(&args.model).map_err(|e| e.to_string())?;
    let size = (face.texture.width(), face.texture.height());
    if !args.rect.fits(size.0, size.1) {
        return Err(format!("--rect {}: does not fit the {}×{} texture", args.rect, size.0, size.1));
    }
    let region = BuildRegion { rect: args.rect, keep: args.keep.clone(), ring: args.ring };
    let build = |neutral: &Path, expressive: &Path| -> Result<RatioImage, String> {
        let n = read_image(neutral, size)?;
        let e = read_image(expressive, size)?;
        build_ratio(&n, &e, &region).map_err(|e| format!("--rect/--keep: {e}"))
    };
    let front = build(&args.neutral, &args.expressive)?;
    let side = match (&args.side_neutral, &args.side_expressive) {
        (Some(n), Some(e)) => Some(build(n, e)?),
        _ => None,
    };
    let anchors = anchors(&face, &args)?;

    // Write the images, then the manifest entry.
    let manifest_path = args.model.join(MANIFEST);
    let text = std::fs::read_to_string(&manifest_path).map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    let mut manifest: Manifest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    let existing = manifest.peris.iter().position(|p| p.name == args.name);
    if existing.is_some() && !args.replace {
        return Err(format!(
            "{}: a PERI named '{}' exists already; --replace replaces it",
            manifest_path.display(),
            args.name
        ));
    }
    std::fs::create_dir_all(args.model.join("peris")).map_err(|e| format!("{}: {e}", args.model.display()))?;
    let front_file = format!("peris/{}.png", args.name);
    let side_file = side.as_ref().map(|_| format!("peris/{}_side.png", args.name));
    let write = |rel: &str, r: &RatioImage| {
        let p = args.model.join(rel);
        std::fs::write(&p, ratio_png::encode(r)).map_err(|e| format!("{}: {e}", p.display()))
    };
    write(&front_file, &front)?;
    if let (Some(f), Some(s)) = (&side_file, &side) {
        write(f, s)?;
    }
    let r = args.rect;
    let entry = PeriEntry {
        name: args.name.clone(),
        source: match args.source {
            SourceArg::Photo => PeriSource::Photo,
            SourceArg::Synthetic => PeriSource::Synthetic,
        },
        rect: [r.x, r.y, r.width, r.height],
        front: front_file.clone(),
        side: side_file,
        side_source: None,
        driving: args.driving.0.clone(),
        fmax: args.fmax,
        anchors,
    };
    match existing {
        Some(i) => manifest.peris[i] = entry,
        None => manifest.peris.push(entry),
    }
    let json = manifest.to_json();
    std::fs::write(&manifest_path, json).map_err(|e| format!("{}: {e}", manifest_path.display()))?;
    // The folder must still load.
    Face::load_dir(&args.model).map_err(|e| format!("the updated face does not load: {e}"))?;

    let logs = front.logs();
    let ratio = |l: i16| 2f32.powf(f32::from(l) / 1024.0);
    let (lo, hi) = (logs.iter().min().copied().unwrap_or(0), logs.iter().max().copied().unwrap_or(0));
    outln!(
        "built {} ({}): {}×{} at ({}, {}), ratio {:.3}..{:.3}{}; {} now has {} PERIs",
        args.name,
        front_file,
        r.width,
        r.height,
        r.x,
        r.y,
        ratio(lo),
        ratio(hi),
        if side.is_some() { ", with a side view" } else { "" },
        manifest_path.display(),
        manifest.peris.len()
    );
    Ok(ExitCode::SUCCESS)
}

fn anchors(face: &Face, args: &BuildArgs) -> Result<BTreeMap<String, [f32; 2]>, String> {
    let mut out = BTreeMap::new();
    if args.anchors.is_empty() {
        let r = args.rect;
        let (gx, gy) = (r.width as f32 * 0.5, r.height as f32 * 0.5);
        for &point in face.model.feature_points.keys() {
            if let Some([x, y]) = face.texture_point(point) {
                let inside = x >= r.x as f32 - gx
                    && x <= (r.x + r.width) as f32 + gx
                    && y >= r.y as f32 - gy
                    && y <= (r.y + r.height) as f32 + gy;
                if inside {
                    out.insert(point.to_string(), [x, y]);
                }
            }
        }
        if out.len() < 3 {
            return Err(format!(
                "only {} feature points lie near --rect {}; name three or more with --anchors",
                out.len(),
                args.rect
            ));
        }
    } else {
        for name in &args.anchors {
            let point = FeaturePoint::parse(name.trim())
                .ok_or_else(|| format!("--anchors: expected feature points such as 4.1, found '{name}'"))?;
            let at = face
                .texture_point(point)
                .ok_or_else(|| format!("--anchors: the face has no textured feature point {point}"))?;
            out.insert(point.to_string(), at);
        }
        if out.len() < 2 {
            return Err("--anchors: expected two or more feature points".into());
        }
    }
    Ok(out)
}
