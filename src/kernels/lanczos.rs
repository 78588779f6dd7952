//! lanczos launcher: `shaders/lanczos.wgsl`, the antialiased Lanczos downscale (Pillow's way of
//! shrinking: the kernel widened by the shrink) of one dense plane to any smaller or equal size:
//! what follows a native model's upscale when a run asks for a factor between the shipped ones
//! (`net::select::Strategy`, `net::select::Downscale`).

use super::{groups, KernelSpec};
use crate::engine::Recorder;
use crate::error::{Error, Result};

params! {
    pub struct LanczosParams {
        pub src_w: u32,
        pub src_h: u32,
        pub dst_w: u32,
        pub dst_h: u32,
        pub lobes: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

pub static SPEC: KernelSpec = spec!("lanczos", "lanczos.wgsl", LanczosParams, [Read "src": "f32", ReadWrite "dst": "f32"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// The lobes of the filter that ships: Lanczos-2 (on `val/` and `thermal-val/` it gains as much
/// as Lanczos-3 on photos and more on LWIR frames, with fewer taps; docs/results.md).
pub const LOBES: u32 = 2;

/// Whether `lanczos` takes a `src` -> `dst` resize: no side grows, none is empty, and the sides
/// stay below 2^24 (exact in the shader's f32 coordinates).
pub fn fits(src: (usize, usize), dst: (usize, usize)) -> bool {
    let ok = |s: usize, d: usize| d >= 1 && d <= s && s < 1 << 24;
    ok(src.0, dst.0) && ok(src.1, dst.1)
}

/// Records the Lanczos downscale (`lobes` lobes, at least 1) of the `src` plane (`src.0` x
/// `src.1` floats, row-major) into the `dst` plane (`dst.0` x `dst.1`).
pub fn lanczos(
    rec: &mut Recorder,
    src: &wgpu::Buffer,
    (sw, sh): (usize, usize),
    dst: &wgpu::Buffer,
    (dw, dh): (usize, usize),
    lobes: u32,
) -> Result<()> {
    if !fits((sw, sh), (dw, dh)) || lobes == 0 || (src.size() as usize) < sw * sh * 4 || (dst.size() as usize) < dw * dh * 4 {
        return Err(Error::Shape(format!(
            "lanczos: {sw}x{sh} -> {dw}x{dh} with {lobes} lobes (a downscale, at least one lobe), buffers {} and {} bytes",
            src.size(),
            dst.size()
        )));
    }
    let p = LanczosParams { src_w: sw as u32, src_h: sh as u32, dst_w: dw as u32, dst_h: dh as u32, lobes, _pad0: 0, _pad1: 0, _pad2: 0 };
    rec.dispatch(&SPEC, &p, &[src, dst], [groups(dw, 8), groups(dh, 8), 1])
}
