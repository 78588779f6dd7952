//! conv2d launcher: `shaders/conv2d.wgsl` (register-blocked conv + bias + optional ReLU).

use bytemuck::{Pod, Zeroable};

use super::{groups, Binding, KernelSpec};
use crate::engine::Engine;
use crate::error::{Error, Result};
use crate::tensor::GpuTensor;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Conv2dParams {
    pub n: u32,
    pub cin: u32,
    pub cout: u32,
    pub h: u32,
    pub w: u32,
    pub k: u32,
    pub pitch: u32,
    pub rows: u32,
    pub relu: u32,
    pub cobs: u32,
    pub xblocks: u32,
    pub tiles_x: u32,
}

pub static SPEC: KernelSpec = KernelSpec {
    name: "conv2d",
    source: include_str!("../../shaders/conv2d.wgsl"),
    bindings: &[Binding::Uniform, Binding::Read, Binding::Read, Binding::ReadWrite],
    params_size: std::mem::size_of::<Conv2dParams>(),
    constants: &[],
    subgroups: false,
};

/// The same shader with COB2: 8 output channels per invocation.
pub static SPEC_C8: KernelSpec = KernelSpec { name: "conv2d_c8", constants: &[("COB2", 1.0)], ..SPEC };

/// `shaders/conv2d_sg.wgsl`, one pipeline per kernel size (a pipeline constant, so the tap loops
/// unroll): same params, packed weights and result as `conv2d.wgsl`.
pub static SPEC_SG: KernelSpec = KernelSpec {
    name: "conv2d_sg",
    source: include_str!("../../shaders/conv2d_sg.wgsl"),
    bindings: &[Binding::Uniform, Binding::Read, Binding::Read, Binding::ReadWrite],
    params_size: std::mem::size_of::<Conv2dParams>(),
    constants: &[("K", 3.0)],
    subgroups: true,
};
pub static SPEC_SG_K1: KernelSpec = KernelSpec { name: "conv2d_sg_k1", constants: &[("K", 1.0)], ..SPEC_SG };
pub static SPEC_SG_K3: KernelSpec = KernelSpec { name: "conv2d_sg_k3", ..SPEC_SG };
pub static SPEC_SG_K5: KernelSpec = KernelSpec { name: "conv2d_sg_k5", constants: &[("K", 5.0)], ..SPEC_SG };
pub static SPEC_SG_K7: KernelSpec = KernelSpec { name: "conv2d_sg_k7", constants: &[("K", 7.0)], ..SPEC_SG };

/// `shaders/conv2d_rows.wgsl`: one output channel x 16 px x 4 rows per invocation (for c4's single
/// output channel), one pipeline per kernel size; same params, packed weights and result.
pub static SPEC_ROWS: KernelSpec = KernelSpec {
    name: "conv2d_rows",
    source: include_str!("../../shaders/conv2d_rows.wgsl"),
    bindings: &[Binding::Uniform, Binding::Read, Binding::Read, Binding::ReadWrite],
    params_size: std::mem::size_of::<Conv2dParams>(),
    constants: &[("K", 3.0)],
    subgroups: false,
};
pub static SPEC_ROWS_K1: KernelSpec = KernelSpec { name: "conv2d_rows_k1", constants: &[("K", 1.0)], ..SPEC_ROWS };
pub static SPEC_ROWS_K3: KernelSpec = KernelSpec { name: "conv2d_rows_k3", ..SPEC_ROWS };
pub static SPEC_ROWS_K5: KernelSpec = KernelSpec { name: "conv2d_rows_k5", constants: &[("K", 5.0)], ..SPEC_ROWS };
pub static SPEC_ROWS_K7: KernelSpec = KernelSpec { name: "conv2d_rows_k7", constants: &[("K", 7.0)], ..SPEC_ROWS };

