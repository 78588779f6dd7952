//! The kernel choices an engine was tuned to: for a (kernel, shape) at a size, the variant to
//! run. The engine only stores and looks them up; `crate::net::tune` measures them and keeps them in a
//! per-adapter cache, and each launcher reads them for its own kernel (falling back to its rules
//! where none is stored).

use std::sync::RwLock;

/// One tuned choice: `kernel` (e.g. `conv2d`), `shape` (the launcher's key for the shape without
/// its size, e.g. `n1 64->32 k5`), `size` (pixels per image the timing ran at) and `pick` (the
/// variant's name, as the launcher spells it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Choice {
    pub kernel: String,
    pub shape: String,
    pub size: u64,
    pub pick: String,
}

#[derive(Default)]
pub(super) struct Choices(RwLock<Vec<Choice>>);

impl Choices {
    pub fn set(&self, v: Vec<Choice>) {
        if let Ok(mut g) = self.0.write() {
            *g = v;
        }
    }

    pub fn all(&self) -> Vec<Choice> {
        self.0.read().map(|g| g.clone()).unwrap_or_default()
    }

    /// The pick for (kernel, shape) timed at the size nearest `size` (by ratio), if any.
    pub fn get(&self, kernel: &str, shape: &str, size: u64) -> Option<String> {
        let g = self.0.read().ok()?;
        let ratio = |s: u64| (s.max(1) as f64 / size.max(1) as f64).ln().abs();
        g.iter()
            .filter(|c| c.kernel == kernel && c.shape == shape)
            .min_by(|a, b| ratio(a.size).total_cmp(&ratio(b.size)))
            .map(|c| c.pick.clone())
    }
}
