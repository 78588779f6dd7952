//! The `ten` binary: parses the command line (clap derive) and hands it to `cli::run`; prints the
//! error chain on one line and exits non-zero on failure.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Mesa's Vulkan loader layers print "XDG_RUNTIME_DIR is invalid or not set" on headless
    // machines; ten never opens a window, so any writable directory will do. Set before any
    // thread exists.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        // A reader that closed the report's pipe ends the command quietly (see cli::out).
        Err(e) if cli::out::is_quiet_end(&e) => ExitCode::SUCCESS,
        Err(e) => {
            let mut msg = format!("error: {e}");
            let mut src = std::error::Error::source(&e);
            while let Some(s) = src {
                let t = s.to_string();
                if !msg.contains(&t) {
                    msg.push_str(&format!(": {t}"));
                }
                src = s.source();
            }
            cli::out::err_line(format_args!("{msg}"));
            ExitCode::from(e.exit_code())
        }
    }
}
