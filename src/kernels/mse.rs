//! mse launcher: `shaders/mse.wgsl`, the loss of a [`LossOp`] (squared or absolute error inside a
//! margin): per-workgroup partial sums and dL/dY.

use super::{fold, groups, KernelSpec};
use crate::engine::tensor::GpuTensor;
use crate::engine::{Caps, Recorder};
use crate::error::{Error, Result};
use crate::kernels::op::LossOp;

params! {
    pub struct MseParams {
        pub h: u32,
        pub w: u32,
        pub pitch: u32,
        pub rows: u32,
        pub count: u32,
        pub gx: u32,
        pub grad_scale: f32,
        pub margin: u32,
        pub l1: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

pub static SPEC: KernelSpec = spec!(
    "mse", "mse.wgsl", MseParams, [Read "yv": "f32", Read "gv": "f32", ReadWrite "dy": "f32", ReadWrite "part": "f32"],
    prelude: Some(crate::engine::tensor::layout_wgsl)
);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// Number of partial sums (f32) `mse` writes on `engine` for a tensor of `count` interior
/// elements (the folded grid's workgroups: the grid depends on the engine's limits).
pub fn partial_len<'a>(engine: impl Into<Caps<'a>>, count: usize) -> usize {
    let g = fold(engine, groups(count, 256));
    (g[0] * g[1]) as usize
}

/// The loss `op` of Y against G: dY as [`LossOp`] says; `part` receives the per-workgroup sums
/// of the counted errors.
pub fn mse(rec: &mut Recorder, y: &GpuTensor, g: &GpuTensor, op: LossOp, dy: &GpuTensor, part: &wgpu::Buffer) -> Result<()> {
    if y.layout != g.layout || y.layout != dy.layout || (op.planes, op.h, op.w) != (y.layout.n * y.layout.c, y.layout.h, y.layout.w) {
        return Err(Error::Shape(format!("mse: Y {:?}, G {:?}, dY {:?}, {op:?}", y.layout, g.layout, dy.layout)));
    }
    let l = y.layout;
    let count = l.count();
    let grid = fold(rec.caps(), groups(count, 256));
    if (part.size() as usize) < partial_len(rec.caps(), count) * 4 {
        return Err(Error::Shape("mse: partials buffer too small".into()));
    }
    let p = MseParams {
        h: l.h as u32,
        w: l.w as u32,
        pitch: l.pitch() as u32,
        rows: l.rows() as u32,
        count: count as u32,
        gx: grid[0],
        grad_scale: op.grad_scale,
        margin: op.margin as u32,
        l1: op.l1 as u32,
        _pad0: 0,
        _pad1: 0,
        _pad2: 0,
    };
    rec.dispatch(&SPEC, &p, &[&y.buffer, &g.buffer, &dy.buffer, part], grid)
}
