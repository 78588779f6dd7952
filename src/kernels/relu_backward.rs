//! relu_backward launcher: `shaders/relu_backward.wgsl`, `dA <- dA * (A > 0)` in place.

use super::{fold, groups, KernelSpec};
use crate::engine::tensor::GpuTensor;
use crate::engine::Recorder;
use crate::error::{Error, Result};

params! {
    pub struct ReluBackwardParams {
        pub count4: u32,
        pub row: u32,
        pub _pad0: u32,
        pub _pad1: u32,
    }
}

pub static SPEC: KernelSpec =
    spec!("relu_backward", "relu_backward.wgsl", ReluBackwardParams, [Read "act": "vec4<f32>", ReadWrite "grad": "vec4<f32>"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

pub fn relu_backward(rec: &mut Recorder, act: &GpuTensor, grad: &GpuTensor) -> Result<()> {
    if act.layout != grad.layout {
        return Err(Error::Shape(format!("relu_backward: A {:?} vs dA {:?}", act.layout, grad.layout)));
    }
    let count4 = act.layout.len() / 4;
    let grid = fold(rec.caps(), groups(count4, 256));
    let p = ReluBackwardParams { count4: count4 as u32, row: grid[0] * 256, _pad0: 0, _pad1: 0 };
    rec.dispatch(&SPEC, &p, &[&act.buffer, &grad.buffer], grid)
}
