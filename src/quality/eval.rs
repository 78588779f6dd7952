//! Evaluation against ground truth: each image is degraded (bicubic or Gaussian protocol, see
//! `degrade`), then upscaled by bicubic and by TEN; PSNR and SSIM of both against the original
//! (8-bit gray, s-pixel border excluded).

use std::path::PathBuf;

use crate::error::Result;
use crate::image::degrade::{add_noise, degrade_by, Degrade};
use crate::image::factor::Factor;
use crate::image::imageio;
use crate::image::metrics::{psnr, ssim};
use crate::net::runner::{Method, Runner};

#[derive(Clone, Debug)]
pub struct Row {
    pub name: String,
    pub psnr_bicubic: f64,
    pub psnr_ten: f64,
    pub ssim_bicubic: f64,
    pub ssim_ten: f64,
    /// The noise sigma measured in the low-resolution input (`degrade::noise_sigma`, 8-bit
    /// levels): what `--model auto` decides by.
    pub input_noise: f64,
    /// Whether the runner's model for noisy frames took this image.
    pub noisy_model: bool,
}

impl Row {
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "image": self.name, "psnr_bicubic": self.psnr_bicubic, "psnr_ten": self.psnr_ten,
            "psnr_gain": self.psnr_ten - self.psnr_bicubic, "ssim_bicubic": self.ssim_bicubic, "ssim_ten": self.ssim_ten,
            "input_noise_levels": self.input_noise, "noisy_model": self.noisy_model,
        })
    }
}

/// Noise added to the low-resolution input of `evaluate`: sigma in 8-bit gray levels, and the
/// seed of image i's noise stream (seed + i).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Noise {
    pub sigma: f64,
    pub seed: u64,
}

/// The border excluded from the metrics at factor f: ceil(f) pixels (s at a whole s).
pub fn border(f: Factor) -> usize {
    f.value().ceil() as usize
}

/// Evaluates every file at factor `f` (the runner must enhance by it), `method` how TEN runs (the
/// network, or its self-ensemble; `Method::Bicubic` scores bicubic against itself).
/// `progress` is told after each image.
pub fn evaluate(
    runner: &Runner,
    files: &[PathBuf],
    f: Factor,
    how: Degrade,
    noise: Noise,
    method: Method,
    progress: &dyn Fn(usize),
) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (i, file) in files.iter().enumerate() {
        let (gt, low) = degrade_by(&imageio::load_luma(file)?, f, how);
        let low = add_noise(&low, noise.sigma, noise.seed.wrapping_add(i as u64));
        let bic = low.resize(gt.w, gt.h);
        let s = border(f);
        let noisy_model = runner.chooses_noisy(&low, method);
        let ten = runner.upscale_by(&low, method, noisy_model)?;
        rows.push(Row {
            name: file.file_name().unwrap_or_default().to_string_lossy().into(),
            psnr_bicubic: psnr(&bic, &gt, s),
            psnr_ten: psnr(&ten, &gt, s),
            ssim_bicubic: ssim(&bic, &gt, s),
            ssim_ten: ssim(&ten, &gt, s),
            input_noise: crate::image::degrade::noise_sigma(&low),
            noisy_model,
        });
        progress(i + 1);
    }
    Ok(rows)
}

/// Column means (the last row of tables).
pub fn mean(rows: &[Row]) -> Row {
    let n = rows.len().max(1) as f64;
    let m = |f: fn(&Row) -> f64| rows.iter().map(f).sum::<f64>() / n;
    Row {
        name: "mean".into(),
        psnr_bicubic: m(|r| r.psnr_bicubic),
        psnr_ten: m(|r| r.psnr_ten),
        ssim_bicubic: m(|r| r.ssim_bicubic),
        ssim_ten: m(|r| r.ssim_ten),
        input_noise: m(|r| r.input_noise),
        noisy_model: rows.iter().any(|r| r.noisy_model),
    }
}
