//! Shards of a batch for job arrays: which inputs one task of COUNT takes. The share of an input
//! is decided by the FNV-1a 64 hash of its path relative to the folder it was found in (the path
//! as given for a file named on the command line), modulo COUNT: every input lands in exactly one
//! shard, and adding or removing inputs never moves the others between shards (a resubmitted
//! array redoes no finished work elsewhere). The shares are even on average, not exactly.
//!
//! The index and count come from `--shard INDEX/COUNT`, or with `--shard auto` from the
//! scheduler: Slurm's `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_STEP`
//! and `SLURM_ARRAY_TASK_COUNT` (index = (ID - MIN) / STEP, so arrays like `--array=1-7:2` work),
//! or a Kubernetes Indexed Job's `JOB_COMPLETION_INDEX` with the count from `--shard auto/N` or
//! [`COUNT_ENV`].

use crate::error::{Error, Result, Setting};

/// The setting that gives a shard by hand ([`Shard::parse`]; `--shard` on the command line).
const SHARD: &str = "Shard::parse";
use crate::util::hash::Fnv1a;

/// The environment variable that gives the shard count to `--shard auto` on Kubernetes
/// (Indexed Jobs export the index, not the completions).
pub const COUNT_ENV: &str = "TEN_SHARD_COUNT";

/// Where a shard's index and count came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// `--shard INDEX/COUNT`.
    Given,
    /// Slurm's array variables.
    Slurm,
    /// `JOB_COMPLETION_INDEX` of a Kubernetes Indexed Job.
    Kubernetes,
}

impl Source {
    pub fn name(self) -> &'static str {
        match self {
            Source::Given => "given",
            Source::Slurm => "slurm",
            Source::Kubernetes => "kubernetes",
        }
    }
}

/// Shard `index` of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
    pub source: Source,
}

impl Shard {
    /// `INDEX/COUNT`, `auto` or `auto/COUNT`, reading the scheduler's variables through `env`
    /// (`std::env::var` in the binary; a map in tests).
    pub fn parse(spec: &str, env: impl Fn(&str) -> Option<String>) -> Result<Shard> {
        let spec = spec.trim();
        if spec == "auto" || spec.starts_with("auto/") {
            let count = match spec.strip_prefix("auto/") {
                Some(n) => Some(number(n, &format!("the COUNT of {} auto/COUNT", Setting(SHARD)))?),
                None => None,
            };
            return Shard::from_env(count, env);
        }
        let bad = || Error::Usage(format!("shard {spec:?}: expected INDEX/COUNT with 0 <= INDEX < COUNT (e.g. 3/8), auto or auto/COUNT"));
        let (i, n) = spec.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count, source: Source::Given })
    }

    /// The shard of this task from the scheduler's environment; `count` overrides the one the
    /// environment gives.
    pub fn from_env(count: Option<usize>, env: impl Fn(&str) -> Option<String>) -> Result<Shard> {
        let var = |name: &str| env(name).filter(|v| !v.trim().is_empty());
        let num = |name: &str| var(name).map(|v| number(&v, name)).transpose();
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let n = match count {
                Some(n) => n,
                None => num("SLURM_ARRAY_TASK_COUNT")?
                    .ok_or_else(|| Error::Usage("shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".into()))?,
            };
            if id < min || (id - min) % step != 0 || (id - min) / step >= n {
                return Err(Error::Usage(format!(
                    "shard auto: array task {id} is not one of the {n} tasks from {min} in steps of {step} (an array of listed IDs needs {} INDEX/COUNT)", Setting(SHARD)
                )));
            }
            return Ok(Shard { index: (id - min) / step, count: n, source: Source::Slurm });
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let n = match count {
                Some(n) => n,
                None => num(COUNT_ENV)?.ok_or_else(|| {
                    Error::Usage(format!(
                        "shard auto: JOB_COMPLETION_INDEX is set; give the count as {} auto/COUNT or {COUNT_ENV}",
                        Setting(SHARD)
                    ))
                })?,
            };
            if n == 0 || index >= n {
                return Err(Error::Usage(format!("shard auto: JOB_COMPLETION_INDEX {index} is not below the count {n}")));
            }
            return Ok(Shard { index, count: n, source: Source::Kubernetes });
        }
        Err(Error::Usage(format!(
            "shard auto: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set; give {} INDEX/COUNT",
            Setting(SHARD)
        )))
    }

    /// Whether the input at `relative` (its path relative to the folder it was found in) belongs
    /// to this shard.
    pub fn takes(&self, relative: &std::path::Path) -> bool {
        shard_of(relative, self.count) == self.index
    }
}

/// The shard of COUNT that the input at `relative` belongs to (see the module header).
pub fn shard_of(relative: &std::path::Path, count: usize) -> usize {
    // Separators as '/', so that one archive partitions the same on every system.
    let key: Vec<String> = relative.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
    (Fnv1a::of(key.join("/").as_bytes()) % count.max(1) as u64) as usize
}

fn number(v: &str, what: &str) -> Result<usize> {
    v.trim().parse::<usize>().map_err(|_| Error::Usage(format!("shard: {what} is {v:?}, not a whole number")))
}
