//! area launcher: `shaders/area.wgsl`, the area-averaging downscale (OpenCV's INTER_AREA when
//! shrinking) of one dense plane to any smaller or equal size: what follows a native model's
//! upscale when a run asks for a factor between the shipped ones (`net::select::Strategy`).

use super::{groups, KernelSpec};
use crate::engine::Recorder;
use crate::error::{Error, Result};

params! {
    pub struct AreaParams {
        pub src_w: u32,
        pub src_h: u32,
        pub dst_w: u32,
        pub dst_h: u32,
    }
}

pub static SPEC: KernelSpec = spec!("area", "area.wgsl", AreaParams, [Read "src": "f32", ReadWrite "dst": "f32"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// Whether `area` takes a `src` -> `dst` resize: no side grows, none is empty, and the shader's
/// integer coverage (side x side in units) fits in 32 bits.
pub fn fits(src: (usize, usize), dst: (usize, usize)) -> bool {
    let ok = |s: usize, d: usize| d >= 1 && d <= s && (s as u64) * (d as u64) < 1 << 32;
    ok(src.0, dst.0) && ok(src.1, dst.1)
}

/// Records the area downscale of the `src` plane (`src.0` x `src.1` floats, row-major) into the
/// `dst` plane (`dst.0` x `dst.1`).
pub fn area(rec: &mut Recorder, src: &wgpu::Buffer, (sw, sh): (usize, usize), dst: &wgpu::Buffer, (dw, dh): (usize, usize)) -> Result<()> {
    if !fits((sw, sh), (dw, dh)) || (src.size() as usize) < sw * sh * 4 || (dst.size() as usize) < dw * dh * 4 {
        return Err(Error::Shape(format!(
            "area: {sw}x{sh} -> {dw}x{dh} (a downscale, sides below 2^16 each way), buffers {} and {} bytes",
            src.size(),
            dst.size()
        )));
    }
    let p = AreaParams { src_w: sw as u32, src_h: sh as u32, dst_w: dw as u32, dst_h: dh as u32 };
    rec.dispatch(&SPEC, &p, &[src, dst], [groups(dw, 8), groups(dh, 8), 1])
}
