//! SIGTERM and SIGINT for batches and training (`ten::util::interrupt`): the first asks the work
//! to stop after the frame or step in flight (the command then exits 143 or 130), a second ends
//! the process at once, after the temporary files of unfinished writes were removed. Handled on
//! a thread of its own (signal-hook's iterator), so the handler itself only wakes it.

/// Installs the handling; a failure to install leaves the default (the process dies at once,
/// atomic writes keep every output whole) and says so.
pub fn install() {
    listen(|sig| {
        if ten::util::interrupt::requested().is_some() {
            crate::cli::out::err_line(format_args!("ten: second signal: stopped at once"));
            stop_now(sig);
        }
        ten::util::interrupt::request(sig);
        crate::cli::out::err_line(format_args!(
            "ten: {}: finishing what is in flight (a second signal stops at once)",
            if sig == signal_hook::consts::SIGINT { "SIGINT" } else { "SIGTERM" }
        ));
    });
}

/// For a raw stream, which has no "frame in flight" to finish: the first SIGTERM/SIGINT ends
/// the process at once, as the default would, but after the temporary file of its atomic
/// output was removed (`ten::util::atomic`), so a stopped stream leaves nothing behind.
pub fn install_immediate() {
    listen(|sig| stop_now(sig));
}

/// Ends the process for signal `sig` at once, after removing the temporary files of the atomic
/// writes in progress.
fn stop_now(sig: i32) -> ! {
    ten::util::atomic::remove_in_flight();
    std::process::exit(ten::util::interrupt::exit_code(sig).into());
}

/// Calls `on_signal` for each SIGTERM and SIGINT, on a thread of its own; says so when the
/// handling cannot be installed (the default stays: a signal ends ten at once).
fn listen(mut on_signal: impl FnMut(i32) + Send + 'static) {
    use signal_hook::consts::{SIGINT, SIGTERM};
    match signal_hook::iterator::Signals::new([SIGTERM, SIGINT]) {
        Ok(mut signals) => {
            std::thread::spawn(move || signals.forever().for_each(&mut on_signal));
        }
        Err(e) => crate::cli::out::err_line(format_args!("warning: cannot handle SIGTERM/SIGINT ({e}); a signal ends ten at once")),
    }
}

/// The exit status of a command whose work was stopped by a signal, if one was.
pub fn stopped() -> Option<std::process::ExitCode> {
    ten::util::interrupt::requested().map(|s| std::process::ExitCode::from(ten::util::interrupt::exit_code(s)))
}
