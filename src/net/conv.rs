//! Which algorithm runs each of the network's convolutions (`--conv direct|winograd|auto`): the
//! direct kernels (`kernels::conv2d`) or Winograd's minimal filtering (`kernels::winograd`), per
//! layer and adapter. `auto` takes what `ten tune` measured for the layer's shape on this adapter
//! (kernel `conv` in the tuning cache, keyed as conv2d's shapes, see [`crate::net::tune`]) and, where nothing was measured,
//! [`default_algo`]. Owns the transformed filters of a model ([`WinogradSet`]); the forward pass
//! (`net::network`) asks [`algo`] per layer and call.

use crate::engine::tensor::GpuTensor;
use crate::engine::{Caps, Engine};
use crate::error::{Error, Result};
use crate::kernels::op::{Conv2dShape, Filter};
use crate::kernels::winograd::{winograd, WinogradFilters, WinogradScratch, TILES};
use crate::net::model::{slots, TEN};

/// `--conv`: how the convolutions run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ConvChoice {
    /// Per layer, the faster of the two as `ten tune` measured it on this adapter; without a
    /// measurement, Winograd F(4x4, 5x5) for C2 and direct elsewhere (lavapipe's figures).
    #[default]
    Auto,
    /// The direct kernels everywhere.
    Direct,
    /// Winograd F(4x4, r x r) on every layer it has kernels for (3x3 and 5x5: C2, C3, C4); C1
    /// (7x7) stays direct.
    Winograd,
}

impl ConvChoice {
    pub fn name(self) -> &'static str {
        match self {
            ConvChoice::Auto => "auto",
            ConvChoice::Direct => "direct",
            ConvChoice::Winograd => "winograd",
        }
    }
}

/// How one convolution runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Algo {
    Direct,
    /// Winograd with output tiles of m x m.
    Winograd(usize),
}

impl Algo {
    /// The name the tuning cache and `ten bench` use: `direct`, `winograd F(4,5)`.
    pub fn name(self, k: usize) -> String {
        match self {
            Algo::Direct => "direct".into(),
            Algo::Winograd(m) => format!("winograd F({m},{k})"),
        }
    }

    /// The algorithm [`Algo::name`] names for a k x k filter, if it is one there are kernels for.
    pub fn from_name(name: &str, k: usize) -> Option<Algo> {
        if name == "direct" {
            return Some(Algo::Direct);
        }
        Self::candidates(k).into_iter().find(|a| a.name(k) == name)
    }

    /// Every algorithm for a k x k filter: direct, and Winograd at each tile size where there
    /// are kernels for k.
    pub fn candidates(k: usize) -> Vec<Algo> {
        let mut v = vec![Algo::Direct];
        if winograd_kernels(k) {
            v.extend(TILES.iter().map(|&m| Algo::Winograd(m)));
        }
        v
    }
}

/// Whether there are Winograd kernels for k x k filters.
pub fn winograd_kernels(k: usize) -> bool {
    k == 3 || k == 5
}

/// The algorithm without a measurement: Winograd F(4x4, 5x5) for 5x5 filters of at least 16 input
/// and output channels (C2: 1.4x faster than the direct kernel on lavapipe, docs/performance.md),
/// direct elsewhere (C3's 3x3 measured even, C4's single output channel leaves Winograd's
/// products no work to share).
pub fn default_algo(f: Filter) -> Algo {
    if f.k == 5 && f.cin >= 16 && f.cout >= 16 {
        Algo::Winograd(4)
    } else {
        Algo::Direct
    }
}

/// The algorithm `choice` runs a convolution of `shape` with on `engine`.
pub fn algo<'a>(engine: impl Into<Caps<'a>>, choice: ConvChoice, shape: &Conv2dShape) -> Algo {
    if !winograd_kernels(shape.f.k) {
        return Algo::Direct;
    }
    match choice {
        ConvChoice::Direct => Algo::Direct,
        ConvChoice::Winograd => Algo::Winograd(4),
        ConvChoice::Auto => engine
            .into()
            .choice(crate::engine::Tuned::Conv, crate::kernels::conv2d::tune_key(shape), (shape.h * shape.w) as u64)
            .and_then(|p| Algo::from_name(&p, shape.f.k))
            .unwrap_or_else(|| default_algo(shape.f)),
    }
}

