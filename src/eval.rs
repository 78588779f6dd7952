//! Evaluation against ground truth: each image is degraded (bicubic or Gaussian protocol, see
//! `degrade`), then upscaled by bicubic and by TEN; PSNR and SSIM of both against the original
//! (8-bit gray, s-pixel border excluded).

use std::path::PathBuf;

use crate::degrade::{add_noise, degrade, Degrade};
use crate::error::Result;
use crate::imageio::{self, LoadLimits, Range};
use crate::metrics::{psnr, ssim};
use crate::runner::Runner;

#[derive(Clone, Debug)]
pub struct Row {
    pub name: String,
    pub psnr_bicubic: f64,
    pub psnr_ten: f64,
    pub ssim_bicubic: f64,
    pub ssim_ten: f64,
}

impl Row {
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "image": self.name, "psnr_bicubic": self.psnr_bicubic, "psnr_ten": self.psnr_ten,
            "psnr_gain": self.psnr_ten - self.psnr_bicubic, "ssim_bicubic": self.ssim_bicubic, "ssim_ten": self.ssim_ten,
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

/// Evaluates every file; the runner's model decides the scale.
/// `progress` is told after each image.
pub fn evaluate(runner: &Runner, files: &[PathBuf], s: usize, how: Degrade, noise: Noise, progress: &dyn Fn(usize)) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (i, f) in files.iter().enumerate() {
        let frame = imageio::load(f, LoadLimits::default(), Range::Full)?;
        let (gt, low) = degrade(&frame.luma, s, how);
        let low = add_noise(&low, noise.sigma, noise.seed.wrapping_add(i as u64));
        let bic = low.upscale(s);
        let ten = runner.enhance(&low)?;
        rows.push(Row {
            name: f.file_name().unwrap_or_default().to_string_lossy().into(),
            psnr_bicubic: psnr(&bic, &gt, s),
            psnr_ten: psnr(&ten, &gt, s),
            ssim_bicubic: ssim(&bic, &gt, s),
            ssim_ten: ssim(&ten, &gt, s),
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
    }
}

/// Draws the per-image PSNR gain as a bar chart (one bar per image in table order, green above
/// zero, red below, a zero line, grid lines every 0.5 dB) and writes it atomically as PNG.
/// No text: the table printed beside it names the bars.
pub fn plot_gains(rows: &[Row], path: &std::path::Path, overwrite: bool) -> Result<()> {
    use plotters::prelude::*;
    let (w, h) = (64 * rows.len().max(4) as u32 + 40, 360u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let gains: Vec<f64> = rows.iter().map(|r| r.psnr_ten - r.psnr_bicubic).collect();
    let hi = gains.iter().cloned().fold(0.5, f64::max).ceil();
    let lo = gains.iter().cloned().fold(0.0, f64::min).floor();
    let draw_err = |e: String| crate::error::Error::image(path, format!("cannot draw the plot: {e}"));
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
        let area = root.margin(20, 20, 20, 20);
        let mut chart =
            ChartBuilder::on(&area).build_cartesian_2d(0f64..rows.len().max(1) as f64, lo..hi).map_err(|e| draw_err(e.to_string()))?;
        let mut y = (lo * 2.0).ceil() / 2.0;
        while y <= hi {
            chart
                .draw_series(LineSeries::new([(0.0, y), (rows.len() as f64, y)], RGBColor(220, 220, 220)))
                .map_err(|e| draw_err(e.to_string()))?;
            y += 0.5;
        }
        chart
            .draw_series(gains.iter().enumerate().map(|(i, g)| {
                let c = if *g >= 0.0 { RGBColor(40, 160, 70) } else { RGBColor(200, 50, 50) };
                Rectangle::new([(i as f64 + 0.15, 0.0), (i as f64 + 0.85, *g)], c.filled())
            }))
            .map_err(|e| draw_err(e.to_string()))?;
        chart
            .draw_series(LineSeries::new([(0.0, 0.0), (rows.len() as f64, 0.0)], BLACK.stroke_width(2)))
            .map_err(|e| draw_err(e.to_string()))?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| draw_err("buffer size".into()))?;
    crate::atomic::write_with(path, overwrite, |wr| img.write_to(wr, image::ImageFormat::Png).map_err(|e| draw_err(e.to_string())))
}
