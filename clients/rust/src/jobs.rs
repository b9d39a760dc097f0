//! The two jobs of the CLI: publish a file's frames at their rate, and collect one stream.

use std::time::Duration;

use fap_codec::{FapFrame, FrameRate};
use tokio::time::Instant;

use crate::{
    ClientError, ErrorCode, Event, Image, ImageKind, ParticipantClient, StreamInfo, ViewMode, ViewSettings,
    ViewerClient,
};

/// How to publish.
#[derive(Clone, Debug)]
pub struct PublishOptions {
    /// The participant's name.
    pub name: String,
    /// The room's join token.
    pub token: String,
    /// The face model (the server's default if `None`).
    pub model: Option<String>,
    /// Pace (and declare) this rate instead of the file's; the frames keep their times.
    pub fps: Option<FrameRate>,
    /// Start again after the last frame, numbering on, until `max_loops` (or forever).
    pub looping: bool,
    /// With `looping`, stop after this many passes.
    pub max_loops: Option<u64>,
}

/// What a publish did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PublishReport {
    /// Frames sent.
    pub frames_sent: u64,
    /// Error messages the server sent back.
    pub errors: Vec<String>,
}

/// Joins `room` as a participant and sends `frames` paced at `fps` (or `options.fps`), the `i`-th
/// frame sent at start + `i` frame intervals. Looping passes keep numbers and times rising: pass
/// `k` adds `k` × (last number + 1) to the numbers and that many frames at `fps` to the times.
pub async fn publish(
    url: &str,
    room: &str,
    frames: &[FapFrame],
    fps: FrameRate,
    options: &PublishOptions,
) -> Result<PublishReport, ClientError> {
    let file_fps = fps;
    let fps = options.fps.unwrap_or(fps);
    let mut client =
        ParticipantClient::connect(url, room, &options.name, &options.token, options.model.as_deref(), fps).await?;
    let interval = Duration::from_secs_f64(f64::from(fps.denominator) / f64::from(fps.numerator.max(1)));
    let mut report = PublishReport::default();
    let Some(last) = frames.last() else {
        report.errors = client.close().await;
        return Ok(report);
    };
    let pass_frames = u64::from(last.number) + 1;
    // Frames keep the times the file gives them, so a pass lasts as long as the file says.
    let pass_us = file_fps.frame_time_us(pass_frames);
    let start = Instant::now();
    let mut pass = 0u64;
    let mut index = 0u64;
    'passes: loop {
        for frame in frames {
            tokio::time::sleep_until(start + interval.mul_f64(index as f64)).await;
            let mut f = *frame;
            let number = u64::from(frame.number) + pass * pass_frames;
            let Ok(number) = u32::try_from(number) else { break 'passes };
            f.number = number;
            f.time_us = frame.time_us + pass * pass_us;
            client.send_frame(&f).await?;
            report.frames_sent += 1;
            index += 1;
            while let Ok(Some(event)) = tokio::time::timeout(Duration::ZERO, client.next_event()).await {
                match event {
                    Event::Error { message, .. } => report.errors.push(message),
                    Event::Closed { code, reason } => {
                        return Err(ClientError::Closed { room: room.to_owned(), code, reason });
                    }
                    _ => {}
                }
            }
        }
        pass += 1;
        if !options.looping || options.max_loops.is_some_and(|m| pass >= m) {
            break;
        }
    }
    report.errors.extend(client.close().await);
    Ok(report)
}

/// How to view.
#[derive(Clone, Debug, Default)]
pub struct ViewOptions {
    /// The view token of a private room.
    pub token: Option<String>,
    /// The participant whose stream to collect (may be left out when the room has one stream).
    pub stream: Option<String>,
    /// Stop after this many frames.
    pub frames: Option<usize>,
    /// Give up waiting after this long with nothing to collect.
    pub timeout: Option<Duration>,
    /// The mode to watch in (`fap` by default). In `frame` mode `frames` counts images; in
    /// `texture` mode frames, and the view goes on until the first key image has come too.
    pub mode: ViewSettings,
}

