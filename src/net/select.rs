//! Which model serves a run: the policy behind `--model` (auto, clean, noisy, or a shipped model
//! by name), shared by `enhance`, `eval` and `bench`. The library states what is missing in its
//! own terms; the CLI adds the flag names.
//!
//! The clean model for a factor f (`pick_clean`): at a whole factor s of [`PER_SCALE_DEFAULT`]
//! its own per-scale model `x<s>`; at any other factor f in (1, 4) the per-scale model of the
//! whole factor above, ceil(f) (at least 2), run at its own factor and then downscaled (`Downscale`) to
//! the asked size ([`Strategy::Native`]: on `val/` and `thermal-val/` it beats the multi-scale
//! model run at f, and it gains over bicubic below x2 where every model run at f loses;
//! docs/results.md); else the multi-scale model `multi` where f lies in its trained range; else
//! the per-scale model of floor(f). The model for noisy frames: `x<s>-noisy` at a whole s that
//! has one, else `multi-noisy` within its range, else `x<floor(f)>-noisy`, always run at f.
//! Output sizes (`--size`, `--width`, `--height`) without a factor to go by: the multi-scale
//! models serve them.
//!
use std::path::Path;
use std::str::FromStr;

use crate::error::{Error, Result, Setting};
use crate::image::factor::Factor;
use crate::net::model::Weights;

/// Whole factors whose per-scale model stays the clean default beside the multi-scale one,
/// because it is better there on `val/` (weights/README.md, the table of the multi-scale model).
pub const PER_SCALE_DEFAULT: &[usize] = &[2, 3, 4];

/// `--model`: a policy or one shipped model by name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModelChoice {
    /// Per frame: the model for noisy frames where one serves the factor and the frame's
    /// measured noise sigma is at least `runner::NOISY_FROM` levels, else the clean model.
    Auto,
    /// The photo-trained model (sharpest on clean frames; sharpens sensor noise too).
    Clean,
    /// The model trained with sensor noise on its low-resolution input.
    Noisy,
    /// One shipped model by name (`x2`, `x3`, `x2-noisy`, `multi`, `multi-noisy`...), whatever
    /// the factor.
    Named(String),
}

impl FromStr for ModelChoice {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<ModelChoice, String> {
        match s.trim() {
            "auto" => Ok(ModelChoice::Auto),
            "clean" => Ok(ModelChoice::Clean),
            "noisy" => Ok(ModelChoice::Noisy),
            n if Weights::shipped_names().iter().any(|k| k == n) => Ok(ModelChoice::Named(n.to_string())),
            n => Err(format!("{n:?} is neither auto, clean, noisy nor a shipped model ({})", Weights::shipped_names().join(", "))),
        }
    }
}

/// The model that runs, and with [`ModelChoice::Auto`] the one for noisy frames beside it, each
/// with the name runs report (`shipped x2`, a file's path), and how the main model serves the
/// factor.
pub struct Models {
    pub main: Weights,
    pub noisy: Option<Weights>,
    pub main_name: String,
    pub noisy_name: Option<String>,
    pub strategy: Strategy,
    /// How the model for noisy frames serves the factor.
    pub noisy_strategy: Strategy,
}

/// How a model serves a factor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Strategy {
    /// The model runs at the factor itself: bicubic to the output size, then the network.
    #[default]
    Direct,
    /// The model runs at its own whole factor `n` (at least the one asked for), then the runner's
    /// [`Downscale`] brings its output to the asked size.
    Native(usize),
    /// The model runs at its own whole factor `n` (below the one asked for), then bicubic
    /// upscales its output the rest of the way.
    NativeUp(usize),
    /// What a frame gets where the model's own factor `n` lies between its x and y factors (an
    /// output size that changes the aspect): bicubic grows the side that is short, then the
    /// [`Downscale`] shrinks the other. Never a run's policy, only a frame's record
    /// (`Runner::strategy_of`).
    NativeUpDown(usize),
}

impl Strategy {
    /// The name `--json` reports, where `down` shrinks: `direct`, `native x3 + lanczos-2`.
    pub fn name(self, down: Downscale) -> String {
        match self {
            Strategy::Direct => "direct".into(),
            Strategy::Native(n) => format!("native x{n} + {}", down.name()),
            Strategy::NativeUp(n) => format!("native x{n} + bicubic"),
            Strategy::NativeUpDown(n) => format!("native x{n} + bicubic + {}", down.name()),
        }
    }

    /// The model's own factor, where the strategy runs it at one.
    pub fn native(self) -> Option<usize> {
        match self {
            Strategy::Direct => None,
            Strategy::Native(n) | Strategy::NativeUp(n) | Strategy::NativeUpDown(n) => Some(n),
        }
    }
}

/// `--downscale`: what shrinks a native model's output to the asked size
/// ([`Strategy::Native`]). Measured on `val/` and `thermal-val/` after the x2, x3 and x4 models
/// (`examples/probes/resample_probe.rs`, docs/results.md): the antialiased Lanczos-2 gains
/// 0.03-0.79 dB over the area downscale at x1.25 to x3.5.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Downscale {
    /// The antialiased Lanczos filter of `kernels::lanczos::LOBES` lobes (Pillow's way of
    /// shrinking).
    #[default]
    Lanczos,
    /// Area averaging (`kernels::area`, OpenCV's INTER_AREA).
    Area,
}

