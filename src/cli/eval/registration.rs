//! `ten eval --task registration`: the table (per pair and per method, then the means), the JSON
//! document, the histograms (`--plot`) and the match pictures (`--draw`).

use std::path::PathBuf;
use std::process::ExitCode;

use ten::register::{self, Options, Pairs, View};
use ten::{Error, Result, Runner};

pub fn run(
    a: &super::Args,
    f: ten::Factor,
    runner: &Runner,
    files: &[PathBuf],
    noise: ten::eval::Noise,
    bar: Option<indicatif::ProgressBar>,
) -> Result<ExitCode> {
    let o =
        Options { pairs: a.pairs, degrade: a.degrade, noise, seed: a.pair_seed, range: a.pair_range, ten: a.method, ..Options::default() };
    if a.pairs == Pairs::Sequence && files.len() < 2 {
        return Err(Error::Usage(format!("{}: sequence pairs need at least 2 images, found {}", a.data.display(), files.len())));
    }
    if let Some(d) = &a.draw {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
    }
    let ev = register::evaluate(runner, files, f, &o, &|i, n| {
        if let Some(b) = &bar {
            b.set_length(n as u64);
            b.set_position(i as u64);
        }
    });
    let results = &ev.pairs;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let summary = register::summarise(results);
    let title = format!("x{f} on {} ({:?} degradation, {:?} pairs)", a.data.display(), a.degrade, a.pairs);
    if let Some(p) = &a.plot {
        crate::cli::plot::plot_registration(results, &title, p, a.overwrite)?;
    }
    if let Some(d) = &a.draw {
        for (i, r) in results.iter().enumerate() {
            let path = d.join(format!("pair{:03}.png", i + 1));
            let img = register::draw::matches(r, &[View::Bicubic, View::Ten]);
            ten::imageio::save_png(&path, &image::DynamicImage::ImageRgb8(img), a.overwrite, Default::default())?;
        }
    }
    if a.json {
        let pairs: Vec<serde_json::Value> = results
            .iter()
            .map(|r| serde_json::json!({"pair": r.name, "methods": r.outcomes.iter().map(|o| o.json()).collect::<Vec<_>>()}))
            .collect();
        let doc = serde_json::json!({
            "task": "registration", "data": a.data.display().to_string(), "scale": super::factor_json(f),
            "degrade": format!("{:?}", a.degrade).to_lowercase(), "pairs_kind": format!("{:?}", a.pairs).to_lowercase(),
            "pair_seed": a.pair_seed, "pair_range": a.pair_range, "noise_sigma_levels": a.noise, "noise_seed": a.noise_seed,
            "ransac_threshold_px": o.threshold, "registered_within_px": register::REGISTERED_PX,
            "pairs": pairs, "mean": summary.iter().map(|s| s.json()).collect::<Vec<_>>(),
            "failed": ev.failed.iter().map(|(p, e)| serde_json::json!({"pair": p, "error": e.to_string()})).collect::<Vec<_>>(),
        });
        // A closed stdout ends the report, not the verdict: failed pairs still fail the run.
        crate::cli::out::tolerate_closed(outln!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default()))?;
        return Ok(finish(&ev));
    }
    crate::cli::out::tolerate_closed(table(&title, results, &summary))?;
    Ok(finish(&ev))
}

/// The table: per pair and method, then the means.
fn table(title: &str, results: &[register::PairResult], summary: &[register::Summary]) -> Result<()> {
    outln!("registration, {title}")?;
    let err = |e: Option<f64>| e.map_or("-".to_string(), |v| format!("{v:.2}"));
    outln!(
        "{:<40} {:<13} {:>11} {:>8} {:>8} {:>7} {:>7} {:>8} {:>9} {:>5}",
        "pair",
        "method",
        "keypoints",
        "matches",
        "inliers",
        "ratio",
        "spread",
        "resid px",
        "error px",
        "reg."
    )?;
    for r in results {
        for o in &r.outcomes {
            outln!(
                "{:<40} {:<13} {:>5}/{:<5} {:>8} {:>8} {:>7.3} {:>7.3} {:>8} {:>9} {:>5}",
                r.name.chars().take(40).collect::<String>(),
                o.method.name(),
                o.keypoints[0],
                o.keypoints[1],
                o.matches,
                o.inliers,
                o.inlier_ratio(),
                o.spread,
                err(o.residual),
                err(o.corner_error),
                if o.registered { "yes" } else { "no" }
            )?;
        }
    }
    outln!(
        "{:<40} {:<13} {:>11} {:>8} {:>8} {:>7} {:>7} {:>8} {:>9} {:>5}",
        "mean",
        "method",
        "per view",
        "matches",
        "inliers",
        "ratio",
        "spread",
        "resid px",
        "median px",
        "reg."
    )?;
    for s in summary {
        outln!(
            "{:<40} {:<13} {:>11.1} {:>8.1} {:>8.1} {:>7.3} {:>7.3} {:>8} {:>9} {:>4.0}%",
            format!("{} pairs", s.pairs),
            s.method.name(),
            s.keypoints,
            s.matches,
            s.inliers,
            s.inlier_ratio,
            s.spread,
            err(s.residual),
            err(s.median_corner_error),
            100.0 * s.registered
        )?;
    }
    Ok(())
}

/// Names every pair that failed (one line each) and fails the run if any did.
fn finish(ev: &register::Evaluation) -> ExitCode {
    for (p, e) in &ev.failed {
        errln!("error: pair {p}: {e}");
    }
    if ev.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        errln!("registration: {} of {} pairs failed", ev.failed.len(), ev.failed.len() + ev.pairs.len());
        ExitCode::from(1)
    }
}
