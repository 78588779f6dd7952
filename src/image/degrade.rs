//! Degradations that make a low-resolution input from a ground-truth image (training and eval):
//! `Bicubic` = antialiased bicubic downscale by s (Keys a = -0.5, support scaled by s, as PIL and
//! MATLAB's imresize do), `Gaussian` = the paper's Gaussian blur (sigma = 0.5 s, see `sigma`)
//! followed by decimation by s. Either way the ground truth is first cropped to a multiple of s.
//! Any real factor works the same way ([`degrade_by`]), with the sizes of `image::factor`.

use crate::image::factor::Factor;
use crate::image::plane::Plane;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Degrade {
    Bicubic,
    Gaussian,
}

/// Gaussian sigma for scale s: 0.5 * s (0.5 px of blur per unit of scale: the classic
/// anti-aliasing choice for decimation by s).
pub fn sigma(s: usize) -> f64 {
    0.5 * s as f64
}

/// Crops `hr` to a multiple of s and returns (ground truth, low-resolution input).
pub fn degrade(hr: &Plane, s: usize, how: Degrade) -> (Plane, Plane) {
    degrade_by(hr, Factor::int(s), how)
}

/// [`degrade`] by any factor f: the low-resolution side is floor(side / f) ([`Factor::low_len`]),
/// the ground truth is cropped to round(that x f) ([`Factor::out_len`]), and the Gaussian
/// protocol blurs by 0.5 f. At an integer f this is the integer protocol exactly.
pub fn degrade_by(hr: &Plane, f: Factor, how: Degrade) -> (Plane, Plane) {
    let (gt, (lw, lh)) = crop_for(hr, f);
    let lr = match how {
        Degrade::Bicubic => downscale_to(&gt, lw, lh),
        Degrade::Gaussian => decimate_to(&gaussian_blur(&gt, 0.5 * f.value()), lw, lh),
    };
    (gt, lr)
}

/// The ground truth a degradation by f starts from (`hr` cropped to round(floor(side / f) x f)
/// a side) and the low-resolution size it makes (floor(side / f), at least 1).
pub fn crop_for(hr: &Plane, f: Factor) -> (Plane, (usize, usize)) {
    let (lw, lh) = (f.low_len(hr.w).max(1), f.low_len(hr.h).max(1));
    (hr.crop(0, 0, f.out_len(lw).min(hr.w), f.out_len(lh).min(hr.h)), (lw, lh))
}

fn keys_half(x: f64) -> f64 {
    let a = -0.5;
    let x = x.abs();
    if x < 1.0 {
        ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
    } else if x < 2.0 {
        ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a
    } else {
        0.0
    }
}

/// 1-D antialiased downscale of `src` to `n` samples, by sf = len / n: each output averages the
/// input under the cubic stretched by sf, weights normalised, taps clamped at the edges.
fn down_1d(src: &[f64], n: usize) -> Vec<f64> {
    let sf = src.len() as f64 / n as f64;
    (0..n)
        .map(|o| {
            let c = (o as f64 + 0.5) * sf;
            let lo = (c - 2.0 * sf).floor() as i64;
            let hi = (c + 2.0 * sf).ceil() as i64;
            let (mut acc, mut wsum) = (0.0, 0.0);
            for i in lo..hi {
                let wt = keys_half((i as f64 + 0.5 - c) / sf);
                let idx = i.clamp(0, src.len() as i64 - 1) as usize;
                acc += wt * src[idx];
                wsum += wt;
            }
            acc / wsum
        })
        .collect()
}

/// The antialiased bicubic downscale by s of a plane whose sides are multiples of s.
pub fn downscale_aa(p: &Plane, s: usize) -> Plane {
    downscale_to(p, p.w / s, p.h / s)
}

/// The antialiased bicubic downscale of `p` to ow x oh (factors p.w / ow and p.h / oh).
pub fn downscale_to(p: &Plane, ow: usize, oh: usize) -> Plane {
    let mut rows = vec![0.0f64; ow * p.h];
    for y in 0..p.h {
        let r: Vec<f64> = p.data[y * p.w..(y + 1) * p.w].iter().map(|&v| v as f64).collect();
        rows[y * ow..(y + 1) * ow].copy_from_slice(&down_1d(&r, ow));
    }
    let mut out = vec![0.0f32; ow * oh];
    for x in 0..ow {
        let col: Vec<f64> = (0..p.h).map(|y| rows[y * ow + x]).collect();
        for (y, v) in down_1d(&col, oh).into_iter().enumerate() {
            out[y * ow + x] = v as f32;
        }
    }
    Plane::new(ow, oh, out)
}

