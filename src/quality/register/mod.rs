//! The registration evaluation (`ten eval --task registration`), the paper's Sec. IV-B: pairs of
//! views are degraded and upscaled by bicubic and by TEN (and taken at full resolution, the upper
//! bound), then keypoints are detected, described and matched ([`features`]) and a homography is
//! estimated by RANSAC ([`homography`]). Reported per pair and method: keypoints per view,
//! ratio-test matches, RANSAC inliers, inlier ratio, the share of the view the inliers span and,
//! where the true homography is known, the mean corner error.
//!
//! Pairs: `Homography` makes view B of each image by a seeded random homography; both views are
//! the same central window (a margin of `range` x the side keeps the warped window inside the
//! image, so no view has an artificial border). `Sequence` pairs consecutive images of the
//! sorted folder (frames of one camera) with no known homography.

pub mod draw;
pub mod features;
pub mod homography;

use std::path::PathBuf;

use glam::{DMat3, DVec2};
use image::{ImageBuffer, Luma};
use imageproc::geometric_transformations::{warp, Border, Interpolation, Projection};

use crate::error::{Error, Result};
use crate::image::degrade::{add_noise, degrade_by, Degrade};
use crate::image::factor::Factor;
use crate::image::imageio;
use crate::image::plane::Plane;
use crate::net::runner::Runner;
use crate::quality::eval::Noise;
use features::{detect, match_features, Detector, Feature};

/// How the pairs are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Pairs {
    /// Each image and its warp by a seeded random homography (the truth is known).
    Homography,
    /// Consecutive images of the sorted folder (frames of one camera; no truth).
    Sequence,
}

/// The views registration compares, in report order: bicubic upscales, TEN's and the ground
/// truth (`runner::Method` is what upscales; this adds the truth as the upper bound).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    Bicubic,
    Ten,
    /// The ground-truth views themselves: the upper bound.
    Truth,
}

pub const VIEWS: [View; 3] = [View::Bicubic, View::Ten, View::Truth];

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Bicubic => "bicubic",
            View::Ten => "ten",
            View::Truth => "ground truth",
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct Options {
    pub pairs: Pairs,
    pub degrade: Degrade,
    pub noise: Noise,
    /// Seed of the random homographies (image i uses seed + i) and of RANSAC.
    pub seed: u64,
    /// Largest corner move of a random homography, as a share of the side (0.08: 8 %).
    pub range: f64,
    pub detector: Detector,
    /// RANSAC inlier threshold, px at full resolution.
    pub threshold: f64,
    pub iterations: usize,
    /// How the TEN views are made: `runner::Method::Ten` or its self-ensemble `Method::TenX8`.
    pub ten: crate::net::runner::Method,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            pairs: Pairs::Homography,
            degrade: Degrade::Bicubic,
            noise: Noise::default(),
            seed: 1,
            range: 0.08,
            detector: Detector::default(),
            threshold: 3.0,
            iterations: 2000,
            ten: crate::net::runner::Method::Ten,
        }
    }
}

/// Fewest RANSAC inliers that count as an estimate (any 4 matches fit some homography exactly).
pub const MIN_INLIERS: usize = 8;
/// A homography pair is registered when its mean corner error is at most this (px).
pub const REGISTERED_PX: f64 = 3.0;

/// One method on one pair.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub method: View,
    pub keypoints: [usize; 2],
    pub matches: usize,
    pub inliers: usize,
    /// Mean corner error of the estimate against the truth (homography pairs with an estimate).
    pub corner_error: Option<f64>,
    pub registered: bool,
    /// The inlier matches (view A point, view B point), for `--draw`.
    pub inlier_points: Vec<(DVec2, DVec2)>,
    /// Share of view A covered by the convex hull of its inliers: how far the estimate is
    /// constrained towards the corners (many inliers in one band constrain little).
    pub spread: f64,
    /// Mean distance (px) of the inliers' points in B from where the true homography puts their
    /// points of A: how precisely the keypoints are placed (homography pairs with an estimate).
    pub residual: Option<f64>,
}

impl Outcome {
    pub fn inlier_ratio(&self) -> f64 {
        if self.matches == 0 {
            0.0
        } else {
            self.inliers as f64 / self.matches as f64
        }
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "method": self.method.name(), "keypoints": self.keypoints, "matches": self.matches,
            "inliers": self.inliers, "inlier_ratio": self.inlier_ratio(), "corner_error_px": self.corner_error,
            "inlier_spread": self.spread, "inlier_residual_px": self.residual, "registered": self.registered,
        })
    }
}

/// One pair: its name, its views for each method (A, B), and each method's outcome.
pub struct PairResult {
    pub name: String,
    pub views: Vec<(Plane, Plane)>,
    pub outcomes: Vec<Outcome>,
}

