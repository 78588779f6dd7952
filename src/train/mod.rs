//! Training TEN on the GPU kernels: recipe (presets, schedules), the loop, validation PSNR after
//! every epoch, atomic checkpoints with optimizer state, and exact resume.

pub mod data;
pub mod reference;
pub mod step;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use crate::degrade::Degrade;
use crate::engine::Engine;
use crate::error::{Error, Result};
use crate::kernels::adam::AdamStep;
use crate::metrics::psnr;
use crate::model::Weights;
use crate::network::{enhance, GpuNet, Workspace};
use data::{load_pairs, patches_per_epoch, producer, Mix, Pair, Sampling};
use step::{Loss, Opt, Trainer};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OptKind {
    Sgd,
    Adam,
}

/// Learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Schedule {
    /// lr * gamma^(number of multiples of `every` epochs reached, counting only up to `until`).
    Step { every: u64, gamma: f32, until: u64 },
    /// Linear warm-up over `warmup` steps, then cosine from lr down to lr * floor at the end.
    Cosine { floor: f32, warmup: u64 },
}

#[derive(Clone, Debug)]
pub struct Config {
    pub scale: u32,
    pub data: PathBuf,
    pub val: PathBuf,
    pub out: PathBuf,
    pub preset: String,
    pub opt: OptKind,
    pub lr: f32,
    pub schedule: Schedule,
    pub momentum: f32,
    pub wd: f32,
    pub epochs: u64,
    pub batch: usize,
    pub patch: usize,
    pub sampling: Sampling,
    pub degrade: Degrade,
    /// Train on a mixture of degradations instead of `degrade` alone; validation then averages
    /// the clean bicubic and Gaussian protocols (the mixture's first two copies).
    pub mix: Option<Mix>,
    pub loss: Loss,
    pub seed: u64,
    pub checkpoint_every: u64,
    pub val_crop: usize,
    pub init: Option<PathBuf>,
    /// Start from `Weights::identity_init` instead of plain He.
    pub identity_init: bool,
    /// Without `init`: start from the shipped model of `scale`.
    pub init_shipped: bool,
    /// Score `val` before the first step (epoch 0 in the log) and count that model as the best
    /// so far.
    pub validate_first: bool,
    pub max_steps: Option<u64>,
    pub resume: bool,
    pub command: String,
    /// No progress bar and no periodic lines on stderr (the JSON lines still go to stdout).
    pub quiet: bool,
}

impl Config {
    pub fn lr_at(&self, step: u64, epoch: u64, total_steps: u64) -> f32 {
        match self.schedule {
            Schedule::Step { every, gamma, until } => {
                let k = epoch.min(until) / every.max(1);
                self.lr * gamma.powi(k as i32)
            }
            Schedule::Cosine { floor, warmup } => {
                if step < warmup {
                    return self.lr * (step + 1) as f32 / warmup as f32;
                }
                let t = ((step - warmup) as f64 / total_steps.saturating_sub(warmup).max(1) as f64).min(1.0);
                let c = 0.5 * (1.0 + (std::f64::consts::PI * t).cos());
                self.lr * (floor + (1.0 - floor) * c as f32)
            }
        }
    }

    /// Where the weights of a fresh run come from, for the recipe line.
    fn init_name(&self) -> String {
        match (&self.init, self.init_shipped, self.identity_init) {
            (Some(p), _, _) => format!("file:{}", p.display()),
            (None, true, _) => format!("shipped-x{}", self.scale),
            (None, false, true) => "identity+he".into(),
            (None, false, false) => "he".into(),
        }
    }

    /// A one-line description of the recipe, stored in every checkpoint.
    pub fn recipe(&self) -> String {
        format!(
            "preset {} init {} opt {:?} lr {} schedule {:?} momentum {} wd {} epochs {} batch {} patch {} sampling {:?} degrade {} loss {:?} seed {}",
            self.preset, self.init_name(), self.opt, self.lr, self.schedule, self.momentum, self.wd, self.epochs, self.batch, self.patch, self.sampling,
            self.mix.map_or(format!("{:?}", self.degrade), |m| format!("{m:?}")), self.loss, self.seed
        )
    }
}