/// Separable Gaussian blur, radius ceil(3 sigma), edges replicated.
pub fn gaussian_blur(p: &Plane, sigma: f64) -> Plane {
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let ks: f64 = k.iter().sum();
    let pass = |src: &[f64], w: usize, h: usize, horiz: bool| -> Vec<f64> {
        let mut out = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut a = 0.0;
                for (j, kv) in k.iter().enumerate() {
                    let d = j as i64 - r;
                    let (sx, sy) = if horiz {
                        ((x as i64 + d).clamp(0, w as i64 - 1) as usize, y)
                    } else {
                        (x, (y as i64 + d).clamp(0, h as i64 - 1) as usize)
                    };
                    a += kv * src[sy * w + sx];
                }
                out[y * w + x] = a / ks;
            }
        }
        out
    };
    let src: Vec<f64> = p.data.iter().map(|&v| v as f64).collect();
    let t = pass(&src, p.w, p.h, true);
    let o = pass(&t, p.w, p.h, false);
    Plane::new(p.w, p.h, o.into_iter().map(|v| v as f32).collect())
}

/// The centre of each s x s block: pixel (s*x + s/2, s*y + s/2) for odd s; for even s the centre
/// lies between the middle two rows and columns, so it is their mean (2x2 pixels). Either way the
/// low-resolution grid lines up with bicubic's half-pixel centres and the decimation commutes
/// with flips and transposes, as the dihedral training augmentation and `--method ten-x8` assume.
/// (Keeping pixel s/2 for even s shifted the image by half a pixel, in a direction each flip
/// reverses.)
pub fn decimate(p: &Plane, s: usize) -> Plane {
    let (ow, oh) = (p.w / s, p.h / s);
    let taps: &[usize] = if s % 2 == 1 { &[s / 2] } else { &[s / 2 - 1, s / 2] };
    let n = (taps.len() * taps.len()) as f32;
    let mut d = Vec::with_capacity(ow * oh);
    for y in 0..oh {
        for x in 0..ow {
            let sum: f32 = taps.iter().flat_map(|&dy| taps.iter().map(move |&dx| p.at(x * s + dx, y * s + dy))).sum();
            d.push(sum / n);
        }
    }
    Plane::new(ow, oh, d)
}

/// Decimation of `p` to ow x oh: [`decimate`] when both factors are one integer; otherwise each
/// low-resolution pixel o is the bilinear sample of `p` at the centre of its footprint,
/// (o + 0.5) w / ow - 0.5 (likewise y; edges clamped), which at integer factors is the same
/// centre [`decimate`] takes (the pixel at odd s, the mean of the middle two at even s).
pub fn decimate_to(p: &Plane, ow: usize, oh: usize) -> Plane {
    if p.w.is_multiple_of(ow) && p.h.is_multiple_of(oh) && p.w / ow == p.h / oh {
        return decimate(p, p.w / ow);
    }
    // (index, weight) pairs of the two bilinear taps of each output sample along one axis.
    let taps = |n: usize, len: usize| -> Vec<(usize, usize, f64)> {
        (0..n)
            .map(|o| {
                let c = ((o as f64 + 0.5) * len as f64 / n as f64 - 0.5).clamp(0.0, (len - 1) as f64);
                let i = c.floor() as usize;
                (i, (i + 1).min(len - 1), c - i as f64)
            })
            .collect()
    };
    let (tx, ty) = (taps(ow, p.w), taps(oh, p.h));
    let mut d = Vec::with_capacity(ow * oh);
    for &(y0, y1, fy) in &ty {
        for &(x0, x1, fx) in &tx {
            let at = |x: usize, y: usize| p.at(x, y) as f64;
            let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
            let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
            d.push((top * (1.0 - fy) + bottom * fy) as f32);
        }
    }
    Plane::new(ow, oh, d)
}

