//! `Runner`: enhances planes with one model on the GPU (tiled, workspace reused across frames)
//! or on the CPU reference, chosen by `--device`; optionally with a second model that takes the
//! frames measured noisy (`--model auto`).

use crate::engine::{AdapterChoice, Engine};
use crate::error::Result;
use crate::image::factor::{Factor, Target};
use crate::image::plane::Plane;
use crate::kernels::op::Resize;
use crate::net::model::Weights;
use crate::net::network::{
    downscale_area, downscale_lanczos, enhance_cpu_exact_to, enhance_cpu_to, enhance_exact_to, enhance_to, upscale_bicubic_to, GpuNet,
    Workspace,
};
use crate::net::select::{Downscale, Strategy};

type GpuEnhance = fn(&Engine, &GpuNet, &Workspace, &Plane, Resize) -> Result<Plane>;
type CpuEnhance = fn(&Weights, &Plane, Resize) -> Plane;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Device {
    /// The GPU if an adapter is found, else the CPU reference (with a warning).
    Auto,
    /// A GPU adapter (lavapipe counts); an error if none.
    Gpu,
    /// The plain CPU reference (slow, exact).
    Cpu,
}

/// What upscales: the network (bicubic, then TEN) or bicubic alone, the baseline people
/// compare against, through the same pipeline, kernel and writers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Method {
    #[default]
    Ten,
    /// The network's geometric self-ensemble: the frame's eight flips and transposes, each
    /// through bicubic and the network, mapped back and averaged (`crate::net::dihedral`); eight
    /// times the work of `ten`.
    TenX8,
    Bicubic,
}

impl Method {
    /// Whether the network runs (so its kernels are worth tuning).
    pub fn uses_network(self) -> bool {
        self != Method::Bicubic
    }

    /// The name the command line uses.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ten => "ten",
            Method::TenX8 => "ten-x8",
            Method::Bicubic => "bicubic",
        }
    }
}

/// Frames whose measured noise sigma (`degrade::noise_sigma` of the low-resolution input, 8-bit
/// levels) is at least this go to the model for noisy frames when a runner has one
/// ([`Runner::with_noisy`], `--model auto`). Chosen by `scripts/experiments/noise-threshold.sh` on `val/`
/// and `thermal-val/` (docs/training.md): 0.5 and 0.75 levels tie for the best mean gain over
/// the clean and noisy sets. Clean LWIR frames measure 0.00, with sensor noise of sigma 1 level
/// 0.99-1.02; clean photos 0.02-0.29, except those textured all over (1.4-1.9).
pub const NOISY_FROM: f64 = 0.75;

/// Device memory for one tile's activations, MiB, where the caller names none (`enhance`'s
/// `--memory-budget` default; `eval`, `bench` and validation during training use it as it is).
pub const DEFAULT_BUDGET_MIB: u64 = 512;

/// The rule of `--model auto`: whether a low-resolution frame's measured noise sigma
/// (`degrade::noise_sigma`, 8-bit levels) reaches the threshold `from` (normally [`NOISY_FROM`]).
pub fn measures_noisy(lr: &Plane, from: f64) -> bool {
    crate::image::degrade::noise_sigma(lr) >= from
}

/// One model (and optionally a second for noisy frames) on one backend, enhancing every plane
/// to the runner's target (the model's own scale unless [`Runner::with_target`] sets another).
pub struct Runner {
    backend: Backend,
    target: Target,
    /// The network as the paper states it: no border, no flat-input correction
    /// ([`Runner::paper_exact`]).
    exact: bool,
    /// How the convolutions run ([`Runner::with_conv`]); kept so that a model added later
    /// ([`Runner::with_noisy`]) runs the same way: the builders commute.
    conv: crate::net::conv::ConvChoice,
    /// How the main model serves the target ([`Runner::with_strategy`]), and the model for
    /// noisy frames ([`Runner::with_noisy_strategy`]).
    strategy: Strategy,
    noisy_strategy: Strategy,
    /// What shrinks a native model's output ([`Runner::with_downscale`]).
    downscale: Downscale,
}

