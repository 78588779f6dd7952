//! Training TEN on the GPU kernels: the recipe ([`Config`], schedules), the loop, validation PSNR
//! after every epoch, atomic checkpoints with optimizer state, and exact resume. The loop reports
//! through [`Event`]s to a callback and prints nothing (the CLI prints).

pub mod checkpoint;
pub mod data;
mod preset;
pub mod reference;
pub mod step;

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

pub use checkpoint::{best_path, last_path, manifest_hash, Checkpoint, Progress};
pub use preset::Preset;

use crate::engine::Engine;
use crate::error::{Error, Result, Setting};
use crate::image::degrade::Degrade;
use crate::image::factor::{Factor, FactorRange};
use crate::image::metrics::psnr;
use crate::kernels::op::{AdamStep, SgdStep};
use crate::net::model::Weights;
use crate::net::network::{enhance_to, GpuNet, Workspace};
use data::{load_pairs, patches_per_epoch, producer, Mix, Pair, Sampling, Scales};
use step::{Loss, Opt, Trainer};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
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
    /// The model's scale: the factor it trains for, or the nominal one of a multi-scale model.
    pub scale: u32,
    /// Train one model for every factor of this range instead of `scale` alone (`--scale
    /// 1.5..4`): each image gives [`MULTI_COPIES`] copies at factors drawn from it, and
    /// validation averages the whole factors of the range (see [`val_factors`]).
    pub factors: Option<FactorRange>,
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
    /// With `mix`: replace its noise level by one measured on the training frames
    /// ([`data::estimate_mix_noise`]) when the run starts (the adapt preset: the frames are the
    /// camera's own).
    pub mix_noise_auto: bool,
    pub loss: Loss,
    /// Pixels within this many of a patch's edge carry no loss (0: all; 7, the network's
    /// radius: only pixels whose receptive field lies inside the patch).
    pub loss_margin: usize,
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
    /// How the convolutions run (`--conv`); not part of the recipe: a run may resume under
    /// another choice (the results agree to rounding).
    pub conv: crate::net::conv::ConvChoice,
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

    /// The recipe as named values, in the order of its line ([`Config::recipe`]): what a resumed
    /// run compares with its checkpoint's ([`Recipe::change`]).
    pub fn recipe_items(&self) -> Recipe {
        // `noise: auto` until `run_with` has measured the frames; the checkpoints then hold the
        // level used.
        let degrade = self.mix.map_or(format!("{:?}", self.degrade), |m| {
            let noise = match (self.mix_noise_auto, m.noise_min > 0.0) {
                (true, _) => "auto".to_string(),
                (false, false) => format!("{:?}", m.noise),
                (false, true) => format!("{:?}..{:?}", m.noise_min, m.noise),
            };
            format!("Mix {{ variants: {}, blur: {:?}, noise: {noise} }}", m.variants, m.blur)
        });
        let mut items = vec![
            ("preset", self.preset.to_string()),
            ("init", self.init_name()),
            ("opt", format!("{:?}", self.opt)),
            ("lr", self.lr.to_string()),
            ("schedule", format!("{:?}", self.schedule)),
            ("momentum", self.momentum.to_string()),
            ("wd", self.wd.to_string()),
            ("epochs", self.epochs.to_string()),
            ("batch", self.batch.to_string()),
            ("patch", self.patch.to_string()),
            ("sampling", format!("{:?}", self.sampling)),
            ("degrade", degrade),
            ("loss", format!("{:?}", self.loss)),
        ];
        // Only when set, so that the recipe lines of runs without them read as before.
        if self.loss_margin > 0 {
            items.push(("margin", self.loss_margin.to_string()));
        }
        items.push(("seed", self.seed.to_string()));
        if let Some(f) = self.factors {
            items.push(("factors", f.to_string()));
        }
        Recipe(items.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
    }

    /// A one-line description of the recipe, stored in every checkpoint (`key value ...`).
    pub fn recipe(&self) -> String {
        self.recipe_items().line()
    }
}

