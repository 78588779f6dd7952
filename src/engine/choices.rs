//! The kernel choices an engine was tuned to: for a (kernel, shape) at a size, the variant to
//! run. The engine only stores and looks them up; `crate::net::tune` measures them and keeps them in a
//! per-adapter cache, and each launcher reads them for its own kernel (falling back to its rules
//! where none is stored).

use std::sync::{Arc, Mutex};

/// What a tuned choice picks between: the variants of `conv2d`, the mappings of
/// `conv2d_backward_weight`, or a convolution's algorithm (`conv`: direct or Winograd).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tuned {
    Conv2d,
    Conv2dBackwardWeight,
    Conv,
}

impl Tuned {
    pub fn name(self) -> &'static str {
        match self {
            Tuned::Conv2d => "conv2d",
            Tuned::Conv2dBackwardWeight => "conv2d_backward_weight",
            Tuned::Conv => "conv",
        }
    }
}

/// The shape a choice is for, without its size: images per batch, channels in and out, kernel
/// size. Written `n1 64->32 k5` (in the cache and `ten tune`'s table).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ShapeKey {
    pub n: usize,
    pub cin: usize,
    pub cout: usize,
    pub k: usize,
}

impl std::fmt::Display for ShapeKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "n{} {}->{} k{}", self.n, self.cin, self.cout, self.k)
    }
}

impl std::str::FromStr for ShapeKey {
    type Err = String;
    fn from_str(s: &str) -> Result<ShapeKey, String> {
        let bad = || format!("shape {s:?}: expected nN CIN->COUT kK");
        let mut it = s.split(' ');
        let (n, io, k) = (it.next().ok_or_else(bad)?, it.next().ok_or_else(bad)?, it.next().ok_or_else(bad)?);
        let (cin, cout) = io.split_once("->").ok_or_else(bad)?;
        let num = |v: Option<&str>| v.and_then(|v| v.parse().ok()).ok_or_else(bad);
        if it.next().is_some() {
            return Err(bad());
        }
        Ok(ShapeKey { n: num(n.strip_prefix('n'))?, cin: num(Some(cin))?, cout: num(Some(cout))?, k: num(k.strip_prefix('k'))? })
    }
}

impl serde::Serialize for ShapeKey {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for ShapeKey {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<ShapeKey, D::Error> {
        String::deserialize(d)?.parse().map_err(serde::de::Error::custom)
    }
}

/// One tuned choice: what it picks between, the shape, `size` (pixels per image the timing ran
/// at) and `pick` (the variant's name, as the launcher spells it and parses it back).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Choice {
    pub kernel: Tuned,
    pub shape: ShapeKey,
    pub size: u64,
    pub pick: String,
}

/// The tuned choices, read by every dispatch (through `Caps::choice`, while a submission holds
/// the engine's submission lock) and replaced by tuning. A read holds the lock only to clone an
/// `Arc` and searches the snapshot outside it, so no lock is ever held while another is taken
/// here: the engine's lock order (staging, then submissions, then this) cannot be broken from
/// inside a recording, and a writer waiting here never stalls a reader that already holds it.
#[derive(Default)]
pub(super) struct Choices(Mutex<Arc<Vec<Choice>>>);

impl Choices {
    fn snapshot(&self) -> Arc<Vec<Choice>> {
        self.0.lock().map(|g| g.clone()).unwrap_or_default()
    }

    pub fn set(&self, v: Vec<Choice>) {
        if let Ok(mut g) = self.0.lock() {
            *g = Arc::new(v);
        }
    }

    pub fn all(&self) -> Vec<Choice> {
        self.snapshot().as_ref().clone()
    }

    /// The pick for (kernel, shape) timed at the size nearest `size` (by ratio), if any.
    pub fn get(&self, kernel: Tuned, shape: ShapeKey, size: u64) -> Option<String> {
        let g = self.snapshot();
        let ratio = |s: u64| (s.max(1) as f64 / size.max(1) as f64).ln().abs();
        g.iter()
            .filter(|c| c.kernel == kernel && c.shape == shape)
            .min_by(|a, b| ratio(a.size).total_cmp(&ratio(b.size)))
            .map(|c| c.pick.clone())
    }
}
