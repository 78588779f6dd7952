//! bicubic launcher: `shaders/bicubic.wgsl`, OpenCV-equivalent INTER_CUBIC upscaling of a crop of
//! the low-resolution image into one tile of the padded activation layout, by any factor (the
//! shape's ratios: by the sizes, or by the exact factor, `op::Resize`).

use super::{groups, KernelSpec};
use crate::engine::tensor::{GpuTensor, Rect};
use crate::engine::Recorder;
use crate::error::{Error, Result};
use crate::kernels::op::BicubicShape;

params! {
    pub struct BicubicParams {
        pub src_w: u32,
        pub src_h: u32,
        pub crop_x0: u32,
        pub crop_y0: u32,
        pub crop_w: u32,
        pub crop_h: u32,
        pub dst_x0: i32,
        pub dst_y0: i32,
        pub out_w: u32,
        pub out_h: u32,
        pub pitch: u32,
        pub rows: u32,
        pub ratio_x: f32,
        pub ratio_y: f32,
        pub _pad0: u32,
        pub _pad1: u32,
    }
}

pub static SPEC: KernelSpec = spec!(
    "bicubic", "bicubic.wgsl", BicubicParams, [Read "src": "f32", ReadWrite "dst": "f32"], prelude: Some(crate::engine::tensor::layout_wgsl)
);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// Source samples [lo, hi) that bicubic needs to produce destination [d0, d1) of a resize of
/// `src` samples by `ratio` source samples per output pixel (taps floor(f)-1 .. floor(f)+2 of
/// f = (d + 0.5) ratio - 0.5, clamped), with one more each side: the shader computes f in f32,
/// whose floor can fall one sample below or above the exact one where f is (nearly) whole.
pub fn source_span(d0: i64, d1: i64, src: usize, ratio: f64) -> (usize, usize) {
    let f = |d: i64| ((d as f64 + 0.5) * ratio - 0.5).floor() as i64;
    let lo = (f(d0) - 2).clamp(0, src as i64 - 1) as usize;
    let hi = (f(d1 - 1) + 3).clamp(0, src as i64 - 1) as usize + 1;
    (lo, hi)
}

/// The crop of the source of `shape` (its `crop` and `dst` aside) that a w x h destination
/// tile at output coordinates (x0, y0) needs.
pub fn source_crop_of(shape: &BicubicShape, (x0, y0): (i64, i64), (w, h): (usize, usize)) -> Rect {
    let (sx0, sx1) = source_span(x0, x0 + w as i64, shape.src_w, shape.ratio_x);
    let (sy0, sy1) = source_span(y0, y0 + h as i64, shape.src_h, shape.ratio_y);
    Rect { x: sx0, y: sy0, w: sx1 - sx0, h: sy1 - sy0 }
}

/// The crop of a `src_w` x `src_h` source that the destination tile `dst` of its upscale by the
/// integer `s` needs.
pub fn source_crop(dst: Rect, s: usize, src_w: usize, src_h: usize) -> Rect {
    source_crop_of(&BicubicShape::whole(src_w, src_h, s), (dst.x as i64, dst.y as i64), (dst.w, dst.h))
}

/// Resizes `src` (planes of `shape.crop`, a crop of the full source) into the tile `out` (n*c
/// planes) whose top-left pixel is `shape.dst` of the full output.
pub fn bicubic(rec: &mut Recorder, src: &wgpu::Buffer, shape: &BicubicShape, out: &GpuTensor) -> Result<()> {
    let BicubicShape { src_w, src_h, crop, out_w, out_h, ratio_x, ratio_y, dst: (dst_x0, dst_y0) } = *shape;
    let l = out.layout;
    let planes = l.n * l.c;
    if out_w == 0 || out_h == 0 || crop.w == 0 || crop.h == 0 || (src.size() as usize) < planes * crop.w * crop.h * 4 {
        return Err(Error::Shape(format!("bicubic: output {out_w}x{out_h}, crop {crop:?}, {planes} planes")));
    }
    let need = source_crop_of(shape, (dst_x0, dst_y0), (l.w, l.h));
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
        dst_x0: dst_x0 as i32,
        dst_y0: dst_y0 as i32,
        out_w: l.w as u32,
        out_h: l.h as u32,
        pitch: l.pitch() as u32,
        rows: l.rows() as u32,
        // In f64 before the one rounding to f32: at an integer factor s, exactly f32(1/s).
        ratio_x: ratio_x as f32,
        ratio_y: ratio_y as f32,
        _pad0: 0,
        _pad1: 0,
    };
    rec.dispatch(&SPEC, &p, &[src, &out.buffer], [groups(l.w, 8), groups(l.h, 8), planes as u32])
}
