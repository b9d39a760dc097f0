//! Standard output for every command: a reader that goes away (`facecast fap inspect … | head`)
//! ends the program quietly, as it would a C tool, instead of the panic `println!` gives on a
//! closed pipe.

use std::fmt;
use std::io::{ErrorKind, Write};

/// Writes `args` and a line end to standard output; on a closed pipe exits 0, on any other write
/// error reports it and exits 2.
pub fn line(args: fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.write_all(b"\n")) {
        if e.kind() == ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("facecast: standard output: {e}");
        std::process::exit(2);
    }
}

/// `println!` for commands, through [`line`].
macro_rules! outln {
    () => {
        $crate::out::line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::out::line(format_args!($($arg)*))
    };
}
pub(crate) use outln;
