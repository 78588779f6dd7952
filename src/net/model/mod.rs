//! The TEN network as a type: its layers (the one place the architecture is written), the flat
//! parameter vector and [`Weights`]; beside it `init` (He and identity initialisation),
//! `format` (the safetensors weights format, read with full validation, written atomically)
//! and `shipped` (the models compiled into the binary).
//!
//! Weights file: safetensors, f32 little-endian, tensors `c1.weight [64,1,7,7]`, `c1.bias [64]`,
//! `c2.weight [32,64,5,5]`, `c2.bias [32]`, `c3.weight [32,32,3,3]`, `c3.bias [32]`,
//! `c4.weight [1,32,3,3]`, `c4.bias [1]`; metadata `format_version` = "1", `arch` = "ten",
//! `scale` = "2" | "3" | "4" ...; free-form provenance keys (recipe, command, commit...).
//! Checkpoints add optimizer tensors named `opt.*`, which `enhance` ignores.

use std::collections::BTreeMap;

use crate::error::{Error, Result};
use crate::kernels::op::Filter;

mod format;
mod init;
mod shipped;

pub use format::FORMAT_VERSION;
pub(crate) use format::{serialize_f32, tensor_floats};
pub use init::normal;

/// One conv layer of the architecture.
#[derive(Clone, Copy, Debug)]
pub struct LayerSpec {
    pub name: &'static str,
    pub f: Filter,
    pub relu: bool,
}

/// C1(64, 7x7) - ReLU - C2(32, 5x5) - ReLU - C3(32, 3x3) - ReLU - C4(1, 3x3): the one place the
/// architecture is written. The GPU and CPU forward passes, the training step, the weights
/// format, tiling's halo and the workspace sizes all derive from it.
pub const TEN: [LayerSpec; 4] = [
    LayerSpec { name: "c1", f: Filter::new(1, 64, 7), relu: true },
    LayerSpec { name: "c2", f: Filter::new(64, 32, 5), relu: true },
    LayerSpec { name: "c3", f: Filter::new(32, 32, 3), relu: true },
    LayerSpec { name: "c4", f: Filter::new(32, 1, 3), relu: false },
];

/// Layers of the network.
pub const LAYERS: usize = TEN.len();

/// Receptive radius of the network, the sum of the layers' radii (3 + 2 + 1 + 1). Tiles need
/// this much halo.
pub const RADIUS: usize = {
    let (mut r, mut i) = (0, 0);
    while i < TEN.len() {
        r += TEN[i].f.k / 2;
        i += 1;
    }
    r
};
/// Side of the receptive field, 2 RADIUS + 1: the smallest training patch whose centre pixel
/// sees only patch pixels.
pub const RECEPTIVE_FIELD: usize = 2 * RADIUS + 1;

/// Channels of the activations the forward pass holds: the input, each layer's output
/// ([1, 64, 32, 32, 1]).
pub fn channels() -> [usize; LAYERS + 1] {
    let mut c = [TEN[0].f.cin; LAYERS + 1];
    for (i, l) in TEN.iter().enumerate() {
        c[i + 1] = l.f.cout;
    }
    c
}

/// Where one conv layer lives in a flat parameter buffer (the kernels' description, in `op`).
pub use crate::kernels::op::LayerSlot;

/// Where each layer sits in the flat parameter vector: [w1, b1, w2, b2, w3, b3, w4, b4].
pub fn slots() -> [LayerSlot; LAYERS] {
    let mut off = 0;
    TEN.map(|l| {
        let s = LayerSlot { f: l.f, offset: off };
        off += l.f.len();
        s
    })
}

pub fn param_count() -> usize {
    TEN.iter().map(|l| l.f.len()).sum()
}

/// Multiply-adds per output pixel: 63,840.
pub fn macs_per_pixel() -> usize {
    TEN.iter().map(|l| l.f.macs()).sum()
}

/// A model: its scale, flat parameters and metadata.
#[derive(Clone, Debug)]
pub struct Weights {
    pub scale: u32,
    pub params: Vec<f32>,
    pub meta: BTreeMap<String, String>,
}

/// Extra named f32 tensors saved beside the weights (optimizer state in checkpoints).
pub type Extra = Vec<(String, Vec<f32>)>;

impl Weights {
    pub fn layer(&self, i: usize) -> (&[f32], &[f32]) {
        let s = slots()[i];
        let f = s.f;
        (&self.params[s.offset..s.offset + f.weights()], &self.params[s.offset + f.weights()..s.offset + f.len()])
    }
}

impl Weights {
    /// The weight-space interpolation `(1 - t) a + t b` of two models of one scale, parameter by
    /// parameter (as WiSE-FT blends a model with its fine-tune): with `b` fine-tuned from `a` on
    /// another degradation, `t` walks from `a`'s strengths to `b`'s. Metadata: `blend` says how,
    /// every key of `a` and `b` is kept under `a.` and `b.`, and `data_manifest` is kept where
    /// both share it.
    pub fn blend(a: &Weights, b: &Weights, t: f32) -> Result<Weights> {
        if a.scale != b.scale {
            return Err(Error::Usage(format!("blend: the models are for x{} and x{}; both must be for one scale", a.scale, b.scale)));
        }
        if !(0.0..=1.0).contains(&t) {
            return Err(Error::Usage(format!("blend: t {t} outside 0..=1")));
        }
        let params = a.params.iter().zip(&b.params).map(|(x, y)| (1.0 - t) * x + t * y).collect();
        let mut meta = BTreeMap::new();
        for (prefix, w) in [("a.", a), ("b.", b)] {
            for (k, v) in &w.meta {
                meta.insert(format!("{prefix}{k}"), v.clone());
            }
        }
        meta.insert("blend".into(), format!("(1 - t) a + t b, t = {t}"));
        // Trained on one data set, the blend is too (shipped models must say which).
        if let (Some(x), Some(y)) = (a.meta.get("data_manifest"), b.meta.get("data_manifest")) {
            if x == y {
                meta.insert("data_manifest".into(), x.clone());
            }
        }
        Ok(Weights { scale: a.scale, params, meta })
    }
}

impl Weights {
    /// The factors the model was trained for: its `scales` metadata (a multi-scale model,
    /// `1.5..4`), else its scale.
    pub fn factors(&self) -> crate::image::factor::FactorRange {
        use crate::image::factor::{Factor, FactorRange};
        self.meta.get("scales").and_then(|s| s.parse().ok()).unwrap_or_else(|| FactorRange::one(Factor::int(self.scale as usize)))
    }
}
