//! conv2d_pack launcher: `shaders/conv2d_pack.wgsl`, standard weights -> conv2d's vec4 layout,
//! plain (forward) or flipped and transposed (backward input).

use bytemuck::{Pod, Zeroable};

use super::{groups, Binding, KernelSpec};
use crate::engine::Engine;
use crate::error::{Error, Result};

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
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

pub static SPEC: KernelSpec = KernelSpec {
    name: "conv2d_pack",
    source: include_str!("../../shaders/conv2d_pack.wgsl"),
    bindings: &[Binding::Uniform, Binding::Read, Binding::ReadWrite],
    params_size: std::mem::size_of::<Conv2dPackParams>(),
    constants: &[],
    subgroups: false,
};

/// Where one conv layer lives in a flat parameter buffer: `W[cout][cin][k][k]` at `offset`, then
/// `b[cout]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerSlot {
    pub cin: usize,
    pub cout: usize,
    pub k: usize,
    pub offset: usize,
}

impl LayerSlot {
    pub fn weights(&self) -> usize {
        self.cout * self.cin * self.k * self.k
    }
    pub fn len(&self) -> usize {
        self.weights() + self.cout
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// vec4 count of a packed buffer for a conv with `cin` -> `cout` channels.
pub fn packed_len(cin: usize, cout: usize, k: usize) -> usize {
    let cobs = cout.div_ceil(4);
    cobs * cin * k * k + cobs
}

pub fn conv2d_pack(
    engine: &Engine,
    enc: &mut wgpu::CommandEncoder,
    params: &wgpu::Buffer,
    slot: LayerSlot,
    flip: bool,
    dst: &wgpu::Buffer,
) -> Result<()> {
    let total = if flip { packed_len(slot.cout, slot.cin, slot.k) } else { packed_len(slot.cin, slot.cout, slot.k) };
    if (dst.size() as usize) < total * 16 || (params.size() as usize) < (slot.offset + slot.len()) * 4 {
        return Err(Error::Shape(format!("conv2d_pack: buffers too small for {slot:?}")));
    }
    let p = Conv2dPackParams {
        cin: slot.cin as u32,
        cout: slot.cout as u32,
        k: slot.k as u32,
        flip: flip as u32,
        w_off: slot.offset as u32,
        b_off: (slot.offset + slot.weights()) as u32,
        total: total as u32,
        _pad0: 0,
    };
    engine.dispatch(enc, &SPEC, &p, &[params, dst], [groups(total, 64), 1, 1])
}
