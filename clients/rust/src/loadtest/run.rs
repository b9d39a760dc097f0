//! The run: every publisher paced at the script's rate, every receiver counting what comes,
//! and the report made from their tallies.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, RwLock};
use std::time::Duration;

use hdrhistogram::Histogram;
use tokio::time::{Instant, sleep_until};

use super::delivery::{Errors, Receipts, SendLog, Shared, Tally, may_stop, new_histogram, participant_name};
use super::lean::LeanSocket;
use super::script::Script;
use super::setup::{connect_all, create_rooms, delete_rooms};
use super::{LoadtestError, LoadtestOptions, LoadtestProgress, LoadtestReport, NodeReport, check_targets};
use crate::{Event, ViewMode};

/// Runs a load test (see the module). `progress` is updated as it goes.
pub async fn run(options: &LoadtestOptions, progress: Arc<LoadtestProgress>) -> Result<LoadtestReport, LoadtestError> {
    if options.urls.is_empty() {
        return Err(LoadtestError::Nothing("no server URL"));
    }
    options.spread.check(options.urls.len()).map_err(LoadtestError::Spread)?;
    check_targets(&options.urls, options.allow_remote).await?;
    if options.rooms == 0 || options.participants_per_room == 0 {
        return Err(LoadtestError::Nothing("expected at least one room with at least one participant"));
    }
    if options.frames.is_empty() {
        return Err(LoadtestError::Nothing("the file to publish has no frames"));
    }
    let rooms = create_rooms(options).await?;
    let shared = Arc::new(Shared {
        logs: (0..options.rooms)
            .map(|_| (0..options.participants_per_room).map(|_| Arc::new(RwLock::new(SendLog::default()))).collect())
            .collect(),
        finished: AtomicUsize::new(0),
        publishers: options.rooms * options.participants_per_room,
        drain_until: Mutex::new(None),
        errors: Errors { progress: progress.clone(), ..Errors::default() },
        viewer_share: match (options.view.mode, options.view.fps) {
            (ViewMode::Frame, Some(asked)) => (f64::from(asked) / options.fps.as_f64()).min(1.0),
            _ => 1.0,
        },
    });

    let (participants, viewers) = connect_all(options, &rooms, &progress).await?;

    let start = Instant::now() + Duration::from_millis(200);
    let end = start + options.duration;
    progress.publishing.store(true, Ordering::Relaxed);
    let script = Arc::new(Script::new(&options.frames, options.fps, options.duration)?);
    let mut tasks = tokio::task::JoinSet::new();
    let mut publishers_running = 0;
    // Receivers that never connected: what they should have received counts as dropped.
    let mut missing = Vec::new();
    // Per URL: participants and viewers sent there.
    let mut sent = vec![(0u64, 0u64); options.urls.len()];
    for (r, p, node, client) in participants {
        sent[node].0 += 1;
        match client {
            Ok(client) => {
                publishers_running += 1;
                let (shared, script) = (shared.clone(), script.clone());
                tasks.spawn(participant(client, r, p, node, shared, script, start, end, progress.clone()));
            }
            Err(e) => {
                shared.errors.push(format!("participant {} of room {r}: {e}", participant_name(p)));
                missing.push((r, Some(p), node));
            }
        }
    }
    // Publishers that never connected count as finished at once.
    shared.finished.fetch_add(shared.publishers - publishers_running, Ordering::AcqRel);
    for (r, node, client) in viewers {
        sent[node].1 += 1;
        match client {
            Ok(client) => {
                tasks.spawn(viewer(client, r, node, shared.clone(), end, progress.clone()));
            }
            Err(e) => {
                shared.errors.push(format!("a viewer of room {r}: {e}"));
                missing.push((r, None, node));
            }
        }
    }
    let mut tallies = Vec::new();
    while let Some(done) = tasks.join_next().await {
        match done {
            Ok(t) => tallies.push(t),
            Err(e) => shared.errors.push(format!("a client task failed: {e}")),
        }
    }
    let unreceived: Vec<(usize, u64)> =
        missing.iter().map(|&(r, own, node)| (node, shared.expected_for(r, own))).collect();
    delete_rooms(options, &rooms, &shared.errors).await;
    Ok(report(&tallies, &unreceived, &sent, options, &shared))
}

#[allow(clippy::too_many_arguments)]
async fn participant(
    mut client: LeanSocket,
    room: usize,
    index: usize,
    node: usize,
    shared: Arc<Shared>,
    script: Arc<Script>,
    start: Instant,
    end: Instant,
    progress: Arc<LoadtestProgress>,
) -> Tally {
    let who = format!("participant {} of room {room}", participant_name(index));
    let mut receipts = Receipts::new(who, room, &shared, &progress, false, node);
    if let Event::Room { .. } = &client.joined {
        receipts.event(&client.joined);
    }
    let fps = script.fps;
    let interval = Duration::from_secs_f64(f64::from(fps.denominator) / f64::from(fps.numerator.max(1)));
    let log = shared.logs[room][index].clone();
    let mut n: u32 = 0;
    let mut publishing = true;
    // One timer, moved on as it fires (not one per event: thousands of receivers share the wheel).
    let tick = sleep_until(start);
    tokio::pin!(tick);
    loop {
        let next_send = start + interval.mul_f64(f64::from(n));
        if publishing && next_send >= end {
            publishing = false;
            shared.finished.fetch_add(1, Ordering::AcqRel);
        }
        if !publishing && may_stop(&shared, &mut receipts.tally, room, Some(index)) {
            break;
        }
        tokio::select! {
            arrival = client.next_arrival() => match arrival {
                Some(arrival) => {
                    receipts.arrival(&arrival);
                    if arrival.is_closed() {
                        if publishing {
                            shared.finished.fetch_add(1, Ordering::AcqRel);
                        }
                        receipts.tally.expected = shared.expected_for(room, Some(index));
                        return receipts.tally;
                    }
                }
                None => break,
            },
            () = &mut tick => {
                if !publishing {
                    tick.as_mut().reset(Instant::now() + Duration::from_millis(50));
                } else {
                    log.write().unwrap_or_else(|e| e.into_inner()).push(Instant::now());
                    if let Err(e) = client.publish(&script, n).await {
                        shared.errors.push(format!("{}: {e}", receipts.who));
                        log.write().unwrap_or_else(|e| e.into_inner()).pop();
                        publishing = false;
                        shared.finished.fetch_add(1, Ordering::AcqRel);
                    }
                    n += 1;
                    tick.as_mut().reset(start + interval.mul_f64(f64::from(n)));
                }
            }
        }
    }
    receipts.tally.expected = shared.expected_for(room, Some(index));
    client.close().await;
    receipts.tally
}

