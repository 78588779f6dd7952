//! The TEN network as a type: its layers, the flat parameter vector, He initialisation and the
//! safetensors weights format (read with full validation, written atomically).
//!
//! Weights file: safetensors, f32 little-endian, tensors `c1.weight [64,1,7,7]`, `c1.bias [64]`,
//! `c2.weight [32,64,5,5]`, `c2.bias [32]`, `c3.weight [32,32,3,3]`, `c3.bias [32]`,
//! `c4.weight [1,32,3,3]`, `c4.bias [1]`; metadata `format_version` = "1", `arch` = "ten",
//! `scale` = "2" | "3" | "4" ...; free-form provenance keys (recipe, command, commit...).
//! Checkpoints add optimizer tensors named `opt.*`, which `enhance` ignores.

use std::collections::BTreeMap;
use std::collections::HashMap;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::kernels::op::Filter;

pub const FORMAT_VERSION: &str = "1";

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
    /// He (Kaiming normal, fan-in) weights, zero biases, from a ChaCha8 stream seeded by `seed`.
    pub fn he_init(scale: u32, seed: u64) -> Weights {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = vec![0.0f32; param_count()];
        for s in slots() {
            let std = (2.0 / (s.f.cin * s.f.k * s.f.k) as f64).sqrt();
            for v in &mut params[s.offset..s.offset + s.f.weights()] {
                *v = (normal(&mut rng) * std) as f32;
            }
        }
        let mut meta = BTreeMap::new();
        meta.insert("init".into(), format!("he-normal seed {seed}"));
        Weights { scale, params, meta }
    }

    /// He initialisation, then an identity path through channel 0 of every layer (centre tap 1,
    /// the rest of that filter 0; C1 adds 1 and C4 subtracts it again, so bicubic overshoot down
    /// to -1 survives the ReLUs) and the other inputs of C4 scaled by 0.01: the network starts
    /// as (almost exactly) the bicubic upscale instead of noise. The architecture is unchanged;
    /// only the starting point differs (`ten train --init-mode identity`).
    pub fn identity_init(scale: u32, seed: u64) -> Weights {
        let mut w = Self::he_init(scale, seed);
        for (i, s) in slots().iter().enumerate() {
            let f = s.f;
            let kk = f.k * f.k;
            let centre = (f.k / 2) * f.k + f.k / 2;
            // Output channel 0 of this layer reads only input channel 0's centre tap.
            for ci in 0..f.cin {
                for t in 0..kk {
                    w.params[s.offset + ci * kk + t] = if ci == 0 && t == centre { 1.0 } else { 0.0 };
                }
            }
            w.params[s.offset + f.weights()] = match i {
                0 => 1.0,
                3 => -1.0,
                _ => 0.0,
            };
            if i == 3 {
                for v in &mut w.params[s.offset + kk..s.offset + f.weights()] {
                    *v *= 0.01;
                }
            }
        }
        w.meta.insert("init".into(), format!("identity + he-normal seed {seed}"));
        w
    }

    pub fn layer(&self, i: usize) -> (&[f32], &[f32]) {
        let s = slots()[i];
        let f = s.f;
        (&self.params[s.offset..s.offset + f.weights()], &self.params[s.offset + f.weights()..s.offset + f.len()])
    }

    pub fn to_bytes(&self, extra: &Extra) -> Result<Vec<u8>> {
        let mut meta: HashMap<String, String> = self.meta.clone().into_iter().collect();
        meta.insert("format_version".into(), FORMAT_VERSION.into());
        meta.insert("arch".into(), "ten".into());
        meta.insert("scale".into(), self.scale.to_string());
        let mut tensors: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
        for (i, s) in slots().iter().enumerate() {
            let (w, b) = self.layer(i);
            let f = s.f;
            tensors.push((format!("{}.weight", TEN[i].name), vec![f.cout, f.cin, f.k, f.k], w));
            tensors.push((format!("{}.bias", TEN[i].name), vec![f.cout], b));
        }
        for (name, v) in extra {
            tensors.push((name.clone(), vec![v.len()], v));
        }
        serialize_f32(&tensors, meta)
    }

    pub fn save(&self, path: &Path, overwrite: bool, extra: &Extra) -> Result<()> {
        crate::util::atomic::write_bytes(path, overwrite, &self.to_bytes(extra)?)
    }

    pub fn load(path: &Path) -> Result<Weights> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes(&bytes, path).map(|(w, _)| w)
    }

    /// Parses and validates a weights file: every tensor present with its exact shape, f32, finite;
    /// known metadata; unknown tensors only under `opt.`. Returns the `opt.*` tensors too.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<(Weights, Extra)> {
        let bad = |r: String| Error::weights(path, r);
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| bad(format!("not a valid safetensors file ({e})")))?;
        let (_, md) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("bad header ({e})")))?;
        let meta: BTreeMap<String, String> = md.metadata().clone().unwrap_or_default().into_iter().collect();
        match meta.get("format_version").map(String::as_str) {
            Some(FORMAT_VERSION) => {}
            Some(v) => return Err(bad(format!("format_version {v}, this build reads {FORMAT_VERSION}"))),
            None => return Err(bad("no format_version in the metadata (not a ten weights file)".into())),
        }
        let scale: u32 = meta
            .get("scale")
            .ok_or_else(|| bad("no scale in the metadata".into()))?
            .parse()
            .map_err(|_| bad(format!("scale {:?} is not a number", meta["scale"])))?;
        if !(2..=8).contains(&scale) {
            return Err(bad(format!("scale {scale} outside 2..8")));
        }
        let read = |name: &str, shape: &[usize]| -> Result<Vec<f32>> {
            let t = st.tensor(name).map_err(|_| bad(format!("missing tensor {name}")))?;
            if t.dtype() != safetensors::Dtype::F32 {
                return Err(bad(format!("tensor {name} is {:?}, expected F32", t.dtype())));
            }
            if t.shape() != shape {
                return Err(bad(format!("tensor {name} has shape {:?}, expected {shape:?}", t.shape())));
            }
            tensor_floats(&t, name, path)
        };
        let mut params = Vec::with_capacity(param_count());
        let mut known = Vec::new();
        for (i, s) in slots().iter().enumerate() {
            let wn = format!("{}.weight", TEN[i].name);
            let bn = format!("{}.bias", TEN[i].name);
            let f = s.f;
            params.extend(read(&wn, &[f.cout, f.cin, f.k, f.k])?);
            params.extend(read(&bn, &[f.cout])?);
            known.push(wn);
            known.push(bn);
        }
        let mut extra = Vec::new();
        for name in st.names() {
            if known.iter().any(|k| k == name) {
                continue;
            }
            if !name.starts_with("opt.") {
                return Err(bad(format!("unexpected tensor {name} (this is not a TEN model)")));
            }
            let t = st.tensor(name).map_err(|e| bad(e.to_string()))?;
            let shape = t.shape().to_vec();
            extra.push((name.to_string(), read(name, &shape)?));
        }
        extra.sort_by(|a, b| a.0.cmp(&b.0));
        let mut meta = meta;
        for k in ["format_version", "arch", "scale"] {
            meta.remove(k);
        }
        Ok((Weights { scale, params, meta }, extra))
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

