//! cpu::bicubic: OpenCV INTER_CUBIC (Keys a = -0.75, half-pixel centres, clamped taps), by an
//! integer factor (`bicubic`) or to any output size with independent x and y factors
//! (`bicubic_to`: `cv2.resize(src, (out_w, out_h), interpolation=INTER_CUBIC)`), or by an exact
//! factor (`bicubic_region` with `op::Resize::by_factors`: `cv2.resize(src, None, fx=fx, fy=fy)`).

use crate::kernels::op::Resize;

/// Keys' cubic weights for the 4 taps at fractional offset t (OpenCV's interpolateCubic).
pub(crate) fn cubic_weights(t: f64) -> [f64; 4] {
    const A: f64 = -0.75;
    let w0 = ((A * (t + 1.0) - 5.0 * A) * (t + 1.0) + 8.0 * A) * (t + 1.0) - 4.0 * A;
    let w1 = ((A + 2.0) * t - (A + 3.0)) * t * t + 1.0;
    let w2 = ((A + 2.0) * (1.0 - t) - (A + 3.0)) * (1.0 - t) * (1.0 - t) + 1.0;
    [w0, w1, w2, 1.0 - w0 - w1 - w2]
}

/// Upscales each of `planes` w x h planes to (w*s) x (h*s). Separable: rows first, then columns.
pub fn bicubic(src: &[f32], planes: usize, w: usize, h: usize, s: usize) -> Vec<f32> {
    bicubic_to(src, planes, w, h, w * s, h * s)
}

/// Resizes each of `planes` w x h planes to ow x oh: destination pixel d samples source
/// (d + 0.5) w / ow - 0.5 (likewise y), as OpenCV does when given the output size.
pub fn bicubic_to(src: &[f32], planes: usize, w: usize, h: usize, ow: usize, oh: usize) -> Vec<f32> {
    bicubic_region(src, planes, (w, h), Resize::to_size(ow, oh), (0, 0), (ow, oh))
}

/// The rw x rh window at output coordinates (x0, y0) of the resize `r` of `planes` w x h planes
/// (destination d samples source (d + 0.5) ratio - 0.5, [`Resize::ratios`]). The window may reach outside the output (negative x0, or past ow): taps stay clamped
/// to the source, so those pixels continue the image as if its edges were replicated (the
/// network's border, `net::network::BORDER`).
pub fn bicubic_region(
    src: &[f32],
    planes: usize,
    (w, h): (usize, usize),
    r: Resize,
    (x0, y0): (i64, i64),
    (rw, rh): (usize, usize),
) -> Vec<f32> {
    assert_eq!(src.len(), planes * w * h);
    let (rx, ry) = r.ratios(w, h);
    let taps = |d: i64, size: usize, ratio: f64| -> ([usize; 4], [f64; 4]) {
        let f = (d as f64 + 0.5) * ratio - 0.5;
        let b = f.floor();
        let wts = cubic_weights(f - b);
        let mut idx = [0usize; 4];
        for (j, v) in idx.iter_mut().enumerate() {
            *v = (b as i64 - 1 + j as i64).clamp(0, size as i64 - 1) as usize;
        }
        (idx, wts)
    };
    let xt: Vec<_> = (0..rw as i64).map(|x| taps(x0 + x, w, rx)).collect();
    let yt: Vec<_> = (0..rh as i64).map(|y| taps(y0 + y, h, ry)).collect();
    let mut out = vec![0.0f32; planes * rw * rh];
    for p in 0..planes {
        let sp = &src[p * w * h..(p + 1) * w * h];
        // Horizontal pass: h rows x rw.
        let mut tmp = vec![0.0f64; h * rw];
        for y in 0..h {
            for (x, (ix, wx)) in xt.iter().enumerate() {
                tmp[y * rw + x] = (0..4).map(|j| wx[j] * sp[y * w + ix[j]] as f64).sum();
            }
        }
        for (y, (iy, wy)) in yt.iter().enumerate() {
            for x in 0..rw {
                let v: f64 = (0..4).map(|j| wy[j] * tmp[iy[j] * rw + x]).sum();
                out[p * rw * rh + y * rw + x] = v as f32;
            }
        }
    }
    out
}
