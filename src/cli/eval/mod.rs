//! `ten eval`: PSNR and SSIM of bicubic and TEN against ground truth, per image and mean; with
//! `--task registration`, keypoints, matches and homography estimates (`ten::register`).

mod registration;

use std::path::PathBuf;
use std::process::ExitCode;

use ten::degrade::Degrade;
use ten::eval::{evaluate, mean};
use ten::net::select::Need;
use ten::{Device, Result, Target};

/// Metrics: gray (BT.601 luma of colour images; 16-bit frames stretched from their min..max, as
/// enhance's --range auto does), values rounded to 8 bits, an s-pixel border excluded. PSNR with peak 255. SSIM of Wang et al. with an 11x11 Gaussian window (sigma 1.5),
/// K1 0.01, K2 0.03, averaged where the window fits (scikit-image's gaussian_weights=True,
/// use_sample_covariance=False). The ground truth is cropped to a multiple of s, degraded by
/// --degrade to the low-resolution input, then upscaled by bicubic and by TEN.
///
/// `--task registration` (the paper's Sec. IV-B): pairs of views (see --pairs) are degraded
/// alike, upscaled by bicubic and by TEN, and also taken at full resolution (the upper bound);
/// FAST-9 keypoints on a 4-octave pyramid, 256-bit BRIEF descriptors, nearest-neighbour matching
/// with Lowe's ratio test (0.8), RANSAC homography (2000 seeded samples, inliers within 3 px). A
/// pair is registered when the mean corner error is at most 3 px (homography pairs) or when at
/// least 8 inliers support an estimate (sequence pairs).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder of ground-truth images.
    #[arg(long)]
    pub(super) data: PathBuf,
    /// What to measure: psnr (PSNR and SSIM) or registration (features, matches, homography).
    #[arg(long, value_enum, default_value_t = Task::Psnr)]
    pub(super) task: Task,
    /// Registration pairs: homography (each image and its seeded random warp; the truth is
    /// known) or sequence (consecutive images of the sorted folder, frames of one camera).
    #[arg(long, value_enum, default_value_t = ten::register::Pairs::Homography)]
    pub(super) pairs: ten::register::Pairs,
    /// Registration: seed of the random homographies (image i uses seed + i) and of RANSAC.
    #[arg(long, default_value_t = 1)]
    pub(super) pair_seed: u64,
    /// Registration, homography pairs: the largest corner move, as a share of the side, 0..=0.25.
    #[arg(long, default_value_t = 0.08, value_parser = super::values::share)]
    pub(super) pair_range: f64,
    /// Registration: write one picture per pair into DIR, its inlier matches for bicubic (top)
    /// and TEN (bottom).
    #[arg(long, value_name = "DIR")]
    pub(super) draw: Option<PathBuf>,
    /// Upscaling factors, comma-separated, each in (1, 8]: `2`, `2.5`, `8/3`, `1.5,2,2.5,3,4`
    /// (one table per factor, then a summary). The ground truth is cropped to round(floor(side
    /// / f) x f) and degraded to floor(side / f).
    #[arg(short, long, default_value = "2", value_delimiter = ',', num_args = 1..)]
    pub(super) scale: Vec<ten::Factor>,
    /// Weights (default: the shipped model for each factor, see --model).
    #[arg(short, long)]
    pub(super) weights: Option<PathBuf>,
    /// Which shipped model: auto (per image, the model for noisy frames where the degraded
    /// input measures noisy and one is shipped for the factor), clean, noisy, or a shipped
    /// model by name (x2, x3, x4, x2-noisy, multi-noisy); as `enhance`.
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<ten::net::select::ModelChoice>())]
    pub(super) model: ten::net::select::ModelChoice,
    /// Run the network as the paper states it (no border, no flat-input correction), as
    /// `enhance --paper-exact`.
    #[arg(long)]
    pub(super) paper_exact: bool,
    /// bicubic: antialiased bicubic downscale (the usual benchmark protocol); gaussian: the
    /// paper's blur (sigma 0.5 s) and decimation.
    #[arg(long, value_enum, default_value_t = Degrade::Bicubic)]
    pub(super) degrade: Degrade,
    /// Gaussian noise added to the low-resolution input, sigma in 8-bit gray levels, 0..=64
    /// (a raw uncooled LWIR frame has about 1-3); the same noise reaches bicubic and TEN.
    #[arg(long, default_value_t = 0.0, value_parser = super::values::levels)]
    pub(super) noise: f64,
    /// Seed of the --noise stream (image i uses seed + i), any u64.
    #[arg(long, default_value_t = 1)]
    pub(super) noise_seed: u64,
    /// How TEN runs: ten (bicubic, then the network) or ten-x8 (its self-ensemble over the
    /// eight flips and transposes of each input; eight times the work). bicubic is refused:
    /// every row already has it.
    #[arg(long, value_enum, default_value_t = ten::runner::Method::Ten)]
    pub(super) method: ten::runner::Method,
    /// One JSON document instead of the table.
    #[arg(long)]
    pub(super) json: bool,
    /// Also draw the per-image PSNR gain as a bar chart (PNG), bars in table order.
    #[arg(long)]
    pub(super) plot: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    pub(super) quiet: bool,
    /// Replace an existing --plot file.
    #[arg(long)]
    pub(super) overwrite: bool,
    /// Where to run: auto (GPU if found, else CPU), gpu, cpu.
    #[arg(long, value_enum, default_value_t = Device::Auto)]
    pub(super) device: Device,
    /// Adapter: substring of its name or its index in `ten devices`.
    #[arg(long)]
    pub(super) adapter: Option<String>,
    #[command(flatten)]
    pub(super) tune: super::values::Tune,
    /// Convolution algorithm: auto (per layer, what `ten tune` measured on this adapter, else
    /// Winograd for C2 and direct elsewhere), direct, or winograd (every 3x3 and 5x5 layer).
    /// Outputs agree to within one 8-bit level (docs/kernels.md).
    #[arg(long, value_enum, env = "TEN_CONV", default_value_t = ten::ConvChoice::Auto)]
    pub(super) conv: ten::ConvChoice,
    /// What shrinks the output of the model of the whole factor above to the asked size
    /// (`--scale 1.5` runs the x2 model, then this): lanczos (antialiased Lanczos-2, 0.03-0.8 dB
    /// above area on the validation sets) or area (OpenCV's INTER_AREA).
    #[arg(long, value_enum, default_value_t = ten::net::select::Downscale::Lanczos)]
    pub(super) downscale: ten::net::select::Downscale,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Task {
    Psnr,
    Registration,
}