async fn viewer(
    mut client: LeanSocket,
    room: usize,
    node: usize,
    shared: Arc<Shared>,
    end: Instant,
    progress: Arc<LoadtestProgress>,
) -> Tally {
    let mut receipts = Receipts::new(format!("a viewer of room {room}"), room, &shared, &progress, true, node);
    receipts.event(&client.joined);
    // One timer for the whole run: it first fires at the end of publishing, then every 50 ms.
    let check = sleep_until(end);
    tokio::pin!(check);
    loop {
        tokio::select! {
            arrival = client.next_arrival() => match arrival {
                Some(arrival) => {
                    receipts.arrival(&arrival);
                    if arrival.is_closed() {
                        break;
                    }
                }
                None => break,
            },
            () = &mut check => {
                if may_stop(&shared, &mut receipts.tally, room, None) {
                    break;
                }
                check.as_mut().reset(Instant::now() + Duration::from_millis(50));
            }
        }
    }
    receipts.tally.expected = shared.expected_for(room, None);
    client.close().await;
    receipts.tally
}

/// The report: the totals, and with several URLs each one's share. `unreceived` is (URL index,
/// frames) for each receiver that never joined; `sent` the participants and viewers sent to each URL.
fn report(
    tallies: &[Tally],
    unreceived: &[(usize, u64)],
    sent: &[(u64, u64)],
    options: &LoadtestOptions,
    shared: &Shared,
) -> LoadtestReport {
    let mut all = new_histogram();
    let (mut delivered, mut expected, mut viewer_bytes, mut viewers) = (0u64, 0u64, 0u64, 0u64);
    for t in tallies {
        let _ = all.add(&t.latency_us);
        delivered += t.delivered;
        expected += t.expected;
        if t.viewer {
            viewer_bytes += t.bytes;
            viewers += 1;
        }
    }
    expected += unreceived.iter().map(|&(_, frames)| frames).sum::<u64>();
    let secs = options.duration.as_secs_f64().max(1e-3);
    let errors = shared.errors.seen.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let nodes =
        if options.urls.len() > 1 { node_reports(tallies, unreceived, sent, &options.urls) } else { Vec::new() };
    LoadtestReport {
        p50_ms: quantile_ms(&all, 0.50),
        p95_ms: quantile_ms(&all, 0.95),
        p99_ms: quantile_ms(&all, 0.99),
        max_ms: max_ms(&all),
        delivered,
        expected,
        dropped: expected.saturating_sub(delivered),
        kbps_per_viewer: if viewers == 0 { 0.0 } else { viewer_bytes as f64 * 8.0 / 1000.0 / secs / viewers as f64 },
        errors,
        nodes,
    }
}

/// Each URL's share: its sockets, and its receivers' deliveries and latencies.
fn node_reports(
    tallies: &[Tally],
    unreceived: &[(usize, u64)],
    sent: &[(u64, u64)],
    urls: &[String],
) -> Vec<NodeReport> {
    urls.iter()
        .enumerate()
        .map(|(node, url)| {
            let mut latency = new_histogram();
            let (mut delivered, mut expected) = (0u64, 0u64);
            for t in tallies.iter().filter(|t| t.node == node) {
                let _ = latency.add(&t.latency_us);
                delivered += t.delivered;
                expected += t.expected;
            }
            let missing = unreceived.iter().filter(|&&(n, _)| n == node);
            expected += missing.clone().map(|&(_, frames)| frames).sum::<u64>();
            let (participants, viewers) = sent.get(node).copied().unwrap_or_default();
            NodeReport {
                url: url.clone(),
                participants,
                viewers,
                failed: missing.count() as u64,
                delivered,
                expected,
                dropped: expected.saturating_sub(delivered),
                p50_ms: quantile_ms(&latency, 0.50),
                p95_ms: quantile_ms(&latency, 0.95),
                p99_ms: quantile_ms(&latency, 0.99),
                max_ms: max_ms(&latency),
            }
        })
        .collect()
}

fn quantile_ms(latency: &Histogram<u64>, q: f64) -> f64 {
    if latency.is_empty() { 0.0 } else { latency.value_at_quantile(q) as f64 / 1000.0 }
}

fn max_ms(latency: &Histogram<u64>) -> f64 {
    if latency.is_empty() { 0.0 } else { latency.max() as f64 / 1000.0 }
}
