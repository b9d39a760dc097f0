//! `facecast serve`.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use facecast_server::{Config, Faces, Server};

use crate::commands::face_arg;
use crate::out::outln;

/// `facecast serve` arguments.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The address to listen on (loopback by default; put a TLS proxy in front to serve a network).
    #[arg(long, value_name = "ADDR")]
    bind: Option<SocketAddr>,
    /// The face folder the server's default model is (default: the embedded face).
    #[arg(long, value_name = "DIR")]
    model: Option<PathBuf>,
    /// Another face model participants may choose (the `model` of their hello) and viewers see it
    /// drawn with, as NAME=DIR (a face folder); repeatable. NAME joins the configuration's models.
    #[arg(long = "face", value_name = "NAME=DIR", value_parser = parse_face)]
    faces: Vec<(String, PathBuf)>,
    /// Record every publish session as a .fcs stream file in DIR (made if absent), written at
    /// least every 500 ms; replays (POST /api/rooms/{room}/replay) read from DIR only.
    #[arg(long, value_name = "DIR")]
    record_dir: Option<PathBuf>,
    /// Do not open the public room 'demo' with its three built-in participants.
    #[arg(long)]
    no_demo: bool,
    /// Join a cluster of nodes over NATS (nats://HOST:PORT; repeatable, for failover): rooms,
    /// participants and viewers on any node (docs/cluster.md). Needs JetStream on the server.
    #[arg(long, value_name = "URL")]
    nats: Vec<String>,
    /// This node's name in the cluster (letters, digits, '-', '_'; default: node-XXXXXXXX); with
    /// --nats or the configuration file's cluster.
    #[arg(long, value_name = "NAME")]
    node: Option<String>,
    /// The threads that run sockets and rooms (default: one per core). Nodes that share a
    /// machine may each take a share of its cores (docs/cluster.md).
    #[arg(long, value_name = "N")]
    threads: Option<std::num::NonZeroUsize>,
    /// A JSON configuration file: bind, demo, allowed_origins, admin_token, models, record_dir,
    /// limits, cluster (docs/protocol.md and docs/cluster.md list the fields). Command-line
    /// options override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

fn parse_face(text: &str) -> Result<(String, PathBuf), String> {
    let (name, dir) = text.split_once('=').ok_or_else(|| format!("expected NAME=DIR, found '{text}'"))?;
    if !facecast_protocol::is_valid_name(name) {
        return Err(format!("model name '{name}': expected 1 to 64 ASCII letters, digits, '-', '_' or '.'"));
    }
    Ok((name.to_owned(), PathBuf::from(dir)))
}

/// Runs the server until SIGINT or SIGTERM.
pub fn run(args: ServeArgs) -> Result<ExitCode, String> {
    let mut config = match &args.config {
        Some(path) => Config::from_file(path).map_err(|e| format!("{}: {e}", path.display()))?,
        None => Config::default(),
    };
    if let Some(bind) = args.bind {
        config.bind = bind;
    }
    if let Some(dir) = args.record_dir {
        std::fs::create_dir_all(&dir)
            .map_err(|e| format!("{}: cannot create the record folder: {e}", dir.display()))?;
        config.record_dir = Some(dir);
    }
    if args.no_demo {
        config.demo = false;
    }
    if !args.nats.is_empty() || args.node.is_some() {
        let cluster = config.cluster.get_or_insert_with(facecast_server::ClusterConfig::default);
        if !args.nats.is_empty() {
            cluster.nats = args.nats;
        }
        if let Some(node) = args.node {
            cluster.node = Some(node);
        }
        config.check().map_err(|e| format!("--nats/--node: {e}"))?;
    }
    // The face is loaded now, so that a bad folder stops the server before it listens; it is the
    // default model (the first of `models`), which the texture and frame viewer modes draw with.
    let face = face_arg::load_face(args.model.as_deref())?;
    let mut faces = config.models.first().map_or_else(Faces::none, |name| Faces::single(name.clone(), face));
    for (name, dir) in &args.faces {
        if config.models.first() == Some(name) {
            return Err(format!("--face {name}={}: '{name}' is the default model; use --model DIR", dir.display()));
        }
        faces.insert(name.clone(), face_arg::load_face(Some(dir)).map_err(|e| format!("--face {name}: {e}"))?);
        if !config.models.contains(name) {
            config.models.push(name.clone());
        }
    }
    for name in config.models.iter().filter(|n| faces.get(n).is_none()) {
        eprintln!("warning: model '{name}' has no face (--face {name}=DIR): its streams relay, but are not drawn");
    }
    let face_label = match &args.model {
        Some(dir) => dir.display().to_string(),
        None => face_arg::embedded_label(),
    };
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let _ = tracing_subscriber::fmt().with_writer(std::io::stderr).with_ansi(ansi).with_target(false).try_init();
    let record_dir = config.record_dir.clone();
    let nats = config.cluster.as_ref().map(|c| c.nats.join(","));
    let runtime = super::runtime_with(args.threads)?;
    runtime.block_on(async move {
        let server = Server::bind_with_faces(config, faces).await.map_err(|e| e.to_string())?;
        let addr = server.local_addr();
        outln!("facecast serving on http://{addr}/ (face: {face_label})");
        if let Some(cluster) = server.cluster() {
            outln!("node '{}' of the cluster at {}", cluster.node(), nats.as_deref().unwrap_or("?"));
        }
        if let Some(dir) = &record_dir {
            outln!("recording publish sessions in {}", dir.display());
        }
        if let Some(token) = server.demo_token() {
            outln!("room 'demo' is open; its join token is {}", token.expose());
            outln!(
                "watch it at http://{addr}/rooms/demo, join it at http://{addr}/studio?room=demo&token={}",
                token.expose()
            );
        }
        server.run(stop_signal()).await.map_err(|e| format!("http://{addr}/: {e}"))?;
        outln!("facecast stopped");
        Ok(ExitCode::SUCCESS)
    })
}

/// SIGINT (Ctrl-C) or, on Unix, SIGTERM.
async fn stop_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