// One per runner, never in bulk: the GPU variant's size (two models' buffers inline) costs nothing.
#[allow(clippy::large_enum_variant)]
enum Backend {
    Gpu {
        engine: Box<Engine>,
        net: GpuNet,
        ws: Workspace,
        /// The model for noisy frames and the noise sigma from which it takes a frame.
        noisy: Option<(GpuNet, f64)>,
    },
    /// The CPU reference; `fallback` says why, when `Device::Auto` found no usable GPU.
    Cpu { weights: Weights, fallback: Option<String>, noisy: Option<(Weights, f64)> },
}

impl Runner {
    /// `budget`: device memory for one tile's activations, bytes.
    pub fn new(device: Device, choice: &AdapterChoice, weights: Weights, budget: u64) -> Result<Runner> {
        if device == Device::Cpu {
            return Ok(Self::cpu(weights, None));
        }
        match Engine::new(choice, crate::kernels::all()) {
            Ok(engine) => Self::on(Box::new(engine), weights, budget),
            // A device named but not there is the caller's mistake, not a reason to fall back.
            Err(e @ crate::error::Error::AdapterNotFound { .. }) => Err(e),
            Err(e) if device == Device::Auto => Ok(Self::cpu(weights, Some(e.to_string()))),
            Err(e) => Err(e),
        }
    }

    /// The CPU reference; `fallback` says why a GPU was not used, when that was not asked for.
    pub fn cpu(weights: Weights, fallback: Option<String>) -> Runner {
        let target = Target::Factor(Factor::int(weights.scale as usize));
        Runner {
            backend: Backend::Cpu { weights, fallback, noisy: None },
            target,
            exact: false,
            conv: Default::default(),
            strategy: Strategy::Direct,
            noisy_strategy: Strategy::Direct,
            downscale: Downscale::default(),
        }
    }

    pub fn on(engine: Box<Engine>, weights: Weights, budget: u64) -> Result<Runner> {
        let net = GpuNet::new(&engine, &weights)?;
        let ws = Workspace::for_budget(&engine, budget)?;
        Ok(Runner {
            backend: Backend::Gpu { engine, net, ws, noisy: None },
            target: Target::Factor(Factor::int(weights.scale as usize)),
            exact: false,
            conv: Default::default(),
            strategy: Strategy::Direct,
            noisy_strategy: Strategy::Direct,
            downscale: Downscale::default(),
        })
    }

    /// The runner running the network as the paper states it (`--paper-exact`): the
    /// convolutions' zero padding at the image's edge (no edge-continuing border) and no
    /// flat-input correction, so that weights trained elsewhere give the outputs their trainers
    /// expect. docs/usage.md measures what the two cost the shipped models.
    pub fn paper_exact(self) -> Result<Runner> {
        let backend = match self.backend {
            Backend::Gpu { engine, net, ws, noisy } => {
                let net = net.without_flat(&engine)?;
                let noisy = noisy.map(|(n, f)| n.without_flat(&engine).map(|n| (n, f))).transpose()?;
                Backend::Gpu { engine, net, ws, noisy }
            }
            cpu => cpu,
        };
        Ok(Runner { backend, exact: true, ..self })
    }

    /// The runner running its convolutions as `choice` says (`--conv`). The CPU reference has
    /// one algorithm (direct) whatever is asked.
    pub fn with_conv(self, choice: crate::net::conv::ConvChoice) -> Runner {
        let backend = match self.backend {
            Backend::Gpu { engine, net, ws, noisy } => {
                let noisy = noisy.map(|(n, f)| (n.with_conv(choice), f));
                Backend::Gpu { engine, net: net.with_conv(choice), ws, noisy }
            }
            cpu => cpu,
        };
        Runner { backend, conv: choice, ..self }
    }

    /// The runner serving its target by `strategy`: with [`Strategy::Native`] n the main model
    /// runs at n (its own factor), then the downscale ([`Runner::with_downscale`]) brings each output to the target's
    /// size (`net::select` says where that beats running the model at the target).
    pub fn with_strategy(self, strategy: Strategy) -> Runner {
        Runner { strategy, ..self }
    }

    /// The runner serving its target by `strategy` with the model for noisy frames (as
    /// [`Runner::with_strategy`] does with the main one).
    pub fn with_noisy_strategy(self, noisy_strategy: Strategy) -> Runner {
        Runner { noisy_strategy, ..self }
    }