impl Downscale {
    /// The name runs report: `lanczos-2`, `area`.
    pub fn name(self) -> String {
        match self {
            Downscale::Lanczos => format!("lanczos-{}", crate::kernels::lanczos::LOBES),
            Downscale::Area => "area".into(),
        }
    }
}

/// The largest factor with a shipped per-scale model: past it [`Strategy::NativeUp`] runs it.
pub const LARGEST_NATIVE: usize = 4;

/// The strategy of the clean default at factor `f` (measured on `val/` and `thermal-val/` by
/// `scripts/experiments/factor-strategies.sh`, docs/results.md): [`Strategy::Direct`] at the
/// whole factors of [`PER_SCALE_DEFAULT`]; [`Strategy::Native`] with ceil(f) (at least 2) at
/// any other factor in (1, 4); [`Strategy::NativeUp`] with the x4 model past it.
pub fn strategy_for(f: Factor) -> Strategy {
    let v = f.value();
    if f.integer().is_some_and(|s| PER_SCALE_DEFAULT.contains(&s)) || v <= 1.0 {
        return Strategy::Direct;
    }
    if v > LARGEST_NATIVE as f64 {
        return Strategy::NativeUp(LARGEST_NATIVE);
    }
    Strategy::Native((v.ceil() as usize).max(2))
}

/// What a run asks a model for: one factor, or output sizes whose factors vary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Need {
    Factor(Factor),
    Sizes,
}

impl Need {
    fn whole(self) -> Option<usize> {
        match self {
            Need::Factor(f) => f.integer(),
            Need::Sizes => None,
        }
    }

    /// floor(f) for a factor of at least 2 that is not whole: the per-scale model below it.
    fn below(self) -> Option<usize> {
        match self {
            Need::Factor(f) if f.integer().is_none() && f.value() >= 2.0 => Some(f.value().floor() as usize),
            _ => None,
        }
    }

    /// A factor below [`CLEAN_FROM`], which no clean model serves by default.
    fn below_clean(self) -> bool {
        matches!(self, Need::Factor(f) if f.value() < CLEAN_FROM)
    }

    /// Whether `w`, trained for its factors, serves this need: a factor in its range, or a
    /// per-scale model s the factors between s and s + 1 (the fallback above).
    fn served_by(self, w: &Weights) -> bool {
        let r = w.factors();
        match self {
            Need::Factor(f) => {
                (f >= r.lo && f <= r.hi) || (r.single().and_then(|s| s.integer()).is_some() && self.below() == r.lo.integer())
            }
            Need::Sizes => r.single().is_none(),
        }
    }
}

impl std::fmt::Display for Need {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Need::Factor(x) => write!(f, "x{x}"),
            Need::Sizes => f.write_str("output sizes (any factor)"),
        }
    }
}

/// The shipped model `name` with its name.
fn shipped(name: &str) -> Option<Result<(String, Weights)>> {
    Weights::shipped_named(name).map(|w| w.map(|w| (name.to_string(), w)))
}

/// The name runs report for the shipped model `name` (`shipped x2-noisy`).
fn display(name: &str) -> String {
    format!("shipped {}", name.replace('_', "-"))
}

/// The shipped model of `kind` (`""` clean, `"_noisy"` for noisy frames) that serves `need`,
/// with its name: the first of the per-scale model of the factor (its own at a whole factor,
/// the one below otherwise) where `prefer_own`, the multi-scale model `multi<kind>`, and that
/// per-scale model again; each read once.
fn pick(need: Need, kind: &str, prefer_own: bool) -> Option<Result<(String, Weights)>> {
    let own = need.whole().or(need.below()).map(|s| format!("x{s}{kind}"));
    let first = own.clone().filter(|_| prefer_own);
    for name in [first, Some(format!("multi{kind}")), own].into_iter().flatten() {
        match shipped(&name) {
            Some(Ok((n, w))) if need.served_by(&w) => return Some(Ok((n, w))),
            Some(Err(e)) => return Some(Err(e)),
            _ => {}
        }
    }
    None
}

/// The clean model and its strategy: its own per-scale model first at the whole factors of
/// [`PER_SCALE_DEFAULT`]; the native model above at the factors [`strategy_for`] says (where it
/// is shipped); none below [`CLEAN_FROM`] otherwise.
fn pick_clean(need: Need) -> Option<Result<((String, Weights), Strategy)>> {
    if let Need::Factor(f) = need {
        let st = strategy_for(f);
        if let Some(n) = st.native() {
            match shipped(&format!("x{n}")) {
                Some(Ok(m)) => return Some(Ok((m, st))),
                Some(Err(e)) => return Some(Err(e)),
                None => {}
            }
        }
    }
    if need.below_clean() {
        return None;
    }
    pick(need, "", need.whole().is_some_and(|s| PER_SCALE_DEFAULT.contains(&s))).map(|r| r.map(|m| (m, Strategy::Direct)))
}