/// Adds seeded Gaussian noise of `sigma_levels` 8-bit gray levels (sigma / 255 in [0, 1] units)
/// to a low-resolution image, clamped to [0, 1] as a sensor's output is: the read noise of an
/// uncooled LWIR sensor on its low-resolution grid. sigma 0 returns the image unchanged.
pub fn add_noise(p: &Plane, sigma_levels: f64, seed: u64) -> Plane {
    use rand::{Rng, SeedableRng};
    if sigma_levels <= 0.0 {
        return p.clone();
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let sigma = sigma_levels / 255.0;
    let data = p
        .data
        .iter()
        .map(|&v| {
            // Box-Muller: one normal deviate from two uniforms in (0, 1].
            let (u1, u2): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            (v as f64 + sigma * z).clamp(0.0, 1.0) as f32
        })
        .collect();
    Plane::new(p.w, p.h, data)
}

/// The sigma of white noise in `p`, 8-bit gray levels, by Immerkaer's estimator ("Fast noise
/// variance estimation", CVIU 1996) on the flattest part of the frame. The 3x3 mask
/// [1 -2 1; -2 4 -2; 1 -2 1] cancels planes and ramps and turns noise of sigma s into a response
/// of sigma 6 s (mean |response| = 6 s sqrt(2/pi)). Sensor noise covers the whole frame while
/// edges and texture do not, so the frame is cut into blocks of 16x16 responses and the estimate
/// is the mean |response| of the block at the 5th percentile (the flattest blocks), divided by
/// that percentile's value on pure noise ([`FLAT_BLOCK_BIAS`]): a photo textured in most places
/// still reads as clean where it has a few smooth blocks, which a median over all pixels does
/// not. Frames with fewer than 16 blocks fall back to the median |response| over all pixels
/// (s = median / (0.6745 * 6)). Needs at least 3x3 pixels (0 otherwise).
pub fn noise_sigma(p: &Plane) -> f64 {
    if p.w < 3 || p.h < 3 {
        return 0.0;
    }
    let (rw, rh) = (p.w - 2, p.h - 2);
    let mut r = Vec::with_capacity(rw * rh);
    for y in 1..p.h - 1 {
        for x in 1..p.w - 1 {
            let at = |dx: usize, dy: usize| f64::from(p.data[(y + dy - 1) * p.w + x + dx - 1]);
            let edges = at(1, 0) + at(0, 1) + at(2, 1) + at(1, 2);
            let corners = at(0, 0) + at(2, 0) + at(0, 2) + at(2, 2);
            r.push((4.0 * at(1, 1) - 2.0 * edges + corners).abs());
        }
    }
    let (bx, by) = (rw / NOISE_BLOCK, rh / NOISE_BLOCK);
    if bx * by < 16 {
        let mid = r.len() / 2;
        let (_, m, _) = r.select_nth_unstable_by(mid, f64::total_cmp);
        return *m / (0.6745 * 6.0) * 255.0;
    }
    let mut blocks: Vec<f64> = (0..bx * by)
        .map(|b| {
            let (x0, y0) = ((b % bx) * NOISE_BLOCK, (b / bx) * NOISE_BLOCK);
            let sum: f64 = (y0..y0 + NOISE_BLOCK).map(|y| r[y * rw + x0..y * rw + x0 + NOISE_BLOCK].iter().sum::<f64>()).sum();
            sum / (NOISE_BLOCK * NOISE_BLOCK) as f64
        })
        .collect();
    let k = blocks.len() / 20;
    let (_, m, _) = blocks.select_nth_unstable_by(k, f64::total_cmp);
    *m / (6.0 * (2.0 / std::f64::consts::PI).sqrt()) / FLAT_BLOCK_BIAS * 255.0
}

/// Side of the blocks of [`noise_sigma`], in mask responses.
const NOISE_BLOCK: usize = 16;

/// The 5th-percentile block of [`noise_sigma`] on pure white noise reads this fraction of its
/// sigma (simulated: 0.870 at 16 to 63 blocks, 0.863 at 285, 0.861 at 1209).
pub const FLAT_BLOCK_BIAS: f64 = 0.865;
