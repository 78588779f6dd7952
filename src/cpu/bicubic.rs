//! cpu::bicubic: OpenCV INTER_CUBIC (Keys a = -0.75, half-pixel centres, clamped taps).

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
    assert_eq!(src.len(), planes * w * h);
    let (ow, oh) = (w * s, h * s);
    let taps = |d: usize, size: usize| -> ([usize; 4], [f64; 4]) {
        let f = (d as f64 + 0.5) / s as f64 - 0.5;
        let b = f.floor();
        let wts = cubic_weights(f - b);
        let mut idx = [0usize; 4];
        for (j, v) in idx.iter_mut().enumerate() {
            *v = (b as i64 - 1 + j as i64).clamp(0, size as i64 - 1) as usize;
        }
        (idx, wts)
    };
    let xt: Vec<_> = (0..ow).map(|x| taps(x, w)).collect();
    let yt: Vec<_> = (0..oh).map(|y| taps(y, h)).collect();
    let mut out = vec![0.0f32; planes * ow * oh];
    for p in 0..planes {
        let sp = &src[p * w * h..(p + 1) * w * h];
        // Horizontal pass: h rows x ow.
        let mut tmp = vec![0.0f64; h * ow];
        for y in 0..h {
            for (x, (ix, wx)) in xt.iter().enumerate() {
                tmp[y * ow + x] = (0..4).map(|j| wx[j] * sp[y * w + ix[j]] as f64).sum();
            }
        }
        for (y, (iy, wy)) in yt.iter().enumerate() {
            for x in 0..ow {
                let v: f64 = (0..4).map(|j| wy[j] * tmp[iy[j] * ow + x]).sum();
                out[p * ow * oh + y * ow + x] = v as f32;
            }
        }
    }
    out
}