impl Config {
    /// Refuses values that have no meaning (the CLI's parsers refuse them first; this guards
    /// library callers): each message names the flag, the value and the valid range.
    pub fn validate(&self) -> Result<()> {
        let bad = |flag: &str, v: String, range: &str| Err(Error::Usage(format!("--{flag} {v}: outside {range}")));
        if !(2..=8).contains(&self.scale) {
            return bad("scale", self.scale.to_string(), "2..=8");
        }
        if !(self.lr.is_finite() && self.lr > 0.0 && self.lr <= 1.0) {
            return bad("lr", self.lr.to_string(), "(0, 1]");
        }
        if !(self.wd.is_finite() && (0.0..1.0).contains(&self.wd)) {
            return bad("weight-decay", self.wd.to_string(), "[0, 1)");
        }
        if !(1..=1024).contains(&self.batch) {
            return bad("batch", self.batch.to_string(), "1..=1024");
        }
        if !(crate::model::RECEPTIVE_FIELD..=256).contains(&self.patch) {
            return bad("patch", self.patch.to_string(), &format!("{}..=256 (the receptive field)", crate::model::RECEPTIVE_FIELD));
        }
        if self.epochs == 0 {
            return bad("epochs", "0".into(), "1..=100000");
        }
        match self.sampling {
            Sampling::Grid { stride: 0 } => return bad("grid-stride", "0".into(), "1..=4096"),
            Sampling::Random { per_epoch: 0, .. } => return bad("patches-per-epoch", "0".into(), "1..=10^8"),
            _ => {}
        }
        if self.val_crop != 0 && self.val_crop < 16 {
            return bad("val-crop", self.val_crop.to_string(), "0 or 16..=65536");
        }
        if self.max_steps == Some(0) {
            return bad("max-steps", "0".into(), "1..=10^12");
        }
        Ok(())
    }
}

/// Training recipes; `ten train --preset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// The paper: He init, SGD lr 1e-3 (momentum 0.9, coupled weight decay 5e-4), lr / 10 at
    /// epochs 30 and 60, 100 epochs, batch 128, every 36x36 patch on a stride-6 grid, Gaussian
    /// degradation, mean squared error.
    Paper,
    /// Faster: identity initialisation, Adam lr 5e-4 (100 warm-up steps, then cosine to 1%),
    /// batch 64, 6400 random 36x36 patches per epoch with flips/transposes, 40 epochs, bicubic
    /// degradation, mean squared error.
    Fast,
    /// Camera adaptation (self-supervised: each frame is its own ground truth): starts from the
    /// shipped model of --scale (or --init), Adam lr 5e-5 (no warm-up, cosine to 1 %), batch 64,
    /// 3200 random patches per epoch with flips/transposes, 10 epochs, the degradation mixture
    /// (--mix), mean squared error; --val is scored before the first step, so best.safetensors
    /// is never worse on it than the model the run started from.
    Adapt,
}

