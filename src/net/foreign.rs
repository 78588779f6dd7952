//! Weights from other tools: a TEN saved by a PyTorch (or Keras) port as safetensors, read into
//! [`Weights`], and `ten`'s weights written back under a PyTorch port's names (`ten convert`).
//!
//! Accepted: any file holding exactly four convolutions, each a weight and a bias named
//! `<key>.weight` / `<key>.bias` (PyTorch) or `<key>/kernel` / `<key>/bias` (Keras, with an
//! optional `:0`), where the keys, ordered by name with digit runs compared as numbers, are C1..C4:
//! `conv1`..`conv4`, `conv_1`.., `c1`.., `layer1`.., `features.0`, `.2`, `.4`, `.6` of an
//! `nn.Sequential` (its ReLUs hold no tensors), each optionally under `module.` (DataParallel)
//! or any other shared prefix. Weights are OIHW `[64,1,7,7]` (PyTorch) or HWIO `[7,7,1,64]`
//! (Keras, transposed on reading); f32, f16, bf16 or f64 (read as f32). The scale comes from
//! the file's `scale` metadata or from the caller.
//!
//! Written (`to_port_bytes`): `conv1.weight [64,1,7,7]`, `conv1.bias [64]`, ..., `conv4.bias
//! [1]`, f32, with metadata `arch` = "ten" and `scale`, which `torch.nn.Module.load_state_dict`
//! of the usual port (`self.conv1 = nn.Conv2d(1, 64, 7, padding=3)` ...) takes as it is.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::net::model::{serialize_f32, slots, tensor_floats, Weights, TEN};

/// Splits a name into text and numbers, so that `layer10` sorts after `layer2`.
fn natural_key(s: &str) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    let mut text = String::new();
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() {
            let mut n = c.to_digit(10).unwrap_or(0) as u64;
            while let Some(d) = chars.peek().and_then(|d| d.to_digit(10)) {
                n = n.saturating_mul(10).saturating_add(d as u64);
                chars.next();
            }
            out.push((std::mem::take(&mut text), n));
        } else {
            text.push(c);
        }
    }
    out.push((text, u64::MAX));
    out
}

/// (layer key, is weight) of a tensor name, if it names a weight or a bias.
fn role(name: &str) -> Option<(String, bool)> {
    let n = name.strip_suffix(":0").unwrap_or(name);
    for (suffix, weight) in [(".weight", true), (".bias", false), ("/kernel", true), ("/bias", false)] {
        if let Some(key) = n.strip_suffix(suffix) {
            return Some((key.to_string(), weight));
        }
    }
    None
}

/// One layer of a port's file: its key, and the names of its weight and bias tensors.
type Layer = (String, Option<String>, Option<String>);

