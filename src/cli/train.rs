//! `ten train`: trains one model per scale on the GPU kernels; presets give the paper's recipe
//! or a faster one, and every flag overrides its preset.

use std::path::PathBuf;
use std::process::ExitCode;

use ten::degrade::Degrade;
use ten::train::data::Sampling;
use ten::train::step::Loss;
use ten::train::{self, Config, Event, OptKind, Preset};
use ten::{AdapterChoice, Engine, Result};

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
    /// Upscaling factor of the model: a whole 2..=8, any factor in (1, 8] (2.5, 8/3), or a range
    /// LO..HI (1.5..4) for one multi-scale model trained on factors drawn from it.
    #[arg(long, default_value = "2")]
    scale: ten::FactorRange,
    /// Run directory: last.safetensors (checkpoint), best.safetensors, log.jsonl.
    #[arg(short, long)]
    out: PathBuf,
    /// Recipe; every flag below overrides its part of it.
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
    /// Optimizer (default: sgd for paper, adam for fast).
    #[arg(long, value_enum)]
    optimizer: Option<OptKind>,
    /// Base learning rate, in (0, 1] (default: 1e-3 paper, 2e-3 fast, 5e-4 adapt).
    #[arg(long, value_parser = super::values::rate)]
    lr: Option<f32>,
    /// Epochs, 1..=100000 (default: 100 paper, 40 fast, 20 adapt); the schedule spans them.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    epochs: Option<u64>,
    /// Patches per step, 1..=1024 (default: 128 paper, 64 fast).
    #[arg(long, value_parser = super::values::usize_in(1, 1024))]
    batch: Option<usize>,
    /// Random patches per epoch, 1..=10^8, at least one batch (switches to random sampling).
    #[arg(long, value_parser = super::values::usize_in(1, 100_000_000))]
    patches_per_epoch: Option<usize>,
    /// Every patch on this grid stride, 1..=4096 px, shuffled per epoch (switches to grid
    /// sampling).
    #[arg(long, value_parser = super::values::usize_in(1, 4096))]
    grid_stride: Option<usize>,
    /// Draw the random patches in proportion to the ground truth's gradient energy inside them
    /// (a floor of a tenth of the mean keeps flat regions in), instead of uniformly.
    #[arg(long, conflicts_with = "grid_stride")]
    energy_sampling: bool,
    /// How the low-resolution input is made: gaussian (blur sigma 0.5 s, decimate; paper default)
    /// or bicubic (antialiased bicubic downscale; fast default); then bicubic back up.
    #[arg(long, value_enum)]
    degrade: Option<Degrade>,
    /// Train on a mixture of degradations (bicubic, Gaussian blur of sigma 0.35..0.65 s, noise
    /// on the low-resolution input): 4 degraded copies of each image; --degrade is then unused
    /// and validation averages the clean bicubic and Gaussian protocols.
    #[arg(long)]
    mix: bool,
    /// Largest noise sigma of the degradation mixture (--mix, and the adapt preset), 8-bit gray
    /// levels, 0..=64; or a range LO..HI: with LO > 0 every copy is noisy (no clean protocol
    /// copies; a model for noisy frames, validated on noisy copies); or auto: twice the median
    /// noise sigma measured in the training frames themselves (0 for clean or compressed
    /// frames). Default: auto with --preset adapt (the frames are the camera's), else 3 (a raw
    /// uncooled sensor's 1-3 levels).
    #[arg(long, value_parser = super::values::mix_noise)]
    mix_noise: Option<super::values::MixNoise>,
    /// Loss convention: mean (mean squared error over pixels; the default of every preset),
    /// caffe (Caffe's EuclideanLoss 1/(2N) sum, the paper's eq. 4; diverges at the paper's lr
    /// 1e-3) or l1 (mean absolute error).
    #[arg(long, value_enum)]
    loss: Option<Loss>,
    /// Pixels within this many of a patch's edge carry no loss, 0..=127 and under half of
    /// --patch: 0 counts every pixel; 7 (the network's radius) only those whose receptive field
    /// lies inside the patch, so none is trained on the zero padding.
    #[arg(long, default_value_t = 0, value_parser = super::values::usize_in(0, 127))]
    loss_margin: usize,
    /// Coupled L2 weight decay, in [0, 1) (default: 5e-4 paper, 0 fast).
    #[arg(long, value_parser = super::values::decay)]
    weight_decay: Option<f32>,
    /// Patch side (ground truth and input), 15..=256: at least the network's 15-px receptive
    /// field. Training images smaller than a patch are skipped with a warning.
    #[arg(long, default_value_t = 36, value_parser = super::values::usize_in(15, 256))]
    patch: usize,
    /// Seed of the initialisation and of the patch stream (any u64).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also checkpoint every N steps (0: at epoch ends only; any u64).
    #[arg(long, default_value_t = 50)]
    checkpoint_every: u64,
    /// Validate on centre crops of at most N x N pixels: 0 (whole images) or 16..=65536.
    #[arg(long, default_value_t = 256, value_parser = super::values::val_crop)]
    val_crop: usize,
    /// Stop after this many steps in total (checkpointed), 1..=10^12.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000_000))]
    max_steps: Option<u64>,
    /// Adapter: substring of its name or its index in `ten devices`.
    #[arg(long)]
    adapter: Option<String>,
    /// No progress bar or periodic lines (the per-epoch JSON lines still go to stdout).
    #[arg(short, long)]
    quiet: bool,
    #[command(flatten)]
    tune: super::values::Tune,
    /// Convolution algorithm of the training step's forward layers and input gradients (the
    /// weight gradients stay direct): auto (what `ten tune` measured for the step's shapes,
    /// else Winograd for C2), direct, or winograd. Validation runs as `enhance`'s default.
    #[arg(long, value_enum, env = "TEN_CONV", default_value_t = ten::ConvChoice::Auto)]
    conv: ten::ConvChoice,
}

