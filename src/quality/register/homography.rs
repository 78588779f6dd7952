//! Homographies for the registration evaluation: the 4-point and least-squares DLT (with Hartley
//! normalisation), a seeded RANSAC over point matches, seeded random homographies that move an
//! image's corners, and the corner error between two homographies. Points are pixel coordinates
//! with pixel centres at integers (imageproc's convention). `glam::DMat3` carries the maths;
//! the 8x8 solve is written here because no maintained crate in the tree offers it small.

use glam::{DMat3, DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Applies `h` to a point; `None` at infinity.
pub fn apply(h: &DMat3, p: DVec2) -> Option<DVec2> {
    let q = *h * DVec3::new(p.x, p.y, 1.0);
    (q.z.abs() > 1e-12).then(|| DVec2::new(q.x / q.z, q.y / q.z))
}

/// The similarity that moves the points' centroid to 0 and their mean distance to sqrt(2).
fn normaliser(ps: &[DVec2]) -> DMat3 {
    let n = ps.len().max(1) as f64;
    let c = ps.iter().copied().sum::<DVec2>() / n;
    let d = ps.iter().map(|p| (*p - c).length()).sum::<f64>() / n;
    let s = if d > 1e-12 { std::f64::consts::SQRT_2 / d } else { 1.0 };
    DMat3::from_cols(DVec3::new(s, 0.0, 0.0), DVec3::new(0.0, s, 0.0), DVec3::new(-s * c.x, -s * c.y, 1.0))
}

/// Solves the 8x8 system `a x = b` by Gaussian elimination with partial pivoting.
fn solve8(mut a: [[f64; 8]; 8], mut b: [f64; 8]) -> Option<[f64; 8]> {
    for col in 0..8 {
        let piv = (col..8).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let (prow, pb) = (a[col], b[col]);
        for (row, br) in a.iter_mut().zip(b.iter_mut()).skip(col + 1) {
            let f = row[col] / prow[col];
            for (x, p) in row.iter_mut().zip(prow).skip(col) {
                *x -= f * p;
            }
            *br -= f * pb;
        }
    }
    let mut x = [0.0; 8];
    for r in (0..8).rev() {
        let s: f64 = (r + 1..8).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The homography H (h33 = 1) with H * `from[i]` ~ `to[i]`, least squares over all pairs (exact for
/// 4 in general position); `None` for fewer than 4 pairs or a degenerate set.
pub fn fit(from: &[DVec2], to: &[DVec2]) -> Option<DMat3> {
    fit_weighted(from, to, &vec![1.0; from.len()])
}

/// [`fit`] with a weight per pair (1 / variance of its position): weighted least squares.
pub fn fit_weighted(from: &[DVec2], to: &[DVec2], weights: &[f64]) -> Option<DMat3> {
    if from.len() < 4 || from.len() != to.len() || weights.len() != from.len() {
        return None;
    }
    let (tf, tt) = (normaliser(from), normaliser(to));
    // Normal equations of the 2n x 8 DLT system in normalised coordinates.
    let (mut ata, mut atb) = ([[0.0; 8]; 8], [0.0; 8]);
    for ((p, q), &wt) in from.iter().zip(to).zip(weights) {
        let (p, q) = (apply(&tf, *p)?, apply(&tt, *q)?);
        let rows =
            [([p.x, p.y, 1.0, 0.0, 0.0, 0.0, -p.x * q.x, -p.y * q.x], q.x), ([0.0, 0.0, 0.0, p.x, p.y, 1.0, -p.x * q.y, -p.y * q.y], q.y)];
        for (r, rhs) in rows {
            for i in 0..8 {
                for j in 0..8 {
                    ata[i][j] += wt * r[i] * r[j];
                }
                atb[i] += wt * r[i] * rhs;
            }
        }
    }
    let x = solve8(ata, atb)?;
    let hn = DMat3::from_cols(DVec3::new(x[0], x[3], x[6]), DVec3::new(x[1], x[4], x[7]), DVec3::new(x[2], x[5], 1.0));
    let h = tt.inverse() * hn * tf;
    (h.z_axis.z.abs() > 1e-12 && h.is_finite()).then(|| h * (1.0 / h.z_axis.z))
}

/// What RANSAC found: the homography refitted on its inliers, and which matches they are.
#[derive(Clone, Debug)]
pub struct Estimate {
    pub h: DMat3,
    pub inliers: Vec<bool>,
}

impl Estimate {
    pub fn count(&self) -> usize {
        self.inliers.iter().filter(|&&b| b).count()
    }
}

/// RANSAC over matched points: `iterations` seeded 4-point samples, inliers within `threshold`
/// px (forward transfer error), the best set refitted by least squares weighted by `weights`
/// (1 / variance of each match's position; empty: all equal) and counted again. `None` with
/// fewer than 4 matches or no non-degenerate sample.
pub fn ransac(from: &[DVec2], to: &[DVec2], weights: &[f64], threshold: f64, iterations: usize, seed: u64) -> Option<Estimate> {
    let n = from.len().min(to.len());
    let weights = if weights.len() == n { weights.to_vec() } else { vec![1.0; n] };
    if n < 4 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let inliers_of =
        |h: &DMat3| -> Vec<bool> { (0..n).map(|i| apply(h, from[i]).is_some_and(|p| (p - to[i]).length() <= threshold)).collect() };
    let mut best: Option<(usize, DMat3)> = None;
    for _ in 0..iterations {
        let mut idx = [0usize; 4];
        for k in 0..4 {
            loop {
                let c = rng.random_range(0..n);
                if !idx[..k].contains(&c) {
                    idx[k] = c;
                    break;
                }
            }
        }
        let (f, t): (Vec<DVec2>, Vec<DVec2>) = idx.iter().map(|&i| (from[i], to[i])).unzip();
        let Some(h) = fit(&f, &t) else { continue };
        let count = inliers_of(&h).iter().filter(|&&b| b).count();
        if best.as_ref().is_none_or(|(c, _)| count > *c) {
            best = Some((count, h));
            if count == n {
                break;
            }
        }
    }
    let (_, h) = best?;
    // Refit on the inliers (twice: the refit's own inliers, then once more), weighted, so the
    // precise matches set the estimate; the sample's inliers stand if a refit degenerates.
    let mut est = Estimate { h, inliers: inliers_of(&h) };
    for _ in 0..2 {
        let keep: Vec<usize> = (0..n).filter(|&i| est.inliers[i]).collect();
        let (f, t): (Vec<DVec2>, Vec<DVec2>) = keep.iter().map(|&i| (from[i], to[i])).unzip();
        let wk: Vec<f64> = keep.iter().map(|&i| weights[i]).collect();
        match fit_weighted(&f, &t, &wk) {
            Some(r) => est = Estimate { h: r, inliers: inliers_of(&r) },
            None => break,
        }
    }
    Some(est)
}

/// Mean distance (px) between the images of a w x h view's four corners under `est` and under
/// `truth`; `None` if either sends a corner to infinity.
pub fn corner_error(est: &DMat3, truth: &DMat3, w: usize, h: usize) -> Option<f64> {
    let (x1, y1) = ((w.max(1) - 1) as f64, (h.max(1) - 1) as f64);
    let corners = [DVec2::new(0.0, 0.0), DVec2::new(x1, 0.0), DVec2::new(x1, y1), DVec2::new(0.0, y1)];
    let mut sum = 0.0;
    for c in corners {
        sum += (apply(est, c)? - apply(truth, c)?).length();
    }
    let e = sum / 4.0;
    e.is_finite().then_some(e)
}

/// A seeded random homography of a w x h image: each corner moves by up to `range` x the side
/// in x and in y (uniform), and H maps the original corners to the moved ones.
pub fn random(w: usize, h: usize, range: f64, seed: u64) -> DMat3 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (x1, y1) = ((w.max(1) - 1) as f64, (h.max(1) - 1) as f64);
    let from = [DVec2::new(0.0, 0.0), DVec2::new(x1, 0.0), DVec2::new(x1, y1), DVec2::new(0.0, y1)];
    let mut jitter = |side: f64| if range > 0.0 { rng.random_range(-range..=range) * side } else { 0.0 };
    let to: Vec<DVec2> = from.iter().map(|p| *p + DVec2::new(jitter(w as f64), jitter(h as f64))).collect();
    fit(&from, &to).unwrap_or(DMat3::IDENTITY)
}

/// Area of the convex hull of `pts` (Andrew's monotone chain, then the shoelace formula); 0 for
/// fewer than 3 points or collinear ones.
pub fn hull_area(pts: &[DVec2]) -> f64 {
    let mut p: Vec<DVec2> = pts.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return 0.0;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let n = hull.len();
    (0..n).map(|i| hull[i].perp_dot(hull[(i + 1) % n])).sum::<f64>().abs() / 2.0
}

/// The translation by (tx, ty).
pub fn translation(tx: f64, ty: f64) -> DMat3 {
    DMat3::from_translation(DVec2::new(tx, ty))
}
