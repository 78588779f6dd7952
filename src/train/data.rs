//! Training data: photos loaded as gray luma in [0, 1], degraded whole (so patch borders are not
//! artificially sharp) and upscaled back by bicubic; then 36x36 patch pairs drawn in a fixed order
//! from (seed, epoch): random positions (with optional dihedral augmentation) or the paper's
//! stride grid, shuffled. A producer thread prepares batches while the GPU trains.

use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver};

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::degrade::{degrade, Degrade};
use crate::error::{Error, Result};
use crate::imageio::{self, LoadLimits, Range};
use crate::plane::Plane;

/// One image: ground truth, its degraded low-resolution copy, and that copy's bicubic upscale
/// (the network's input, same size as the ground truth).
pub struct Pair {
    pub name: String,
    pub gt: Plane,
    pub low: Plane,
    pub input: Plane,
}

/// Loads every image of `dir`, optionally centre-cropped to at most `crop` x `crop` (0 = whole).
pub fn load_pairs(dir: &Path, s: usize, how: Degrade, crop: usize) -> Result<Vec<Pair>> {
    imageio::image_files(dir)?
        .iter()
        .map(|p| {
            let f = imageio::load(p, LoadLimits::default(), Range::Full)?;
            let mut hr = f.luma;
            if crop > 0 && (hr.w > crop || hr.h > crop) {
                let (cw, ch) = (hr.w.min(crop), hr.h.min(crop));
                hr = hr.crop((hr.w - cw) / 2, (hr.h - ch) / 2, cw, ch);
            }
            if hr.w < 4 * s || hr.h < 4 * s {
                return Err(Error::image(p, format!("{}x{} is too small for x{s}", hr.w, hr.h)));
            }
            let (gt, lr) = degrade(&hr, s, how);
            let input = lr.upscale(s);
            Ok(Pair { name: p.file_name().unwrap_or_default().to_string_lossy().into(), gt, low: lr, input })
        })
        .collect()
}

/// How patches are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// `per_epoch` patches at uniform random positions of uniformly chosen images.
    Random { per_epoch: usize, augment: bool },
    /// Every patch on a `stride` grid, shuffled each epoch (the paper: stride 6).
    Grid { stride: usize },
}

#[derive(Clone, Copy, Debug)]
struct Spot {
    img: u32,
    x: u32,
    y: u32,
    /// Dihedral transform 0..8 (0 = identity).
    t: u8,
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
        Sampling::Random { per_epoch, .. } => per_epoch,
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
