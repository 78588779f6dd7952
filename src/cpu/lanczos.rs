//! cpu::lanczos: the antialiased Lanczos downscale (Pillow's way of shrinking), in f64: on each
//! axis the kernel sinc(t) sinc(t / lobes) widened by the shrink, taps past the edge dropped and
//! the weights renormalised; separable.

fn kernel(t: f64, a: f64) -> f64 {
    let sinc = |t: f64| if t.abs() < 1e-6 { 1.0 } else { (std::f64::consts::PI * t).sin() / (std::f64::consts::PI * t) };
    if t.abs() >= a {
        0.0
    } else {
        sinc(t) * sinc(t / a)
    }
}

/// One axis: per output index, its source taps and their normalised weights.
fn taps(s: usize, d: usize, a: f64) -> Vec<Vec<(usize, f64)>> {
    let scale = d as f64 / s as f64;
    let wide = (1.0 / scale).max(1.0);
    (0..d)
        .map(|o| {
            let c = (o as f64 + 0.5) / scale - 0.5;
            let lo = (c - a * wide).floor().max(0.0) as usize;
            let hi = ((c + a * wide).ceil().max(0.0) as usize).min(s - 1);
            let w: Vec<(usize, f64)> = (lo..=hi).map(|i| (i, kernel((i as f64 - c) / wide, a))).collect();
            let sum: f64 = w.iter().map(|t| t.1).sum();
            w.into_iter().map(|(i, v)| (i, v / sum)).collect()
        })
        .collect()
}

/// Downscales the w x h plane `src` to ow x oh (each side no larger than the source's) with
/// `lobes` lobes.
pub fn lanczos(src: &[f32], (w, h): (usize, usize), (ow, oh): (usize, usize), lobes: u32) -> Vec<f32> {
    let a = f64::from(lobes);
    let (tx, ty) = (taps(w, ow, a), taps(h, oh, a));
    let mut out = vec![0.0f32; ow * oh];
    for (y, ry) in ty.iter().enumerate() {
        for (x, rx) in tx.iter().enumerate() {
            let mut acc = 0.0f64;
            for &(j, b) in ry {
                for &(i, c) in rx {
                    acc += b * c * f64::from(src[j * w + i]);
                }
            }
            out[y * ow + x] = acc as f32;
        }
    }
    out
}