impl Config {
    /// Refuses values that have no meaning (the CLI's parsers refuse them first; this guards
    /// library callers): each message names the setting, the value and the valid range.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, v: String, range: &str| Err(Error::Usage(format!("{} {v}: outside {range}", Setting(field))));
        if !(2..=8).contains(&self.scale) {
            return bad("Config.scale", self.scale.to_string(), "2..=8");
        }
        if !(self.lr.is_finite() && self.lr > 0.0 && self.lr <= 1.0) {
            return bad("Config.lr", self.lr.to_string(), "(0, 1]");
        }
        if !(self.wd.is_finite() && (0.0..1.0).contains(&self.wd)) {
            return bad("Config.wd", self.wd.to_string(), "[0, 1)");
        }
        if !(1..=1024).contains(&self.batch) {
            return bad("Config.batch", self.batch.to_string(), "1..=1024");
        }
        if !(crate::net::model::RECEPTIVE_FIELD..=256).contains(&self.patch) {
            return bad(
                "Config.patch",
                self.patch.to_string(),
                &format!("{}..=256 (the receptive field)", crate::net::model::RECEPTIVE_FIELD),
            );
        }
        if 2 * self.loss_margin >= self.patch {
            return bad(
                "Config.loss_margin",
                self.loss_margin.to_string(),
                &format!("0..={} (under half of {} {})", (self.patch - 1) / 2, Setting("Config.patch"), self.patch),
            );
        }
        if self.epochs == 0 {
            return bad("Config.epochs", "0".into(), "1..=100000");
        }
        match self.sampling {
            Sampling::Grid { stride: 0 } => return bad("Sampling::Grid.stride", "0".into(), "1..=4096"),
            Sampling::Random { per_epoch: 0, .. } | Sampling::Energy { per_epoch: 0, .. } => {
                return bad("Sampling.per_epoch", "0".into(), "1..=10^8")
            }
            _ => {}
        }
        if self.val_crop != 0 && self.val_crop < 16 {
            return bad("Config.val_crop", self.val_crop.to_string(), "0 or 16..=65536");
        }
        if self.max_steps == Some(0) {
            return bad("Config.max_steps", "0".into(), "1..=10^12");
        }
        Ok(())
    }
}

/// Low-resolution copies per image of a multi-scale run.
pub const MULTI_COPIES: usize = 8;

/// The factors a multi-scale run over `range` validates on: its whole factors, or its ends and
/// middle where it holds fewer than two.
pub fn val_factors(range: FactorRange) -> Vec<Factor> {
    let whole: Vec<Factor> = (2..=8).map(Factor::int).filter(|f| *f >= range.lo && *f <= range.hi).collect();
    if whole.len() >= 2 {
        whole
    } else {
        vec![range.lo, range.at(0.5), range.hi]
    }
}

/// The factors a run trains on and validates on.
fn scales(cfg: &Config) -> (Scales, Scales) {
    match cfg.factors {
        None => (Scales::One(Factor::int(cfg.scale as usize)), Scales::One(Factor::int(cfg.scale as usize))),
        Some(r) => match r.single() {
            Some(f) => (Scales::One(f), Scales::One(f)),
            None => (Scales::Range { range: r, copies: MULTI_COPIES, seed: cfg.seed }, Scales::List(val_factors(r))),
        },
    }
}

/// Validation: mean PSNR of bicubic and of the model over `val` (border of ceil(factor) px
/// excluded), each pair at its own factor.
pub fn validate(engine: &Engine, w: &Weights, val: &[Pair], ws: &Workspace) -> Result<(f64, f64)> {
    Ok(means(&validate_by_factor(engine, w, val, ws)?))
}

/// The mean bicubic and model PSNRs over every pair of [`validate_by_factor`]'s sums.
fn means(per: &[(Factor, f64, f64, usize)]) -> (f64, f64) {
    let n = per.iter().map(|p| p.3).sum::<usize>().max(1) as f64;
    (per.iter().map(|p| p.1).sum::<f64>() / n, per.iter().map(|p| p.2).sum::<f64>() / n)
}

/// [`validate`] per factor: (factor, sum of bicubic PSNRs, sum of model PSNRs, pairs), in the
/// order the factors first appear.
fn validate_by_factor(engine: &Engine, w: &Weights, val: &[Pair], ws: &Workspace) -> Result<Vec<(Factor, f64, f64, usize)>> {
    let net = GpuNet::new(engine, w)?;
    let mut per: Vec<(Factor, f64, f64, usize)> = Vec::new();
    for p in val {
        let out = enhance_to(engine, &net, ws, &p.low, (p.gt.w, p.gt.h))?;
        let border = crate::quality::eval::border(p.factor);
        let (b, m) = (psnr(&p.input, &p.gt, border), psnr(&out, &p.gt, border));
        match per.iter_mut().find(|e| e.0 == p.factor) {
            Some(e) => (e.1, e.2, e.3) = (e.1 + b, e.2 + m, e.3 + 1),
            None => per.push((p.factor, b, m, 1)),
        }
    }
    Ok(per)
}

