//! Training data: photos loaded as gray luma in [0, 1], degraded whole (so patch borders are not
//! artificially sharp) and upscaled back by bicubic; then 36x36 patch pairs drawn in a fixed order
//! from (seed, epoch): random positions (with optional dihedral augmentation) or the paper's
//! stride grid, shuffled. A producer thread prepares batches while the GPU trains.

use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver};

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::image::degrade::{crop_for, degrade_by, Degrade};
use crate::image::factor::{Factor, FactorRange};
use crate::image::imageio;
use crate::image::plane::Plane;

/// One image: ground truth, its degraded low-resolution copy, and that copy's bicubic upscale
/// (the network's input, same size as the ground truth).
pub struct Pair {
    pub name: String,
    /// The factor the low-resolution copy was made with.
    pub factor: Factor,
    pub gt: Plane,
    pub low: Plane,
    pub input: Plane,
}

/// A mixture of degradations for training (`ten train --mix`): real low-resolution sensors blur
/// more or less than an antialiased bicubic downscale, and raw uncooled-LWIR frames are noisy.
/// Each image gets `variants` degraded copies: copy 0 is the clean bicubic protocol, copy 1 the
/// clean Gaussian protocol (sigma 0.5 s); every further copy draws bicubic or Gaussian (sigma
/// uniform in `blur` x s) with even odds, then noise of sigma uniform in `noise_min`..`noise`
/// 8-bit levels on the low-resolution image. With `noise_min` > 0 (a model for noisy frames)
/// copies 0 and 1 are drawn that way too, so no copy is clean. The draws come from (seed,
/// image, copy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mix {
    pub variants: usize,
    pub blur: (f64, f64),
    pub noise: f64,
    pub noise_min: f64,
}

impl Default for Mix {
    /// 4 copies, blur 0.35..0.65 s around the paper's 0.5 s, noise up to 3 levels (an uncooled
    /// sensor's temporal noise on a frame stretched to 8 bits is 1-3 levels).
    fn default() -> Mix {
        Mix { variants: 4, blur: (0.35, 0.65), noise: 3.0, noise_min: 0.0 }
    }
}

/// What [`estimate_mix_noise`] measured: the median over the frames of each frame's noise sigma
/// (8-bit levels, `degrade::noise_sigma`), how many frames, and the mixture's noise level drawn
/// from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseEstimate {
    pub median_sigma: f64,
    pub frames: usize,
    pub level: f64,
}

/// The mixture's largest noise sigma for training frames of one camera (`--mix-noise auto`): twice
/// the median of their measured noise sigmas, rounded to 0.1 and at most 64, so that the uniform
/// draw 0..level centres on the camera's own noise. Compressed or clean frames measure about 0
/// (8-bit quantisation and codecs leave flat areas exactly flat) and get no noise; raw uncooled
/// frames stretched to 8 bits measure several levels. Frames load as training loads them.
pub fn estimate_mix_noise(dir: &Path) -> Result<NoiseEstimate> {
    let mut sigmas = Vec::new();
    for p in imageio::image_files(dir)? {
        sigmas.push(crate::image::degrade::noise_sigma(&imageio::load_luma(&p)?));
    }
    if sigmas.is_empty() {
        return Err(Error::Usage(format!("{}: no images to measure the noise of", dir.display())));
    }
    sigmas.sort_by(f64::total_cmp);
    let median_sigma = sigmas[sigmas.len() / 2];
    let level = ((2.0 * median_sigma * 10.0).round() / 10.0).min(64.0);
    Ok(NoiseEstimate { median_sigma, frames: sigmas.len(), level })
}

