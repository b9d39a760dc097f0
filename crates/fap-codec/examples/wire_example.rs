//! Prints the packets of the worked example in docs/wire-format.md.
use fap_codec::wire::{WireEncoder, WireOptions};
use fap_codec::{FapFrame, FrameRate};

fn main() {
    let fps = FrameRate::per_second(25);
    let mut enc = WireEncoder::new(fps, WireOptions::default()).unwrap();
    let mut a = FapFrame::default();
    a.set(3, 120);
    a.set(6, -40);
    a.set(7, -40);
    let mut b = a;
    b.number = 1;
    b.time_us = 40_000;
    b.set(3, 124);
    b.set(6, -44);
    b.set(7, -44);
    for f in [a, b] {
        let p = enc.encode(&f).unwrap();
        println!("{}", p.iter().map(|x| format!("{x:02x}")).collect::<Vec<_>>().join(" "));
    }
}
