//! SIGTERM and SIGINT for batches and training (`ten::util::interrupt`): the first asks the work
//! to stop after the frame or step in flight (the command then exits 143 or 130), a second ends
//! the process at once, after the temporary files of unfinished writes were removed. Handled on
//! a thread of its own (signal-hook's iterator), so the handler itself only wakes it.

/// Installs the handling; a failure to install leaves the default (the process dies at once,
/// atomic writes keep every output whole) and says so.
pub fn install() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    match signal_hook::iterator::Signals::new([SIGTERM, SIGINT]) {
        Ok(mut signals) => {
            std::thread::spawn(move || {
                for sig in signals.forever() {
                    if ten::util::interrupt::requested().is_some() {
                        ten::util::atomic::remove_in_flight();
                        crate::cli::out::err_line(format_args!("ten: second signal: stopped at once"));
                        std::process::exit(ten::util::interrupt::exit_code(sig).into());
                    }
                    ten::util::interrupt::request(sig);
                    crate::cli::out::err_line(format_args!(
                        "ten: {}: finishing what is in flight (a second signal stops at once)",
                        if sig == SIGINT { "SIGINT" } else { "SIGTERM" }
                    ));
                }
            });
        }
        Err(e) => crate::cli::out::err_line(format_args!("warning: cannot handle SIGTERM/SIGINT ({e}); a signal ends ten at once")),
    }
}

/// The exit status of a command whose work was stopped by a signal, if one was.
pub fn stopped() -> Option<std::process::ExitCode> {
    ten::util::interrupt::requested().map(|s| std::process::ExitCode::from(ten::util::interrupt::exit_code(s)))
}
