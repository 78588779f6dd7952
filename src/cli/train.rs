//! `ten train`: trains one model per scale on the GPU kernels; presets give the paper's recipe
//! or a faster one, and every flag overrides its preset.

use std::path::PathBuf;
use std::process::ExitCode;

use ten::degrade::Degrade;
use ten::train::data::Sampling;
use ten::train::step::Loss;
use ten::train::{self, Config, OptKind, Schedule};
use ten::{AdapterChoice, Engine, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// The paper: SGD lr 1e-3 (momentum 0.9, coupled weight decay 5e-4), lr / 10 at epochs 30
    /// and 60, 100 epochs, batch 128, every 36x36 patch on a stride-6 grid, Gaussian degradation,
    /// Caffe's EuclideanLoss.
    Paper,
    /// Faster: identity initialisation, Adam lr 5e-4 (100 warm-up steps, then cosine to 1%),
    /// batch 64, 6400 random 36x36 patches per epoch with flips/transposes, 40 epochs, bicubic
    /// degradation, mean squared error.
    Fast,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InitMode {
    He,
    Identity,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder of training photos (PNG/JPEG/TIFF; colour is converted to luma).
    #[arg(long)]
    data: PathBuf,
    /// Folder of validation photos (PSNR after every epoch; best checkpoint chosen on it).
    #[arg(long)]
    val: PathBuf,
    /// Upscaling factor of the model.
    #[arg(long, default_value_t = 2)]
    scale: u32,
    /// Run directory: last.safetensors (checkpoint), best.safetensors, log.jsonl.
    #[arg(short, long)]
    out: PathBuf,
    #[arg(long, value_enum, default_value_t = Preset::Paper)]
    preset: Preset,
    /// Continue from OUT/last.safetensors (same seed stream, same step count).
    #[arg(long)]
    resume: bool,
    /// Start from these weights instead of He initialisation (e.g. x3 from a trained x2).
    #[arg(long)]
    init: Option<PathBuf>,
    /// Initialisation: he (the paper) or identity (He plus an identity path, so training starts
    /// at bicubic quality). Default: he for paper, identity for fast.
    #[arg(long, value_enum)]
    init_mode: Option<InitMode>,
    #[arg(long, value_enum)]
    optimizer: Option<OptKind>,
    #[arg(long)]
    lr: Option<f32>,
    #[arg(long)]
    epochs: Option<u64>,
    #[arg(long)]
    batch: Option<usize>,
    /// Random patches per epoch (switches to random sampling).
    #[arg(long)]
    patches_per_epoch: Option<usize>,
    /// Every patch on this grid stride, shuffled per epoch (switches to grid sampling).
    #[arg(long)]
    grid_stride: Option<usize>,
    #[arg(long, value_enum)]
    degrade: Option<Degrade>,
    #[arg(long, value_enum)]
    loss: Option<Loss>,
    #[arg(long)]
    weight_decay: Option<f32>,
    /// Patch side (ground truth and input).
    #[arg(long, default_value_t = 36)]
    patch: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also checkpoint every N steps (0: at epoch ends only).
    #[arg(long, default_value_t = 50)]
    checkpoint_every: u64,
    /// Validate on centre crops of at most N x N pixels (0: whole images).
    #[arg(long, default_value_t = 256)]
    val_crop: usize,
    /// Stop after this many steps in total (checkpointed).
    #[arg(long)]
    max_steps: Option<u64>,
    #[arg(long)]
    adapter: Option<String>,
}

pub fn config(a: &Args) -> Config {
    let paper = a.preset == Preset::Paper;
    let sampling = match (a.grid_stride, a.patches_per_epoch) {
        (Some(stride), _) => Sampling::Grid { stride },
        (None, Some(per_epoch)) => Sampling::Random { per_epoch, augment: !paper },
        (None, None) if paper => Sampling::Grid { stride: 6 },
        (None, None) => Sampling::Random { per_epoch: 6400, augment: true },
    };
    Config {
        scale: a.scale,
        data: a.data.clone(),
        val: a.val.clone(),
        out: a.out.clone(),
        preset: format!("{:?}", a.preset).to_lowercase(),
        opt: a.optimizer.unwrap_or(if paper { OptKind::Sgd } else { OptKind::Adam }),
        lr: a.lr.unwrap_or(if paper { 1e-3 } else { 5e-4 }),
        schedule: if paper { Schedule::Step { every: 30, gamma: 0.1, until: 60 } } else { Schedule::Cosine { floor: 0.01, warmup: 100 } },
        momentum: 0.9,
        wd: a.weight_decay.unwrap_or(if paper { 5e-4 } else { 0.0 }),
        epochs: a.epochs.unwrap_or(if paper { 100 } else { 40 }),
        batch: a.batch.unwrap_or(if paper { 128 } else { 64 }),
        patch: a.patch,
        sampling,
        degrade: a.degrade.unwrap_or(if paper { Degrade::Gaussian } else { Degrade::Bicubic }),
        loss: a.loss.unwrap_or(if paper { Loss::Caffe } else { Loss::Mean }),
        seed: a.seed,
        checkpoint_every: a.checkpoint_every,
        val_crop: a.val_crop,
        init: a.init.clone(),
        identity_init: a.init_mode.unwrap_or(if paper { InitMode::He } else { InitMode::Identity }) == InitMode::Identity,
        max_steps: a.max_steps,
        resume: a.resume,
        command: std::env::args().collect::<Vec<_>>().join(" "),
    }
}

pub fn run(a: Args) -> Result<ExitCode> {
    let cfg = config(&a);
    let engine = Engine::new(&AdapterChoice { name: a.adapter.clone() })?;
    eprintln!("ten: {}", engine.describe());
    eprintln!("recipe: {}", cfg.recipe());
    let p = train::run(&engine, &cfg)?;
    eprintln!("train: stopped at step {}, epoch {}; best val gain {:.3} dB", p.step, p.epoch, p.best_gain);
    Ok(ExitCode::SUCCESS)
}
