//! enhance_folder: the library used as an integrator would, without the `ten` command line. One
//! `Engine` is built for the adapter and handed to a `Runner` with the shipped model of the
//! scale; a folder of frames (8- or 16-bit; 16-bit frames come back 16-bit) goes through the
//! batch pipeline (decode, network, encode on their own threads), each outcome is reported as it
//! arrives, a bad frame is reported and skipped, and the exit status says whether all went
//! through.
//!
//! `cargo run --release --example enhance_folder -- IN_DIR OUT_DIR [SCALE]` (default x2; needs a
//! Vulkan or Metal adapter: lavapipe is enough). OUT_DIR gets one PNG per input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ten::batch::{self, Job, Status};
use ten::imageio::{LoadLimits, PngLevel, Range};
use ten::runner::{Method, Runner, DEFAULT_BUDGET_MIB};
use ten::{AdapterChoice, Engine, Weights};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 || args.len() > 3 {
        eprintln!("usage: enhance_folder IN_DIR OUT_DIR [SCALE]");
        return ExitCode::from(2);
    }
    match run(Path::new(&args[0]), Path::new(&args[1]), args.get(2).map(String::as_str).unwrap_or("2")) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Enhances every image of `input` into `output`; Ok(false) when some frame failed.
fn run(input: &Path, output: &Path, scale: &str) -> ten::Result<bool> {
    let scale: u32 = scale.parse().map_err(|_| ten::Error::Usage(format!("scale {scale:?} is not a whole number")))?;
    let model = Weights::shipped(scale).ok_or_else(|| ten::Error::Usage(format!("no shipped model for x{scale}")))??;
    // One engine for the adapter (built once: its pipelines compile here), passed to the runner.
    let engine = Engine::new(&AdapterChoice::default(), ten::kernels::all())?;
    eprintln!("adapter: {}", engine.describe());
    let runner = Runner::on(Box::new(engine), model, DEFAULT_BUDGET_MIB << 20)?;
    std::fs::create_dir_all(output).map_err(|e| ten::Error::io(output, e))?;
    let jobs: Vec<Job> = ten::imageio::image_files(input)?
        .into_iter()
        .map(|f| {
            let name = f.file_stem().map(PathBuf::from).unwrap_or_default().with_extension("png");
            Job { output: output.join(name), input: f }
        })
        .collect();
    let (loaders, savers) = batch::default_jobs(std::thread::available_parallelism().map_or(2, |n| n.get()));
    let options = batch::Options {
        limits: LoadLimits::default(),
        range: Range::Auto,
        overwrite: false,
        skip_existing: false,
        compare: false,
        colormap: None,
        depth: 2,
        loaders,
        savers,
        png: PngLevel::Fast,
    };
    let total = jobs.len();
    let mut done = 0;
    let stats = batch::run(
        |p| runner.upscale(p, Method::Ten),
        &jobs,
        &options,
        |o| {
            done += 1;
            match &o.status {
                Status::Done { width, height, .. } => {
                    eprintln!("[{done}/{total}] {} -> {} ({width}x{height})", o.job.input.display(), o.job.output.display())
                }
                Status::Skipped => eprintln!("[{done}/{total}] {} skipped", o.job.input.display()),
                Status::Interrupted => eprintln!("[{done}/{total}] {} not started (stopped)", o.job.input.display()),
                Status::Failed(e) => eprintln!("[{done}/{total}] failed: {e}"),
            }
        },
    )?;
    eprintln!("{} done, {} failed in {:.1} s", stats.done, stats.failed, stats.wall.as_secs_f64());
    Ok(stats.failed == 0)
}
