//! adam launcher: `shaders/adam.wgsl`, Adam with bias correction (PyTorch's form).

use bytemuck::{Pod, Zeroable};

use super::{groups, Binding, KernelSpec};
use crate::engine::Engine;
use crate::error::Result;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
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

pub static SPEC: KernelSpec = KernelSpec {
    name: "adam",
    source: include_str!("../../shaders/adam.wgsl"),
    bindings: &[Binding::Uniform, Binding::ReadWrite, Binding::Read, Binding::ReadWrite, Binding::ReadWrite],
    params_size: std::mem::size_of::<AdamParams>(),
    constants: &[],
    subgroups: false,
};

/// Hyper-parameters of one Adam step; `t` counts steps from 1.
#[derive(Clone, Copy, Debug)]
pub struct AdamStep {
    pub lr: f32,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    pub wd: f32,
    pub t: u64,
}

impl AdamStep {
    pub fn params(&self, count: usize) -> AdamParams {
        AdamParams {
            count: count as u32,
            lr: self.lr,
            beta1: self.beta1,
            beta2: self.beta2,
            eps: self.eps,
            wd: self.wd,
            bc1: (1.0 - (self.beta1 as f64).powf(self.t as f64)) as f32,
            bc2: (1.0 - (self.beta2 as f64).powf(self.t as f64)) as f32,
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub fn adam(
    engine: &Engine,
    enc: &mut wgpu::CommandEncoder,
    count: usize,
    step: AdamStep,
    w: &wgpu::Buffer,
    g: &wgpu::Buffer,
    m: &wgpu::Buffer,
    v: &wgpu::Buffer,
) -> Result<()> {
    engine.dispatch(enc, &SPEC, &step.params(count), &[w, g, m, v], [groups(count, 256), 1, 1])
}
