//! `ten enhance`: one image to one file, or many images / directories into a directory. A bad
//! file is reported and skipped; the run ends with a summary and fails if any file failed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ten::batch::{self, Job, Status};
use ten::imageio::{self, LoadLimits, Range};
use ten::io::shard::Shard;
use ten::net::select::{select, ModelChoice, Models, Need};
use ten::render::Colormap;
use ten::runner::Method;
use ten::stream::{RawSpec, StreamRange};
use ten::{Device, Error, Result, Weights};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Low-resolution images (PNG, TIFF, JPEG; 8/16-bit gray, RGB, RGBA) or directories of them.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output file (one input) or directory (several inputs or a directory; created if missing).
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    geometry: super::geometry::Geometry,
    /// Weights file (.safetensors) from `ten train`, `ten init-weights` or `ten convert`
    /// (default: the model shipped for the factor, built into the binary); a per-scale model
    /// serves its own factor, a multi-scale one its range.
    #[arg(short, long)]
    weights: Option<PathBuf>,
    /// Which shipped model: auto (per frame, the model for noisy frames where the frame measures
    /// noisy and one is shipped for the factor, else the photo-trained one), clean (the
    /// photo-trained model for the factor), noisy (trained with sensor noise), or one shipped
    /// model by name: x2, x3, x4, x2-noisy, multi-noisy (a name that is not shipped is refused
    /// with the list).
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<ModelChoice>())]
    model: ModelChoice,
    /// Run the network as the paper states it: zero padding at the image's edge, no
    /// edge-continuing border and no flat-input correction, for weights trained elsewhere
    /// (`ten convert`) that should give what their trainers saw (docs/usage.md).
    #[arg(long)]
    paper_exact: bool,
    /// What upscales: ten (bicubic, then the network), ten-x8 (the network's self-ensemble over
    /// the eight flips and transposes of each frame, averaged: +0.06 to +0.10 dB on the validation
    /// photos for eight times the work) or bicubic alone (the baseline, through the same pipeline and writers).
    #[arg(long, value_enum, default_value_t = Method::Ten)]
    method: Method,
    /// Where to run: auto (GPU if found, else CPU), gpu, cpu (the reference loops).
    #[arg(long, value_enum, default_value_t = Device::Auto)]
    device: Device,
    /// Adapter to use: a substring of its name or its index in `ten devices` (default:
    /// WGPU_ADAPTER_NAME, else the high-performance adapter). For a batch, several: `0,1` (one
    /// engine and compute thread each; the same one twice is two devices on one adapter) or `all`.
    #[arg(long)]
    adapter: Option<String>,
    /// 16-bit value mapping: auto stretches the frame's min..max to 0..1 and back (for --raw
    /// streams: a running min..max that widens at once and narrows by 5 % of the gap per frame,
    /// so it does not flicker); full is v/65535; fixed:LO:HI maps LO..HI counts to 0..1 (--raw
    /// only).
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<StreamRange>())]
    range: StreamRange,
    /// Read a raw frame stream instead of image files: frames of WxH:gray8 or WxH:gray16le back
    /// to back (the one input: `-` for stdin, or a file), written back to back in the same
    /// format at s times the size to -o (`-` for stdout, or a file written atomically).
    #[arg(long, value_name = "WxH:FMT", value_parser = |s: &str| s.parse::<RawSpec>())]
    raw: Option<RawSpec>,
    /// Refuse images with more pixels than this (checked from the header, before decoding);
    /// 1..=10^12.
    #[arg(long, default_value_t = 100_000_000, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000_000))]
    max_pixels: u64,
    /// Device memory for one tile's activations, MiB, 1..=1048576 (larger images are tiled; a
    /// budget below the smallest tile is refused with the size it needs).
    #[arg(long, default_value_t = ten::runner::DEFAULT_BUDGET_MIB, value_parser = clap::value_parser!(u64).range(1..=1_048_576))]
    memory_budget: u64,
    /// Replace existing output files.
    #[arg(long)]
    overwrite: bool,
    /// Leave inputs whose output already exists alone (counted as skipped): re-running an
    /// interrupted batch does only what is missing.
    #[arg(long, conflicts_with = "overwrite")]
    skip_existing: bool,
    /// Process only shard INDEX of COUNT (0-based), or `auto` (from a Slurm job array's
    /// SLURM_ARRAY_TASK_* or a Kubernetes Indexed Job's JOB_COMPLETION_INDEX with `auto/COUNT` or
    /// TEN_SHARD_COUNT). An input belongs to shard fnv1a64(its path relative to its folder) %
    /// COUNT, so adding inputs never moves the others (docs/cluster.md).
    #[arg(long, value_name = "INDEX/COUNT|auto|auto/COUNT")]
    shard: Option<String>,
    /// Append one JSON line per written output to this file: input and output paths and hashes,
    /// model and its hash, scale, device, milliseconds (docs/cluster.md).
    #[arg(long, value_name = "FILE.jsonl")]
    manifest: Option<PathBuf>,
    /// Also write OUT_STEM.compare.png: bicubic | TEN side by side, labelled.
    #[arg(long)]
    compare: bool,
    /// Also write OUT_STEM.<map>.png, a false-colour rendering of the result for viewing.
    #[arg(long, value_enum)]
    colormap: Option<Colormap>,
    /// Frames that may wait between the load, compute and save stages (they run on separate
    /// threads so decoding and encoding overlap the network).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=64))]
    queue: u64,
    /// Loader and saver threads, LOAD:SAVE, each 1..=64 (default from the core count: 1:1 on 2
    /// cores, 1:6 on 8, 2:13 on 16); results keep input order.
    #[arg(long, value_name = "LOAD:SAVE", value_parser = ten::batch::parse_jobs)]
    jobs: Option<(usize, usize)>,
    /// PNG encoder effort for PNG outputs: fast (the default; about 8 ms per 640x512 16-bit
    /// frame here), balanced or best (smaller files, several times the encode time; see
    /// docs/performance.md). The pixels are the same.
    #[arg(long, value_enum, default_value_t = imageio::PngLevel::Fast)]
    png: imageio::PngLevel,
    /// Print one JSON document on stdout: per file its status, size, seconds, device index and
    /// (with --model auto) model; then the summary.
    #[arg(long)]
    json: bool,
    /// No per-file lines and no progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// Kernel tuning: auto (the per-adapter cache, timing what it lacks), off (the built-in
    /// rules), force (time everything again). Default from $TEN_TUNE, else auto.
    #[arg(long, value_enum, env = "TEN_TUNE", default_value_t = ten::tune::Mode::Auto)]
    tune: ten::tune::Mode,
    /// Convolution algorithm: auto (per layer, what `ten tune` measured on this adapter, else
    /// Winograd for C2 and direct elsewhere), direct, or winograd (every 3x3 and 5x5 layer).
    /// Outputs agree to within one 8-bit level (docs/kernels.md).
    #[arg(long, value_enum, env = "TEN_CONV", default_value_t = ten::ConvChoice::Auto)]
    conv: ten::ConvChoice,
}

