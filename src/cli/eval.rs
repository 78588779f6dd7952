//! `ten eval`: PSNR and SSIM of bicubic and TEN against ground truth, per image and mean.

use std::path::PathBuf;
use std::process::ExitCode;

use ten::degrade::Degrade;
use ten::eval::{evaluate, mean};
use ten::{Device, Result};

/// Metrics: gray (BT.601 luma of colour images), values rounded to 8 bits, an s-pixel border
/// excluded. PSNR with peak 255. SSIM of Wang et al. with an 11x11 Gaussian window (sigma 1.5),
/// K1 0.01, K2 0.03, averaged where the window fits (scikit-image's gaussian_weights=True,
/// use_sample_covariance=False). The ground truth is cropped to a multiple of s, degraded by
/// --degrade to the low-resolution input, then upscaled by bicubic and by TEN.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder of ground-truth images.
    #[arg(long)]
    data: PathBuf,
    /// Upscaling factor, 2..=8 (shipped models: 2, 3, 4).
    #[arg(short, long, default_value_t = 2, value_parser = super::values::scale())]
    scale: u32,
    /// Weights (default: the shipped model for --scale).
    #[arg(short, long)]
    weights: Option<PathBuf>,
    /// bicubic: antialiased bicubic downscale (the usual benchmark protocol); gaussian: the
    /// paper's blur (sigma 0.5 s) and decimation.
    #[arg(long, value_enum, default_value_t = Degrade::Bicubic)]
    degrade: Degrade,
    /// Gaussian noise added to the low-resolution input, sigma in 8-bit gray levels, 0..=64
    /// (a raw uncooled LWIR frame has about 1-3); the same noise reaches bicubic and TEN.
    #[arg(long, default_value_t = 0.0, value_parser = super::values::levels)]
    noise: f64,
    /// Seed of the --noise stream (image i uses seed + i), any u64.
    #[arg(long, default_value_t = 1)]
    noise_seed: u64,
    /// One JSON document instead of the table.
    #[arg(long)]
    json: bool,
    /// Also draw the per-image PSNR gain as a bar chart (PNG), bars in table order.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// Replace an existing --plot file.
    #[arg(long)]
    overwrite: bool,
    /// Where to run: auto (GPU if found, else CPU), gpu, cpu.
    #[arg(long, value_enum, default_value_t = Device::Auto)]
    device: Device,
    /// Adapter: substring of its name or its index in `ten devices`.
    #[arg(long)]
    adapter: Option<String>,
    /// Kernel tuning: auto (the per-adapter cache, timing what it lacks), off (the built-in
    /// rules), force (time everything again). Default from $TEN_TUNE, else auto.
    #[arg(long, value_enum, env = "TEN_TUNE", default_value_t = ten::tune::Mode::Auto)]
    tune: ten::tune::Mode,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let weights = super::enhance::load_weights(&a.weights, a.scale)?;
    let files = ten::imageio::image_files(&a.data)?;
    let runner = super::runner(a.device, &a.adapter, weights, 512 << 20)?;
    eprintln!("ten: {}", runner.describe());
    let (w, h) = files.iter().find_map(|f| image::image_dimensions(f).ok()).map_or((256, 256), |(w, h)| (w as usize, h as usize));
    super::report_tune(runner.tune(a.tune, w, h)?, a.quiet);
    let bar = (!a.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let b = indicatif::ProgressBar::new(files.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let noise = ten::eval::Noise { sigma: a.noise, seed: a.noise_seed };
    let rows = evaluate(&runner, &files, a.scale as usize, a.degrade, noise, &|i| {
        if let Some(b) = &bar {
            b.set_position(i as u64);
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let m = mean(&rows);
    if let Some(p) = &a.plot {
        super::plot::plot_gains(&rows, p, a.overwrite)?;
    }
    if a.json {
        let doc = serde_json::json!({
            "data": a.data.display().to_string(), "scale": a.scale, "degrade": format!("{:?}", a.degrade).to_lowercase(),
            "noise_sigma_levels": a.noise, "noise_seed": a.noise_seed,
            "images": rows.iter().map(|r| r.json()).collect::<Vec<_>>(), "mean": m.json(),
        });
        println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        let noise = if a.noise > 0.0 { format!(", noise sigma {} levels, seed {}", a.noise, a.noise_seed) } else { String::new() };
        println!("x{} on {} ({:?} degradation{noise})", a.scale, a.data.display(), a.degrade);
        println!("{:<44} {:>9} {:>9} {:>7} {:>8} {:>8}", "image", "PSNR bic", "PSNR TEN", "gain", "SSIM bic", "SSIM TEN");
        for r in rows.iter().chain(std::iter::once(&m)) {
            println!(
                "{:<44} {:>9.2} {:>9.2} {:>+7.2} {:>8.4} {:>8.4}",
                r.name,
                r.psnr_bicubic,
                r.psnr_ten,
                r.psnr_ten - r.psnr_bicubic,
                r.ssim_bicubic,
                r.ssim_ten
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
