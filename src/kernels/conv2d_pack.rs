//! conv2d_pack launcher: `shaders/conv2d_pack.wgsl`, standard weights -> conv2d's vec4 layout,
//! plain (forward) or flipped and transposed (backward input).

use super::{groups, KernelSpec};
use crate::engine::Recorder;
use crate::error::{Error, Result};
use crate::kernels::op::LayerSlot;

params! {
    pub struct Conv2dPackParams {
        pub cin: u32,
        pub cout: u32,
        pub k: u32,
        pub flip: u32,
        pub w_off: u32,
        pub b_off: u32,
        pub total: u32,
        pub _pad0: u32,
    }
}

pub static SPEC: KernelSpec = spec!("conv2d_pack", "conv2d_pack.wgsl", Conv2dPackParams, [Read "src": "f32", ReadWrite "dst": "vec4<f32>"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// Packs the layer at `slot` of the flat `params` into `dst`: for `conv2d` over its filters, or
/// with `flip` for the input gradient (`slot.f.transposed()`, taps reversed).
pub fn conv2d_pack(rec: &mut Recorder, params: &wgpu::Buffer, slot: LayerSlot, flip: bool, dst: &wgpu::Buffer) -> Result<()> {
    let f = slot.f;
    let total = if flip { f.transposed().packed_len() } else { f.packed_len() };
    if (dst.size() as usize) < total * 16 || (params.size() as usize) < (slot.offset + f.len()) * 4 {
        return Err(Error::Shape(format!("conv2d_pack: buffers too small for {slot:?}")));
    }
    let p = Conv2dPackParams {
        cin: f.cin as u32,
        cout: f.cout as u32,
        k: f.k as u32,
        flip: flip as u32,
        w_off: slot.offset as u32,
        b_off: (slot.offset + f.weights()) as u32,
        total: total as u32,
        _pad0: 0,
    };
    rec.dispatch(&SPEC, &p, &[params, dst], [groups(total, 64), 1, 1])
}
