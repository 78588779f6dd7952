//! `ten tune`: times every variant of every tunable kernel on this adapter for a frame size (and
//! with --train the training step's shapes), prints each shape's times with the pick marked,
//! and keeps the picks in the per-adapter cache that `--tune auto` reads.

use std::process::ExitCode;

use ten::tune::{self, Mode, Workload};
use ten::{AdapterChoice, Engine, Result};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output frame size WxH to tune the forward layers for, each side 1..=16384.
    #[arg(long, default_value = "640x512", value_parser = super::values::size)]
    size: (usize, usize),
    /// Also tune the training step's shapes (forward, input and weight gradients).
    #[arg(long)]
    train: bool,
    /// Training batch for --train, 1..=1024 (36x36 patches).
    #[arg(long, default_value_t = 64, value_parser = super::values::usize_in(1, 1024))]
    batch: usize,
    /// One JSON document instead of the table.
    #[arg(long)]
    json: bool,
    /// Adapter: substring of its name or its index in `ten devices`.
    #[arg(long)]
    adapter: Option<String>,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let engine = Engine::new(&AdapterChoice { name: a.adapter.clone() }, ten::kernels::all())?;
    errln!("ten: {}", engine.describe());
    let work = Workload { frame: Some(a.size), train: a.train.then_some((a.batch, 36)) };
    let o = tune::prepare(&engine, work, Mode::Force, None)?;
    for w in &o.warnings {
        errln!("{w}");
    }
    let timed = &o.entries[..o.timed];
    if a.json {
        let doc = serde_json::json!({
            "adapter": engine.describe(), "cache": o.cache, "seconds": o.seconds,
            "key": tune::cache_key(&engine), "entries": timed,
        });
        outln!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default())?;
        return Ok(ExitCode::SUCCESS);
    }
    for e in timed {
        let times: Vec<String> =
            e.times.iter().map(|(v, t)| format!("{v} {:.2}{}", t * 1e3, if *v == e.pick { "*" } else { "" })).collect();
        outln!("{:<28} {:<22} {:<12} {}", e.role, e.kernel.name(), e.shape.to_string(), times.join("  "))?;
    }
    outln!("times in ms (best of up to {} runs after a warm-up), * = pick; tuning took {:.1} s", ten::tune::RUNS, o.seconds)?;
    match &o.cache {
        Some(p) => outln!("cache: {}", p.display())?,
        None => outln!("cache: none (no $XDG_CACHE_HOME or $HOME)")?,
    }
    Ok(ExitCode::SUCCESS)
}
