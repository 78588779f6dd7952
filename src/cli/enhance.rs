//! `ten enhance`: one image to one file, or many images / directories into a directory. A bad
//! file is reported and skipped; the run ends with a summary and fails if any file failed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ten::imageio::{self, LoadLimits, Range};
use ten::{AdapterChoice, Device, Error, Result, Runner, Weights};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Low-resolution images (PNG, TIFF, JPEG; 8/16-bit gray, RGB, RGBA) or directories of them.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output file (one input) or directory (several inputs or a directory; created if missing).
    #[arg(short, long)]
    output: PathBuf,
    /// Upscaling factor; must match the weights.
    #[arg(short, long, default_value_t = 2)]
    scale: u32,
    /// Weights file (.safetensors) from `ten train` or `ten init-weights` (default: the model
    /// shipped for --scale, built into the binary).
    #[arg(short, long)]
    weights: Option<PathBuf>,
    /// Where to run: auto (GPU if found, else CPU), gpu, cpu (the reference loops).
    #[arg(long, value_enum, default_value_t = Device::Auto)]
    device: Device,
    /// Adapter to use: a substring of its name or its index in `ten devices`
    /// (default: WGPU_ADAPTER_NAME, else the high-performance adapter).
    #[arg(long)]
    adapter: Option<String>,
    /// 16-bit value mapping: auto stretches the frame's min..max to 0..1 and back; full is v/65535.
    #[arg(long, value_enum, default_value_t = Range::Auto)]
    range: Range,
    /// Refuse images with more pixels than this (checked from the header, before decoding).
    #[arg(long, default_value_t = 100_000_000)]
    max_pixels: u64,
    /// Device memory for one tile's activations, MiB (larger images are tiled).
    #[arg(long, default_value_t = 512)]
    memory_budget: u64,
    /// Replace existing output files.
    #[arg(long)]
    overwrite: bool,
    /// No per-file lines.
    #[arg(short, long)]
    quiet: bool,
}

const EXTS: [&str; 5] = ["png", "tif", "tiff", "jpg", "jpeg"];

fn is_image(p: &Path) -> bool {
    p.extension().and_then(|e| e.to_str()).is_some_and(|e| EXTS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Expands directories (sorted, image extensions only) and keeps files as given.
pub fn collect_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| Error::io(p, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && is_image(f))
                .collect();
            v.sort();
            if v.is_empty() {
                return Err(Error::Usage(format!("{}: no PNG, TIFF or JPEG files in this directory", p.display())));
            }
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// The weights of `--weights`, else the shipped model for the scale; the scales must agree.
pub fn load_weights(path: &Option<PathBuf>, scale: u32) -> Result<Weights> {
    let w = match path {
        Some(p) => Weights::load(p)?,
        None => Weights::shipped(scale).ok_or_else(|| {
            Error::Usage(format!(
                "no --weights given and no model for x{scale} is shipped (shipped: {:?}); write one with `ten train` or `ten init-weights`",
                Weights::shipped_scales()
            ))
        })??,
    };
    if w.scale != scale {
        let p = path.clone().unwrap_or_default();
        return Err(Error::weights(p, format!("model is for x{}, but --scale is {scale}", w.scale)));
    }
    Ok(w)
}

pub fn run(a: Args) -> Result<ExitCode> {
    let weights = load_weights(&a.weights, a.scale)?;
    let files = collect_inputs(&a.inputs)?;
    let single = files.len() == 1 && a.inputs.len() == 1 && !a.inputs[0].is_dir() && !a.output.is_dir();
    if !single {
        std::fs::create_dir_all(&a.output).map_err(|e| Error::io(&a.output, e))?;
    }
    let runner = Runner::new(a.device, &AdapterChoice { name: a.adapter.clone() }, weights, a.memory_budget << 20)?;
    eprintln!("ten: {}", runner.describe());
    let limits = LoadLimits { max_pixels: a.max_pixels };
    let s = a.scale as usize;
    let (mut done, mut failed) = (0usize, Vec::new());
    for f in &files {
        let out = if single {
            a.output.clone()
        } else {
            let ext = f.extension().and_then(|e| e.to_str()).filter(|e| EXTS.contains(&e.to_ascii_lowercase().as_str())).unwrap_or("png");
            a.output.join(Path::new(f.file_stem().unwrap_or_default()).with_extension(ext))
        };
        let r = (|| -> Result<()> {
            if out.exists() && !a.overwrite {
                return Err(Error::io(
                    &out,
                    std::io::Error::new(std::io::ErrorKind::AlreadyExists, "exists (pass --overwrite to replace it)"),
                ));
            }
            if out.canonicalize().ok().is_some_and(|o| f.canonicalize().ok() == Some(o)) {
                return Err(Error::Usage(format!("{}: output would overwrite the input", out.display())));
            }
            imageio::format_for(&out)?;
            let frame = imageio::load(f, limits, a.range)?;
            let luma = runner.enhance(&frame.luma)?;
            imageio::save(&out, &imageio::assemble(&frame, luma, s), a.overwrite)
        })();
        match r {
            Ok(()) => {
                done += 1;
                if !a.quiet {
                    eprintln!("ok {} -> {}", f.display(), out.display());
                }
            }
            Err(e) => {
                eprintln!("failed: {e}");
                failed.push(f.clone());
            }
        }
    }
    if files.len() > 1 {
        eprintln!("summary: {done} done, {} failed", failed.len());
    }
    if failed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else if single {
        Ok(ExitCode::FAILURE)
    } else {
        for f in &failed {
            eprintln!("failed file: {}", f.display());
        }
        Ok(ExitCode::FAILURE)
    }
}
