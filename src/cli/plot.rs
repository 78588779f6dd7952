//! Charts the CLI draws (plotters, behind the `cli` feature): `ten eval --plot`.

/// Draws the per-image PSNR gain as a bar chart (one bar per image in table order, green above
/// zero, red below, a zero line, grid lines every 0.5 dB) and writes it atomically as PNG.
/// No text: the table printed beside it names the bars.
pub fn plot_gains(rows: &[ten::eval::Row], path: &std::path::Path, overwrite: bool) -> ten::Result<()> {
    use plotters::prelude::*;
    let (w, h) = (64 * rows.len().max(4) as u32 + 40, 360u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let gains: Vec<f64> = rows.iter().map(|r| r.psnr_ten - r.psnr_bicubic).collect();
    let hi = gains.iter().cloned().fold(0.5, f64::max).ceil();
    let lo = gains.iter().cloned().fold(0.0, f64::min).floor();
    let draw_err = |e: String| ten::Error::image(path, format!("cannot draw the plot: {e}"));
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
    ten::atomic::write_with(path, overwrite, |wr| img.write_to(wr, image::ImageFormat::Png).map_err(|e| draw_err(e.to_string())))
}
