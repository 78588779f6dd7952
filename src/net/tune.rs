//! Autotuning: times every variant of the tunable kernels (conv2d's register blockings and row
//! counts, direct against Winograd per forward layer, the weight gradient's mappings and
//! workgroup sizes) on the shapes a run will use, keeps
//! the fastest per (kernel, shape, size), installs the picks into the [`Engine`] (the launchers
//! read them, falling back to their rules where none is stored) and keeps them in a per-adapter
//! JSON cache, as MIOpen's find-db does.
//!
//! Cache: `$XDG_CACHE_HOME/ten/tune-<adapter hash>.json` (else `~/.cache/ten/`), written atomically
//! (a temporary file renamed into place, so two processes tuning at once never leave a torn file;
//! the last one wins). Its key is the adapter's name, driver, driver version and backend, ten's
//! version and a hash of every shader source and pipeline constant: a cache written under another
//! key is stale, and a stale or unreadable cache is reported as a warning, ignored and rewritten.

use std::cell::OnceCell;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::engine::tensor::GpuTensor;
use crate::engine::{Choice, Engine, ShapeKey, Tuned};
use crate::error::{Error, Result};
use crate::kernels::conv2d::{conv2d_variant, Variant};
use crate::kernels::conv2d_backward_weight::{conv2d_backward_weight_with, partial_len, Mapping};
use crate::kernels::op::Conv2dShape;
use crate::kernels::winograd::{winograd, WinogradFilters, WinogradScratch, TILES};
use crate::net::conv::{winograd_kernels, Algo};
use crate::net::model::{LayerSlot, TEN};
use crate::util::hash::Fnv1a;

/// `--tune`: `auto` uses the cache and times what it lacks; `off` uses the launchers' rules;
/// `force` times everything again and rewrites the cache.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Mode {
    #[default]
    Auto,
    Off,
    Force,
}

/// The shapes a run will use: the forward layers on one tile of `frame` (output pixels, w x h),
/// and the training step's layers on `train` = (batch, patch).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Workload {
    pub frame: Option<(usize, usize)>,
    pub train: Option<(usize, usize)>,
}

/// One tuned shape: every candidate's time (seconds, best of the timed runs) and the pick; as
/// the cache and `ten tune --json` write it (`times` as an object, candidate -> seconds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub kernel: Tuned,
    pub shape: ShapeKey,
    pub size: u64,
    /// What the shape is in the network (e.g. `forward c2`), for people.
    pub role: String,
    #[serde(with = "times_map")]
    pub times: Vec<(String, f64)>,
    pub pick: String,
}

/// `Entry::times` as a JSON object (candidate -> seconds), kept in candidate order in memory.
mod times_map {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(times: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(times.iter().map(|(k, t)| (k, t)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(String, f64)>, D::Error> {
        Ok(std::collections::BTreeMap::<String, f64>::deserialize(d)?.into_iter().collect())
    }
}

/// What a cached choice is only valid for: the adapter and driver, ten's version and the hash
/// of every kernel's text and constants.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CacheKey {
    pub adapter_id: AdapterId,
    pub ten: String,
    pub shaders: String,
}

/// The adapter part of a [`CacheKey`] (its hash names the cache file). Fields in alphabetical
/// order, as the cache has always written them.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AdapterId {
    pub backend: String,
    pub driver: String,
    pub driver_info: String,
    pub name: String,
}

/// The cache file: its key and entries.
#[derive(Serialize, Deserialize)]
struct CacheFile {
    key: CacheKey,
    entries: Vec<Entry>,
}

/// What [`prepare`] did.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// The entries the engine now uses, timed now or read from the cache.
    pub entries: Vec<Entry>,
    /// How many of them were timed now.
    pub timed: usize,
    /// Seconds spent timing.
    pub seconds: f64,
    /// The cache file, if there is a cache directory.
    pub cache: Option<PathBuf>,
    /// A stale or unreadable cache, a cache that could not be written: one line each.
    pub warnings: Vec<String>,
}

/// Timed runs per candidate, after one untimed warm-up (the best counts); a candidate slower
/// than `CUT` times the best so far after its first timed run is not run again. Frames are timed on a crop of at most `PROXY` x
/// `PROXY` pixels of the tile (what each variant costs per pixel settles well below a whole
/// 640x512 frame, which takes seconds per layer on lavapipe), and the choice is kept for the
/// proxy's size (the launchers look up the nearest size, so it serves every larger tile).
pub const RUNS: usize = 3;
const CUT: f64 = 1.5;
pub const PROXY: usize = 256;

