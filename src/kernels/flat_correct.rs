//! flat_correct launcher: `shaders/flat_correct.wgsl`, `y <- y - h(x)` with h the model's
//! flat-input offset table ([`crate::net::flat::FlatTable`], uploaded once per model).

use super::{fold, groups, KernelSpec};
use crate::engine::tensor::GpuTensor;
use crate::engine::Recorder;
use crate::error::{Error, Result};

params! {
    pub struct FlatCorrectParams {
        pub count: u32,
        pub row: u32,
        pub len: u32,
        pub _pad0: u32,
        pub lo: f32,
        pub step: f32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

pub static SPEC: KernelSpec =
    spec!("flat_correct", "flat_correct.wgsl", FlatCorrectParams, [Read "x": "f32", Read "table": "f32", ReadWrite "y": "f32"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// The table as the kernel reads it: `len` values from `lo` in steps of `step`.
#[derive(Clone, Copy, Debug)]
pub struct TableShape {
    pub len: usize,
    pub lo: f32,
    pub step: f32,
}

/// Records `y <- y - h(x)` over the whole padded buffer of two single-channel tensors of one layout.
pub fn flat_correct(rec: &mut Recorder, x: &GpuTensor, table: &wgpu::Buffer, shape: TableShape, y: &GpuTensor) -> Result<()> {
    if x.layout != y.layout
        || x.layout.c != 1
        || shape.len < 2
        || (table.size() as usize) < shape.len * 4
        || shape.step.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
    {
        return Err(Error::Shape(format!("flat_correct: x {:?}, y {:?}, table {shape:?} in {} bytes", x.layout, y.layout, table.size())));
    }
    let count = x.layout.len();
    let grid = fold(rec.caps(), groups(count, 256));
    let p = FlatCorrectParams {
        count: count as u32,
        row: grid[0] * 256,
        len: shape.len as u32,
        _pad0: 0,
        lo: shape.lo,
        step: shape.step,
        _pad1: 0,
        _pad2: 0,
    };
    rec.dispatch(&SPEC, &p, &[&x.buffer, table, &y.buffer], grid)
}