/// Register-blocking variant: 8 pixels x 4 output channels, or x 8 output channels
/// (`conv2d.wgsl`), or 8 pixels x 8 output channels with the weights shared through subgroup
/// broadcasts (`conv2d_sg.wgsl`, only where the engine has subgroups), or one output channel x
/// 16 pixels x 4 rows (`conv2d_rows.wgsl`, for the last layer).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    C4,
    C8,
    Sg,
    Rows,
}

impl Variant {
    /// What `conv2d` picks: Rows for a single output channel (c4 at 640x512 on lavapipe: 10 ms,
    /// SG 37-41 ms, C4 48-54 ms), else Sg where the engine has subgroups, else C8 for at least 8
    /// output channels, else C4.
    pub fn auto(engine: &Engine, cout: usize) -> Variant {
        if cout == 1 {
            Variant::Rows
        } else if engine.subgroups() {
            Variant::Sg
        } else if cout >= 8 {
            Variant::C8
        } else {
            Variant::C4
        }
    }

    /// The variants this engine can run (Sg needs subgroups).
    pub fn available(engine: &Engine) -> Vec<Variant> {
        let mut v = vec![Variant::C4, Variant::C8, Variant::Rows];
        if engine.subgroups() {
            v.push(Variant::Sg);
        }
        v
    }

    /// The available variants worth timing for a layer with `cout` output channels: Rows (one
    /// output channel per invocation, the input read once per channel) only where cout <= 4.
    pub fn candidates(engine: &Engine, cout: usize) -> Vec<Variant> {
        Variant::available(engine).into_iter().filter(|&v| v != Variant::Rows || cout <= 4).collect()
    }

    pub fn name(self) -> &'static str {
        match self {
            Variant::C4 => "C4",
            Variant::C8 => "C8",
            Variant::Sg => "SG",
            Variant::Rows => "ROWS",
        }
    }
}

/// Y = conv(X, W) + b (ReLU if `relu`), `packed` from `conv2d_pack` for (x.c -> y.c, k).
/// Writes only Y's interior; its border must already be zero.
pub fn conv2d(
    engine: &Engine,
    enc: &mut wgpu::CommandEncoder,
    x: &GpuTensor,
    packed: &wgpu::Buffer,
    k: usize,
    relu: bool,
    y: &GpuTensor,
) -> Result<()> {
    conv2d_variant(engine, enc, x, packed, k, relu, y, Variant::auto(engine, y.layout.c))
}

#[allow(clippy::too_many_arguments)]
pub fn conv2d_variant(
    engine: &Engine,
    enc: &mut wgpu::CommandEncoder,
    x: &GpuTensor,
    packed: &wgpu::Buffer,
    k: usize,
    relu: bool,
    y: &GpuTensor,
    variant: Variant,
) -> Result<()> {
    let (xl, yl) = (x.layout, y.layout);
    if k.is_multiple_of(2) || k > 7 {
        return Err(Error::Shape(format!("conv2d: kernel {k} must be odd and <= 7")));
    }
    if (xl.n, xl.h, xl.w) != (yl.n, yl.h, yl.w) || xl.c == 0 || yl.c == 0 {
        return Err(Error::Shape(format!("conv2d: input {xl:?} and output {yl:?} differ")));
    }
    let cobs = yl.c.div_ceil(4);
    let need = (cobs * xl.c * k * k + cobs) * 16;
    if (packed.size() as usize) < need || (x.buffer.size() as usize) < xl.len() * 4 || (y.buffer.size() as usize) < yl.len() * 4 {
        return Err(Error::Shape(format!("conv2d: a buffer is smaller than {xl:?} -> {yl:?}, k {k} needs")));
    }
    if variant == Variant::Rows {
        return conv2d_rows(engine, enc, x, packed, k, relu, y);
    }
    let xblocks = xl.w.div_ceil(8);
    let (tiles_x, tiles) = tiling(xblocks, xl.h).unwrap_or((0, groups(xblocks * xl.h, 64) as usize));
    let p = params(x, y, k, relu, xblocks, tiles_x);
    let (spec, zper) = match variant {
        Variant::C4 => (&SPEC, cobs),
        Variant::C8 => (&SPEC_C8, cobs.div_ceil(2)),
        Variant::Rows => return Err(Error::Internal("conv2d: the Rows variant reached the 8-px launch".into())),
        Variant::Sg => {
            let spec = match k {
                1 => &SPEC_SG_K1,
                3 => &SPEC_SG_K3,
                5 => &SPEC_SG_K5,
                _ => &SPEC_SG_K7,
            };
            (spec, cobs.div_ceil(2))
        }
    };
    let grid = [tiles as u32, 1, (xl.n * zper) as u32];
    engine.dispatch(enc, spec, &p, &[&x.buffer, packed, &y.buffer], grid)
}