/// Tunes `engine` for `work` by `mode` (see [`Mode`]), with the cache in `cache_dir` (None:
/// [`cache_dir`]'s default; no directory at all: no cache).
pub fn prepare(engine: &Engine, work: Workload, mode: Mode, cache_dir: Option<&Path>) -> Result<Outcome> {
    let mut out = Outcome::default();
    if mode == Mode::Off {
        engine.set_choices(Vec::new());
        return Ok(out);
    }
    let key = cache_key(engine);
    let dir = cache_dir.map(Path::to_path_buf).or_else(self::cache_dir);
    let id = serde_json::to_string(&key.adapter_id).map_err(|e| Error::Internal(format!("tuning cache key: {e}")))?;
    out.cache = dir.as_ref().map(|d| d.join(format!("tune-{}.json", Fnv1a::of(id.as_bytes()))));
    let mut cached = match &out.cache {
        Some(p) if p.exists() => match read_cache(p, &key) {
            Ok(v) => v,
            Err(why) => {
                out.warnings.push(format!("warning: tuning cache {} ignored ({why}); it will be rewritten", p.display()));
                Vec::new()
            }
        },
        _ => Vec::new(),
    };
    let t0 = Instant::now();
    let mut changed = false;
    // One Winograd scratch for every `conv` job, made when the first one runs.
    let scratch = std::cell::OnceCell::new();
    for job in jobs(work) {
        let have = cached.iter().position(|e| e.kernel == job.kernel && e.shape == job.shape && e.size == job.size);
        let entry = match have.map(|i| cached.remove(i)) {
            Some(e) if mode == Mode::Auto => e,
            _ => {
                changed = true;
                out.timed += 1;
                time_job(engine, &job, &out.entries, &scratch)?
            }
        };
        out.entries.push(entry);
    }
    out.seconds = t0.elapsed().as_secs_f64();
    // Entries of other workloads stay in the cache (and in use: the nearest size serves).
    out.entries.append(&mut cached);
    engine
        .set_choices(out.entries.iter().map(|e| Choice { kernel: e.kernel, shape: e.shape, size: e.size, pick: e.pick.clone() }).collect());
    if let (Some(p), true) = (&out.cache, changed || !out.warnings.is_empty()) {
        if let Err(e) = write_cache(p, &key, &out.entries) {
            out.warnings.push(format!("warning: tuning cache not written: {e}"));
        }
    }
    Ok(out)
}

/// The default cache directory: `$XDG_CACHE_HOME/ten`, else `$HOME/.cache/ten` (None without
/// either).
pub fn cache_dir() -> Option<PathBuf> {
    let abs = |v: std::ffi::OsString| Some(PathBuf::from(v)).filter(|p| p.is_absolute());
    std::env::var_os("XDG_CACHE_HOME")
        .and_then(abs)
        .or_else(|| std::env::var_os("HOME").and_then(abs).map(|h| h.join(".cache")))
        .map(|d| d.join("ten"))
}

/// The cache key of `engine`: what a stored choice is only valid for.
pub fn cache_key(engine: &Engine) -> CacheKey {
    let i = engine.info();
    let adapter_id = AdapterId {
        backend: format!("{:?}", i.backend),
        driver: i.driver.clone(),
        driver_info: i.driver_info.clone(),
        name: i.name.clone(),
    };
    let mut h = Fnv1a::default();
    for s in crate::kernels::all() {
        h.eat(s.name.as_bytes());
        h.eat(s.text(s.source).as_bytes());
        h.eat(format!("{:?}", s.constants).as_bytes());
    }
    CacheKey { adapter_id, ten: env!("CARGO_PKG_VERSION").into(), shaders: h.hex() }
}

fn read_cache(path: &Path, key: &CacheKey) -> std::result::Result<Vec<Entry>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("not JSON: {e}"))?;
    if v.get("key").and_then(|k| CacheKey::deserialize(k).ok()).as_ref() != Some(key) {
        return Err("written for another adapter, driver, ten version or shader set".into());
    }
    CacheFile::deserialize(v).map(|f| f.entries).map_err(|e| format!("malformed entries: {e}"))
}

fn write_cache(path: &Path, key: &CacheKey, entries: &[Entry]) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
    }
    let doc = CacheFile { key: key.clone(), entries: entries.to_vec() };
    let text = serde_json::to_string_pretty(&doc).map_err(|e| Error::Internal(format!("tuning cache: {e}")))?;
    crate::util::atomic::write_bytes(path, true, text.as_bytes())
}

