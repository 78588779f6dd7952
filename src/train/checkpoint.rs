//! Checkpoints: a model plus where the loop stands ([`Progress`]) and the optimizer state, as
//! one safetensors file (progress and provenance in the metadata, the moments as `opt.m` and
//! `opt.v`); and the provenance every saved model carries (data manifest hash, commit).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::net::model::Weights;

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
    let mut h = crate::util::hash::Fnv1a::default();
    for f in crate::image::imageio::image_files(dir)? {
        let bytes = std::fs::read(&f).map_err(|e| Error::io(&f, e))?;
        h.eat(f.file_name().unwrap_or_default().as_encoded_bytes());
        h.eat(&(bytes.len() as u64).to_le_bytes());
        h.eat(&bytes);
    }
    Ok(h.hex())
}

/// The commit this binary was built from (`git describe --dirty` at build time).
pub fn git_commit() -> String {
    env!("TEN_GIT_COMMIT").to_string()
}

/// A checkpoint read back: the model, the progress and the optimizer moments (absent in a
/// checkpoint written without them).
pub struct Checkpoint {
    pub weights: Weights,
    pub progress: Progress,
    pub m: Option<Vec<f32>>,
    pub v: Option<Vec<f32>>,
}

impl Checkpoint {
    /// Reads `path`, which must be a checkpoint of scale `scale`.
    pub fn load(path: &Path, scale: u32) -> Result<Checkpoint> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let (weights, extra) = Weights::from_bytes(&bytes, path)?;
        if weights.scale != scale {
            return Err(Error::weights(
                path,
                format!("checkpoint is x{}, {} is {scale}", weights.scale, crate::error::Setting("Config.scale")),
            ));
        }
        let g = |k: &str| -> Result<u64> {
            weights.meta.get(k).and_then(|v| v.parse().ok()).ok_or_else(|| Error::weights(path, format!("checkpoint lacks {k}")))
        };
        let progress = Progress {
            step: g("step")?,
            epoch: g("epoch")?,
            next_batch: g("next_batch")?,
            best_gain: weights.meta.get("best_val_gain_db").and_then(|v| v.parse().ok()).unwrap_or(f64::NEG_INFINITY),
        };
        let find = |n: &str| extra.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
        let (m, v) = (find("opt.m"), find("opt.v"));
        Ok(Checkpoint { weights, progress, m, v })
    }

    /// Writes the progress into `w`'s metadata (what `load` reads back).
    pub fn stamp(w: &mut Weights, prog: &Progress) {
        w.meta.insert("step".into(), prog.step.to_string());
        w.meta.insert("epoch".into(), prog.epoch.to_string());
        w.meta.insert("next_batch".into(), prog.next_batch.to_string());
        w.meta.insert("best_val_gain_db".into(), format!("{:.4}", prog.best_gain));
    }
}