impl Mix {
    /// The low-resolution copy `j` (of size `low`) of ground truth `gt`, by factor `f`.
    fn degrade(&self, gt: &Plane, f: Factor, low: (usize, usize), seed: u64, img: usize, j: usize) -> Plane {
        use crate::image::degrade::{add_noise, decimate_to, downscale_to, gaussian_blur};
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((img as u64) << 20) ^ (j as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
        let (lw, lh) = low;
        match j {
            0 if self.noise_min <= 0.0 => downscale_to(gt, lw, lh),
            1 if self.noise_min <= 0.0 => decimate_to(&gaussian_blur(gt, 0.5 * f.value()), lw, lh),
            _ => {
                let low = if rng.random_bool(0.5) {
                    downscale_to(gt, lw, lh)
                } else {
                    let sg = rng.random_range(self.blur.0..=self.blur.1) * f.value();
                    decimate_to(&gaussian_blur(gt, sg), lw, lh)
                };
                let lo = self.noise_min.max(0.0);
                let n = rng.random_range(lo..=self.noise.max(lo));
                add_noise(&low, n, rng.random())
            }
        }
    }
}

/// The factors each image is degraded by: one, a fixed list (a copy per factor: validation of a
/// multi-scale model), or `copies` draws from a range per image, stratified (copy j draws from
/// the j-th of `copies` equal parts of the range) and seeded by (seed, image, copy).
#[derive(Clone, Debug, PartialEq)]
pub enum Scales {
    One(Factor),
    List(Vec<Factor>),
    Range { range: FactorRange, copies: usize, seed: u64 },
}

impl Scales {
    /// The factors of image `img`.
    pub fn of(&self, img: usize) -> Vec<Factor> {
        match self {
            Scales::One(f) => vec![*f],
            Scales::List(v) => v.clone(),
            Scales::Range { range, copies, seed } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005C_A1E5 ^ ((img as u64) << 24));
                let n = (*copies).max(1);
                (0..n).map(|j| range.at((j as f64 + rng.random::<f64>()) / n as f64)).collect()
            }
        }
    }

    /// The largest factor (images must hold 4 low-resolution pixels a side at it).
    pub fn max(&self) -> Factor {
        match self {
            Scales::One(f) => *f,
            Scales::List(v) => v.iter().copied().fold(Factor::int(2), |a, b| if b > a { b } else { a }),
            Scales::Range { range, .. } => range.hi,
        }
    }

    /// Copies each image gives (before a mixture's).
    pub fn copies(&self) -> usize {
        match self {
            Scales::One(_) => 1,
            Scales::List(v) => v.len(),
            Scales::Range { copies, .. } => (*copies).max(1),
        }
    }
}

/// Loads every image of `dir`, optionally centre-cropped to at most `crop` x `crop` (0 = whole).
/// Images whose (cropped) ground truth is smaller than `min_side` or than 4 low-resolution
/// pixels at the largest factor on a side are left out; they come back as `skipped`, one
/// "name: why" line each. Each image gives a pair per factor of `scales`, and with `mix`,
/// `mix.variants` pairs per factor (see [`Mix`]) instead of one degraded by `how`.
pub fn load_pairs(dir: &Path, scales: &Scales, how: Degrade, crop: usize, min_side: usize, mix: Option<(Mix, u64)>) -> Result<Loaded> {
    let mut out = Loaded { pairs: Vec::new(), skipped: Vec::new() };
    let fmax = scales.max();
    for (img, p) in imageio::image_files(dir)?.into_iter().enumerate() {
        let mut hr = imageio::load_luma(&p)?;
        if crop > 0 && (hr.w > crop || hr.h > crop) {
            let (cw, ch) = (hr.w.min(crop), hr.h.min(crop));
            hr = hr.crop((hr.w - cw) / 2, (hr.h - ch) / 2, cw, ch);
        }
        let need = min_side.max(fmax.out_len(4));
        let side = |n: usize| fmax.out_len(fmax.low_len(n));
        if side(hr.w) < need || side(hr.h) < need {
            out.skipped.push(format!("{}: {}x{} is smaller than {need}x{need} (patch or 4 x scale)", p.display(), hr.w, hr.h));
            continue;
        }
        let name: String = p.file_name().unwrap_or_default().to_string_lossy().into();
        let many = scales.copies() > 1;
        for (k, f) in scales.of(img).into_iter().enumerate() {
            let tag = if many { format!("@{f}") } else { String::new() };
            match mix {
                None => {
                    let (gt, lr) = degrade_by(&hr, f, how);
                    let input = lr.resize(gt.w, gt.h);
                    out.pairs.push(Pair { name: format!("{name}{tag}"), factor: f, gt, low: lr, input });
                }
                Some((m, seed)) => {
                    let (gt, low_size) = crop_for(&hr, f);
                    for j in 0..m.variants.max(1) {
                        // Copy k of a multi-scale set draws its mixture from its own stream.
                        let low = m.degrade(&gt, f, low_size, seed ^ (k as u64).wrapping_mul(0x9E37_79B9), img, j);
                        let input = low.resize(gt.w, gt.h);
                        out.pairs.push(Pair { name: format!("{name}{tag}#{j}"), factor: f, gt: gt.clone(), low, input });
                    }
                }
            }
        }
    }
    if out.pairs.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no image large enough to train or validate on ({} skipped{})",
            dir.display(),
            out.skipped.len(),
            out.skipped.first().map(|w| format!("; {w}")).unwrap_or_default()
        )));
    }
    Ok(out)
}