/// Reads a port's safetensors file (see the module header). `scale`: the factor the model is
/// for, where the file's metadata does not say (it must agree where both do).
pub fn from_port_bytes(bytes: &[u8], path: &Path, scale: Option<u32>) -> Result<Weights> {
    let bad = |r: String| Error::weights(path, r);
    let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| bad(format!("not a valid safetensors file ({e})")))?;
    let (_, md) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("bad header ({e})")))?;
    let meta: BTreeMap<String, String> = md.metadata().clone().unwrap_or_default().into_iter().collect();
    let mut layers: BTreeMap<Vec<(String, u64)>, Layer> = BTreeMap::new();
    for name in st.names() {
        let (key, weight) = role(name).ok_or_else(|| bad(format!("tensor {name} is neither a weight nor a bias of a convolution")))?;
        let e = layers.entry(natural_key(&key)).or_insert_with(|| (key.clone(), None, None));
        let slot = if weight { &mut e.1 } else { &mut e.2 };
        if slot.replace(name.to_string()).is_some() {
            return Err(bad(format!("layer {key} has two {}s", if weight { "weight" } else { "bias" })));
        }
    }
    if layers.len() != TEN.len() {
        let keys: Vec<&str> = layers.values().map(|l| l.0.as_str()).collect();
        return Err(bad(format!("{} layers ({}), TEN has {}", layers.len(), keys.join(", "), TEN.len())));
    }
    let mut params = Vec::new();
    for ((key, wn, bn), (spec, s)) in layers.into_values().zip(TEN.iter().zip(slots())) {
        let f = s.f;
        let (wn, bn) = match (wn, bn) {
            (Some(w), Some(b)) => (w, b),
            _ => return Err(bad(format!("layer {key} ({}) needs both a weight and a bias", spec.name))),
        };
        let t = st.tensor(&wn).map_err(|e| bad(e.to_string()))?;
        let v = tensor_floats(&t, &wn, path)?;
        let (oihw, hwio) = (vec![f.cout, f.cin, f.k, f.k], vec![f.k, f.k, f.cin, f.cout]);
        let w = if t.shape() == oihw.as_slice() {
            v
        } else if t.shape() == hwio.as_slice() {
            // HWIO -> OIHW.
            let mut o = vec![0.0f32; v.len()];
            for (i, x) in v.iter().enumerate() {
                let (co, ci, kx, ky) = (i % f.cout, (i / f.cout) % f.cin, (i / (f.cout * f.cin)) % f.k, i / (f.cout * f.cin * f.k));
                o[((co * f.cin + ci) * f.k + ky) * f.k + kx] = *x;
            }
            o
        } else {
            return Err(bad(format!("{wn} ({}) has shape {:?}, expected {oihw:?} (OIHW) or {hwio:?} (HWIO)", spec.name, t.shape())));
        };
        let tb = st.tensor(&bn).map_err(|e| bad(e.to_string()))?;
        if tb.shape() != [f.cout] {
            return Err(bad(format!("{bn} ({}) has shape {:?}, expected [{}]", spec.name, tb.shape(), f.cout)));
        }
        params.extend(w);
        params.extend(tensor_floats(&tb, &bn, path)?);
    }
    let from_file =
        meta.get("scale").map(|s| s.parse::<u32>().map_err(|_| bad(format!("scale {s:?} in the metadata is not a whole number"))));
    let scale = match (from_file.transpose()?, scale) {
        (Some(a), Some(b)) if a != b => return Err(bad(format!("the file says scale {a}, the caller {b}"))),
        (Some(a), _) | (None, Some(a)) => a,
        (None, None) => return Err(bad("the file does not say its scale; give it".into())),
    };
    if !(2..=8).contains(&scale) {
        return Err(bad(format!("scale {scale} outside 2..8")));
    }
    let mut out = Weights { scale, params, meta: BTreeMap::new() };
    out.meta.insert("converted_from".into(), path.display().to_string());
    for (k, v) in meta {
        if k != "scale" && k != "format_version" && k != "arch" {
            out.meta.insert(format!("source.{k}"), v);
        }
    }
    Ok(out)
}

/// `w` as a PyTorch port's safetensors file: `conv1.weight` ... `conv4.bias`, f32 OIHW, with
/// `arch` and `scale` (and `scales` of a multi-scale model) in the metadata.
pub fn to_port_bytes(w: &Weights) -> Result<Vec<u8>> {
    let mut tensors: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
    for (i, s) in slots().iter().enumerate() {
        let (wt, b) = w.layer(i);
        let f = s.f;
        tensors.push((format!("conv{}.weight", i + 1), vec![f.cout, f.cin, f.k, f.k], wt));
        tensors.push((format!("conv{}.bias", i + 1), vec![f.cout], b));
    }
    let mut meta = std::collections::HashMap::new();
    meta.insert("arch".to_string(), "ten".to_string());
    meta.insert("scale".to_string(), w.scale.to_string());
    if let Some(s) = w.meta.get("scales") {
        meta.insert("scales".to_string(), s.clone());
    }
    serialize_f32(&tensors, meta)
}

/// Whether `bytes` hold `ten`'s own format (its `format_version` metadata).
pub fn is_ten_format(bytes: &[u8]) -> bool {
    safetensors::SafeTensors::read_metadata(bytes)
        .ok()
        .and_then(|(_, m)| m.metadata().as_ref().map(|m| m.contains_key("format_version")))
        .unwrap_or(false)
}