/// What the training loop reports while it runs.
#[derive(Clone, Debug)]
pub enum Event {
    /// An image left out of the training or validation set, and why.
    Skipped(String),
    /// `mix_noise_auto`: the noise measured in the training frames, and the level the mixture
    /// uses.
    MixNoise(data::NoiseEstimate),
    /// The data is loaded: images (before degraded copies), copies each (with a mixture), the
    /// manifest hash, validation pairs, patches and steps per epoch, epochs, seconds taken.
    Loaded {
        images: usize,
        copies: Option<usize>,
        manifest: String,
        val_pairs: usize,
        patches_per_epoch: usize,
        steps_per_epoch: u64,
        epochs: u64,
        seconds: f64,
    },
    /// Continuing from a checkpoint; `recipe_change` says how this run's recipe differs from
    /// the one the checkpoint was trained with ([`recipe_change`]), when it does.
    Resumed { path: PathBuf, progress: Progress, recipe_change: Option<String> },
    /// The loop starts at `step` of `total` (the last step it will run).
    Started { step: u64, total: u64 },
    /// One step done: its learning rate, the mean loss since the last epoch, seconds per step.
    Step { step: u64, epoch: u64, lr: f32, loss: f64, seconds_per_step: f64 },
    /// One validation: the JSON line also appended to `log.jsonl`.
    Validated(serde_json::Value),
}

/// [`run_with`] that reports to nobody.
pub fn run(engine: &Engine, cfg: &Config) -> Result<Progress> {
    run_with(engine, cfg, &mut |_| {})
}

/// A training recipe as named values (key, value as written in the recipe line), in order.
/// Checkpoints keep it beside the line (metadata `recipe.items`, JSON).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Recipe(pub Vec<(String, String)>);

impl Recipe {
    /// `key value key value ...`.
    pub fn line(&self) -> String {
        self.0.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(" ")
    }

    /// How `now` differs from `was`, value by value: `"loss L1 -> Mean"`, a key only one of them
    /// has as `"margin (none) -> 7"`; `None` when they are the same. A resume continues with
    /// the flags given, so a changed preset or a forgotten flag changes the run, which the CLI
    /// says before the first step.
    pub fn change(was: &Recipe, now: &Recipe) -> Option<String> {
        let get = |r: &Recipe, k: &str| r.0.iter().find(|(key, _)| key == k).map(|(_, v)| v.clone());
        let mut keys: Vec<&String> = now.0.iter().map(|(k, _)| k).collect();
        keys.extend(was.0.iter().map(|(k, _)| k).filter(|k| get(now, k).is_none()));
        let changes: Vec<String> = keys
            .into_iter()
            .filter_map(|k| {
                let (a, b) = (get(was, k), get(now, k));
                (a != b).then(|| format!("{k} {} -> {}", a.as_deref().unwrap_or("(none)"), b.as_deref().unwrap_or("(none)")))
            })
            .collect();
        (!changes.is_empty()).then(|| changes.join("; "))
    }
}

/// The metadata key of a checkpoint's [`Recipe`].
pub const RECIPE_ITEMS: &str = "recipe.items";

/// How the recipe of a checkpoint's metadata differs from `now`: by value where the checkpoint
/// holds its [`Recipe`], else (a checkpoint written before it did) by its recipe line.
fn checkpoint_recipe_change(meta: &std::collections::BTreeMap<String, String>, now: &Recipe) -> Option<String> {
    match meta.get(RECIPE_ITEMS).and_then(|j| serde_json::from_str::<Recipe>(j).ok()) {
        Some(was) => Recipe::change(&was, now),
        None => meta.get("recipe").and_then(|was| recipe_change(was, &now.line())),
    }
}