/// Expands directories (sorted, image extensions only) and keeps files as given; with each
/// input, the path its shard is decided by (relative to its directory, or as given).
pub fn collect_inputs(inputs: &[PathBuf]) -> Result<Vec<(PathBuf, PathBuf)>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            for f in imageio::image_files(p)? {
                let rel = f.strip_prefix(p).map(Path::to_path_buf).unwrap_or_else(|_| f.clone());
                out.push((f, rel));
            }
        } else {
            out.push((p.clone(), p.clone()));
        }
    }
    Ok(out)
}

/// `--shard`: the shard, its share of the inputs and how many there were.
struct Share {
    shard: Shard,
    inputs: usize,
    of: usize,
}

/// What the model must serve: the factor of `--scale`, or for an output size the factor it gives
/// the first frame of `first` = (width, height) (the larger of its x and y factors; one model
/// serves the whole run), else output sizes at large.
fn need_of(g: &super::geometry::Geometry, first: Option<(usize, usize)>) -> Need {
    match g.need() {
        Need::Sizes => first
            .and_then(|(w, h)| {
                let (ow, oh) = g.target().out_size(w, h);
                ten::Factor::new((ow as f64 / w as f64).max(oh as f64 / h as f64)).ok()
            })
            .map_or(Need::Sizes, Need::Factor),
        n => n,
    }
}

