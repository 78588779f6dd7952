//! Standard output and standard error, written through one fallible path: every report and
//! message of the command line goes through [`outln!`] (stdout) or [`errln!`] (stderr), never
//! `println!` / `eprintln!`, which panic when their stream fails.
//!
//! - **A closed stdout** (EPIPE: `ten eval ... | head`) is a quiet end of the report: no message,
//!   nothing more is written to stdout, and the exit status is that of the work (0 when it went
//!   through). A reader that stops reading has read all it wanted; with `set -o pipefail` a
//!   141 (SIGPIPE) would fail the script for it, and in `enhance` and `train`, whose products
//!   are files, the work was done. Report-only commands (`eval`, `bench`, `tune`, `devices`)
//!   stop at the first closed write; `enhance` and `train` go on and only stop reporting.
//! - **Any other stdout failure** (ENOSPC on `> /dev/full`, EIO) is an error naming `<stdout>`
//!   and exit 1; files already written stay as they are.
//! - **A failing stderr** drops the message: there is nowhere left to say it, and the exit status
//!   still tells.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// The name a stdout failure carries in its error message.
pub const STDOUT: &str = "<stdout>";

static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes one line to stdout. A closed pipe sets the closed state and returns its error (which
/// [`is_quiet_end`] recognises); after that every write is skipped and returns the same.
pub fn line(args: std::fmt::Arguments) -> ten::Result<()> {
    if CLOSED.load(Ordering::Relaxed) {
        return Err(broken_pipe());
    }
    let mut so = std::io::stdout().lock();
    match so.write_fmt(args).and_then(|()| so.write_all(b"\n")).and_then(|()| so.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            CLOSED.store(true, Ordering::Relaxed);
            Err(broken_pipe())
        }
        Err(e) => Err(ten::Error::io(STDOUT, e)),
    }
}

/// Writes one line to stderr; a failure drops it (see the module header).
pub fn err_line(args: std::fmt::Arguments) {
    let mut se = std::io::stderr().lock();
    let _ = se.write_fmt(args).and_then(|()| se.write_all(b"\n")).and_then(|()| se.flush());
}

fn broken_pipe() -> ten::Error {
    ten::Error::io(STDOUT, std::io::Error::from(std::io::ErrorKind::BrokenPipe))
}

/// True when `e` is the closed stdout of a report: the command ends quietly with the status of
/// its work.
pub fn is_quiet_end(e: &ten::Error) -> bool {
    CLOSED.load(Ordering::Relaxed)
        && matches!(e, ten::Error::Io { path, source } if path.as_os_str() == STDOUT && source.kind() == std::io::ErrorKind::BrokenPipe)
}

/// For commands whose products are files (`enhance`, `train`): a closed stdout only stops the
/// report, so its error is dropped; any other failure stays.
pub fn tolerate_closed(r: ten::Result<()>) -> ten::Result<()> {
    match r {
        Err(e) if is_quiet_end(&e) => Ok(()),
        other => other,
    }
}

/// `println!` through [`line`]: evaluates to `ten::Result<()>`.
macro_rules! outln {
    ($($t:tt)*) => { $crate::cli::out::line(format_args!($($t)*)) };
}

/// `eprintln!` through [`err_line`]: never fails, never panics.
macro_rules! errln {
    ($($t:tt)*) => { $crate::cli::out::err_line(format_args!($($t)*)) };
}