/// How recipe line `now` differs from `was`, word by word (for checkpoints without a
/// [`Recipe`]), each change after the word before it (its key): `"loss L1 -> Mean"`; both
/// lines whole when their word counts differ; `None` when they are the same.
pub fn recipe_change(was: &str, now: &str) -> Option<String> {
    if was == now {
        return None;
    }
    let (a, b): (Vec<&str>, Vec<&str>) = (was.split(' ').collect(), now.split(' ').collect());
    if a.len() != b.len() {
        return Some(format!("{was} -> {now}"));
    }
    let changes: Vec<String> = (0..a.len())
        .filter(|&i| a[i] != b[i])
        .map(|i| match i {
            0 => format!("{} -> {}", a[i], b[i]),
            _ => format!("{} {} -> {}", a[i - 1], a[i], b[i]),
        })
        .collect();
    Some(changes.join("; "))
}

/// Where a run starts: the last checkpoint with its progress and optimizer state, or fresh
/// weights at step 0.
fn start(cfg: &Config, on: &mut dyn FnMut(Event)) -> Result<Checkpoint> {
    if cfg.resume && last_path(&cfg.out).exists() {
        let path = last_path(&cfg.out);
        let ck = Checkpoint::load(&path, cfg.scale)?;
        let recipe_change = checkpoint_recipe_change(&ck.weights.meta, &cfg.recipe_items());
        on(Event::Resumed { path, progress: ck.progress, recipe_change });
        return Ok(ck);
    }
    let w = match &cfg.init {
        Some(p) => {
            let mut w = Weights::load(p)?;
            w.meta.insert("init".into(), format!("from {}", p.display()));
            w.scale = cfg.scale;
            w
        }
        None if cfg.init_shipped => {
            let mut w = Weights::shipped(cfg.scale)
                .ok_or_else(|| Error::Usage(format!("no shipped x{} model to start from; give {}", cfg.scale, Setting("Config.init"))))??;
            w.meta.insert("init".into(), format!("from the shipped x{} model", cfg.scale));
            w
        }
        None if cfg.identity_init => Weights::identity_init(cfg.scale, cfg.seed),
        None => Weights::he_init(cfg.scale, cfg.seed),
    };
    Ok(Checkpoint { weights: w, progress: Progress { best_gain: f64::NEG_INFINITY, ..Default::default() }, m: None, v: None })
}

/// The training run's output folder: its log and checkpoints, stamped with the provenance.
struct Outputs<'a> {
    cfg: &'a Config,
    log: std::fs::File,
    manifest: String,
    commit: String,
    init: String,
    /// The trainer's algorithm per layer (`Trainer::algorithms_json`), on every log line.
    conv: serde_json::Value,
}

impl Outputs<'_> {
    fn log(&mut self, line: &serde_json::Value) -> Result<()> {
        writeln!(self.log, "{line}").map_err(|e| Error::io(self.cfg.out.join("log.jsonl"), e))
    }

    /// Stamps progress and provenance (and `extra_meta`) into `w`'s metadata.
    fn stamp(&self, w: &mut Weights, prog: &Progress, extra_meta: &[(&str, String)]) {
        Checkpoint::stamp(w, prog);
        let recipe = self.cfg.recipe_items();
        w.meta.insert("recipe".into(), recipe.line());
        if let Ok(items) = serde_json::to_string(&recipe) {
            w.meta.insert(RECIPE_ITEMS.into(), items);
        }
        w.meta.insert("command".into(), self.cfg.command.clone());
        w.meta.insert("data_manifest".into(), self.manifest.clone());
        w.meta.insert("commit".into(), self.commit.clone());
        w.meta.insert("init".into(), self.init.clone());
        if let Some(f) = self.cfg.factors {
            w.meta.insert("scales".into(), f.to_string());
        }
        for (k, v) in extra_meta {
            w.meta.insert((*k).into(), v.clone());
        }
    }

    /// Validates `w`, logs and reports the line, and saves `best.safetensors` when it beats the
    /// best so far.
    fn validate(
        &mut self,
        v: &Validation,
        w: &mut Weights,
        prog: &mut Progress,
        fields: serde_json::Value,
        on: &mut dyn FnMut(Event),
    ) -> Result<()> {
        let per = validate_by_factor(v.engine, w, v.pairs, v.ws)?;
        let (pb, pm) = means(&per);
        let mut line = fields;
        line["conv"] = self.conv.clone();
        line["val_psnr_bicubic"] = pb.into();
        line["val_psnr_model"] = pm.into();
        line["val_gain_db"] = (pm - pb).into();
        if per.len() > 1 {
            let by: serde_json::Map<String, serde_json::Value> =
                per.iter().map(|(f, b, m, k)| (f.to_string(), ((m - b) / *k as f64).into())).collect();
            line["val_gain_db_by_factor"] = by.into();
        }
        self.log(&line)?;
        on(Event::Validated(line));
        if pm - pb > prog.best_gain {
            prog.best_gain = pm - pb;
            self.stamp(w, prog, &[("val_psnr_bicubic", format!("{pb:.4}")), ("val_psnr_model", format!("{pm:.4}"))]);
            w.save(&best_path(&self.cfg.out), true, &Vec::new())?;
        }
        Ok(())
    }
}

