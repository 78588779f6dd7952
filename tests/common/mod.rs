//! Shared test helpers: the one Engine for a test binary (fails loudly when no adapter exists:
//! GPU tests never skip themselves), seeded data, and closeness checks that print the first
//! mismatch with its index, expected and actual values and the parameters.
#![allow(dead_code)]

pub mod cli;

use std::sync::OnceLock;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ten::engine::Engine;
use ten::tensor::{GpuTensor, Layout};

pub fn engine() -> &'static Engine {
    static E: OnceLock<Engine> = OnceLock::new();
    E.get_or_init(|| match Engine::new(&Default::default(), ten::kernels::ALL) {
        Ok(e) => e,
        Err(e) => panic!("GPU tests need an adapter (CI installs lavapipe: apt-get install mesa-vulkan-drivers): {e}"),
    })
}

pub fn rand_vec(seed: u64, n: usize, lo: f32, hi: f32) -> Vec<f32> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| r.random_range(lo..hi)).collect()
}

/// Uploads plain NCHW data as a padded tensor.
pub fn tensor(l: Layout, plain: &[f32]) -> GpuTensor {
    GpuTensor { buffer: engine().upload("test", &l.pad(plain)).unwrap(), layout: l }
}

pub fn zeros(l: Layout) -> GpuTensor {
    GpuTensor { buffer: engine().storage("test", l.bytes()).unwrap(), layout: l }
}

/// Reads a padded tensor back as plain NCHW, and checks that its border stayed zero.
pub fn read(t: &GpuTensor) -> Vec<f32> {
    let v = engine().read(&t.buffer, 0, t.layout.len()).unwrap();
    let plain = t.layout.unpad(&v);
    let interior: f64 = plain.iter().map(|x| x.abs() as f64).sum();
    let all: f64 = v.iter().map(|x| x.abs() as f64).sum();
    assert!((all - interior).abs() <= 1e-6 * all.max(1.0), "border of {:?} is not zero", t.layout);
    plain
}

/// |a - e| <= atol + rtol*|e| everywhere, else panics with the first mismatch.
pub fn assert_close(what: &str, expected: &[f32], actual: &[f32], atol: f32, rtol: f32) {
    assert_eq!(expected.len(), actual.len(), "{what}: lengths differ");
    for (i, (&e, &a)) in expected.iter().zip(actual).enumerate() {
        let ok = (a - e).abs() <= atol + rtol * e.abs();
        assert!(ok && a.is_finite(), "{what}: first mismatch at index {i}: expected {e}, actual {a} (atol {atol}, rtol {rtol})");
    }
}