    /// How the main model serves the target.
    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    /// The runner shrinking a native model's output by `downscale` (default
    /// [`Downscale::Lanczos`]).
    pub fn with_downscale(self, downscale: Downscale) -> Runner {
        Runner { downscale, ..self }
    }

    /// What shrinks a native model's output.
    pub fn downscale(&self) -> Downscale {
        self.downscale
    }

    /// The runner enhancing to `target` instead of by its model's scale.
    pub fn with_target(self, target: Target) -> Runner {
        Runner { target, ..self }
    }

    /// Adds a second model, for noisy frames: [`Runner::enhance`] then measures each frame's
    /// noise sigma and gives the frames at or above `from` levels to it. It must serve every
    /// factor the main model serves (its own scale, or a range holding the main model's).
    pub fn with_noisy(self, weights: Weights, from: f64) -> Result<Runner> {
        let (main, other) = (self.main_weights_factors(), weights.factors());
        if main.lo < other.lo || main.hi > other.hi {
            return Err(crate::error::Error::Usage(format!("the model for noisy frames is for x{other}, the runner's for x{main}")));
        }
        let backend = match self.backend {
            Backend::Gpu { engine, net, ws, .. } => {
                // The settings of the builders called before this one apply to it too.
                let mut n = GpuNet::new(&engine, &weights)?.with_conv(self.conv);
                if self.exact {
                    n = n.without_flat(&engine)?;
                }
                Backend::Gpu { engine, net, ws, noisy: Some((n, from)) }
            }
            Backend::Cpu { weights: w, fallback, .. } => Backend::Cpu { weights: w, fallback, noisy: Some((weights, from)) },
        };
        Ok(Runner { backend, ..self })
    }

    /// The factors the main model was trained for.
    fn main_weights_factors(&self) -> crate::image::factor::FactorRange {
        match &self.backend {
            Backend::Gpu { net, .. } => net.factors,
            Backend::Cpu { weights, .. } => weights.factors(),
        }
    }

    /// Whether [`Runner::enhance`] gives `lr` to the model for noisy frames.
    pub fn picks_noisy(&self, lr: &Plane) -> bool {
        self.noisy_from().is_some_and(|f| measures_noisy(lr, f))
    }

    /// The noise sigma (8-bit levels) from which a frame goes to the model for noisy frames,
    /// where the runner holds one: a caller that measured the noise itself decides by it.
    pub fn noisy_from(&self) -> Option<f64> {
        match &self.backend {
            Backend::Gpu { noisy, .. } => noisy.as_ref().map(|n| n.1),
            Backend::Cpu { noisy, .. } => noisy.as_ref().map(|n| n.1),
        }
    }

    /// The engine of a GPU runner.
    pub fn engine(&self) -> Option<&Engine> {
        match &self.backend {
            Backend::Gpu { engine, .. } => Some(engine),
            Backend::Cpu { .. } => None,
        }
    }

    /// Tunes the GPU kernels for frames of `w` x `h` output pixels (tiles of at most the
    /// workspace's region); nothing on the CPU reference.
    pub fn tune(&self, mode: crate::net::tune::Mode, w: usize, h: usize) -> Result<Option<crate::net::tune::Outcome>> {
        match &self.backend {
            Backend::Gpu { engine, ws, .. } => {
                let work = crate::net::tune::Workload { frame: Some((w.clamp(1, ws.region), h.clamp(1, ws.region))), train: None };
                crate::net::tune::prepare(engine, work, mode, None).map(Some)
            }
            Backend::Cpu { .. } => Ok(None),
        }
    }

    /// Why a `Device::Auto` runner fell back to the CPU reference, if it did (the CLI warns).
    pub fn fallback(&self) -> Option<&str> {
        match &self.backend {
            Backend::Cpu { fallback, .. } => fallback.as_deref(),
            Backend::Gpu { .. } => None,
        }
    }

