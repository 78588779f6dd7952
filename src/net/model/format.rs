//! The weights file: safetensors, f32 tensors `cN.weight`/`cN.bias` with ten's metadata (see
//! the module above), read with full validation and written atomically; the safetensors
//! helpers `net::foreign` shares.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use super::{param_count, slots, Extra, Weights, TEN};
use crate::error::{Error, Result};

pub const FORMAT_VERSION: &str = "1";

impl Weights {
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
