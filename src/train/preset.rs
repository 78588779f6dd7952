//! The training recipes (`ten train --preset`): the paper's, a faster one, camera adaptation.
//! Each is a full [`Config`]; callers override fields afterwards.

use std::path::PathBuf;

use super::data::{Mix, Sampling};
use super::step::Loss;
use super::{Config, OptKind, Schedule};
use crate::image::degrade::Degrade;

/// Training recipes; `ten train --preset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Preset {
    /// The paper: He init, SGD lr 1e-3 (momentum 0.9, coupled weight decay 5e-4), lr / 10 at
    /// epochs 30 and 60, 100 epochs, batch 128, every 36x36 patch on a stride-6 grid, Gaussian
    /// degradation, mean squared error.
    Paper,
    /// Faster: identity initialisation, Adam lr 2e-3 (100 warm-up steps, then cosine to 1%),
    /// batch 64, 6400 random 36x36 patches per epoch with flips/transposes, 40 epochs, bicubic
    /// degradation, mean squared error (the best row of the equal-budget ablation,
    /// `weights/README.md`; at lr 1e-3 the squared error led the absolute error).
    Fast,
    /// Camera adaptation (self-supervised: each frame is its own ground truth): starts from the
    /// shipped model of --scale (or --init), Adam lr 5e-4 (no warm-up, cosine to 1 %), batch 64,
    /// 3200 random patches per epoch with flips/transposes, 20 epochs, the degradation mixture
    /// (--mix), mean squared error; --val is scored before the first step, so best.safetensors
    /// is never worse on it than the model the run started from. (On 30 LWIR frames, lr 5e-4
    /// for 20 epochs beat lr 5e-5 for 10 on the camera's other frames: `docs/training.md`.)
    Adapt,
}

impl Config {
    /// The preset's full recipe; callers override fields afterwards.
    pub fn preset(p: Preset, scale: u32, data: PathBuf, val: PathBuf, out: PathBuf) -> Config {
        let paper = p == Preset::Paper;
        let adapt = p == Preset::Adapt;
        Config {
            scale,
            factors: None,
            data,
            val,
            out,
            preset: format!("{p:?}").to_lowercase(),
            opt: if paper { OptKind::Sgd } else { OptKind::Adam },
            // `fast`: the best of its ablation (x0.5, x1, x2 and x4 of the former 5e-4).
            lr: if paper {
                1e-3
            } else if adapt {
                5e-4
            } else {
                2e-3
            },
            schedule: if paper {
                Schedule::Step { every: 30, gamma: 0.1, until: 60 }
            } else {
                Schedule::Cosine { floor: 0.01, warmup: if adapt { 0 } else { 100 } }
            },
            momentum: 0.9,
            wd: if paper { 5e-4 } else { 0.0 },
            epochs: if paper {
                100
            } else if adapt {
                20
            } else {
                40
            },
            batch: if paper { 128 } else { 64 },
            patch: 36,
            sampling: if paper {
                Sampling::Grid { stride: 6 }
            } else {
                Sampling::Random { per_epoch: if adapt { 3200 } else { 6400 }, augment: true }
            },
            degrade: if paper { Degrade::Gaussian } else { Degrade::Bicubic },
            mix: adapt.then(Mix::default),
            mix_noise_auto: adapt,
            // The mission's "MSE": the mean over pixels. Caffe's 1/(2N) sum convention (the paper's
            // eq. 4) is `--loss caffe`; at lr 1e-3 it diverged within 3 steps here. `--loss l1`
            // led the squared error at `fast`'s former lr 5e-4 and trailed it at 1e-3.
            loss: Loss::Mean,
            loss_margin: 0,
            seed: 1,
            checkpoint_every: 50,
            val_crop: 256,
            init: None,
            identity_init: !paper,
            init_shipped: adapt,
            validate_first: adapt,
            max_steps: None,
            resume: false,
            command: String::new(),
            conv: crate::net::conv::ConvChoice::Auto,
        }
    }
}