/// One stream's frames, as a viewer received them.
#[derive(Clone, Debug, PartialEq)]
pub struct Viewed {
    /// The participant's name.
    pub name: String,
    /// The stream's frame rate.
    pub fps: FrameRate,
    /// The frames, in order.
    pub frames: Vec<FapFrame>,
    /// The stream's rendered images, in order (`texture` and `frame` modes).
    pub images: Vec<Image>,
}

fn pick(streams: &[StreamInfo], wanted: Option<&str>, room: &str) -> Result<Option<StreamInfo>, ClientError> {
    match wanted {
        Some(name) => Ok(streams.iter().find(|s| s.name == name).cloned()),
        None => match streams {
            [] => Ok(None),
            [one] => Ok(Some(one.clone())),
            many => Err(ClientError::Ambiguous {
                room: room.to_owned(),
                streams: many.iter().map(|s| s.name.clone()).collect(),
            }),
        },
    }
}

/// Watches `room` and collects one stream's frames until `frames` are in, its participant
/// leaves, or the socket closes.
pub async fn view(url: &str, room: &str, options: &ViewOptions) -> Result<Viewed, ClientError> {
    let mut viewer = ViewerClient::connect_with(url, room, options.token.as_deref(), &options.mode).await?;
    let counts_images = options.mode.mode == ViewMode::Frame;
    // A texture viewer's frames are of use with the texture they modulate: it also waits for the
    // first key image (the whole texture), which a renderer may send after a few frames.
    let needs_key = options.mode.mode == ViewMode::Texture;
    let Event::Room { streams, .. } = &viewer.joined else { unreachable!("connect returns the room event") };
    let mut chosen = pick(streams, options.stream.as_deref(), room)?;
    let mut viewed =
        Viewed { name: String::new(), fps: FrameRate::per_second(25), frames: Vec::new(), images: Vec::new() };
    let collected = |v: &Viewed| if counts_images { v.images.len() } else { v.frames.len() };
    let has_key = |v: &Viewed| v.images.iter().any(|i| i.kind == ImageKind::TextureKey);
    let wait = options.timeout.unwrap_or(Duration::MAX);
    loop {
        if options.frames.is_some_and(|n| collected(&viewed) >= n) && (!needs_key || has_key(&viewed)) {
            break;
        }
        let event = match tokio::time::timeout(wait, viewer.next_event()).await {
            Err(_) if collected(&viewed) == 0 => {
                return Err(ClientError::Closed {
                    room: room.to_owned(),
                    code: None,
                    reason: "nothing to collect before the timeout".into(),
                });
            }
            Err(_) | Ok(None) => break,
            Ok(Some(e)) => e,
        };
        match event {
            Event::Joined(info) if chosen.is_none() && options.stream.as_deref().is_none_or(|n| n == info.name) => {
                chosen = Some(info);
            }
            Event::Frame { stream, frame, fps, .. } if chosen.as_ref().is_some_and(|c| c.stream == stream) => {
                viewed.fps = fps;
                viewed.frames.push(frame);
            }
            Event::Image(image) if chosen.as_ref().is_some_and(|c| c.stream == image.stream) => {
                viewed.images.push(image);
            }
            Event::Error { code: code @ (ErrorCode::BadMode | ErrorCode::RenderUnavailable), message, .. } => {
                return Err(ClientError::Closed {
                    room: room.to_owned(),
                    code: None,
                    reason: format!("{code}: {message}"),
                });
            }
            Event::Left { stream, .. } if chosen.as_ref().is_some_and(|c| c.stream == stream) => break,
            Event::Closed { code, reason } => {
                if collected(&viewed) == 0 {
                    return Err(ClientError::Closed { room: room.to_owned(), code, reason });
                }
                break;
            }
            _ => {}
        }
    }
    viewed.name = chosen.map(|c| c.name).unwrap_or_default();
    viewer.close().await;
    Ok(viewed)
}
