//! Image quality metrics on 8-bit gray scale: PSNR and SSIM, with an s-pixel border excluded.

use crate::plane::Plane;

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
