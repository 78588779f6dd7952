//! `--manifest FILE.jsonl`: one JSON line per written output (input path and hash, output path
//! and hash, model and its hash, scale, device, milliseconds), so that a cluster run can be
//! audited and its shards' manifests merged (`cat manifest-*.jsonl`). The file is opened for
//! appending and each line goes out in one write, so lines of several processes appending to one
//! manifest on a local file system do not interleave (on NFS, give each task its own file).
//! Hashes are FNV-1a 64 (`util::hash`): they tell files apart, they are not signatures.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::util::hash::Fnv1a;

pub struct Manifest {
    path: PathBuf,
    file: std::fs::File,
}

impl Manifest {
    /// Opens `path` for appending (created when missing).
    pub fn open(path: &Path) -> Result<Manifest> {
        let file = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(|e| Error::io(path, e))?;
        Ok(Manifest { path: path.to_path_buf(), file })
    }

    /// Appends `record` as one line, in one write.
    pub fn append(&self, record: &serde_json::Value) -> Result<()> {
        let mut line = serde_json::to_string(record).map_err(|e| Error::Internal(format!("manifest line: {e}")))?;
        line.push('\n');
        (&self.file).write_all(line.as_bytes()).map_err(|e| Error::io(&self.path, e))
    }
}

/// `fnv1a64:` and the hash of the file at `path`.
pub fn file_hash(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut h = Fnv1a::default();
    h.eat(&bytes);
    Ok(h.hex())
}

/// `fnv1a64:` and the hash of a model's parameters (their f32 bytes, little-endian) and scale:
/// the same for a model whatever its file's metadata says.
pub fn model_hash(w: &crate::net::model::Weights) -> String {
    let mut h = Fnv1a::default();
    h.eat(&w.scale.to_le_bytes());
    for p in &w.params {
        h.eat(&p.to_le_bytes());
    }
    h.hex()
}
