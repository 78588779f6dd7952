//! bicubic launcher: `shaders/bicubic.wgsl`, OpenCV-equivalent INTER_CUBIC upscaling of a crop of
//! the low-resolution image into one tile of the padded activation layout.

use bytemuck::{Pod, Zeroable};

use super::{groups, Binding, KernelSpec};
use crate::engine::tensor::{GpuTensor, Rect};
use crate::engine::Recorder;
use crate::error::{Error, Result};
use crate::kernels::op::BicubicShape;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct BicubicParams {
    pub src_w: u32,
    pub src_h: u32,
    pub crop_x0: u32,
    pub crop_y0: u32,
    pub crop_w: u32,
    pub crop_h: u32,
    pub dst_x0: u32,
    pub dst_y0: u32,
    pub out_w: u32,
    pub out_h: u32,
    pub pitch: u32,
    pub rows: u32,
    pub inv_scale: f32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

pub static SPEC: KernelSpec = KernelSpec {
    name: "bicubic",
    file: "bicubic.wgsl",
    source: include_str!("../../shaders/bicubic.wgsl"),
    bindings: &[Binding::Uniform, Binding::Read, Binding::ReadWrite],
    params_size: std::mem::size_of::<BicubicParams>(),
    constants: &[],
    subgroups: false,
};

/// Source rows/columns [lo, hi) that bicubic needs to produce destination [d0, d1) at scale s
/// from a source of `size` (taps floor(f)-1 .. floor(f)+2, clamped).
pub fn source_span(d0: usize, d1: usize, s: usize, size: usize) -> (usize, usize) {
    let f = |d: usize| ((d as f64 + 0.5) / s as f64 - 0.5).floor() as i64;
    let lo = (f(d0) - 1).clamp(0, size as i64 - 1) as usize;
    let hi = (f(d1 - 1) + 2).clamp(0, size as i64 - 1) as usize + 1;
    (lo, hi)
}

/// The crop of a `src_w` x `src_h` source that the destination tile `dst` needs.
pub fn source_crop(dst: Rect, s: usize, src_w: usize, src_h: usize) -> Rect {
    let (x0, x1) = source_span(dst.x, dst.x + dst.w, s, src_w);
    let (y0, y1) = source_span(dst.y, dst.y + dst.h, s, src_h);
    Rect { x: x0, y: y0, w: x1 - x0, h: y1 - y0 }
}

/// Upscales `src` (planes of `shape.crop`, a crop of the full source) by `shape.scale` into the
/// tile `out` (n*c planes) whose top-left pixel is `shape.dst` of the full upscaled image.
pub fn bicubic(rec: &mut Recorder, src: &wgpu::Buffer, shape: &BicubicShape, out: &GpuTensor) -> Result<()> {
    let BicubicShape { src_w, src_h, crop, scale: s, dst: (dst_x0, dst_y0) } = *shape;
    let l = out.layout;
    let planes = l.n * l.c;
    if s == 0 || crop.w == 0 || crop.h == 0 || (src.size() as usize) < planes * crop.w * crop.h * 4 {
        return Err(Error::Shape(format!("bicubic: scale {s}, crop {crop:?}, {planes} planes")));
    }
    let need = source_crop(Rect { x: dst_x0, y: dst_y0, w: l.w, h: l.h }, s, src_w, src_h);
    if need.x < crop.x || need.y < crop.y || need.x + need.w > crop.x + crop.w || need.y + need.h > crop.y + crop.h {
        return Err(Error::Shape(format!("bicubic: crop {crop:?} misses {need:?}")));
    }
    let p = BicubicParams {
        src_w: src_w as u32,
        src_h: src_h as u32,
        crop_x0: crop.x as u32,
        crop_y0: crop.y as u32,
        crop_w: crop.w as u32,
        crop_h: crop.h as u32,
        dst_x0: dst_x0 as u32,
        dst_y0: dst_y0 as u32,
        out_w: l.w as u32,
        out_h: l.h as u32,
        pitch: l.pitch() as u32,
        rows: l.rows() as u32,
        inv_scale: 1.0 / s as f32,
        _pad0: 0,
        _pad1: 0,
        _pad2: 0,
    };
    rec.dispatch(&SPEC, &p, &[src, &out.buffer], [groups(l.w, 8), groups(l.h, 8), planes as u32])
}