/// The size of the run's first frame: a raw stream's frame size, else the first input (a
/// file, or the first image of a folder) whose header reads.
fn first_frame(a: &Args) -> Option<(usize, usize)> {
    if let Some(spec) = a.raw {
        return Some((spec.w, spec.h));
    }
    a.inputs
        .iter()
        .flat_map(|p| if p.is_dir() { imageio::image_files(p).unwrap_or_default() } else { vec![p.clone()] })
        .find_map(|f| image::image_dimensions(f).ok())
        .map(|(w, h)| (w as usize, h as usize))
}

/// The models of `--weights` or `--model` for `need` (`ten::net::select`), its errors in the
/// flags' terms.
pub fn load_models(path: &Option<PathBuf>, need: Need, model: &ModelChoice) -> Result<Models> {
    if path.is_some() && *model == ModelChoice::Noisy {
        return Err(Error::Usage(
            "--model noisy runs the shipped model for noisy frames, --weights another model: give one of them".into(),
        ));
    }
    select(path.as_deref(), need, model).map_err(|e| match e {
        Error::Usage(m) if *model == ModelChoice::Noisy => {
            Error::Usage(format!("--model noisy: {m}; use --model clean, or adapt one to the camera with `ten train --preset adapt`"))
        }
        Error::Usage(m) if path.is_none() && matches!(model, ModelChoice::Auto | ModelChoice::Clean) => Error::Usage(format!(
            "no --weights given and {m}; `--method bicubic` upscales without a model, `ten train` makes one, --model names a shipped one"
        )),
        Error::Weights { path, reason } => Error::Weights { path, reason: reason.replace("not x", "but --scale is ") },
        e => e,
    })
}

