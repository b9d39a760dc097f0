//! `facecast loadtest`: arguments, the open-file limit, the progress bar and the report; the
//! test itself is `facecast_client::loadtest`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use clap::Args;
use facecast_client::loadtest::{self, LoadtestOptions, LoadtestProgress, Spread};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::commands::fap::load;
use crate::out::outln;

/// `facecast loadtest` arguments.
#[derive(Debug, Args)]
pub struct LoadtestArgs {
    /// The server, as http://HOST:PORT (loopback only unless --allow-remote). Give it once per node
    /// to load a cluster (where a room made on one node exists on all): the rooms are made and
    /// deleted through the first, and the participants and viewers spread over them by --spread.
    #[arg(long, value_name = "URL", required = true)]
    url: Vec<String>,
    /// With several --url, which one each participant and viewer connects to. round-robin (the
    /// default): in each room, participant i goes to URL (room + i) mod N and viewer j to
    /// (room + participants + j) mod N, so that each meeting, and each room's viewers, spread over
    /// every node. Or ROLE=NODES[,ROLE=NODES], ROLE participants or viewers, NODES all or URL
    /// indices joined by + (0 is the first --url; round-robin over those the same way): e.g.
    /// participants=0,viewers=1, or participants=0 (publishers on the first node, viewers over
    /// all). A role not named is all.
    #[arg(long, value_name = "SPREAD", default_value = "round-robin", value_parser = parse_spread)]
    spread: Spread,
    /// Rooms to create.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    rooms: u32,
    /// View-only watchers in each room.
    #[arg(long, default_value_t = 0)]
    viewers_per_room: u32,
    /// The FAP file every participant publishes, looping (.fap, .fba, .fcs or a Live Link CSV take).
    #[arg(long, value_name = "FILE")]
    publish: PathBuf,
    /// How long participants publish: 30s, 500ms, 2m, or plain seconds. The whole run is bounded:
    /// at most 120 s to connect, this, and 5 s for the last frames to arrive.
    #[arg(long, value_parser = parse_duration)]
    duration: Duration,
    /// Participants in each room; each publishes FILE and receives the others.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    participants_per_room: u32,
    /// How viewers watch: fap (the streams; each frame is a delivery), texture (the streams and the
    /// composed textures' changed rectangles; timed by the packets) or frame (frames rendered by the
    /// server; each image is a delivery of the frame it shows, and frames beyond --fps are skipped
    /// by design, so expected counts only --fps of them).
    #[arg(long, value_enum, default_value_t = super::view::ModeArg::Fap)]
    mode: super::view::ModeArg,
    /// frame mode: the images' side, pixels.
    #[arg(long, value_name = "PX")]
    size: Option<u32>,
    /// frame mode: the most images a second per stream (default: the stream's rate).
    #[arg(long, value_name = "N")]
    fps: Option<u32>,
    /// texture and frame modes: the image format.
    #[arg(long, value_enum)]
    format: Option<super::view::FormatArg>,
    /// How much of each packet a receiver decodes before it counts the delivery: headers (its frame
    /// number and time, a fraction of a full decode, so that the load generator does not need more
    /// CPU than the server it loads) or frames (every FAP, as a viewer that draws the face).
    #[arg(long, value_enum, default_value_t = DecodeArg::Headers)]
    decode: DecodeArg,
    /// Print the report as JSON (p50_ms, p95_ms, p99_ms, max_ms, delivered, expected, dropped,
    /// kbps_per_viewer, errors; with several --url also nodes, each URL's url, participants,
    /// viewers, failed, delivered, expected, dropped, p50_ms, p95_ms, p99_ms, max_ms). Exit 0 when
    /// nothing was dropped and nothing went wrong, 1 otherwise.
    #[arg(long)]
    json: bool,
    /// Allow a server that is not on this machine's loopback.
    #[arg(long)]
    allow_remote: bool,
    /// The server's admin token, if creating rooms needs one.
    #[arg(long, value_name = "TOKEN")]
    admin_token: Option<String>,
}

/// `--decode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum DecodeArg {
    Headers,
    Frames,
}

fn parse_spread(text: &str) -> Result<Spread, String> {
    text.parse().map_err(|e: loadtest::SpreadError| e.to_string())
}

fn parse_duration(text: &str) -> Result<Duration, String> {
    let t = text.trim();
    let (number, scale) = if let Some(n) = t.strip_suffix("ms") {
        (n, 0.001)
    } else if let Some(n) = t.strip_suffix('s') {
        (n, 1.0)
    } else if let Some(n) = t.strip_suffix('m') {
        (n, 60.0)
    } else {
        (t, 1.0)
    };
    let secs = number.trim().parse::<f64>().ok().map(|n| n * scale).filter(|s| s.is_finite() && *s > 0.0);
    match secs {
        Some(s) if s <= 24.0 * 3600.0 => Ok(Duration::from_secs_f64(s)),
        _ => Err(format!("expected a duration like 30s, 500ms or 2m (at most 24 h), found '{text}'")),
    }
}