pub fn config(a: &Args) -> Config {
    // A whole factor trains as before; any other factor or a range trains with `factors`, the
    // model's nominal scale then the whole factor nearest the range's lower end (at least 2).
    let whole = a.scale.single().and_then(|f| f.integer()).filter(|s| (2..=8).contains(s));
    let nominal = whole.unwrap_or_else(|| (a.scale.lo.value().round() as usize).clamp(2, 8));
    let mut c = Config::preset(a.preset, nominal as u32, a.data.clone(), a.val.clone(), a.out.clone());
    if whole.is_none() {
        c.factors = Some(a.scale);
    }
    let augment = a.preset != Preset::Paper;
    match (a.grid_stride, a.patches_per_epoch) {
        (Some(stride), _) => c.sampling = Sampling::Grid { stride },
        (None, Some(per_epoch)) => c.sampling = Sampling::Random { per_epoch, augment },
        (None, None) => {}
    }
    if a.energy_sampling {
        let per_epoch = match c.sampling {
            Sampling::Random { per_epoch, .. } | Sampling::Energy { per_epoch, .. } => per_epoch,
            // The paper preset grids; energy sampling draws as many patches as the fast preset.
            Sampling::Grid { .. } => a.patches_per_epoch.unwrap_or(6400),
        };
        c.sampling = Sampling::Energy { per_epoch, augment };
    }
    c.opt = a.optimizer.unwrap_or(c.opt);
    c.lr = a.lr.unwrap_or(c.lr);
    c.wd = a.weight_decay.unwrap_or(c.wd);
    c.epochs = a.epochs.unwrap_or(c.epochs);
    c.batch = a.batch.unwrap_or(c.batch);
    c.degrade = a.degrade.unwrap_or(c.degrade);
    c.loss = a.loss.unwrap_or(c.loss);
    c.loss_margin = a.loss_margin;
    if a.mix || c.mix.is_some() {
        c.mix = Some(c.mix.unwrap_or_default());
        match a.mix_noise {
            Some(super::values::MixNoise::Levels { min, max }) => {
                c.mix = c.mix.map(|m| ten::train::data::Mix { noise: max, noise_min: min, ..m });
                c.mix_noise_auto = false;
            }
            Some(super::values::MixNoise::Auto) => c.mix_noise_auto = true,
            None => {}
        }
    }
    if let Some(m) = a.init_mode {
        c.identity_init = m == InitMode::Identity;
    }
    c.patch = a.patch;
    c.seed = a.seed;
    c.checkpoint_every = a.checkpoint_every;
    c.conv = a.conv;
    c.val_crop = a.val_crop;
    c.init = a.init.clone();
    c.max_steps = a.max_steps;
    c.resume = a.resume;
    c.command = std::env::args().collect::<Vec<_>>().join(" ");
    c
}