/// One shape to time: a conv2d call (its candidates are variants), a convolution's algorithm
/// (`conv`: direct or Winograd) or a weight gradient (its candidates are mappings).
#[derive(Clone)]
struct Job {
    kernel: Tuned,
    shape: ShapeKey,
    size: u64,
    role: String,
    conv: Conv2dShape,
    relu: bool,
}

fn jobs(work: Workload) -> Vec<Job> {
    let conv = |role: String, s: Conv2dShape, size: usize, relu: bool| Job {
        kernel: Tuned::Conv2d,
        shape: crate::kernels::conv2d::tune_key(&s),
        size: size as u64,
        role,
        conv: s,
        relu,
    };
    let mut v = Vec::new();
    if let Some((w, h)) = work.frame {
        let (tw, th) = (w.min(PROXY), h.min(PROXY));
        let at = if (tw, th) == (w, h) { String::new() } else { format!(" (timed at {tw}x{th})") };
        for l in TEN {
            // Keyed by the size timed: every frame of at least PROXY x PROXY shares one tuning.
            v.push(conv(format!("forward {} {w}x{h}{at}", l.name), Conv2dShape::new(1, th, tw, l.f), tw * th, l.relu));
        }
    }
    if let Some((n, p)) = work.train {
        for l in TEN {
            v.push(conv(format!("train forward {} batch {n}", l.name), Conv2dShape::new(n, p, p, l.f), p * p, l.relu));
        }
        for l in TEN.iter().skip(1) {
            v.push(conv(format!("train dX {} batch {n}", l.name), Conv2dShape::new(n, p, p, l.f.transposed()), p * p, false));
        }
        for l in TEN {
            let s = Conv2dShape::new(n, p, p, l.f);
            v.push(Job {
                kernel: Tuned::Conv2dBackwardWeight,
                shape: crate::kernels::conv2d_backward_weight::tune_key(n, l.f),
                size: (p * p) as u64,
                role: format!("train dW {} batch {n}", l.name),
                conv: s,
                relu: false,
            });
        }
    }
    // The algorithm (direct or Winograd) of every convolution Winograd can run, after all the
    // direct variants (the best of which is the `direct` candidate's time).
    let algos: Vec<Job> = v
        .iter()
        .filter(|j| j.kernel == Tuned::Conv2d && winograd_kernels(j.conv.f.k))
        .map(|j| Job { kernel: Tuned::Conv, ..j.clone() })
        .collect();
    v.extend(algos);
    // One job per (kernel, shape, size): the training step's c3 dX is c3's own shape, say.
    let mut seen = std::collections::HashSet::new();
    v.retain(|j| seen.insert((j.kernel, j.shape, j.size)));
    v
}

/// Deterministic filler in [-0.5, 0.5).
fn fill(n: usize, seed: usize) -> Vec<f32> {
    (0..n).map(|i| ((i * 7919 + seed * 104_729) % 1000) as f32 * 1e-3 - 0.5).collect()
}

fn time_job(engine: &Engine, job: &Job, so_far: &[Entry], scratch: &OnceCell<WinogradScratch>) -> Result<Entry> {
    let s = job.conv;
    let f = s.f;
    let tensor = |l: crate::engine::tensor::Layout, seed: usize| -> Result<GpuTensor> {
        Ok(GpuTensor { buffer: engine.upload("tune", &l.pad(&fill(l.count(), seed)))?, layout: l })
    };
    let x = tensor(s.input(), 1)?;
    let mut times = Vec::new();
    if job.kernel == Tuned::Conv {
        times = time_algos(engine, job, &x, so_far, scratch)?;
    } else if job.kernel == Tuned::Conv2d {
        let y = GpuTensor { buffer: engine.storage("tune out", s.output().bytes())?, layout: s.output() };
        let packed = engine.upload("tune packed", &fill(f.packed_len() * 4, 2))?;
        // The rule's pick first, so that the cut applies to the others at once.
        let rule = Variant::auto(engine, f.cout);
        let mut cands = Variant::candidates(engine, f.cout);
        cands.sort_by_key(|&v| v != rule);
        for v in cands {
            let t = best_time(&times, || engine.run("tuning", |rec| conv2d_variant(rec, &x, &packed, f.k, job.relu, &y, v)))?;
            times.push((v.name().to_string(), t));
        }
    } else {
        let dy = tensor(s.output(), 3)?;
        let part = engine.storage("tune partials", (partial_len(s.n, f) * 16) as u64)?;
        let grad = engine.storage("tune grad", (f.len() * 4) as u64)?;
        let slot = LayerSlot { f, offset: 0 };
        let rule = Mapping::pick(engine, f);
        let mut cands = Mapping::available(engine);
        cands.sort_by_key(|&m| m != rule);
        for m in cands {
            let t = best_time(&times, || engine.run("tuning", |rec| conv2d_backward_weight_with(rec, &x, &dy, slot, &part, &grad, m)))?;
            times.push((m.name().to_string(), t));
        }
    }
    let pick = times.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map(|t| t.0.clone()).unwrap_or_default();
    Ok(Entry { kernel: job.kernel, shape: job.shape, size: job.size, role: job.role.clone(), times, pick })
}

