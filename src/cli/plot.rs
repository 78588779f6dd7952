//! Charts the CLI draws (plotters, behind the `cli` feature): `ten eval --plot`, the per-image
//! PSNR gains and, for `--task registration`, the paper's Fig. 9 (c, d) as histograms. Text is
//! drawn with DejaVu Sans (`assets/fonts`, Bitstream Vera licence), compiled into the binary.

use plotters::prelude::*;
use plotters::style::FontStyle;

use ten::register::{PairResult, VIEWS};

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const COLORS: [RGBColor; 3] = [RGBColor(120, 120, 120), RGBColor(220, 90, 30), RGBColor(40, 110, 200)];

fn font() -> ten::Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    ok.then_some(()).ok_or_else(|| ten::Error::Internal("the plot font cannot be loaded".into()))
}

/// Renders `draw` into a w x h RGB buffer and writes it atomically as PNG.
fn render_png(
    path: &std::path::Path,
    overwrite: bool,
    (w, h): (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<(), String>,
) -> ten::Result<()> {
    font()?;
    let err = |e: String| ten::Error::image(path, format!("cannot draw the plot: {e}"));
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        draw(root.clone()).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| err("buffer size".into()))?;
    ten::imageio::save_png(path, &image::DynamicImage::ImageRgb8(img), overwrite, Default::default())
}

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The per-image PSNR gain of TEN over bicubic as labelled bars (image names under the bars,
/// each bar's value above it, green above zero, red below), titled with `title`.
pub fn plot_gains(rows: &[ten::eval::Row], title: &str, path: &std::path::Path, overwrite: bool) -> ten::Result<()> {
    let n = rows.len().max(1);
    let gains: Vec<f64> = rows.iter().map(|r| r.psnr_ten - r.psnr_bicubic).collect();
    let hi = (gains.iter().cloned().fold(0.5, f64::max) * 1.15 * 2.0).ceil() / 2.0;
    let lo = (gains.iter().cloned().fold(0.0, f64::min) * 1.15 * 2.0).floor() / 2.0;
    // Names without their extension, cut to what fits under a 90-px bar.
    let names: Vec<String> = rows
        .iter()
        .map(|r| {
            std::path::Path::new(&r.name).file_stem().map_or(r.name.clone(), |s| s.to_string_lossy().into()).chars().take(14).collect()
        })
        .collect();
    render_png(path, overwrite, (90 * n as u32 + 160, 480), |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(70)
            .y_label_area_size(60)
            .build_cartesian_2d((0..n as i32 - 1).into_segmented(), lo..hi)
            .map_err(s)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc("PSNR gain over bicubic (dB)")
            .x_desc("image")
            .x_labels(n)
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i as usize).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .x_label_style(("sans-serif", 11))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(s)?;
        chart
            .draw_series(gains.iter().enumerate().map(|(i, g)| {
                let c = if *g >= 0.0 { RGBColor(40, 160, 70) } else { RGBColor(200, 50, 50) };
                let mut bar = Rectangle::new([(SegmentValue::Exact(i as i32), 0.0), (SegmentValue::Exact(i as i32 + 1), *g)], c.filled());
                bar.set_margin(0, 0, 12, 12);
                bar
            }))
            .map_err(s)?;
        chart
            .draw_series(gains.iter().enumerate().map(|(i, g)| {
                let y = if *g >= 0.0 { *g } else { 0.0 };
                Text::new(
                    format!("{g:+.2}"),
                    (SegmentValue::CenterOf(i as i32), y),
                    TextStyle::from(("sans-serif", 13).into_font()).pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Bottom,
                    )),
                )
            }))
            .map_err(s)?;
        Ok(())
    })
}

/// Histograms of one value per (pair, method): bins on x, one bar per method in each bin.
fn histogram(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    values: &[Vec<f64>],
    (lo, hi, bins): (f64, f64, usize),
    legend_at: SeriesLabelPosition,
) -> Result<(), String> {
    let width = (hi - lo) / bins as f64;
    let counts: Vec<Vec<usize>> = values
        .iter()
        .map(|vs| {
            let mut c = vec![0; bins];
            for v in vs {
                c[(((v - lo) / width).floor().max(0.0) as usize).min(bins - 1)] += 1;
            }
            c
        })
        .collect();
    let top = counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64 * 1.15;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(50)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(s)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("pairs")
        .y_labels(top.ceil() as usize + 1)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_label_formatter(&|v| if hi > 10.0 { format!("{v:.0}") } else { format!("{v:.1}") })
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(s)?;
    let k = values.len().max(1) as f64;
    for (m, c) in counts.iter().enumerate() {
        let color = COLORS[m % COLORS.len()];
        chart
            .draw_series(c.iter().enumerate().map(|(b, &n)| {
                let x0 = lo + b as f64 * width + width * (0.1 + 0.8 * m as f64 / k);
                Rectangle::new([(x0, 0.0), (x0 + width * 0.8 / k, n as f64)], color.filled())
            }))
            .map_err(s)?
            .label(VIEWS[m].name())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(legend_at)
        .draw()
        .map_err(s)?;
    Ok(())
}

/// The paper's Fig. 9 (c, d): histograms of keypoints per view and of the inlier ratio, per
/// method (bicubic, TEN, ground truth), over the pairs.
pub fn plot_registration(pairs: &[PairResult], title: &str, path: &std::path::Path, overwrite: bool) -> ten::Result<()> {
    let per = |f: &dyn Fn(&ten::register::Outcome) -> f64| -> Vec<Vec<f64>> {
        (0..VIEWS.len()).map(|k| pairs.iter().filter_map(|p| p.outcomes.get(k)).map(f).collect()).collect()
    };
    let kps = per(&|o| (o.keypoints[0] + o.keypoints[1]) as f64 / 2.0);
    let ratio = per(&|o| o.inlier_ratio());
    let kmax = kps.iter().flatten().cloned().fold(10.0, f64::max);
    let kmax = 10f64.powf(kmax.log10().floor()) * (kmax / 10f64.powf(kmax.log10().floor())).ceil();
    render_png(path, overwrite, (1100, 460), |root| {
        let root = root.titled(title, ("sans-serif", 20)).map_err(s)?;
        let (l, r) = root.split_horizontally(550);
        histogram(&l, "(c) keypoints per view", "keypoints per view", &kps, (0.0, kmax, 10), SeriesLabelPosition::UpperRight)?;
        histogram(&r, "(d) inlier ratio", "RANSAC inliers / ratio-test matches", &ratio, (0.0, 1.0, 10), SeriesLabelPosition::UpperLeft)?;
        Ok(())
    })
}
