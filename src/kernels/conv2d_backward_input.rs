//! conv2d_backward_input: dL/dX of a conv layer, as conv2d over dY with the layer's weights
//! flipped and transposed (`conv2d_pack` with flip, then `shaders/conv2d.wgsl`): the same
//! register-blocked kernel serves the forward and this backward pass, so it has no shader of its
//! own. `dX[ci] = sum_co sum_ky,kx dY[co][y+p-ky][x+p-kx] W[co][ci][ky][kx]`.

use super::conv2d::conv2d;
use super::conv2d_pack::conv2d_pack;
use crate::engine::tensor::GpuTensor;
use crate::engine::Recorder;
use crate::error::{Error, Result};
use crate::kernels::op::LayerSlot;

/// vec4s the `scratch` buffer needs for this layer.
pub fn scratch_len(slot: LayerSlot) -> usize {
    slot.f.transposed().packed_len()
}

pub fn conv2d_backward_input(
    rec: &mut Recorder,
    dy: &GpuTensor,
    params: &wgpu::Buffer,
    slot: LayerSlot,
    scratch: &wgpu::Buffer,
    dx: &GpuTensor,
) -> Result<()> {
    if dy.layout.c != slot.f.cout || dx.layout.c != slot.f.cin {
        return Err(Error::Shape(format!("conv2d_backward_input: dY {:?}, dX {:?} for {slot:?}", dy.layout, dx.layout)));
    }
    conv2d_pack(rec, params, slot, true, scratch)?;
    conv2d(rec, dy, scratch, slot.f.k, false, dx)
}