/// The candidates of a `conv` job: `direct` at its best variant's time (the conv2d entry of the
/// same shape and size, timed or cached before this job), then Winograd at each tile size, in
/// `scratch` (made here the first time).
fn time_algos(
    engine: &Engine,
    job: &Job,
    x: &GpuTensor,
    so_far: &[Entry],
    scratch: &OnceCell<WinogradScratch>,
) -> Result<Vec<(String, f64)>> {
    let s = job.conv;
    let f = s.f;
    let y = GpuTensor { buffer: engine.storage("tune out", s.output().bytes())?, layout: s.output() };
    let direct = so_far.iter().find(|e| e.kernel == Tuned::Conv2d && e.shape == job.shape && e.size == job.size);
    let direct = match direct.and_then(|e| e.times.iter().map(|t| t.1).min_by(f64::total_cmp)) {
        Some(t) => t,
        None => {
            let packed = engine.upload("tune packed", &fill(f.packed_len() * 4, 2))?;
            best_time(&[], || engine.run("tuning", |rec| crate::kernels::conv2d::conv2d(rec, x, &packed, f.k, job.relu, &y)))?
        }
    };
    let mut times = vec![(Algo::Direct.name(f.k), direct)];
    let params = engine.upload("tune params", &fill(f.len(), 4))?;
    let scratch = match scratch.get() {
        Some(s) => s,
        None => {
            let made = crate::net::network::winograd_scratch(engine, crate::net::network::SCRATCH_TILES)?;
            scratch.get_or_init(|| made)
        }
    };
    for m in TILES {
        let algo = Algo::Winograd(m);
        let wf = WinogradFilters::new(engine, &fill(f.weights(), 5), f, m)?;
        let t = best_time(&times, || engine.run("tuning", |rec| winograd(rec, x, &wf, &params, Some(f.weights()), job.relu, &y, scratch)))?;
        times.push((algo.name(f.k), t));
    }
    Ok(times)
}

/// The best of [`RUNS`] timed runs (one only when the first is [`CUT`] times slower than the
/// best candidate so far), after one untimed run: a pipeline's first dispatch pays what later
/// ones do not (lavapipe compiles the shader to machine code then, the driver allocates its
/// scratch), and timing it made the tuner prefer whichever kernel had already run (c2 direct
/// 179 ms against Winograd F(4,5)'s cold 860 ms, where warm F(4,5) is the faster).
fn best_time(so_far: &[(String, f64)], mut run: impl FnMut() -> Result<()>) -> Result<f64> {
    let best_other = so_far.iter().map(|t| t.1).fold(f64::INFINITY, f64::min);
    run()?;
    let mut best = f64::INFINITY;
    for i in 0..RUNS {
        let t0 = Instant::now();
        run()?;
        best = best.min(t0.elapsed().as_secs_f64());
        if i == 0 && best > CUT * best_other {
            break;
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first (cold) run is never timed: a candidate whose first run is slow and whose later
    /// runs are fast is timed fast and is not cut after its first run.
    #[test]
    fn a_cold_first_run_is_not_timed() {
        let mut calls = 0;
        let t = best_time(&[("other".into(), 0.05)], || {
            calls += 1;
            std::thread::sleep(std::time::Duration::from_millis(if calls == 1 { 300 } else { 1 }));
            Ok(())
        })
        .unwrap();
        assert_eq!(calls, 1 + RUNS, "one warm-up and {RUNS} timed runs");
        assert!(t < 0.1, "timed {t:.3} s: the cold run counted");
    }
}