impl Config {
    /// The preset's full recipe; callers override fields afterwards.
    pub fn preset(p: Preset, scale: u32, data: PathBuf, val: PathBuf, out: PathBuf) -> Config {
        let paper = p == Preset::Paper;
        let adapt = p == Preset::Adapt;
        Config {
            scale,
            data,
            val,
            out,
            preset: format!("{p:?}").to_lowercase(),
            opt: if paper { OptKind::Sgd } else { OptKind::Adam },
            lr: if paper {
                1e-3
            } else if adapt {
                5e-5
            } else {
                5e-4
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
                10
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
            // The mission's "MSE": the mean over pixels. Caffe's 1/(2N) sum convention (the paper's
            // eq. 4) is `--loss caffe`; at lr 1e-3 it diverged within 3 steps here.
            loss: Loss::Mean,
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
            quiet: false,
        }
    }
}

/// Where the loop stands; saved in checkpoints.
#[derive(Clone, Copy, Debug, Default)]
pub struct Progress {
    pub step: u64,
    pub epoch: u64,
    /// Next batch of `epoch` to train on.
    pub next_batch: u64,
    pub best_gain: f64,
}

pub fn last_path(out: &Path) -> PathBuf {
    out.join("last.safetensors")
}
pub fn best_path(out: &Path) -> PathBuf {
    out.join("best.safetensors")
}

/// FNV-1a 64 over the names, sizes and bytes of the files of `dir`, sorted: a manifest hash.
pub fn manifest_hash(dir: &Path) -> Result<String> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: &[u8]| {
        for &x in b {
            h ^= x as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for f in crate::imageio::image_files(dir)? {
        let bytes = std::fs::read(&f).map_err(|e| Error::io(&f, e))?;
        eat(f.file_name().unwrap_or_default().as_encoded_bytes());
        eat(&(bytes.len() as u64).to_le_bytes());
        eat(&bytes);
    }
    Ok(format!("fnv1a64:{h:016x}"))
}

/// The commit this binary was built from (`git describe --dirty` at build time).
fn git_commit() -> String {
    env!("TEN_GIT_COMMIT").to_string()
}

/// Validation: mean PSNR of bicubic and of the model over `val` (border s excluded).
pub fn validate(engine: &Engine, w: &Weights, val: &[Pair], ws: &Workspace) -> Result<(f64, f64)> {
    let net = GpuNet::new(engine, w)?;
    let s = w.scale as usize;
    let (mut pb, mut pm) = (0.0, 0.0);
    for p in val {
        let out = enhance(engine, &net, ws, &p.low)?;
        pb += psnr(&p.input, &p.gt, s);
        pm += psnr(&out, &p.gt, s);
    }
    Ok((pb / val.len() as f64, pm / val.len() as f64))
}

pub fn run(engine: &Engine, cfg: &Config) -> Result<Progress> {
    cfg.validate()?;
    let s = cfg.scale as usize;
    let t_load = Instant::now();
    let train = load_pairs(&cfg.data, s, cfg.degrade, 0, cfg.patch, cfg.mix.map(|m| (m, cfg.seed)))?;
    let val_mix = cfg.mix.map(|m| (Mix { variants: 2, ..m }, cfg.seed));
    let val = load_pairs(&cfg.val, s, cfg.degrade, cfg.val_crop, 0, val_mix)?;
    for w in train.skipped.iter().chain(&val.skipped) {
        eprintln!("warning: skipped {w}");
    }
    let (pairs, val) = (Arc::new(train.pairs), val.pairs);
    std::fs::create_dir_all(&cfg.out).map_err(|e| Error::io(&cfg.out, e))?;
    let ppe = patches_per_epoch(&pairs, cfg.patch, cfg.sampling);
    let steps_per_epoch = (ppe / cfg.batch) as u64;
    if steps_per_epoch == 0 {
        return Err(Error::Usage(format!("{ppe} patches per epoch is less than one batch of {}", cfg.batch)));
    }
    let total_steps = steps_per_epoch * cfg.epochs;
    let manifest = manifest_hash(&cfg.data)?;
    eprintln!(
        "train: {} images{} ({}), {} validation pairs, {ppe} patches/epoch = {steps_per_epoch} steps, {} epochs; loaded in {:.1}s",
        pairs.len() / cfg.mix.map_or(1, |m| m.variants.max(1)),
        cfg.mix.map_or(String::new(), |m| format!(" x {} degraded copies", m.variants)),
        manifest,
        val.len(),
        cfg.epochs,
        t_load.elapsed().as_secs_f64()
    );

    let (mut weights, mut prog, opt_state) = if cfg.resume && last_path(&cfg.out).exists() {
        let path = last_path(&cfg.out);
        let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
        let (w, extra) = Weights::from_bytes(&bytes, &path)?;
        if w.scale != cfg.scale {
            return Err(Error::weights(&path, format!("checkpoint is x{}, --scale is {}", w.scale, cfg.scale)));
        }
        let g = |k: &str| -> Result<u64> {
            w.meta.get(k).and_then(|v| v.parse().ok()).ok_or_else(|| Error::weights(&path, format!("checkpoint lacks {k}")))
        };
        let prog = Progress {
            step: g("step")?,
            epoch: g("epoch")?,
            next_batch: g("next_batch")?,
            best_gain: w.meta.get("best_val_gain_db").and_then(|v| v.parse().ok()).unwrap_or(f64::NEG_INFINITY),
        };
        let find = |n: &str| extra.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
        let st = (find("opt.m"), find("opt.v"));
        eprintln!("train: resuming {} at step {}, epoch {}, batch {}", path.display(), prog.step, prog.epoch, prog.next_batch);
        (w, prog, Some(st))
    } else {
        let w = match &cfg.init {
            Some(p) => {
                let mut w = Weights::load(p)?;
                w.meta.insert("init".into(), format!("from {}", p.display()));
                w.scale = cfg.scale;
                w
            }
            None if cfg.init_shipped => {
                let mut w = Weights::shipped(cfg.scale)
                    .ok_or_else(|| Error::Usage(format!("no shipped x{} model to start from; give --init", cfg.scale)))??;
                w.meta.insert("init".into(), format!("from the shipped x{} model", cfg.scale));
                w
            }
            None if cfg.identity_init => Weights::identity_init(cfg.scale, cfg.seed),
            None => Weights::he_init(cfg.scale, cfg.seed),
        };
        (w, Progress { best_gain: f64::NEG_INFINITY, ..Default::default() }, None)
    };
    let trainer = Trainer::new(engine, &weights.params, cfg.batch, cfg.patch)?;
    if let Some((Some(m), Some(v))) = opt_state {
        trainer.set_opt_state(engine, &m, &v);
    }
    let vmax = val.iter().map(|p| p.gt.w.max(p.gt.h)).max().unwrap_or(16) + 2 * crate::model::RADIUS;
    let ws = Workspace::new(engine, vmax.min(crate::tiling::max_region(512 << 20, engine.max_binding())), s)?;
    let init_meta = weights.meta.get("init").cloned().unwrap_or_default();
    let commit = git_commit();

    let save = |w: &mut Weights, prog: &Progress, extra_meta: &[(&str, String)]| -> Result<()> {
        w.meta.insert("step".into(), prog.step.to_string());
        w.meta.insert("epoch".into(), prog.epoch.to_string());
        w.meta.insert("next_batch".into(), prog.next_batch.to_string());
        w.meta.insert("best_val_gain_db".into(), format!("{:.4}", prog.best_gain));
        w.meta.insert("recipe".into(), cfg.recipe());
        w.meta.insert("command".into(), cfg.command.clone());
        w.meta.insert("data_manifest".into(), manifest.clone());
        w.meta.insert("commit".into(), commit.clone());
        w.meta.insert("init".into(), init_meta.clone());
        for (k, v) in extra_meta {
            w.meta.insert((*k).into(), v.clone());
        }
        Ok(())
    };

    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(cfg.out.join("log.jsonl"))
        .map_err(|e| Error::io(cfg.out.join("log.jsonl"), e))?;
    if cfg.validate_first && prog.step == 0 {
        // Epoch 0: the starting model on --val, the best so far until an epoch beats it.
        let (pb, pm) = validate(engine, &weights, &val, &ws)?;
        let line = serde_json::json!({
            "epoch": 0, "step": 0, "lr": 0.0, "train_loss": null,
            "val_psnr_bicubic": pb, "val_psnr_model": pm, "val_gain_db": pm - pb, "seconds": 0.0,
        });
        writeln!(log, "{line}").map_err(|e| Error::io(cfg.out.join("log.jsonl"), e))?;
        println!("{line}");
        prog.best_gain = pm - pb;
        save(&mut weights, &prog, &[("val_psnr_bicubic", format!("{pb:.4}")), ("val_psnr_model", format!("{pm:.4}"))])?;
        weights.save(&best_path(&cfg.out), true, &Vec::new())?;
    }
    let rx = producer(pairs.clone(), cfg.patch, cfg.batch, cfg.sampling, cfg.seed, prog.epoch, prog.next_batch);
    let t0 = Instant::now();
    let step0 = prog.step;
    // A progress bar on a terminal, plain lines every 20 steps otherwise.
    let bar = (!cfg.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let b = indicatif::ProgressBar::new(cfg.max_steps.unwrap_or(total_steps).min(total_steps));
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps {per_sec} eta {eta} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_position(prog.step);
        b
    });
    let (mut loss_sum, mut loss_n) = (0.0f64, 0u64);
    let mut t_epoch = Instant::now();
    while prog.epoch < cfg.epochs && cfg.max_steps.is_none_or(|m| prog.step < m) {
        let b = rx.recv().map_err(|_| Error::Usage("data producer stopped".into()))?;
        debug_assert_eq!((b.epoch, b.index), (prog.epoch, prog.next_batch));
        let lr = cfg.lr_at(prog.step, prog.epoch, total_steps);
        let opt = match cfg.opt {
            OptKind::Sgd => Opt::Sgd { lr, momentum: cfg.momentum, wd: cfg.wd },
            OptKind::Adam => Opt::Adam(AdamStep { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, wd: cfg.wd, t: prog.step + 1 }),
        };
        let loss = trainer.step(engine, &b.input, &b.gt, cfg.loss, opt)?;
        if !loss.is_finite() {
            return Err(Error::Diverged { step: prog.step, loss });
        }
        loss_sum += loss;
        loss_n += 1;
        prog.step += 1;
        prog.next_batch += 1;
        let epoch_end = prog.next_batch == steps_per_epoch;
        let sps = t0.elapsed().as_secs_f64() / (prog.step - step0) as f64;
        match &bar {
            Some(b) => {
                b.set_position(prog.step);
                b.set_message(format!("epoch {} lr {lr:.2e} loss {:.6}", prog.epoch, loss_sum / loss_n as f64));
            }
            None if !cfg.quiet && prog.step % 20 == 0 => {
                eprintln!("step {} epoch {} lr {:.2e} loss {:.6} ({sps:.2} s/step)", prog.step, prog.epoch, lr, loss_sum / loss_n as f64);
            }
            None => {}
        }
        if epoch_end {
            prog.epoch += 1;
            prog.next_batch = 0;
        }
        let ckpt = cfg.checkpoint_every > 0 && prog.step % cfg.checkpoint_every == 0;
        if epoch_end || ckpt || cfg.max_steps == Some(prog.step) {
            weights.params = trainer.read_params(engine)?;
            let (m, v) = trainer.read_opt_state(engine)?;
            let extra = vec![("opt.m".to_string(), m), ("opt.v".to_string(), v)];
            if epoch_end {
                let (pb, pm) = validate(engine, &weights, &val, &ws)?;
                let gain = pm - pb;
                let line = serde_json::json!({
                    "epoch": prog.epoch, "step": prog.step, "lr": lr,
                    "train_loss": loss_sum / loss_n.max(1) as f64,
                    "val_psnr_bicubic": pb, "val_psnr_model": pm, "val_gain_db": gain,
                    "seconds": t_epoch.elapsed().as_secs_f64(),
                });
                writeln!(log, "{line}").map_err(|e| Error::io(cfg.out.join("log.jsonl"), e))?;
                match &bar {
                    Some(b) => b.println(line.to_string()),
                    None => println!("{line}"),
                }
                (loss_sum, loss_n) = (0.0, 0);
                t_epoch = Instant::now();
                if gain > prog.best_gain {
                    prog.best_gain = gain;
                    save(&mut weights, &prog, &[("val_psnr_bicubic", format!("{pb:.4}")), ("val_psnr_model", format!("{pm:.4}"))])?;
                    weights.save(&best_path(&cfg.out), true, &Vec::new())?;
                }
            }
            save(&mut weights, &prog, &[])?;
            weights.save(&last_path(&cfg.out), true, &extra)?;
        }
    }
    Ok(prog)
}