/// Runs the load test; exit 0 when it ran (the figures say how well), 1 when frames were
/// dropped or errors happened.
pub fn run(args: LoadtestArgs) -> Result<ExitCode, String> {
    args.spread.check(args.url.len()).map_err(|e| format!("--spread {e}"))?;
    let loaded = load::load(&args.publish)?;
    // Every socket is a file descriptor; the usual soft limit of 1024 would stop a test of a few
    // hundred viewers, so take the hard limit. Failing to is not fatal for a small test.
    let limit = loadtest::raise_open_file_limit();
    let options = LoadtestOptions {
        urls: args.url.clone(),
        spread: args.spread.clone(),
        rooms: args.rooms as usize,
        viewers_per_room: args.viewers_per_room as usize,
        participants_per_room: args.participants_per_room as usize,
        frames: loaded.frames,
        fps: loaded.header.fps,
        duration: args.duration,
        allow_remote: args.allow_remote,
        admin_token: args.admin_token,
        view: super::view::view_mode(args.mode, args.size, args.fps, args.format),
        reading: match args.decode {
            DecodeArg::Headers => loadtest::Reading::Headers,
            DecodeArg::Frames => loadtest::Reading::Frames,
        },
    };
    let sockets = u64::from(args.rooms) * u64::from(args.viewers_per_room + args.participants_per_room);
    match limit {
        Ok(n) if n < sockets + 64 => {
            eprintln!("warning: the open-file limit is {n}, below the {sockets} sockets wanted")
        }
        Err(e) => eprintln!("warning: cannot raise the open-file limit: {e}"),
        Ok(_) => {}
    }
    let progress = Arc::new(LoadtestProgress::default());
    let bar = progress_bar(sockets, args.duration);
    let watcher = spawn_progress(bar.clone(), progress.clone(), sockets, args.duration);
    let runtime = super::runtime()?;
    let result = runtime.block_on(loadtest::run(&options, progress.clone()));
    bar.finish_and_clear();
    drop(watcher);
    // With one URL its errors say which server; with several, each error names its URL.
    let report = result.map_err(|e| match args.url.as_slice() {
        [url] => format!("{url}: {e}"),
        _ => e.to_string(),
    })?;
    if args.json {
        let json = serde_json::to_string_pretty(&report).map_err(|e| format!("cannot write the report: {e}"))?;
        outln!("{json}");
    } else {
        outln!(
            "latency p50 {:.2} ms, p95 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            report.p50_ms,
            report.p95_ms,
            report.p99_ms,
            report.max_ms
        );
        outln!("delivered {} of {} frames ({} dropped)", report.delivered, report.expected, report.dropped);
        outln!("{:.2} kbit/s per viewer", report.kbps_per_viewer);
        for (i, n) in report.nodes.iter().enumerate() {
            outln!(
                "url {i} {}: {} participants, {} viewers ({} failed); delivered {} of {}, p99 {:.2} ms",
                n.url,
                n.participants,
                n.viewers,
                n.failed,
                n.delivered,
                n.expected,
                n.p99_ms
            );
        }
        for e in &report.errors {
            outln!("error: {e}");
        }
    }
    Ok(if report.dropped == 0 && report.errors.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn progress_bar(sockets: u64, duration: Duration) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(sockets), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(format!("connecting (then {} s of publishing)", duration.as_secs_f64()));
    bar
}

/// Updates the bar from the counters, a few times a second, until dropped.
fn spawn_progress(
    bar: ProgressBar,
    progress: Arc<LoadtestProgress>,
    sockets: u64,
    duration: Duration,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut publishing_since = None;
        while !bar.is_finished() {
            let publishing = progress.publishing.load(Ordering::Relaxed);
            if publishing && publishing_since.is_none() {
                publishing_since = Some(Instant::now());
                bar.set_length(duration.as_millis().max(1) as u64);
            }
            match publishing_since {
                None => bar.set_position(progress.connected.load(Ordering::Relaxed).min(sockets)),
                Some(t) => {
                    bar.set_position((t.elapsed().as_millis() as u64).min(duration.as_millis() as u64));
                    bar.set_message(format!(
                        "publishing: {} frames delivered, {} errors",
                        progress.delivered.load(Ordering::Relaxed),
                        progress.errors.load(Ordering::Relaxed)
                    ));
                }
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration("30s"), Ok(Duration::from_secs(30)));
        assert_eq!(parse_duration("500ms"), Ok(Duration::from_millis(500)));
        assert_eq!(parse_duration("2m"), Ok(Duration::from_secs(120)));
        assert_eq!(parse_duration("2"), Ok(Duration::from_secs(2)));
        assert!(parse_duration("-1s").is_err());
        assert!(parse_duration("soon").is_err());
    }

    #[test]
    fn spread_arguments() {
        use clap::Parser;
        #[derive(Debug, Parser)]
        struct Cli {
            #[command(flatten)]
            args: LoadtestArgs,
        }
        let base = ["facecast", "--publish", "f.fap", "--duration", "1s"];
        let parse = |extra: &[&str]| Cli::try_parse_from(base.iter().chain(extra)).map(|c| c.args);
        let one = parse(&["--url", "http://a:1"]).unwrap();
        assert_eq!((one.url, one.spread), (vec!["http://a:1".to_owned()], Spread::default()));
        let two =
            parse(&["--url", "http://a:1", "--url", "http://b:2", "--spread", "participants=0,viewers=1"]).unwrap();
        assert_eq!(two.url, ["http://a:1", "http://b:2"]);
        assert_eq!(two.spread.to_string(), "participants=0,viewers=1");
        let e = parse(&["--url", "http://a:1", "--spread", "viewers=x"]).unwrap_err().to_string();
        assert!(e.contains("invalid value 'viewers=x' for '--spread <SPREAD>'"), "{e}");
        assert!(e.contains("expected all or URL indices joined by +"), "{e}");
        assert!(parse(&[]).unwrap_err().to_string().contains("--url <URL>"));
    }
}