/// A model's filters transformed for Winograd, per layer and tile size: on the host once when
/// the model is loaded (`GpuNet`, [`WinogradSet::new`]: every layer with kernels, every tile
/// size, a few hundred KiB), or on the device after every optimizer step (the training step,
/// [`WinogradSet::on_device`] and [`WinogradSet::record`]: what its algorithms use).
pub struct WinogradSet {
    /// (layer, its filters for one tile size).
    filters: Vec<(usize, WinogradFilters)>,
    /// The input gradient's filters (flipped and transposed), not the layer's own.
    flip: bool,
}

impl WinogradSet {
    /// The filters of the flat parameters `params` (TEN's layout) transformed on the host.
    pub fn new(engine: &Engine, params: &[f32]) -> Result<WinogradSet> {
        let mut filters = Vec::new();
        for (i, (l, s)) in TEN.iter().zip(slots()).enumerate().filter(|(_, (l, _))| winograd_kernels(l.f.k)) {
            let w = &params[s.offset..s.offset + l.f.weights()];
            for m in TILES {
                filters.push((i, WinogradFilters::new(engine, w, l.f, m)?));
            }
        }
        Ok(WinogradSet { filters, flip: false })
    }

    /// Room on the device for the filters of the layers where `tile` (given the convolution's
    /// filter: the layer's, or with `flip` its input gradient's) names a tile size; filled by
    /// [`WinogradSet::record`].
    pub fn on_device(engine: &Engine, flip: bool, tile: impl Fn(usize, Filter) -> Option<usize>) -> Result<WinogradSet> {
        let mut filters = Vec::new();
        for (i, l) in TEN.iter().enumerate() {
            let f = if flip { l.f.transposed() } else { l.f };
            if let Some(m) = tile(i, f).filter(|_| winograd_kernels(f.k)) {
                filters.push((i, WinogradFilters::storage(engine, f, m)?));
            }
        }
        Ok(WinogradSet { filters, flip })
    }

    /// Records the transform of every filter set from the flat parameters `params` on the device.
    pub fn record(&self, rec: &mut crate::engine::Recorder, params: &wgpu::Buffer) -> Result<()> {
        let ss = slots();
        self.filters.iter().try_for_each(|(i, wf)| crate::kernels::winograd::winograd_filter(rec, params, ss[*i], self.flip, wf))
    }

    /// Records layer `i`'s convolution of `x` into `y` by F(m x m) through these filters (with
    /// the bias at `bias` of `params`, if any, and ReLU if asked): the forward layer, or with a
    /// flipped set the layer's input gradient.
    #[allow(clippy::too_many_arguments)]
    pub fn convolve(
        &self,
        rec: &mut crate::engine::Recorder,
        (i, m): (usize, usize),
        (x, y): (&GpuTensor, &GpuTensor),
        params: &wgpu::Buffer,
        bias: Option<usize>,
        relu: bool,
        scratch: &WinogradScratch,
    ) -> Result<()> {
        let wf = self.get(i, m).ok_or_else(|| Error::Shape(format!("no Winograd F({m}) filters for layer {i} (flip {})", self.flip)))?;
        winograd(rec, x, wf, params, bias, relu, y, scratch)
    }

    /// Whether no layer has filters here.
    pub fn is_empty(&self) -> bool {
        self.filters.is_empty()
    }

    /// Layer `i`'s filters for tiles of m x m, if it has them.
    pub fn get(&self, i: usize, m: usize) -> Option<&WinogradFilters> {
        self.filters.iter().find(|(l, f)| *l == i && f.m == m).map(|(_, f)| f)
    }
}