/// Registers one pair of views, `truth` (A -> B) if known.
pub fn register(a: &Plane, b: &Plane, truth: Option<&DMat3>, method: View, o: &Options) -> Outcome {
    let pairs = features::test_pairs();
    let (fa, fb) = (detect(a, &o.detector, &pairs), detect(b, &o.detector, &pairs));
    let m = match_features(&fa, &fb, o.detector.ratio);
    let pts = |f: &[Feature], i: usize| f[i].at;
    let (from, to): (Vec<DVec2>, Vec<DVec2>) = m.iter().map(|&(i, j)| (pts(&fa, i), pts(&fb, j))).unzip();
    // A keypoint of octave o is placed to about 2^o px: weight its match by 1 / 4^o in the refit.
    let weights: Vec<f64> = m.iter().map(|&(i, j)| 1.0 / (1u64 << (2 * (fa[i].octave + fb[j].octave) / 2)) as f64).collect();
    let est = homography::ransac(&from, &to, &weights, o.threshold, o.iterations, o.seed).filter(|e| e.count() >= MIN_INLIERS);
    let corner_error = match (&est, truth) {
        (Some(e), Some(t)) => homography::corner_error(&e.h, t, a.w, a.h),
        _ => None,
    };
    let registered = match truth {
        Some(_) => corner_error.is_some_and(|c| c <= REGISTERED_PX),
        None => est.is_some(),
    };
    let inlier_points: Vec<(DVec2, DVec2)> =
        est.as_ref().map(|e| (0..from.len()).filter(|&i| e.inliers[i]).map(|i| (from[i], to[i])).collect()).unwrap_or_default();
    let hull: Vec<DVec2> = inlier_points.iter().map(|(p, _)| *p).collect();
    let spread = homography::hull_area(&hull) / (a.w.max(1) * a.h.max(1)) as f64;
    let residual = truth.filter(|_| !inlier_points.is_empty()).and_then(|t| {
        let d: Option<Vec<f64>> = inlier_points.iter().map(|(p, q)| homography::apply(t, *p).map(|r| (r - *q).length())).collect();
        d.map(|d| d.iter().sum::<f64>() / d.len() as f64)
    });
    Outcome {
        method,
        spread,
        residual,
        keypoints: [fa.len(), fb.len()],
        matches: m.len(),
        inliers: est.as_ref().map_or(0, |e| e.count()),
        corner_error,
        registered,
        inlier_points,
    }
}

/// Warps `p` by `h` (source -> destination pixel coordinates), bicubic, edges replicated.
pub fn warp_plane(p: &Plane, h: &DMat3) -> Result<Plane> {
    let img: ImageBuffer<Luma<f32>, Vec<f32>> = ImageBuffer::from_raw(p.w as u32, p.h as u32, p.data.clone())
        .ok_or_else(|| Error::Shape(format!("plane {}x{} with {} values", p.w, p.h, p.data.len())))?;
    let m = h.transpose().to_cols_array().map(|v| v as f32);
    let proj = Projection::from_matrix(m).ok_or_else(|| Error::Shape("the random homography is not invertible".into()))?;
    let out = warp(&img, proj, Interpolation::Bicubic, Border::Replicate);
    Ok(Plane::new(p.w, p.h, out.into_raw().into_iter().map(|v| v.clamp(0.0, 1.0)).collect()))
}

/// The two views of a homography pair made from `g`, and the true homography from A to B.
pub fn homography_views(g: &Plane, range: f64, seed: u64) -> Result<(Plane, Plane, DMat3)> {
    let m = (range * g.w.max(g.h) as f64).ceil() as usize + 2;
    if g.w <= 2 * m + 16 || g.h <= 2 * m + 16 {
        return Err(Error::Shape(format!("{}x{} is too small for a {:.0} % homography pair", g.w, g.h, range * 100.0)));
    }
    let h = homography::random(g.w, g.h, range, seed);
    let warped = warp_plane(g, &h)?;
    let (w, hh) = (g.w - 2 * m, g.h - 2 * m);
    let t = homography::translation(m as f64, m as f64);
    let truth = t.inverse() * h * t;
    Ok((g.crop(m, m, w, hh), warped.crop(m, m, w, hh), truth))
}

/// Both views degraded by s, then each method's upscale (or the truth), cropped alike.
fn methods(runner: &Runner, a: &Plane, b: &Plane, f: Factor, o: &Options, noise_seed: u64) -> Result<Vec<(Plane, Plane)>> {
    let (ga, la) = degrade_by(a, f, o.degrade);
    let (gb, lb) = degrade_by(b, f, o.degrade);
    let la = add_noise(&la, o.noise.sigma, noise_seed);
    let lb = add_noise(&lb, o.noise.sigma, noise_seed.wrapping_add(1 << 32));
    Ok(vec![(la.resize(ga.w, ga.h), lb.resize(gb.w, gb.h)), (runner.upscale(&la, o.ten)?, runner.upscale(&lb, o.ten)?), (ga, gb)])
}

/// What [`evaluate`] measured: the pairs that ran, and those that could not (a file that does not
/// load, an image too small for its pair, frames of different sizes) with the reason.
pub struct Evaluation {
    pub pairs: Vec<PairResult>,
    pub failed: Vec<(String, Error)>,
}