/// f32 tensors (name, shape, values) as the bytes of a safetensors file with `meta`: ten's
/// format and a port's (`net::foreign`) alike.
pub(crate) fn serialize_f32(tensors: &[(String, Vec<usize>, &[f32])], meta: HashMap<String, String>) -> Result<Vec<u8>> {
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .map(|(n, shape, data)| {
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), bytemuck::cast_slice(data)).map(|v| (n.clone(), v))
        })
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| Error::Internal(format!("safetensors: {e}")))?;
    safetensors::serialize(views, Some(meta)).map_err(|e| Error::Internal(format!("safetensors: {e}")))
}

/// A tensor's values as f32, whatever its float type (F32, F16, BF16, F64), refused (naming
/// `name` in `path`) when one is not finite. Ten's own format reads F32 only and checks that
/// first; ports' files (`net::foreign`) may hold any of the four.
pub(crate) fn tensor_floats(t: &safetensors::tensor::TensorView, name: &str, path: &Path) -> Result<Vec<f32>> {
    use safetensors::Dtype;
    let d = t.data();
    let v: Vec<f32> = match t.dtype() {
        Dtype::F32 => d.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect(),
        Dtype::F64 => d.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f32).collect(),
        Dtype::F16 => d.chunks_exact(2).map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32()).collect(),
        Dtype::BF16 => d.chunks_exact(2).map(|c| half::bf16::from_le_bytes([c[0], c[1]]).to_f32()).collect(),
        other => return Err(Error::weights(path, format!("tensor {name} is {other:?}; floats only (F32, F16, BF16, F64)"))),
    };
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(Error::weights(path, format!("tensor {name} holds a non-finite value ({}) at {i}", v[i])));
    }
    Ok(v)
}

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/embedded.rs"));
}

impl Weights {
    /// The shipped model for scale `s`, compiled into the binary, if there is one.
    pub fn shipped(s: u32) -> Option<Result<Weights>> {
        Self::shipped_named(&format!("x{s}"))
    }

    /// The shipped model for noisy frames of scale `s` (trained with sensor noise on its
    /// low-resolution input; see weights/README.md), if there is one.
    pub fn shipped_noisy(s: u32) -> Option<Result<Weights>> {
        Self::shipped_named(&format!("x{s}_noisy"))
    }

    /// The shipped model `name` (`x2`, `x2_noisy`, `multi`, `multi_noisy`...; a `-` reads as
    /// `_`), if there is one.
    pub fn shipped_named(name: &str) -> Option<Result<Weights>> {
        let name = name.replace('-', "_");
        embedded::EMBEDDED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, bytes)| Weights::from_bytes(bytes, Path::new(&format!("<shipped ten_{n}>"))).map(|(w, _)| w))
    }

    /// The names of the shipped models, as the command line writes them (`x2`, `x2-noisy`,
    /// `multi`...).
    pub fn shipped_names() -> Vec<String> {
        embedded::EMBEDDED.iter().map(|(n, _)| n.replace('_', "-")).collect()
    }

    /// Scales with a shipped model.
    pub fn shipped_scales() -> Vec<u32> {
        Self::whole_scales(false)
    }

    /// Scales with a shipped model for noisy frames.
    pub fn shipped_noisy_scales() -> Vec<u32> {
        Self::whole_scales(true)
    }

    fn whole_scales(noisy: bool) -> Vec<u32> {
        let parse =
            |n: &str| n.strip_prefix('x').and_then(|r| if noisy { r.strip_suffix("_noisy") } else { Some(r) }).and_then(|r| r.parse().ok());
        embedded::EMBEDDED.iter().filter_map(|(n, _)| parse(n)).collect()
    }

    /// The factors the model was trained for: its `scales` metadata (a multi-scale model,
    /// `1.5..4`), else its scale.
    pub fn factors(&self) -> crate::image::factor::FactorRange {
        use crate::image::factor::{Factor, FactorRange};
        self.meta.get("scales").and_then(|s| s.parse().ok()).unwrap_or_else(|| FactorRange::one(Factor::int(self.scale as usize)))
    }
}

/// Standard normal by Box-Muller from a reproducible stream.
pub fn normal(rng: &mut impl rand::Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
