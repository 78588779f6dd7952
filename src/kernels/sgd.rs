//! sgd launcher: `shaders/sgd.wgsl`, momentum SGD with coupled weight decay (Caffe's form).

use super::{groups, KernelSpec};
use crate::engine::Recorder;
use crate::error::Result;
use crate::kernels::op::SgdStep;

params! {
    pub struct SgdParams {
        pub count: u32,
        pub lr: f32,
        pub momentum: f32,
        pub wd: f32,
    }
}

pub static SPEC: KernelSpec = spec!("sgd", "sgd.wgsl", SgdParams, [ReadWrite "w": "f32", Read "g": "f32", ReadWrite "v": "f32"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// One step on `count` weights `w` with gradient `g` and momentum `v`.
pub fn sgd(rec: &mut Recorder, count: usize, step: SgdStep, w: &wgpu::Buffer, g: &wgpu::Buffer, v: &wgpu::Buffer) -> Result<()> {
    let p = SgdParams { count: count as u32, lr: step.lr, momentum: step.momentum, wd: step.wd };
    rec.dispatch(&SPEC, &p, &[w, g, v], [groups(count, 256), 1, 1])
}