pub fn run(a: Args) -> Result<ExitCode> {
    let cfg = config(&a);
    super::signals::install();
    let engine = Engine::new(&AdapterChoice { name: a.adapter.clone() }, ten::kernels::all())?;
    errln!("ten: {}", engine.describe());
    errln!("recipe: {}", cfg.recipe());
    // The training step's shapes, and validation's tiles (centre crops of --val-crop px).
    let v = if cfg.val_crop > 0 { cfg.val_crop } else { 256 };
    let work = ten::tune::Workload { frame: Some((v, v)), train: Some((cfg.batch, cfg.patch)) };
    super::report_tune(Some(ten::tune::prepare(&engine, work, a.tune.mode, None)?), a.quiet);
    let mut reporter = Reporter::new(a.quiet);
    let p = train::run_with(&engine, &cfg, &mut reporter.callback())?;
    errln!("train: stopped at step {}, epoch {}; best val gain {:.3} dB", p.step, p.epoch, p.best_gain);
    // The checkpoints are written; a stdout that failed on the way fails the run now.
    reporter.stdout?;
    if let Some(code) = super::signals::stopped() {
        errln!("train: stopped by a signal at step {}; checkpointed: rerun with --resume to go on", p.step);
        return Ok(code);
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints the loop's events: the JSON line of every validation on stdout; warnings, the data
/// summary and progress on stderr (a bar on a terminal, a line every 20 steps otherwise, none
/// with --quiet). Training goes on when stdout fails (the log is in the run's log.jsonl too):
/// a closed stdout only ends the lines there, any other failure is kept in `stdout` for the end.
struct Reporter {
    quiet: bool,
    bar: Option<indicatif::ProgressBar>,
    stdout: Result<()>,
}

impl Reporter {
    fn new(quiet: bool) -> Reporter {
        Reporter { quiet, bar: None, stdout: Ok(()) }
    }

    fn callback(&mut self) -> impl FnMut(Event) + '_ {
        move |e| self.event(e)
    }

    fn event(&mut self, e: Event) {
        match e {
            Event::Skipped(what) => errln!("warning: skipped {what}"),
            Event::MixNoise(e) => errln!(
                "train: mix noise auto: median noise sigma {:.2} levels over {} training frames -> noise up to {} levels",
                e.median_sigma, e.frames, e.level
            ),
            Event::Loaded { images, copies, manifest, val_pairs, patches_per_epoch, steps_per_epoch, epochs, seconds } => errln!(
                "train: {images} images{} ({manifest}), {val_pairs} validation pairs, {patches_per_epoch} patches/epoch = {steps_per_epoch} steps, {epochs} epochs; loaded in {seconds:.1}s",
                copies.map_or(String::new(), |c| format!(" x {c} degraded copies")),
            ),
            Event::Resumed { path, progress: p, recipe_change } => {
                errln!("train: resuming {} at step {}, epoch {}, batch {}", path.display(), p.step, p.epoch, p.next_batch);
                if let Some(c) = recipe_change {
                    errln!("train: note: this recipe differs from the checkpoint's: {c}");
                }
            }
            Event::Started { step, total } => {
                if !self.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
                    let b = indicatif::ProgressBar::new(total);
                    b.set_style(
                        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps {per_sec} eta {eta} {msg}")
                            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                    );
                    b.set_position(step);
                    self.bar = Some(b);
                }
            }
            Event::Step { step, epoch, lr, loss, seconds_per_step } => match &self.bar {
                Some(b) => {
                    b.set_position(step);
                    b.set_message(format!("epoch {epoch} lr {lr:.2e} loss {loss:.6}"));
                }
                None if !self.quiet && step % 20 == 0 => {
                    errln!("step {step} epoch {epoch} lr {lr:.2e} loss {loss:.6} ({seconds_per_step:.2} s/step)")
                }
                None => {}
            },
            Event::Validated(line) => match &self.bar {
                Some(b) => b.println(line.to_string()),
                None if self.stdout.is_ok() => self.stdout = super::out::tolerate_closed(outln!("{line}")),
                None => {}
            },
        }
    }
}
