//! `facecast bridge livelink`: Live Link Face's UDP packets (`face_capture::livelink::packet`)
//! published to a room.

use std::process::ExitCode;

use clap::Args;
use face_capture::livelink::packet::{self, PacketError};

use super::{Face, Kind, Outcome, Reading, RoomArgs, Source};

/// `bridge livelink --help`'s long description.
pub(crate) const LONG_ABOUT: &str = "\
Publish the faces Live Link Face (iPhone, ARKit) sends over UDP to a room.

In Live Link Face: Settings → Live Link → Add Target: this machine's IP address and the port \
(11111 by default). The phone and this machine must be on the same network, and --listen must be \
an address the phone reaches (the default, 0.0.0.0:11111, is every interface).

Each packet's 52 blendshapes and head and eye rotations become one frame by face-capture's \
measured ARKit table, published as it comes, at most --max-fps a second (latest wins). When the \
face is lost (no packet, or a no-face packet) the last face is held for 0.5 s, then eased to \
neutral over 0.5 s, then nothing is sent until the face is back. Packets of another subject than \
--subject (default: the first subject seen) and datagrams that are not version-6 packets are \
counted and dropped, with at most one line on stderr per kind every 5 s. Ctrl-C or SIGTERM \
leaves the room and prints a summary on stderr; a lost server connection exits with code 1.";

/// `facecast bridge livelink` arguments.
#[derive(Debug, Args)]
pub struct LiveLinkArgs {
    /// The UDP address to receive the phone's packets on (port 0: any free port).
    #[arg(long, value_name = "HOST:PORT", default_value = "0.0.0.0:11111")]
    listen: String,
    /// Publish only this subject's packets (the app's Subject Name, iPhone unless changed).
    /// Without it the first subject seen is locked in; other subjects are counted and dropped.
    #[arg(long)]
    subject: Option<String>,
    #[command(flatten)]
    room: RoomArgs,
}

/// Runs the bridge.
pub fn run(args: LiveLinkArgs) -> Result<ExitCode, String> {
    let source = LiveLink { given: args.subject.is_some(), subject: args.subject };
    super::run_bridge(source, &args.listen, args.room)
}

const SHORT: Kind = Kind { key: "short", what: "short datagrams dropped" };
const VERSION: Kind = Kind { key: "other_version", what: "datagrams of another version (or not Live Link) dropped" };
const MALFORMED: Kind = Kind { key: "malformed", what: "malformed packets dropped" };
const OTHER_SUBJECT: Kind = Kind { key: "other_subject", what: "packets of another subject dropped" };

/// Live Link Face's packets, one subject's.
#[derive(Debug)]
struct LiveLink {
    subject: Option<String>,
    /// Whether `--subject` named it (else it is the first one seen).
    given: bool,
}

fn kind_of(datagram: &[u8], error: &PacketError) -> Kind {
    match datagram.first() {
        Some(&v) if v != packet::VERSION => VERSION,
        // Cut short: a field runs past the end, or fewer values than the count says.
        _ if error.message.contains("datagram's end") || error.offset == datagram.len() => SHORT,
        _ => MALFORMED,
    }
}

impl Source for LiveLink {
    const SENDER: &'static str = "Live Link Face";
    const NAME: &'static str = "livelink";
    const DROPS: &'static [Kind] = &[SHORT, VERSION, MALFORMED, OTHER_SUBJECT];
    const NOTICES: &'static [Kind] = &[];

    fn read(&mut self, datagram: &[u8]) -> Reading {
        let packet = match packet::parse(datagram) {
            Ok(p) => p,
            Err(e) => return Reading::of(Outcome::Dropped(kind_of(datagram, &e), e.to_string())),
        };
        let mut announce = None;
        match &self.subject {
            Some(subject) if *subject != packet.subject => {
                let why = if self.given { "--subject" } else { "the first subject seen; --subject chooses" };
                let detail = format!(
                    "subject {:?} (device {:?}), following {subject:?} ({why})",
                    packet.subject, packet.device_id
                );
                return Reading::of(Outcome::Dropped(OTHER_SUBJECT, detail));
            }
            Some(_) => {}
            None => {
                announce = Some(format!(
                    "following subject {:?} (device {:?}); other subjects are dropped (--subject chooses)",
                    packet.subject, packet.device_id
                ));
                self.subject = Some(packet.subject.clone());
            }
        }
        let outcome = match packet.pose() {
            Some(pose) => Outcome::Face(Face::Arkit(*pose)),
            None => Outcome::NoFace,
        };
        Reading { announce, ..Reading::of(outcome) }
    }

    fn facts(&self) -> Vec<(&'static str, serde_json::Value)> {
        vec![("subject", self.subject.clone().into())]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use face_capture::ArkitPose;
    use face_capture::livelink::packet::{LiveLinkFrame, LiveLinkPacket};
    use fap_codec::FrameRate;

    fn packet(subject: &str, pose: Option<ArkitPose>) -> Vec<u8> {
        packet::encode(&LiveLinkPacket {
            device_id: "dev".into(),
            subject: subject.into(),
            frame: Some(LiveLinkFrame { number: 1, subframe: 0.0, rate: FrameRate::per_second(60), pose }),
        })
    }

    #[test]
    fn the_first_subject_is_locked_in_and_bad_datagrams_have_kinds() {
        let mut source = LiveLink { subject: None, given: false };
        let first = source.read(&packet("iPhone", Some(ArkitPose::NEUTRAL)));
        assert!(matches!(first.outcome, Outcome::Face(_)) && first.announce.is_some());
        assert!(matches!(source.read(&packet("iPhone", None)).outcome, Outcome::NoFace));
        let kind = |r: Reading| match r.outcome {
            Outcome::Dropped(kind, _) => kind.key,
            _ => "used",
        };
        assert_eq!(kind(source.read(&packet("iPad", None))), "other_subject");
        let good = packet("iPhone", Some(ArkitPose::NEUTRAL));
        assert_eq!(kind(source.read(&good[..good.len() - 3])), "short");
        assert_eq!(kind(source.read(&[])), "short");
        assert_eq!(kind(source.read(b"hello")), "other_version");
        let mut nan = good.clone();
        let at = nan.len() - 4;
        nan[at..].copy_from_slice(&f32::NAN.to_be_bytes());
        assert_eq!(kind(source.read(&nan)), "malformed");
    }
}