/// The Rows launch: units of 16 px x 4 rows, 8x8 units per workgroup unless that leaves more
/// than 1/8 of the lanes idle (then units row after row over all images), z = output channel.
fn conv2d_rows(
    engine: &Engine,
    enc: &mut wgpu::CommandEncoder,
    x: &GpuTensor,
    packed: &wgpu::Buffer,
    k: usize,
    relu: bool,
    y: &GpuTensor,
) -> Result<()> {
    let (xl, yl) = (x.layout, y.layout);
    let (xunits, bands) = (xl.w.div_ceil(16), xl.h.div_ceil(4));
    let (tiles_x, groups_x) = match tiling(xunits, bands) {
        Some((tx, tiles)) => (tx, xl.n * tiles),
        None => (0, groups(xl.n * xunits * bands, 64) as usize),
    };
    let p = params(x, y, k, relu, xunits, tiles_x);
    let spec = match k {
        1 => &SPEC_ROWS_K1,
        3 => &SPEC_ROWS_K3,
        5 => &SPEC_ROWS_K5,
        _ => &SPEC_ROWS_K7,
    };
    // Engine::dispatch checks the grid against the adapter's limit (a count past u32 saturates
    // and fails that check).
    let grid = [groups_x, 1, yl.c].map(|g| u32::try_from(g).unwrap_or(u32::MAX));
    engine.dispatch(enc, spec, &p, &[&x.buffer, packed, &y.buffer], grid)
}

/// 8x8-unit workgroup tiles over `across` x `down` units of one image: Some((tiles across, tiles
/// in the image)), or None where they would leave more than 1/8 of the lanes idle (narrow
/// images: the launcher then numbers units row after row).
fn tiling(across: usize, down: usize) -> Option<(usize, usize)> {
    let (tx, ty) = (across.div_ceil(8), down.div_ceil(8));
    (tx * ty * 64 * 8 <= across * down * 9).then_some((tx, tx * ty))
}

/// The params every conv2d shader reads; `xblocks` counts the mapping's pixel blocks per row
/// (8 px, or 16 px for Rows) and `tiles_x` its 8x8-block tiles across (0: blocks row after row).
fn params(x: &GpuTensor, y: &GpuTensor, k: usize, relu: bool, xblocks: usize, tiles_x: usize) -> Conv2dParams {
    let (xl, yl) = (x.layout, y.layout);
    Conv2dParams {
        n: xl.n as u32,
        cin: xl.c as u32,
        cout: yl.c as u32,
        h: xl.h as u32,
        w: xl.w as u32,
        k: k as u32,
        pitch: xl.pitch() as u32,
        rows: xl.rows() as u32,
        relu: relu as u32,
        cobs: yl.c.div_ceil(4) as u32,
        xblocks: xblocks as u32,
        tiles_x: tiles_x as u32,
    }
}

/// FLOPs (2 per multiply-add) of one conv2d call.
pub fn flops(n: usize, cin: usize, cout: usize, h: usize, w: usize, k: usize) -> f64 {
    2.0 * (n * cin * cout * h * w * k * k) as f64
}
