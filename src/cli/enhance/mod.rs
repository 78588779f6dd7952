//! `ten enhance`: one image to one file, or many images / directories into a directory
//! (`files`: a bad file is reported and skipped; the run ends with a summary and fails if any
//! file failed), or a raw frame stream (`raw`). Here: the arguments and the models they ask for.

mod files;
mod raw;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ten::imageio;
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
    /// model by name, run at the factor itself: x2, x3, x4, multi, x2-noisy, multi-noisy (a
    /// name that is not shipped is refused with the list).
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
    /// Mirror the inputs' folders under the output folder (`a/x.png` -> OUT/a/x.png) instead of
    /// writing every output straight into it; inputs whose outputs would share a name are
    /// refused before any work either way.
    #[arg(long)]
    keep_tree: bool,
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
    #[command(flatten)]
    tune: super::values::Tune,
    /// Convolution algorithm: auto (per layer, what `ten tune` measured on this adapter, else
    /// Winograd for C2 and direct elsewhere), direct, or winograd (every 3x3 and 5x5 layer).
    /// Outputs agree to within one 8-bit level (docs/kernels.md).
    #[arg(long, value_enum, env = "TEN_CONV", default_value_t = ten::ConvChoice::Auto)]
    conv: ten::ConvChoice,
    /// What shrinks the output of the model of the whole factor above to the asked size
    /// (`--scale 1.5` runs the x2 model, then this): lanczos (antialiased Lanczos-2, 0.03-0.8 dB
    /// above area on the validation sets) or area (OpenCV's INTER_AREA).
    #[arg(long, value_enum, default_value_t = ten::net::select::Downscale::Lanczos)]
    downscale: ten::net::select::Downscale,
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
        e => e,
    })
}

pub fn run(a: Args) -> Result<ExitCode> {
    let weights = match load_models(&a.weights, need_of(&a.geometry, first_frame(&a)), &a.model) {
        // `--method bicubic` runs no model: a factor no model serves (x1.5) is no reason to
        // refuse it. The runner still holds one (the shipped x2), which it never runs.
        Err(Error::Usage(_)) if a.method == Method::Bicubic && a.weights.is_none() => bicubic_only()?,
        r => r?,
    };
    // --model auto at a scale with no model for noisy frames: frames that measure noisy get
    // the photo-trained model, which sharpens their noise; the run says so.
    let unserved = a.weights.is_none() && a.model == ModelChoice::Auto && weights.noisy.is_none() && a.method.uses_network();
    if a.compare && a.method == Method::Bicubic {
        return Err(Error::Usage("--compare puts bicubic beside TEN; with --method bicubic there is nothing to compare".into()));
    }
    if let Some(spec) = a.raw {
        // A raw stream ends at once on SIGTERM/SIGINT, its temporary output removed.
        super::signals::install_immediate();
        return raw::run(&a, spec, weights, unserved);
    }
    // A batch stops cleanly on SIGTERM/SIGINT (a raw stream keeps the default: it ends at once).
    super::signals::install();
    files::run(&a, weights, unserved)
}

/// The models of a `--method bicubic` run with no `--weights`: the shipped x2 model, never run.
fn bicubic_only() -> Result<Models> {
    let main = Weights::shipped(2).ok_or_else(|| Error::Internal("no shipped x2 model".into()))??;
    Ok(Models {
        main,
        noisy: None,
        main_name: "none (bicubic)".into(),
        noisy_name: None,
        strategy: Default::default(),
        noisy_strategy: Default::default(),
    })
}

/// The warning for frames that measure noisy at a factor with no model for noisy frames.
fn unserved_warning(which: &str, need: Need) -> String {
    format!(
        "{which} noisy (noise sigma >= {} levels) and no model for noisy frames is shipped for {need} (shipped: {}): the photo-trained model sharpens their noise (photos textured all over also measure so); --method bicubic does not, `ten train --preset adapt` fits a model to the camera",
        ten::runner::NOISY_FROM,
        Weights::shipped_names().join(", ")
    )
}
