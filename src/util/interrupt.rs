//! Preemption: a scheduler stops a task with SIGTERM (then SIGKILL after a grace period), a
//! user with Ctrl-C (SIGINT). The command line's signal thread calls [`request`] on the first
//! signal; the batch pipeline then takes no new input (the rest is reported interrupted) and
//! the training loop writes its checkpoint and returns, and the command exits with 128 + the
//! signal (143, 130). A second signal ends the process at once, after
//! `util::atomic::remove_in_flight` took the temporary files of unfinished atomic writes away, so no partial or temporary file is
//! left either way. Process-wide, as signals are.

use std::sync::atomic::{AtomicI32, Ordering};

static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// Asks every running batch and training loop of this process to stop after their current
/// frame or step, naming the signal (`exit_code` gives 128 + it).
pub fn request(signal: i32) {
    let _ = SIGNAL.compare_exchange(0, signal.max(1), Ordering::SeqCst, Ordering::SeqCst);
}

/// The signal a stop was requested with, if one was.
pub fn requested() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The exit status of a process stopped by `signal`: 128 + its number, as a shell reports one.
pub fn exit_code(signal: i32) -> u8 {
    (128 + signal.clamp(1, 127)) as u8
}