    /// The device, the tile size and whether the subgroup kernels run (`TEN_NO_SUBGROUPS=1` or
    /// an adapter without subgroups: the fallback variants), as runs report it.
    pub fn describe(&self) -> String {
        match &self.backend {
            Backend::Gpu { engine, ws, .. } => {
                let sg = if engine.subgroups() { "subgroup kernels" } else { "no subgroup kernels" };
                format!("{} (tiles up to {}x{}, {sg})", engine.describe(), ws.region, ws.region)
            }
            Backend::Cpu { .. } => "CPU reference".into(),
        }
    }

    /// Enhances a decoded image: luma through the network, chroma and alpha bicubic, same bit
    /// depth out (see [`crate::image::imageio`] for the value mapping).
    pub fn enhance_image(&self, img: &image::DynamicImage, range: crate::image::imageio::Range) -> Result<image::DynamicImage> {
        let f = crate::image::imageio::from_dynamic(img.clone(), range);
        let luma = self.enhance(&f.luma)?;
        Ok(crate::image::imageio::to_dynamic(&crate::image::imageio::assemble(&f, luma)))
    }

    /// What every plane is enhanced to.
    pub fn target(&self) -> Target {
        self.target
    }

    /// The output size of a w x h input.
    pub fn out_size(&self, w: usize, h: usize) -> (usize, usize) {
        self.target.out_size(w, h)
    }

    /// Upscales one plane (values in [0, 1]) by the runner's factor with `method`, the model
    /// chosen by the plane's measured noise ([`Runner::picks_noisy`]).
    pub fn upscale(&self, lr: &Plane, method: Method) -> Result<Plane> {
        self.upscale_by(lr, method, self.chooses_noisy(lr, method))
    }

    /// Whether [`Runner::upscale`] with `method` gives `lr` to the model for noisy frames: the
    /// one rule that batches (which count the frames) and streams (which decide once) share.
    pub fn chooses_noisy(&self, lr: &Plane, method: Method) -> bool {
        method.uses_network() && self.picks_noisy(lr)
    }

    /// [`Runner::upscale`] with the model chosen by the caller: the one for noisy frames when
    /// `noisy` and the runner has one (a stream decides once, on its first frame).
    pub fn upscale_by(&self, lr: &Plane, method: Method, noisy: bool) -> Result<Plane> {
        let out = self.target.checked_resize(lr.w, lr.h).map_err(crate::error::Error::Usage)?;
        match (method, &self.backend) {
            (Method::Ten, _) => self.enhance_by(lr, out, noisy),
            // One model for all eight views of the frame; each view's output is that view of
            // the output size (a transpose swaps the sides).
            (Method::TenX8, _) => crate::net::dihedral::ensemble_views(lr, |v, k| {
                let o = if k & 4 != 0 { out.transposed() } else { out };
                self.enhance_by(v, o, noisy)
            }),
            (Method::Bicubic, Backend::Gpu { engine, net, ws, .. }) => upscale_bicubic_to(engine, net, ws, lr, out),
            (Method::Bicubic, Backend::Cpu { .. }) => Ok(lr.resized(out)),
        }
    }

    /// Whether the runner holds a model for noisy frames.
    pub fn has_noisy(&self) -> bool {
        match &self.backend {
            Backend::Gpu { noisy, .. } => noisy.is_some(),
            Backend::Cpu { noisy, .. } => noisy.is_some(),
        }
    }

    /// Enhances one plane (values in [0, 1]) by the runner's factor: with the model for noisy
    /// frames when there is one and the plane measures noisy ([`Runner::picks_noisy`]).
    pub fn enhance(&self, lr: &Plane) -> Result<Plane> {
        let out = self.target.checked_resize(lr.w, lr.h).map_err(crate::error::Error::Usage)?;
        self.enhance_by(lr, out, self.picks_noisy(lr))
    }