/// What `load_pairs` read: the usable images and one line per image left out.
pub struct Loaded {
    pub pairs: Vec<Pair>,
    pub skipped: Vec<String>,
}

/// How patches are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// `per_epoch` patches at uniform random positions of uniformly chosen images.
    Random { per_epoch: usize, augment: bool },
    /// Every patch on a `stride` grid, shuffled each epoch (the paper: stride 6).
    Grid { stride: usize },
    /// `per_epoch` patches at positions drawn in proportion to the ground truth's gradient energy
    /// inside the patch (plus a floor of a tenth of the mean, so flat regions still appear):
    /// flat sky teaches the network nothing. Positions on a 2-px grid.
    Energy { per_epoch: usize, augment: bool },
}

/// Gradient energy of every patch position (top-left on a `step` grid) of one image: the sum
/// over the patch of squared horizontal and vertical differences of `gt`, from an integral image.
fn patch_energies(gt: &Plane, patch: usize, step: usize) -> Vec<(u32, u32, f64)> {
    let (w, h) = (gt.w, gt.h);
    let mut ii = vec![0.0f64; (w + 1) * (h + 1)];
    for y in 0..h {
        let mut row = 0.0;
        for x in 0..w {
            let v = gt.at(x, y) as f64;
            let dx = if x + 1 < w { gt.at(x + 1, y) as f64 - v } else { 0.0 };
            let dy = if y + 1 < h { gt.at(x, y + 1) as f64 - v } else { 0.0 };
            row += dx * dx + dy * dy;
            ii[(y + 1) * (w + 1) + x + 1] = ii[y * (w + 1) + x + 1] + row;
        }
    }
    let sum = |x0: usize, y0: usize| {
        let (x1, y1) = (x0 + patch, y0 + patch);
        ii[y1 * (w + 1) + x1] - ii[y0 * (w + 1) + x1] - ii[y1 * (w + 1) + x0] + ii[y0 * (w + 1) + x0]
    };
    let mut out = Vec::new();
    for y in (0..=h - patch).step_by(step) {
        for x in (0..=w - patch).step_by(step) {
            out.push((x as u32, y as u32, sum(x, y).max(0.0)));
        }
    }
    out
}

#[derive(Clone, Copy, Debug)]
struct Spot {
    img: u32,
    x: u32,
    y: u32,
    /// Dihedral transform 0..8 (0 = identity).
    t: u8,
}

/// The patch positions of one epoch, in order: (image, x, y) of each patch's top-left corner.
pub fn epoch_positions(pairs: &[Pair], patch: usize, sampling: Sampling, seed: u64, epoch: u64) -> Vec<(usize, usize, usize)> {
    epoch_spots(pairs, patch, sampling, seed, epoch).into_iter().map(|s| (s.img as usize, s.x as usize, s.y as usize)).collect()
}