struct Validation<'a> {
    engine: &'a Engine,
    pairs: &'a [Pair],
    ws: &'a Workspace,
}

/// `cfg` with `--mix-noise auto` resolved: the mixture's noise measured on the training
/// frames (reported as [`Event::MixNoise`]).
fn resolve_mix<'c>(cfg: &'c Config, on: &mut dyn FnMut(Event)) -> Result<std::borrow::Cow<'c, Config>> {
    Ok(match cfg.mix {
        Some(m) if cfg.mix_noise_auto => {
            let est = data::estimate_mix_noise(&cfg.data)?;
            on(Event::MixNoise(est));
            std::borrow::Cow::Owned(Config { mix: Some(Mix { noise: est.level, ..m }), mix_noise_auto: false, ..cfg.clone() })
        }
        _ => std::borrow::Cow::Borrowed(cfg),
    })
}

/// A run's data: the training pairs (shared with the patch producer), the validation pairs,
/// the schedule's length and the training data's manifest hash.
struct Data {
    pairs: Arc<Vec<Pair>>,
    val: Vec<Pair>,
    steps_per_epoch: u64,
    total_steps: u64,
    manifest: String,
}

/// Loads and degrades the training and validation images (reporting skipped files and
/// [`Event::Loaded`]) and creates the output folder.
fn load_data(cfg: &Config, on: &mut dyn FnMut(Event)) -> Result<Data> {
    let (train_scales, val_scales) = scales(cfg);
    let t_load = Instant::now();
    let train = load_pairs(&cfg.data, &train_scales, cfg.degrade, 0, cfg.patch, cfg.mix.map(|m| (m, cfg.seed)))?;
    let val_mix = cfg.mix.map(|m| (Mix { variants: 2, ..m }, cfg.seed));
    let val = load_pairs(&cfg.val, &val_scales, cfg.degrade, cfg.val_crop, 0, val_mix)?;
    for w in train.skipped.iter().chain(&val.skipped) {
        on(Event::Skipped(w.clone()));
    }
    let (pairs, val) = (Arc::new(train.pairs), val.pairs);
    std::fs::create_dir_all(&cfg.out).map_err(|e| Error::io(&cfg.out, e))?;
    let ppe = patches_per_epoch(&pairs, cfg.patch, cfg.sampling);
    let steps_per_epoch = (ppe / cfg.batch) as u64;
    if steps_per_epoch == 0 {
        return Err(Error::Usage(format!("{ppe} patches per epoch is less than one batch of {}", cfg.batch)));
    }
    let manifest = manifest_hash(&cfg.data)?;
    on(Event::Loaded {
        images: pairs.len() / cfg.mix.map_or(1, |m| m.variants.max(1)) / train_scales.copies(),
        copies: cfg.mix.map(|m| m.variants),
        manifest: manifest.clone(),
        val_pairs: val.len(),
        patches_per_epoch: ppe,
        steps_per_epoch,
        epochs: cfg.epochs,
        seconds: t_load.elapsed().as_secs_f64(),
    });
    Ok(Data { pairs, val, steps_per_epoch, total_steps: steps_per_epoch * cfg.epochs, manifest })
}

