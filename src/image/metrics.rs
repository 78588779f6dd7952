//! Image quality metrics on 8-bit gray scale: PSNR and SSIM, with an s-pixel border excluded.

use crate::image::plane::Plane;

/// Values are clamped to [0, 1] and rounded to 8 bits first (as a saved image would be).
fn q(v: f32) -> f64 {
    (v.clamp(0.0, 1.0) * 255.0).round() as f64
}

/// PSNR in dB (peak 255) over the image less `border` pixels on each side.
pub fn psnr(a: &Plane, b: &Plane, border: usize) -> f64 {
    assert_eq!((a.w, a.h), (b.w, b.h));
    let mut se = 0.0;
    let mut n = 0usize;
    for y in border..a.h.saturating_sub(border) {
        for x in border..a.w.saturating_sub(border) {
            let d = q(a.at(x, y)) - q(b.at(x, y));
            se += d * d;
            n += 1;
        }
    }
    if se == 0.0 {
        return f64::INFINITY;
    }
    10.0 * (255.0f64 * 255.0 / (se / n as f64)).log10()
}

/// SSIM (Wang et al. 2004) on 8-bit values: Gaussian window sigma 1.5 (truncated at 3.5 sigma,
/// 11x11), K1 = 0.01, K2 = 0.03, L = 255, population covariances; the mean of the SSIM map over
/// the pixels whose window lies inside the image less `border`. This is scikit-image's
/// `structural_similarity(gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
/// data_range=255)` on the border-cropped images (it too averages only where the window fits).
pub fn ssim(a: &Plane, b: &Plane, border: usize) -> f64 {
    assert_eq!((a.w, a.h), (b.w, b.h));
    let (w, h) = (a.w.saturating_sub(2 * border), a.h.saturating_sub(2 * border));
    let r = 5usize;
    if w < 2 * r + 1 || h < 2 * r + 1 {
        return f64::NAN;
    }
    let g: Vec<f64> = (0..=2 * r).map(|i| (-((i as f64 - r as f64).powi(2)) / (2.0 * 1.5 * 1.5)).exp()).collect();
    let gs: f64 = g.iter().sum();
    let g: Vec<f64> = g.iter().map(|v| v / gs).collect();
    let px = |p: &Plane, x: usize, y: usize| q(p.at(x + border, y + border));
    let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
    // Separable filtering of x, y, x^2, y^2, xy: horizontal then vertical, valid region only.
    let mut hz = vec![[0.0f64; 5]; (w - 2 * r) * h];
    for y in 0..h {
        for x in 0..w - 2 * r {
            let mut acc = [0.0f64; 5];
            for (j, gv) in g.iter().enumerate() {
                let (u, v) = (px(a, x + j, y), px(b, x + j, y));
                acc[0] += gv * u;
                acc[1] += gv * v;
                acc[2] += gv * u * u;
                acc[3] += gv * v * v;
                acc[4] += gv * u * v;
            }
            hz[y * (w - 2 * r) + x] = acc;
        }
    }
    let (mut total, mut n) = (0.0f64, 0usize);
    for y in 0..h - 2 * r {
        for x in 0..w - 2 * r {
            let mut m = [0.0f64; 5];
            for (j, gv) in g.iter().enumerate() {
                let hv = hz[(y + j) * (w - 2 * r) + x];
                for k in 0..5 {
                    m[k] += gv * hv[k];
                }
            }
            let (mu_a, mu_b) = (m[0], m[1]);
            let (va, vb, cov) = (m[2] - mu_a * mu_a, m[3] - mu_b * mu_b, m[4] - mu_a * mu_b);
            total += ((2.0 * mu_a * mu_b + c1) * (2.0 * cov + c2)) / ((mu_a * mu_a + mu_b * mu_b + c1) * (va + vb + c2));
            n += 1;
        }
    }
    total / n as f64
}
