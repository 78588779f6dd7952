//! adam launcher: `shaders/adam.wgsl`, Adam with bias correction (PyTorch's form).

use super::{groups, KernelSpec};
use crate::engine::Recorder;
use crate::error::Result;
pub use crate::kernels::op::AdamStep;

params! {
    pub struct AdamParams {
        pub count: u32,
        pub lr: f32,
        pub beta1: f32,
        pub beta2: f32,
        pub eps: f32,
        pub wd: f32,
        pub bc1: f32,
        pub bc2: f32,
    }
}

pub static SPEC: KernelSpec =
    spec!("adam", "adam.wgsl", AdamParams, [ReadWrite "w": "f32", Read "g": "f32", ReadWrite "m": "f32", ReadWrite "v": "f32"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

impl AdamParams {
    pub fn new(count: usize, step: &AdamStep) -> AdamParams {
        let (bc1, bc2) = step.corrections();
        AdamParams { count: count as u32, lr: step.lr, beta1: step.beta1, beta2: step.beta2, eps: step.eps, wd: step.wd, bc1, bc2 }
    }
}

/// One step on `count` weights `w` with gradient `g` and moments `m`, `v`.
pub fn adam(
    rec: &mut Recorder,
    count: usize,
    step: AdamStep,
    w: &wgpu::Buffer,
    g: &wgpu::Buffer,
    m: &wgpu::Buffer,
    v: &wgpu::Buffer,
) -> Result<()> {
    rec.dispatch(&SPEC, &AdamParams::new(count, &step), &[w, g, m, v], [groups(count, 256), 1, 1])
}
