//! `facecast bridge vmc`: the VMC protocol's blendshape messages (`face_capture::vmc`) published
//! to a room.

use std::process::ExitCode;

use clap::Args;
use face_capture::vmc::VmcReceiver;

use super::{Face, Kind, Outcome, Reading, RoomArgs, Source};

/// `bridge vmc --help`'s long description.
pub(crate) const LONG_ABOUT: &str = "\
Publish the faces a VMC protocol sender (VSeeFace, Warudo, iFacialMocap's bridge, …) sends over \
UDP to a room.

In the sender: turn on its VMC protocol sender (VSeeFace: General settings → OSC/VMC protocol → \
Send); IP: this machine's address; port: 39539 (the default here). --listen must be an address the \
sender reaches (the default, 0.0.0.0:39539, is every interface).

/VMC/Ext/Blend/Val sets a blendshape (ARKit's 52 names in either case style, or VRM's presets: \
vowels to FAP1, emotions to FAP2, blinks and looks to the ARKit shapes); /VMC/Ext/Blend/Apply \
publishes the face, at most --max-fps a second (latest wins); the Head and eye bones of \
/VMC/Ext/Bone/Pos turn the head and eyes. When no Apply comes the last face is held for 0.5 s, \
then eased to neutral over 0.5 s, then nothing is sent until faces come again. Datagrams that \
are not OSC or carry bad arguments are counted and dropped, with at most one line on stderr per \
kind every 5 s. Ctrl-C or SIGTERM leaves the room and prints a summary on stderr; a lost server \
connection exits with code 1.";

/// `facecast bridge vmc` arguments.
#[derive(Debug, Args)]
pub struct VmcArgs {
    /// The UDP address to receive the VMC messages on (port 0: any free port).
    #[arg(long, value_name = "HOST:PORT", default_value = "0.0.0.0:39539")]
    listen: String,
    #[command(flatten)]
    room: RoomArgs,
}

/// Runs the bridge.
pub fn run(args: VmcArgs) -> Result<ExitCode, String> {
    super::run_bridge(Vmc { rx: VmcReceiver::new(), ignored: 0 }, &args.listen, args.room)
}

const NOT_OSC: Kind = Kind { key: "not_osc", what: "datagrams that are not OSC dropped" };
const BAD_MESSAGE: Kind = Kind { key: "bad_message", what: "datagrams with a bad VMC message dropped" };
const UNKNOWN_NAME: Kind = Kind { key: "unknown_name", what: "datagrams naming unknown blendshapes (ignored names)" };

/// A VMC receiver.
#[derive(Debug)]
struct Vmc {
    rx: VmcReceiver,
    /// Messages whose address the receiver does not use.
    ignored: u64,
}

impl Source for Vmc {
    const SENDER: &'static str = "VMC";
    const NAME: &'static str = "vmc";
    const DROPS: &'static [Kind] = &[NOT_OSC, BAD_MESSAGE];
    const NOTICES: &'static [Kind] = &[UNKNOWN_NAME];

    fn read(&mut self, datagram: &[u8]) -> Reading {
        let mut update = match self.rx.datagram(datagram) {
            Ok(u) => u,
            Err(e) => {
                let kind = if e.address.is_empty() { NOT_OSC } else { BAD_MESSAGE };
                return Reading::of(Outcome::Dropped(kind, e.to_string()));
            }
        };
        self.ignored += update.ignored as u64;
        let notice = (!update.unknown_names.is_empty())
            .then(|| (UNKNOWN_NAME, format!("names neither ARKit's nor VRM's: {:?}", update.unknown_names)));
        let superseded = update.applied.len().saturating_sub(1) as u64;
        let outcome = match update.applied.pop() {
            Some(face) => Outcome::Face(Face::Vmc(face)),
            None => Outcome::Nothing,
        };
        Reading { notice, superseded, ..Reading::of(outcome) }
    }

    fn facts(&self) -> Vec<(&'static str, serde_json::Value)> {
        vec![("ignored_messages", self.ignored.into())]
    }
}