/// The smallest factor a shipped clean model serves run at the factor itself: below it every
/// one of them loses to bicubic on `val/` (at x1.5 the multi-scale model -1.17 dB, the x2 model
/// -2.60, docs/results.md). Below it the default is the x2 model then the downscale
/// ([`strategy_for`]); were no x2 model shipped, `--model auto|clean` would refuse and point at
/// `--method bicubic` (`--model multi` runs it at the factor).
pub const CLEAN_FROM: f64 = 2.0;

/// The strategy of the model for noisy frames at factor `f`: [`strategy_for`]'s below x3, but
/// run at the factor itself from x3 to x4, where the multi-scale model for noisy frames loses
/// 0.06-0.13 dB when run at x4 and area-downscaled (at x1.5 and x2.5 running at the factor above
/// gains 0.2-3.3 dB; docs/results.md). Past x4 it is not measured: no model for noisy frames
/// serves those factors (their noisy frames go to the clean model, with a warning).
pub fn noisy_strategy_for(f: Factor) -> Strategy {
    match strategy_for(f) {
        Strategy::Native(n) if n <= 3 => Strategy::Native(n),
        _ => Strategy::Direct,
    }
}

/// The model for noisy frames and its strategy: at the factors [`noisy_strategy_for`] serves by
/// a native factor n, the model for noisy frames of n (`x<n>-noisy`, else the multi-scale one
/// where it serves n) run at n; otherwise its own per-scale model first at every whole factor,
/// run at the factor.
fn pick_noisy(need: Need) -> Option<Result<((String, Weights), Strategy)>> {
    if let Need::Factor(f) = need {
        let st = noisy_strategy_for(f);
        if let Some(n) = st.native() {
            for name in [format!("x{n}_noisy"), "multi_noisy".to_string()] {
                match shipped(&name) {
                    Some(Ok(m)) if Need::Factor(Factor::int(n)).served_by(&m.1) => return Some(Ok((m, st))),
                    Some(Err(e)) => return Some(Err(e)),
                    _ => {}
                }
            }
        }
    }
    pick(need, "_noisy", need.whole().is_some()).map(|r| r.map(|m| (m, Strategy::Direct)))
}

/// The name of the shipped clean model for `need`, if one serves it (`x2`, `multi`...).
pub fn clean_name(need: Need) -> Option<String> {
    pick_clean(need).and_then(|r| r.ok()).map(|((n, _), _)| n)
}

/// The name of the shipped model for noisy frames for `need`, if one serves it (`x2_noisy`,
/// `multi_noisy`...).
pub fn noisy_name(need: Need) -> Option<String> {
    pick_noisy(need).and_then(|r| r.ok()).map(|((n, _), _)| n)
}

/// The setting that asks for a factor ([`select`]'s `need`; `--scale` on the command line).
const FACTOR: &str = "select's need";

/// The models for `need` by `choice`, or the file at `path` alone (which must serve the need:
/// a per-scale model its own factor, a multi-scale one its range).
pub fn select(path: Option<&Path>, need: Need, choice: &ModelChoice) -> Result<Models> {
    if let Some(p) = path {
        let w = Weights::load(p)?;
        if !need.served_by(&w) {
            let asked = match need {
                Need::Factor(x) => format!("but {} is {x}", Setting(FACTOR)),
                Need::Sizes => format!("not {need}"),
            };
            return Err(Error::weights(p, format!("model is for x{}, {asked}", w.factors())));
        }
        return Ok(Models {
            main: w,
            noisy: None,
            main_name: p.display().to_string(),
            noisy_name: None,
            strategy: Strategy::Direct,
            noisy_strategy: Strategy::Direct,
        });
    }
    let missing = |what: String| Error::Usage(format!("{what} (shipped: {})", Weights::shipped_names().join(", ")));
    let ((main, strategy), noisy) = match choice {
        ModelChoice::Named(n) => ((shipped(n).ok_or_else(|| missing(format!("no model {n} is shipped")))??, Strategy::Direct), None),
        ModelChoice::Noisy => (pick_noisy(need).ok_or_else(|| missing(format!("no model for noisy frames is shipped for {need}")))??, None),
        ModelChoice::Clean | ModelChoice::Auto => {
            let none = if need.below_clean() {
                format!("no shipped clean model serves {need}: below x{CLEAN_FROM} each loses to bicubic")
            } else {
                format!("no model for {need} is shipped")
            };
            let main = pick_clean(need).ok_or_else(|| missing(none))??;
            let noisy = match choice {
                ModelChoice::Auto => pick_noisy(need).transpose()?,
                _ => None,
            };
            (main, noisy)
        }
    };
    let (noisy_name, noisy, noisy_strategy) = match noisy {
        Some(((n, w), st)) => (Some(display(&n)), Some(w), st),
        None => (None, None, Strategy::Direct),
    };
    Ok(Models { main: main.1, noisy, main_name: display(&main.0), noisy_name, strategy, noisy_strategy })
}