/// The patches of one epoch, in order.
fn epoch_spots(pairs: &[Pair], patch: usize, sampling: Sampling, seed: u64, epoch: u64) -> Vec<Spot> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (epoch.wrapping_mul(0x9E37_79B9_7F4A_7C15)));
    match sampling {
        Sampling::Random { per_epoch, augment } => (0..per_epoch)
            .map(|_| {
                let img = rng.random_range(0..pairs.len());
                let p = &pairs[img];
                let x = rng.random_range(0..=p.gt.w - patch);
                let y = rng.random_range(0..=p.gt.h - patch);
                let t = if augment { rng.random_range(0..8u8) } else { 0 };
                Spot { img: img as u32, x: x as u32, y: y as u32, t }
            })
            .collect(),
        Sampling::Energy { per_epoch, augment } => {
            let mut spots = Vec::new();
            let mut cum = Vec::new();
            for (i, p) in pairs.iter().enumerate() {
                for (x, y, e) in patch_energies(&p.gt, patch, 2) {
                    spots.push((i as u32, x, y));
                    cum.push(e);
                }
            }
            let floor = 0.1 * cum.iter().sum::<f64>() / cum.len().max(1) as f64;
            let mut acc = 0.0;
            for c in cum.iter_mut() {
                acc += *c + floor.max(1e-12);
                *c = acc;
            }
            (0..per_epoch)
                .map(|_| {
                    let r = rng.random_range(0.0..acc.max(1e-12));
                    let k = cum.partition_point(|&c| c <= r).min(spots.len().saturating_sub(1));
                    let (img, x, y) = spots[k];
                    let t = if augment { rng.random_range(0..8u8) } else { 0 };
                    Spot { img, x, y, t }
                })
                .collect()
        }
        Sampling::Grid { stride } => {
            let mut v = Vec::new();
            for (i, p) in pairs.iter().enumerate() {
                for y in (0..=p.gt.h - patch).step_by(stride) {
                    for x in (0..=p.gt.w - patch).step_by(stride) {
                        v.push(Spot { img: i as u32, x: x as u32, y: y as u32, t: 0 });
                    }
                }
            }
            v.shuffle(&mut rng);
            v
        }
    }
}

pub fn patches_per_epoch(pairs: &[Pair], patch: usize, sampling: Sampling) -> usize {
    match sampling {
        Sampling::Random { per_epoch, .. } | Sampling::Energy { per_epoch, .. } => per_epoch,
        Sampling::Grid { stride } => pairs.iter().map(|p| ((p.gt.h - patch) / stride + 1) * ((p.gt.w - patch) / stride + 1)).sum(),
    }
}

fn cut(p: &Plane, s: Spot, patch: usize, out: &mut Vec<f32>) {
    for yy in 0..patch {
        for xx in 0..patch {
            // Dihedral transform of the patch coordinates: bit 0 flips x, bit 1 flips y, bit 2
            // transposes.
            let (mut a, mut b) = (xx, yy);
            if s.t & 4 != 0 {
                std::mem::swap(&mut a, &mut b);
            }
            if s.t & 1 != 0 {
                a = patch - 1 - a;
            }
            if s.t & 2 != 0 {
                b = patch - 1 - b;
            }
            out.push(p.at(s.x as usize + a, s.y as usize + b));
        }
    }
}

/// A batch: inputs and ground truths, plain N x 1 x patch x patch.
pub struct Batch {
    pub epoch: u64,
    pub index: u64,
    pub input: Vec<f32>,
    pub gt: Vec<f32>,
}

/// Starts a thread producing the batches of epochs `epoch..`, beginning at batch `first` of the
/// first epoch (resume). An epoch's last partial batch is dropped. Ends when the receiver goes.
pub fn producer(
    pairs: std::sync::Arc<Vec<Pair>>,
    patch: usize,
    batch: usize,
    sampling: Sampling,
    seed: u64,
    epoch: u64,
    first: u64,
) -> Receiver<Batch> {
    let (tx, rx) = sync_channel(3);
    std::thread::spawn(move || {
        let mut e = epoch;
        let mut start = first;
        loop {
            let spots = epoch_spots(&pairs, patch, sampling, seed, e);
            for (bi, chunk) in spots.chunks_exact(batch).enumerate().skip(start as usize) {
                let mut input = Vec::with_capacity(batch * patch * patch);
                let mut gt = Vec::with_capacity(batch * patch * patch);
                for s in chunk {
                    let p = &pairs[s.img as usize];
                    cut(&p.input, *s, patch, &mut input);
                    cut(&p.gt, *s, patch, &mut gt);
                }
                if tx.send(Batch { epoch: e, index: bi as u64, input, gt }).is_err() {
                    return;
                }
            }
            e += 1;
            start = 0;
        }
    });
    rx
}
