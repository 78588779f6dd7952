//! The shipped models, compiled into the binary by `build.rs` (`weights/*.safetensors`).

use std::path::Path;

use super::Weights;
use crate::error::Result;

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
}