pub fn run(a: Args) -> Result<ExitCode> {
    if a.method == ten::runner::Method::Bicubic {
        return Err(ten::Error::Usage("--method bicubic: eval already scores bicubic beside TEN; choose ten or ten-x8".into()));
    }
    if a.task == Task::Psnr && a.draw.is_some() {
        return Err(ten::Error::Usage("--draw needs --task registration".into()));
    }
    if a.task == Task::Registration && a.scale.len() != 1 {
        return Err(ten::Error::Usage(format!("--task registration takes one --scale, not {}", a.scale.len())));
    }
    let files = ten::imageio::image_files(&a.data)?;
    let mut docs = Vec::new();
    let mut summary = Vec::new();
    for &f in &a.scale {
        let weights = super::enhance::load_models(&a.weights, Need::Factor(f), &a.model)?;
        let runner = super::runner(a.device, &a.adapter, &weights, ten::runner::DEFAULT_BUDGET_MIB << 20)?;
        let runner = super::finish_runner(runner, Target::Factor(f), a.paper_exact, a.conv, a.downscale)?;
        errln!("ten: {} ({}, x{f}, {})", runner.describe(), weights.main_name, weights.strategy.name(a.downscale));
        let (w, h) = files.iter().find_map(|p| image::image_dimensions(p).ok()).map_or((256, 256), |(w, h)| (w as usize, h as usize));
        super::report_tune(runner.tune(a.tune.mode, w, h)?, a.quiet);
        let bar = (!a.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
            let b = indicatif::ProgressBar::new(files.len() as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images eta {eta}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        let noise = ten::eval::Noise { sigma: a.noise, seed: a.noise_seed };
        if a.task == Task::Registration {
            // The bar was made for one step per image; the task sets its own length (pairs).
            return registration::run(&a, f, &runner, &files, noise, bar);
        }
        let rows = evaluate(&runner, &files, f, a.degrade, noise, a.method, &|i| {
            if let Some(b) = &bar {
                b.set_position(i as u64);
            }
        })?;
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        let m = mean(&rows);
        summary.push((f, weights.main_name.clone(), m.psnr_bicubic, m.psnr_ten, m.ssim_bicubic, m.ssim_ten));
        if let Some(p) = &a.plot {
            let title = format!("TEN x{f} on {} ({:?} degradation)", a.data.display(), a.degrade);
            // One factor writes the file as named; several write one per factor beside it.
            let path = if a.scale.len() == 1 { p.clone() } else { p.with_extension(format!("x{f}.png")) };
            super::plot::plot_gains(&rows, &title, &path, a.overwrite)?;
        }
        if a.json {
            docs.push(serde_json::json!({
                "data": a.data.display().to_string(), "scale": factor_json(f), "degrade": format!("{:?}", a.degrade).to_lowercase(),
                "noise_sigma_levels": a.noise, "noise_seed": a.noise_seed, "method": a.method.name(),
                "model": model_json(&a.model), "model_name": weights.main_name, "strategy": weights.strategy.name(a.downscale), "paper_exact": a.paper_exact,
                "noisy_model_images": rows.iter().filter(|r| r.noisy_model).count(),
                "images": rows.iter().map(|r| r.json()).collect::<Vec<_>>(), "mean": m.json(),
            }));
        } else {
            table(&a, f, &rows, &m)?;
        }
    }
    if a.json {
        // One factor: the document as it always was; several: one per factor.
        let doc = if docs.len() == 1 { docs.remove(0) } else { serde_json::json!({ "factors": docs }) };
        outln!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default())?;
    } else if summary.len() > 1 {
        outln!("summary on {} ({:?} degradation)", a.data.display(), a.degrade)?;
        outln!("{:<8} {:<20} {:>9} {:>9} {:>7} {:>8} {:>8}", "factor", "model", "PSNR bic", "PSNR TEN", "gain", "SSIM bic", "SSIM TEN")?;
        for (f, name, pb, pt, sb, st) in &summary {
            outln!("{:<8} {:<20} {pb:>9.2} {pt:>9.2} {:>+7.2} {sb:>8.4} {st:>8.4}", format!("x{f}"), name, pt - pb)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A whole factor as a number (as `scale` always was), any other as a float.
pub(super) fn factor_json(f: ten::Factor) -> serde_json::Value {
    f.integer().map_or_else(|| f.value().into(), |s| s.into())
}

/// `--model` as the JSON names it: auto, clean, noisy or the shipped model's name.
fn model_json(m: &ten::net::select::ModelChoice) -> String {
    use ten::net::select::ModelChoice;
    match m {
        ModelChoice::Named(n) => n.clone(),
        other => format!("{other:?}").to_lowercase(),
    }
}

/// The per-image table of one factor, its mean last.
fn table(a: &Args, f: ten::Factor, rows: &[ten::eval::Row], m: &ten::eval::Row) -> Result<()> {
    let noise = if a.noise > 0.0 { format!(", noise sigma {} levels, seed {}", a.noise, a.noise_seed) } else { String::new() };
    let x8 = if a.method == ten::runner::Method::TenX8 { ", TEN self-ensemble x8" } else { "" };
    outln!("x{f} on {} ({:?} degradation{noise}{x8})", a.data.display(), a.degrade)?;
    outln!("{:<44} {:>9} {:>9} {:>7} {:>8} {:>8}", "image", "PSNR bic", "PSNR TEN", "gain", "SSIM bic", "SSIM TEN")?;
    for r in rows.iter().chain(std::iter::once(m)) {
        outln!(
            "{:<44} {:>9.2} {:>9.2} {:>+7.2} {:>8.4} {:>8.4}",
            r.name,
            r.psnr_bicubic,
            r.psnr_ten,
            r.psnr_ten - r.psnr_bicubic,
            r.ssim_bicubic,
            r.ssim_ten
        )?;
    }
    let noisy = rows.iter().filter(|r| r.noisy_model).count();
    if noisy > 0 {
        outln!(
            "the model for noisy frames took {noisy} of {} images (input noise sigma >= {} levels)",
            rows.len(),
            ten::runner::NOISY_FROM
        )?;
    }
    Ok(())
}
