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
    E.get_or_init(|| match Engine::new(&Default::default(), ten::kernels::all()) {
        Ok(e) => expect_adapter(e),
        Err(e) => panic!("GPU tests need an adapter (CI installs lavapipe: apt-get install mesa-vulkan-drivers): {e}"),
    })
}

/// `e`, where it is the adapter the run declares: `TEN_EXPECT_ADAPTER` (CI sets `llvmpipe`), when
/// set, must be part of the adapter's name or driver, or the test fails. A CI whose driver went
/// missing or changed then fails by name, instead of testing another adapter's branch.
pub fn expect_adapter(e: Engine) -> Engine {
    if let Some(want) = std::env::var("TEN_EXPECT_ADAPTER").ok().filter(|v| !v.is_empty()) {
        let info = e.info();
        let seen = format!("{} {} {}", info.name, info.driver, info.driver_info).to_lowercase();
        assert!(seen.contains(&want.to_lowercase()), "TEN_EXPECT_ADAPTER={want}, but the tests run on {}", e.describe());
    }
    e
}

/// Whether the engine runs on lavapipe (Mesa's llvmpipe Vulkan driver).
pub fn is_lavapipe(e: &Engine) -> bool {
    e.info().driver.to_lowercase().contains("llvmpipe") || e.info().name.contains("llvmpipe")
}

/// Whether this run asks for engines without subgroup kernels (`TEN_NO_SUBGROUPS=1`).
pub fn no_subgroups() -> bool {
    ten::engine::EngineOptions::from_env().no_subgroups
}

pub fn rand_vec(seed: u64, n: usize, lo: f32, hi: f32) -> Vec<f32> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| r.random_range(lo..hi)).collect()
}

/// The poison of test buffers: a signaling NaN with a payload of its own. Read into a result it
/// makes the result NaN (which `assert_close` rejects); any arithmetic on it gives a quiet NaN,
/// so a stray write of `f(POISON)` changes its bits too (a quiet NaN would pass its payload on
/// unchanged and hide the write).
pub const POISON: f32 = f32::from_bits(0x7f80_5eed);

/// Floats of poison after the logical end of every test buffer: as many as the buffer holds
/// (at least 256), so that an access past the end lands in the slack however far it strays
/// within one buffer's length, and shows on every driver (past a binding, reads give 0 and
/// writes vanish on lavapipe, so an out-of-bounds access there is invisible).
pub fn slack(len: usize) -> usize {
    len.max(256)
}

/// Uploads `data` followed by its poisoned slack.
pub fn upload(label: &str, data: &[f32]) -> wgpu::Buffer {
    upload_on(engine(), label, data)
}

/// [`upload`] on another engine than the test binary's.
pub fn upload_on(e: &Engine, label: &str, data: &[f32]) -> wgpu::Buffer {
    let mut v = data.to_vec();
    v.resize(data.len() + slack(data.len()), POISON);
    e.upload(label, &v).unwrap()
}

/// Reads the first `len` floats of a buffer made by [`upload`], and checks that its slack was
/// left alone.
pub fn read_flat(buf: &wgpu::Buffer, len: usize) -> Vec<f32> {
    read_flat_on(engine(), buf, len)
}

/// [`read_flat`] on another engine than the test binary's.
pub fn read_flat_on(e: &Engine, buf: &wgpu::Buffer, len: usize) -> Vec<f32> {
    let mut v = e.read(buf, 0, len + slack(len)).unwrap();
    let tail = v.split_off(len);
    if let Some(i) = tail.iter().position(|x| x.to_bits() != POISON.to_bits()) {
        panic!("slack of a {len}-float buffer changed: float {} after the end holds {} (bits {:#x})", i, tail[i], tail[i].to_bits());
    }
    v
}

/// Uploads plain NCHW data as a padded tensor with poisoned slack after it.
pub fn tensor(l: Layout, plain: &[f32]) -> GpuTensor {
    tensor_on(engine(), l, plain)
}

/// [`tensor`] on another engine than the test binary's.
pub fn tensor_on(e: &Engine, l: Layout, plain: &[f32]) -> GpuTensor {
    GpuTensor { buffer: upload_on(e, "test", &l.pad(plain)), layout: l }
}

/// A tensor of zeros (border and interior) with poisoned slack after it.
pub fn zeros(l: Layout) -> GpuTensor {
    GpuTensor { buffer: upload("test", &vec![0.0; l.len()]), layout: l }
}

/// An output tensor whose interior is poison (its border zero, as the layout requires): for
/// kernels that must write every interior element, so a skipped one reads back as NaN.
pub fn dirty(l: Layout) -> GpuTensor {
    GpuTensor { buffer: upload("test", &l.pad(&vec![POISON; l.count()])), layout: l }
}

/// Reads a padded tensor back as plain NCHW, and checks that its border stayed zero and its
/// slack poisoned.
pub fn read(t: &GpuTensor) -> Vec<f32> {
    read_on(engine(), t)
}

/// [`read`] on another engine than the test binary's.
pub fn read_on(e: &Engine, t: &GpuTensor) -> Vec<f32> {
    let v = read_flat_on(e, &t.buffer, t.layout.len());
    let mask = t.layout.pad(&vec![1.0; t.layout.count()]);
    if let Some(i) = (0..v.len()).find(|&i| mask[i] == 0.0 && v[i] != 0.0) {
        panic!("border of {:?} is not zero: padded index {i} holds {}", t.layout, v[i]);
    }
    t.layout.unpad(&v)
}

/// |a - e| <= atol + rtol*|e| everywhere, else panics with the first mismatch.
pub fn assert_close(what: &str, expected: &[f32], actual: &[f32], atol: f32, rtol: f32) {
    assert_eq!(expected.len(), actual.len(), "{what}: lengths differ");
    for (i, (&e, &a)) in expected.iter().zip(actual).enumerate() {
        let ok = (a - e).abs() <= atol + rtol * e.abs();
        assert!(ok && a.is_finite(), "{what}: first mismatch at index {i}: expected {e}, actual {a} (atol {atol}, rtol {rtol})");
    }
}

/// Runs `f` on a thread of its own and fails (instead of hanging the suite) if it takes longer
/// than `secs`: for tests of code that must not deadlock or hang.
pub fn within<T: Send + 'static>(secs: u64, what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(std::time::Duration::from_secs(secs)).unwrap_or_else(|_| panic!("{what}: still running after {secs} s (hung)"))
}
