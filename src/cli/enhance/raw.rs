//! `ten enhance --raw`: one stream of raw frames in, one out (`ten::stream`), written atomically
//! to a file or straight to standard output.

use std::process::ExitCode;

use ten::net::select::Models;
use ten::stream::RawSpec;
use ten::{Error, Result};

use super::{unserved_warning, Args};

/// `--raw`: one stream in, one stream out.
pub(super) fn run(a: &Args, spec: RawSpec, weights: Models, unserved: bool) -> Result<ExitCode> {
    if a.inputs.len() != 1 || a.inputs[0].is_dir() {
        return Err(Error::Usage("--raw takes exactly one input: `-` (standard input) or a raw file".into()));
    }
    if a.compare || a.colormap.is_some() || a.json || a.shard.is_some() || a.skip_existing || a.manifest.is_some() {
        return Err(Error::Usage("--raw streams take none of --compare, --colormap, --json, --shard, --skip-existing, --manifest".into()));
    }
    let source = if a.inputs[0].as_os_str() == "-" { "standard input".to_string() } else { a.inputs[0].display().to_string() };
    let input: Box<dyn std::io::Read + Send> = if a.inputs[0].as_os_str() == "-" {
        Box::new(std::io::stdin())
    } else {
        Box::new(std::fs::File::open(&a.inputs[0]).map_err(|e| Error::io(&a.inputs[0], e))?)
    };
    let to_stdout = a.output.as_os_str() == "-";
    if !to_stdout {
        ten::atomic::refuse_existing(&a.output, a.overwrite)?;
    }
    let runner = crate::cli::finish_runner(
        crate::cli::runner(a.device, &a.adapter, &weights, a.memory_budget << 20)?,
        a.geometry.target(),
        a.paper_exact,
        a.conv,
        a.downscale,
    )?;
    if !a.quiet {
        errln!("ten: {}", runner.describe());
    }
    let (ow, oh) =
        runner.target().checked_out_size(spec.w, spec.h).map_err(|e| Error::Usage(format!("--raw {}x{}: {e}", spec.w, spec.h)))?;
    if a.method.uses_network() {
        crate::cli::report_tune(runner.tune(a.tune.mode, ow, oh)?, a.quiet);
    }
    let method = a.method;
    let opts = ten::stream::StreamOptions { spec, range: a.range, out: runner.out_size(spec.w, spec.h), depth: a.queue as usize };
    // One camera, one noise level: with --model auto the first frame's measured noise picks the
    // model for the whole stream, so that the output never switches models between frames.
    let first = std::sync::OnceLock::new();
    let quiet = a.quiet;
    let up = |p: &ten::Plane| {
        let noisy = *first.get_or_init(|| {
            if unserved && !quiet && ten::runner::measures_noisy(p, ten::runner::NOISY_FROM) {
                errln!("warning: {}", unserved_warning("the first frame measures", a.geometry.need()));
            }
            runner.chooses_noisy(p, method)
        });
        runner.upscale_by(p, method, noisy)
    };
    let t0 = std::time::Instant::now();
    let stats = if to_stdout {
        ten::stream::run(&source, input, std::io::stdout(), opts, up)?
    } else {
        // Written atomically (`ten::atomic`, as image outputs are): renamed over the output only
        // when the whole stream went through, removed on a stop by signal; a failed stream
        // leaves nothing.
        let file = ten::atomic::AtomicFile::create(&a.output, a.overwrite)?;
        let stats = ten::stream::run(&source, input, file.handle()?, opts, up)?;
        file.commit(a.overwrite)?;
        stats
    };
    if !a.quiet && runner.has_noisy() && method.uses_network() {
        let which = if first.get() == Some(&true) { "the model for noisy frames" } else { "the photo-trained model" };
        errln!("model: {which} for every frame (--model auto, decided on the first frame's noise)");
    }
    if !a.quiet {
        let secs = t0.elapsed().as_secs_f64();
        errln!(
            "summary: {} frames {}x{} -> {}x{} in {secs:.1} s ({:.2} frames/s)",
            stats.frames,
            spec.w,
            spec.h,
            ow,
            oh,
            stats.frames as f64 / secs.max(1e-9)
        );
    }
    Ok(ExitCode::SUCCESS)
}