    /// How [`Runner::upscale_by`] serves a `w` x `h` frame enhanced to `out` with the model for
    /// noisy frames (when `noisy` and there is one) or the main one: that model's strategy as
    /// this frame's sizes carry it out. A native factor n whose output is the asked size runs
    /// as [`Strategy::Direct`]; its output larger on both sides is downscaled (the runner's
    /// [`Downscale`], [`Strategy::Native`]), smaller on both grown by bicubic
    /// ([`Strategy::NativeUp`]), larger on one side only both in turn ([`Strategy::NativeUpDown`]).
    pub fn strategy_of(&self, (w, h): (usize, usize), out: Resize, noisy: bool) -> Strategy {
        let st = if noisy && self.has_noisy() { self.noisy_strategy } else { self.strategy };
        let Some(n) = st.native() else { return Strategy::Direct };
        let (hw, hh) = (w * n, h * n);
        if (hw, hh) == (out.w, out.h) {
            Strategy::Direct
        } else if out.w >= hw && out.h >= hh {
            Strategy::NativeUp(n)
        } else if out.w <= hw && out.h <= hh {
            Strategy::Native(n)
        } else {
            Strategy::NativeUpDown(n)
        }
    }

    /// Enhances to `out` with the model for noisy frames (when `noisy` and there is one) or the
    /// main one, by [`Runner::strategy_of`] (its native factor, then the downscale, bicubic or
    /// both, where it has one).
    fn enhance_by(&self, lr: &Plane, out: Resize, noisy: bool) -> Result<Plane> {
        let noisy = noisy && self.has_noisy();
        let st = self.strategy_of((lr.w, lr.h), out, noisy);
        let Some(n) = st.native() else { return self.enhance_model(lr, out, noisy) };
        let mut hr = self.enhance_model(lr, Resize::from((lr.w * n, lr.h * n)), noisy)?;
        // Growing is bicubic's (through the tiles of `--method bicubic`), to the larger of the
        // two sizes on each side; shrinking is the runner's downscale's.
        let grow = (out.w.max(hr.w), out.h.max(hr.h));
        if grow != (hr.w, hr.h) {
            hr = match &self.backend {
                Backend::Gpu { engine, net, ws, .. } => upscale_bicubic_to(engine, net, ws, &hr, grow)?,
                Backend::Cpu { .. } => hr.resize(grow.0, grow.1),
            };
        }
        if (hr.w, hr.h) == (out.w, out.h) {
            return Ok(hr);
        }
        let to = (out.w, out.h);
        let fits = match self.downscale {
            Downscale::Lanczos => crate::kernels::lanczos::fits((hr.w, hr.h), to),
            Downscale::Area => crate::kernels::area::fits((hr.w, hr.h), to),
        };
        if !fits {
            return Err(crate::error::Error::Usage(format!(
                "the native x{n} output {}x{} cannot be downscaled ({}) to {}x{}",
                hr.w,
                hr.h,
                self.downscale.name(),
                out.w,
                out.h
            )));
        }
        let lobes = crate::kernels::lanczos::LOBES;
        match (&self.backend, self.downscale) {
            (Backend::Gpu { engine, .. }, Downscale::Lanczos) => downscale_lanczos(engine, &hr, to, lobes),
            (Backend::Gpu { engine, .. }, Downscale::Area) => downscale_area(engine, &hr, to),
            (Backend::Cpu { .. }, Downscale::Lanczos) => Ok(hr.lanczos_to(to.0, to.1, lobes)),
            (Backend::Cpu { .. }, Downscale::Area) => Ok(hr.area_to(to.0, to.1)),
        }
    }

    /// Enhances to `out` with the model for noisy frames (when `noisy` and there is one) or the
    /// main one, that model run at the output's own factor.
    fn enhance_model(&self, lr: &Plane, out: Resize, noisy: bool) -> Result<Plane> {
        let (gpu, cpu): (GpuEnhance, CpuEnhance) = if self.exact {
            (|e, n, ws, lr, out| enhance_exact_to(e, n, ws, lr, out), |w, lr, out| enhance_cpu_exact_to(w, lr, out))
        } else {
            (|e, n, ws, lr, out| enhance_to(e, n, ws, lr, out), |w, lr, out| enhance_cpu_to(w, lr, out))
        };
        match &self.backend {
            Backend::Gpu { engine, noisy: Some((n, _)), ws, .. } if noisy => gpu(engine, n, ws, lr, out),
            Backend::Gpu { engine, net, ws, .. } => gpu(engine, net, ws, lr, out),
            Backend::Cpu { noisy: Some((n, _)), .. } if noisy => Ok(cpu(n, lr, out)),
            Backend::Cpu { weights, .. } => Ok(cpu(weights, lr, out)),
        }
    }
}