pub fn run(a: Args) -> Result<ExitCode> {
    let target = a.geometry.target();
    let weights = load_models(&a.weights, need_of(&a.geometry, first_frame(&a)), &a.model)?;
    // --model auto at a scale with no model for noisy frames: frames that measure noisy get
    // the photo-trained model, which sharpens their noise; the run says so.
    let unserved = a.weights.is_none() && a.model == ModelChoice::Auto && weights.noisy.is_none() && a.method.uses_network();
    if a.compare && a.method == Method::Bicubic {
        return Err(Error::Usage("--compare puts bicubic beside TEN; with --method bicubic there is nothing to compare".into()));
    }
    if let Some(spec) = a.raw {
        return run_stream(&a, spec, weights, unserved);
    }
    // A batch stops cleanly on SIGTERM/SIGINT (a raw stream keeps the default: it ends at once).
    super::signals::install();
    let range = match a.range {
        StreamRange::Full => Range::Full,
        StreamRange::Running => Range::Auto,
        StreamRange::Fixed { .. } => return Err(Error::Usage("--range fixed:LO:HI applies to --raw streams only".into())),
    };
    let stdin = a.inputs.len() == 1 && a.inputs[0].as_os_str() == "-";
    let keyed = if stdin { vec![(a.inputs[0].clone(), a.inputs[0].clone())] } else { collect_inputs(&a.inputs)? };
    let of = keyed.len();
    let shard = a.shard.as_deref().map(|spec| Shard::parse(spec, |k| std::env::var(k).ok())).transpose()?;
    let files: Vec<PathBuf> = keyed.into_iter().filter(|(_, rel)| shard.is_none_or(|s| s.takes(rel))).map(|(f, _)| f).collect();
    let share = shard.map(|shard| Share { shard, inputs: files.len(), of });
    if a.manifest.is_some() && (stdin || a.output.as_os_str() == "-") {
        return Err(Error::Usage("--manifest records files: not with - (standard input or output)".into()));
    }
    let manifest = a.manifest.as_deref().map(ten::io::manifest::Manifest::open).transpose()?;
    let to_stdout = a.output.as_os_str() == "-";
    let single = stdin || (files.len() == 1 && a.inputs.len() == 1 && !a.inputs[0].is_dir() && !a.output.is_dir());
    if single && !to_stdout {
        // A one-file run names its output: an extension ten cannot write is a usage error, found
        // before any work.
        imageio::format_for(&a.output).map_err(|e| Error::Usage(format!("-o {e}")))?;
    }
    if to_stdout && (!single || a.json) {
        return Err(Error::Usage("-o - (standard output) takes exactly one input and no --json".into()));
    }
    if !single {
        std::fs::create_dir_all(&a.output).map_err(|e| Error::io(&a.output, e))?;
    }
    // One runner per adapter of --adapter (`0,1`, `all`): frames go to whichever is free.
    let runners = super::runners(a.device, &a.adapter, &weights, a.memory_budget << 20)?
        .into_iter()
        .map(|r| super::finish_runner(r, target, a.paper_exact, a.conv))
        .collect::<Result<Vec<_>>>()?;
    if a.method.uses_network() {
        // Tuned for the first input's size (the nearest tuned size serves the others).
        let (w, h) =
            files.iter().find_map(|f| image::image_dimensions(f).ok()).map_or((640, 512), |(w, h)| target.out_size(w as usize, h as usize));
        for r in &runners {
            super::report_tune(r.tune(a.tune, w, h)?, a.quiet);
        }
    }
    let jobs: Vec<Job> = files
        .iter()
        .map(|f| {
            let output = if single {
                a.output.clone()
            } else {
                let ext = f
                    .extension()
                    .and_then(|e| e.to_str())
                    .filter(|e| imageio::EXTS.contains(&e.to_ascii_lowercase().as_str()))
                    .unwrap_or("png");
                a.output.join(Path::new(f.file_stem().unwrap_or_default()).with_extension(ext))
            };
            Job { input: f.clone(), output }
        })
        .collect();
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    let threads = a.jobs.unwrap_or_else(|| batch::default_jobs(cores));
    let opts = batch::Options {
        limits: LoadLimits { max_pixels: a.max_pixels },
        range,
        overwrite: a.overwrite,
        skip_existing: a.skip_existing,
        compare: a.compare,
        colormap: a.colormap,
        depth: a.queue as usize,
        loaders: threads.0,
        savers: threads.1,
        png: a.png,
    };
    let bar = (!a.quiet && jobs.len() > 1 && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let b = indicatif::ProgressBar::new(jobs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images {per_sec} eta {eta} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let (quiet, json, several) = (a.quiet, a.json, runners.len() > 1);
    let mut records = Vec::new();
    let mut failed = Vec::new();
    let method = a.method;
    // With --model auto each frame's measured noise picks its model: each file's record names
    // it, and the summary says how many of the written frames went to the model for noisy
    // frames (or, at a scale without one, how many measured noisy). Counted as outcomes come
    // in, so that a frame whose write failed is not counted.
    let (mut noisy_frames, mut without_model) = (0usize, 0usize);
    let auto = method.uses_network() && runners.first().is_some_and(|r| r.has_noisy());
    let compute = runners
        .iter()
        .map(|r| {
            move |p: &ten::Plane| {
                let noisy = r.chooses_noisy(p, method);
                let plane = r.upscale_by(p, method, noisy)?;
                let measured_noisy = unserved && ten::runner::measures_noisy(p, ten::runner::NOISY_FROM);
                Ok(batch::Enhanced { plane, model: auto.then_some(if noisy { "noisy" } else { "clean" }), measured_noisy })
            }
        })
        .collect();
    // For the manifest: the models' names and hashes, each device's description.
    let model_names = ModelNames::new(&weights);
    let describe: Vec<String> = runners.iter().map(|r| r.describe()).collect();
    let mut manifest_error = None;
    let stats = batch::run_on(compute, &jobs, &opts, |o| {
        let say = |m: String| match &bar {
            Some(b) => b.println(m),
            None => errln!("{m}"),
        };
        let (input, output) = (o.job.input.display().to_string(), o.job.output.display().to_string());
        records.push(match &o.status {
            Status::Done { width, height, compute_seconds, device, model, measured_noisy } => {
                noisy_frames += usize::from(*model == Some("noisy"));
                without_model += usize::from(*measured_noisy);
                if let Some(m) = &manifest {
                    let entry = manifest_entry(&o.job, *model, &model_names, *compute_seconds, &describe[*device], target);
                    if let Err(e) = entry.and_then(|r| m.append(&r)) {
                        say(format!("error: {e}"));
                        manifest_error.get_or_insert(e);
                    }
                }
                if !quiet && !json {
                    let on = if several { format!(", device {device}") } else { String::new() };
                    let by = model.map(|m| format!(", {m} model")).unwrap_or_default();
                    say(format!("ok {input} -> {output} ({width}x{height}, {compute_seconds:.2} s{on}{by})"));
                }
                let mut r = serde_json::json!({"input": input, "output": output, "status": "ok", "width": width, "height": height,
                                               "seconds": compute_seconds, "device": device});
                if let Some(m) = model {
                    r["model"] = (*m).into();
                }
                r
            }
            Status::Skipped => serde_json::json!({"input": input, "output": output, "status": "skipped"}),
            Status::Interrupted => serde_json::json!({"input": input, "output": output, "status": "interrupted"}),
            Status::Failed(e) => {
                say(format!("error: {e}"));
                failed.push(o.job.input.clone());
                serde_json::json!({"input": input, "status": "failed", "error": e.to_string()})
            }
        });
        if let Some(b) = &bar {
            b.inc(1);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let secs = stats.wall.as_secs_f64();
    if a.json {
        let doc = serde_json::json!({
            "files": records,
            "summary": {"done": stats.done, "failed": stats.failed, "skipped": stats.skipped, "interrupted": stats.interrupted, "seconds": secs,
                        "images_per_second": stats.frames_per_second(), "gpu_idle_share": stats.gpu_idle_share(),
                        "compute_seconds": stats.compute.as_secs_f64(), "load_seconds": stats.load.as_secs_f64(),
                        "save_seconds": stats.save.as_secs_f64(),
                        "noisy_model_frames": noisy_frames,
                        "shard": share.as_ref().map(|s| serde_json::json!({"index": s.shard.index, "count": s.shard.count,
                                 "source": s.shard.source.name(), "inputs": s.inputs, "of": s.of})),
                        "noisy_frames_without_model": without_model,
                        "device": runners.first().map(|r| r.describe()),
                        "devices": runners.iter().zip(&stats.devices).map(|(r, d)| serde_json::json!({
                            "device": r.describe(), "frames": d.frames, "compute_seconds": d.compute.as_secs_f64(),
                            "images_per_second": d.frames as f64 / secs.max(1e-9)})).collect::<Vec<_>>()},
        });
        // The images are written: a closed stdout only cuts the report short (see cli::out).
        super::out::tolerate_closed(outln!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default()))?;
    }
    if jobs.len() > 1 || stats.skipped > 0 {
        errln!(
            "summary: {} done, {} failed, {} skipped in {secs:.1} s ({:.2} images/s; compute busy {:.1} s, idle {:.0}% of the run)",
            stats.done,
            stats.failed,
            stats.skipped,
            stats.frames_per_second(),
            stats.compute.as_secs_f64(),
            100.0 * stats.gpu_idle_share()
        );
        if runners.len() > 1 {
            for (i, (r, d)) in runners.iter().zip(&stats.devices).enumerate() {
                errln!(
                    "device {i}: {} frames ({:.2} images/s, compute busy {:.1} s) on {}",
                    d.frames,
                    d.frames as f64 / secs.max(1e-9),
                    d.compute.as_secs_f64(),
                    r.describe()
                );
            }
        }
        for f in &failed {
            errln!("failed file: {}", f.display());
        }
    }
    if auto && stats.done > 0 && !a.quiet && !a.json {
        errln!(
            "model: the model for noisy frames took {noisy_frames} of {} frames (measured noise sigma >= {} levels; --model clean|noisy forces one)",
            stats.done,
            ten::runner::NOISY_FROM
        );
    }
    if without_model > 0 && !a.quiet && !a.json {
        errln!("warning: {}", unserved_warning(&format!("{without_model} of {} frames measure", stats.done), a.geometry.need()));
    }
    if let Some(e) = manifest_error {
        return Err(e);
    }
    if let Some(code) = super::signals::stopped() {
        errln!(
            "stopped by a signal: {} done, {} not started (rerun with --skip-existing to finish); nothing partial was written",
            stats.done,
            stats.interrupted
        );
        return Ok(code);
    }
    Ok(if stats.failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// The names and hashes of the models a run may use, for its manifest lines.
struct ModelNames {
    clean: (String, String),
    noisy: Option<(String, String)>,
}

impl ModelNames {
    fn new(m: &Models) -> ModelNames {
        let hash = ten::io::manifest::model_hash;
        ModelNames {
            clean: (m.main_name.clone(), hash(&m.main)),
            noisy: m.noisy.as_ref().zip(m.noisy_name.as_ref()).map(|(n, name)| (format!("{name} for noisy frames"), hash(n))),
        }
    }
}

/// One manifest line for a written output (docs/cluster.md).
fn manifest_entry(
    job: &Job,
    label: Option<&str>,
    models: &ModelNames,
    seconds: f64,
    device: &str,
    target: ten::Target,
) -> Result<serde_json::Value> {
    let file_hash = ten::io::manifest::file_hash;
    let (name, hash) = match (label, &models.noisy) {
        (Some("noisy"), Some(n)) => n,
        _ => &models.clean,
    };
    Ok(serde_json::json!({
        "input": job.input.display().to_string(), "input_hash": file_hash(&job.input)?,
        "output": job.output.display().to_string(), "output_hash": file_hash(&job.output)?,
        "model": name, "model_hash": hash, "scale": target_json(target), "device": device, "ms": seconds * 1e3,
    }))
}

/// The target as the manifest records it: a whole factor as a number (as it always was), any
/// other factor as a float, an output size as text.
fn target_json(t: ten::Target) -> serde_json::Value {
    match t {
        ten::Target::Factor(f) => f.integer().map_or_else(|| f.value().into(), |s| s.into()),
        other => other.to_string().into(),
    }
}

/// The warning for frames that measure noisy at a factor with no model for noisy frames.
fn unserved_warning(which: &str, need: Need) -> String {
    format!(
        "{which} noisy (noise sigma >= {} levels) and no model for noisy frames is shipped for {need} (shipped: {}): the photo-trained model sharpens their noise (photos textured all over also measure so); --method bicubic does not, `ten train --preset adapt` fits a model to the camera",
        ten::runner::NOISY_FROM,
        Weights::shipped_names().join(", ")
    )
}

/// `--raw`: one stream in, one stream out (see `ten::stream`).
fn run_stream(a: &Args, spec: RawSpec, weights: Models, unserved: bool) -> Result<ExitCode> {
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
    let runner = super::finish_runner(
        super::runner(a.device, &a.adapter, &weights, a.memory_budget << 20)?,
        a.geometry.target(),
        a.paper_exact,
        a.conv,
    )?;
    if !a.quiet {
        errln!("ten: {}", runner.describe());
    }
    let (ow, oh) =
        runner.target().checked_out_size(spec.w, spec.h).map_err(|e| Error::Usage(format!("--raw {}x{}: {e}", spec.w, spec.h)))?;
    if a.method.uses_network() {
        super::report_tune(runner.tune(a.tune, ow, oh)?, a.quiet);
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
        // A temporary file beside the output, renamed over it only when the whole stream went
        // through: a failed stream leaves nothing.
        let dir = a.output.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
        let tmp = tempfile::Builder::new().suffix(".tmp").tempfile_in(dir).map_err(|e| Error::io(dir, e))?;
        let file = tmp.reopen().map_err(|e| Error::io(tmp.path(), e))?;
        let stats = ten::stream::run(&source, input, file, opts, up)?;
        let kept = if a.overwrite { tmp.persist(&a.output) } else { tmp.persist_noclobber(&a.output) };
        kept.map_err(|e| Error::io(&a.output, e.error))?;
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