/// Evaluates registration over `files` (sorted) at scale `s`, going on past a pair that fails;
/// `progress` is told after each pair.
pub fn evaluate(runner: &Runner, files: &[PathBuf], f: Factor, o: &Options, progress: &dyn Fn(usize, usize)) -> Evaluation {
    let load = |f: &PathBuf| imageio::load_luma(f);
    let name = |f: &PathBuf| f.file_name().unwrap_or_default().to_string_lossy().to_string();
    let total = match o.pairs {
        Pairs::Homography => files.len(),
        Pairs::Sequence => files.len().saturating_sub(1),
    };
    let one = |i: usize| -> Result<PairResult> {
        let (label, a, b, truth) = match o.pairs {
            Pairs::Homography => {
                let g = load(&files[i])?;
                let (a, b, t) =
                    homography_views(&g, o.range, o.seed.wrapping_add(i as u64)).map_err(|e| Error::image(&files[i], e.to_string()))?;
                (name(&files[i]), a, b, Some(t))
            }
            Pairs::Sequence => {
                let (a, b) = (load(&files[i])?, load(&files[i + 1])?);
                if (a.w, a.h) != (b.w, b.h) {
                    return Err(Error::image(
                        &files[i + 1],
                        format!("{}x{} after a {}x{} frame: sequence pairs need one size", b.w, b.h, a.w, a.h),
                    ));
                }
                (format!("{} -> {}", name(&files[i]), name(&files[i + 1])), a, b, None)
            }
        };
        let views = methods(runner, &a, &b, f, o, o.noise.seed.wrapping_add(i as u64))?;
        let outcomes = VIEWS.iter().zip(&views).map(|(&m, (va, vb))| register(va, vb, truth.as_ref(), m, o)).collect();
        Ok(PairResult { name: label, views, outcomes })
    };
    let mut ev = Evaluation { pairs: Vec::new(), failed: Vec::new() };
    for i in 0..total {
        match one(i) {
            Ok(r) => ev.pairs.push(r),
            Err(e) => {
                let label = match o.pairs {
                    Pairs::Homography => name(&files[i]),
                    Pairs::Sequence => format!("{} -> {}", name(&files[i]), name(&files[i + 1])),
                };
                ev.failed.push((label, e));
            }
        }
        progress(i + 1, total);
    }
    ev
}

/// Per-method means over pairs: keypoints per view, matches, inliers, inlier ratio, the median
/// corner error over the pairs with an estimate, and the share registered.
#[derive(Clone, Debug)]
pub struct Summary {
    pub method: View,
    pub keypoints: f64,
    pub matches: f64,
    pub inliers: f64,
    pub inlier_ratio: f64,
    /// Mean share of view A covered by the inliers' convex hull.
    pub spread: f64,
    /// Mean over pairs of the inliers' mean residual against the truth (px), where known.
    pub residual: Option<f64>,
    pub median_corner_error: Option<f64>,
    pub registered: f64,
    pub pairs: usize,
}

impl Summary {
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "method": self.method.name(), "pairs": self.pairs, "keypoints_per_view": self.keypoints, "matches": self.matches,
            "inliers": self.inliers, "inlier_ratio": self.inlier_ratio, "inlier_spread": self.spread,
            "inlier_residual_px": self.residual, "median_corner_error_px": self.median_corner_error,
            "registered_share": self.registered,
        })
    }
}

pub fn summarise(results: &[PairResult]) -> Vec<Summary> {
    VIEWS
        .iter()
        .enumerate()
        .map(|(k, &method)| {
            let os: Vec<&Outcome> = results.iter().filter_map(|r| r.outcomes.get(k)).collect();
            let n = os.len().max(1) as f64;
            let mean = |f: &dyn Fn(&Outcome) -> f64| os.iter().map(|o| f(o)).sum::<f64>() / n;
            let mut errs: Vec<f64> = os.iter().filter_map(|o| o.corner_error).collect();
            errs.sort_by(f64::total_cmp);
            let median = (!errs.is_empty()).then(|| {
                let m = errs.len() / 2;
                if errs.len() % 2 == 1 {
                    errs[m]
                } else {
                    (errs[m - 1] + errs[m]) / 2.0
                }
            });
            Summary {
                method,
                keypoints: mean(&|o| (o.keypoints[0] + o.keypoints[1]) as f64 / 2.0),
                matches: mean(&|o| o.matches as f64),
                inliers: mean(&|o| o.inliers as f64),
                inlier_ratio: mean(&|o| o.inlier_ratio()),
                spread: mean(&|o| o.spread),
                residual: {
                    let r: Vec<f64> = os.iter().filter_map(|o| o.residual).collect();
                    (!r.is_empty()).then(|| r.iter().sum::<f64>() / r.len() as f64)
                },
                median_corner_error: median,
                registered: mean(&|o| o.registered as u8 as f64),
                pairs: os.len(),
            }
        })
        .collect()
}