/// Trains by `cfg`, reporting to `on`; returns where the loop stopped.
pub fn run_with(engine: &Engine, cfg: &Config, on: &mut dyn FnMut(Event)) -> Result<Progress> {
    cfg.validate()?;
    let cfg = &*resolve_mix(cfg, on)?;
    let Data { pairs, val, steps_per_epoch, total_steps, manifest } = load_data(cfg, on)?;
    let Checkpoint { mut weights, progress: mut prog, m, v } = start(cfg, on)?;
    let trainer = Trainer::with_conv(engine, &weights.params, cfg.batch, cfg.patch, cfg.conv)?.with_margin(cfg.loss_margin);
    if let (Some(m), Some(v)) = (m, v) {
        trainer.set_opt_state(engine, &m, &v)?;
    }
    let vmax = val.iter().map(|p| p.gt.w.max(p.gt.h)).max().unwrap_or(16) + 2 * crate::net::model::RADIUS;
    let ws = Workspace::new(
        engine,
        vmax.min(crate::net::tiling::max_region(crate::net::runner::DEFAULT_BUDGET_MIB << 20, engine.max_binding())),
    )?;
    let log_path = cfg.out.join("log.jsonl");
    let log = std::fs::OpenOptions::new().create(true).append(true).open(&log_path).map_err(|e| Error::io(&log_path, e))?;
    let init = weights.meta.get("init").cloned().unwrap_or_default();
    let mut out = Outputs { cfg, log, manifest, commit: checkpoint::git_commit(), init, conv: trainer.algorithms_json() };
    let vset = Validation { engine, pairs: &val, ws: &ws };
    if cfg.validate_first && prog.step == 0 {
        // Epoch 0: the starting model on --val, the best so far until an epoch beats it.
        prog.best_gain = f64::NEG_INFINITY;
        let fields = serde_json::json!({"epoch": 0, "step": 0, "lr": 0.0, "train_loss": null, "seconds": 0.0});
        out.validate(&vset, &mut weights, &mut prog, fields, on)?;
    }
    let rx = producer(pairs.clone(), cfg.patch, cfg.batch, cfg.sampling, cfg.seed, prog.epoch, prog.next_batch);
    let t0 = Instant::now();
    let step0 = prog.step;
    on(Event::Started { step: prog.step, total: cfg.max_steps.unwrap_or(total_steps).min(total_steps) });
    let (mut loss_sum, mut loss_n) = (0.0f64, 0u64);
    let mut t_epoch = Instant::now();
    while prog.epoch < cfg.epochs && cfg.max_steps.is_none_or(|m| prog.step < m) {
        let b = rx.recv().map_err(|_| Error::Internal("the data producer stopped".into()))?;
        debug_assert_eq!((b.epoch, b.index), (prog.epoch, prog.next_batch));
        let lr = cfg.lr_at(prog.step, prog.epoch, total_steps);
        let opt = match cfg.opt {
            OptKind::Sgd => Opt::Sgd(SgdStep { lr, momentum: cfg.momentum, wd: cfg.wd }),
            OptKind::Adam => {
                Opt::Adam(AdamStep { lr, beta1: AdamStep::BETA1, beta2: AdamStep::BETA2, eps: AdamStep::EPS, wd: cfg.wd, t: prog.step + 1 })
            }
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
        let seconds_per_step = t0.elapsed().as_secs_f64() / (prog.step - step0) as f64;
        on(Event::Step { step: prog.step, epoch: prog.epoch, lr, loss: loss_sum / loss_n as f64, seconds_per_step });
        if epoch_end {
            prog.epoch += 1;
            prog.next_batch = 0;
        }
        let ckpt = cfg.checkpoint_every > 0 && prog.step % cfg.checkpoint_every == 0;
        // A stop request (SIGTERM, SIGINT: util::interrupt) ends the run here, checkpointed, so
        // that `--resume` goes on exactly where it stopped.
        let stop = crate::util::interrupt::requested().is_some();
        if epoch_end || ckpt || stop || cfg.max_steps == Some(prog.step) {
            weights.params = trainer.read_params(engine)?;
            let (m, v) = trainer.read_opt_state(engine)?;
            let extra = vec![("opt.m".to_string(), m), ("opt.v".to_string(), v)];
            if epoch_end {
                let fields = serde_json::json!({
                    "epoch": prog.epoch, "step": prog.step, "lr": lr,
                    "train_loss": loss_sum / loss_n.max(1) as f64,
                    "seconds": t_epoch.elapsed().as_secs_f64(),
                });
                out.validate(&vset, &mut weights, &mut prog, fields, on)?;
                (loss_sum, loss_n) = (0.0, 0);
                t_epoch = Instant::now();
            }
            out.stamp(&mut weights, &prog, &[]);
            weights.save(&last_path(&cfg.out), true, &extra)?;
        }
        if stop {
            break;
        }
    }
    Ok(prog)
}
