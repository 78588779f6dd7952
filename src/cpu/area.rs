//! cpu::area: the area-averaging downscale (OpenCV's INTER_AREA when shrinking), in f64: each
//! output pixel the mean of the source it covers, partial pixels weighted by their overlap.

/// Downscales the w x h plane `src` to ow x oh (each side no larger than the source's).
pub fn area(src: &[f32], (w, h): (usize, usize), (ow, oh): (usize, usize)) -> Vec<f32> {
    // Separable: the weights of one axis, per output pixel, as (source index, overlap share).
    let weights = |s: usize, d: usize| -> Vec<Vec<(usize, f64)>> {
        (0..d)
            .map(|x| {
                let (b0, b1) = (x as f64 * s as f64 / d as f64, (x + 1) as f64 * s as f64 / d as f64);
                let (i0, i1) = (b0.floor() as usize, (b1.ceil() as usize).min(s));
                (i0..i1).map(|i| (i, (b1.min(i as f64 + 1.0) - b0.max(i as f64)) * d as f64 / s as f64)).filter(|&(_, w)| w > 0.0).collect()
            })
            .collect()
    };
    let (wx, wy) = (weights(w, ow), weights(h, oh));
    let mut out = vec![0.0f32; ow * oh];
    for (y, ry) in wy.iter().enumerate() {
        for (x, rx) in wx.iter().enumerate() {
            let mut acc = 0.0f64;
            for &(j, a) in ry {
                for &(i, b) in rx {
                    acc += a * b * src[j * w + i] as f64;
                }
            }
            out[y * ow + x] = acc as f32;
        }
    }
    out
}
