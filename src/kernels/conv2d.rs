//! conv2d launcher: `shaders/conv2d.wgsl` (register-blocked conv + bias + optional ReLU).

use super::KernelSpec;
use crate::engine::tensor::GpuTensor;
use crate::engine::{Caps, Recorder, ShapeKey, Tuned};
use crate::error::{Error, Result};
use crate::kernels::op::Conv2dShape;

params! {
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
}

pub static SPEC: KernelSpec = spec!(
    "conv2d", "conv2d.wgsl", Conv2dParams, [Read "x": "f32", Read "wt": "vec4<f32>", ReadWrite "y": "f32"],
    prelude: Some(crate::engine::tensor::layout_wgsl)
);

/// The same shader with COB2: 8 output channels per invocation.
pub static SPEC_C8: KernelSpec = KernelSpec { name: "conv2d_c8", constants: &[("COB2", 1.0)], ..SPEC };

/// `shaders/conv2d_sg.wgsl`, one pipeline per kernel size (a pipeline constant, so the tap loops
/// unroll): same params, packed weights and result as `conv2d.wgsl`.
const SG_BASE: KernelSpec = spec!(
    "conv2d_sg", "conv2d_sg.wgsl", Conv2dParams, [Read "x4": "vec4<f32>", Read "wt": "f32", ReadWrite "y": "f32"],
    constants: &[("K", 3.0)], subgroups: true, prelude: Some(crate::engine::tensor::layout_wgsl)
);
/// `conv2d_sg` per kernel size.
pub static SG: [KernelSpec; 4] = per_k!(SG_BASE, "conv2d_sg", "K");

/// `shaders/conv2d_rows.wgsl`: one output channel x 16 px x R rows per invocation (for c4's single
/// output channel), one pipeline per kernel size and R (2, 4 or 8); same params, packed weights
/// and result.
const ROWS_BASE: KernelSpec = spec!(
    "conv2d_rows", "conv2d_rows.wgsl", Conv2dParams, [Read "x4": "vec4<f32>", Read "wt": "f32", ReadWrite "y": "f32"],
    constants: &[("K", 3.0)], prelude: Some(crate::engine::tensor::layout_wgsl)
);
/// `conv2d_rows` per kernel size, 4 rows (R's default), then 2 and 8 rows.
pub static ROWS: [KernelSpec; 4] = per_k!(ROWS_BASE, "conv2d_rows", "K");
pub static ROWS2: [KernelSpec; 4] = per_k!(ROWS_BASE, "conv2d_rows2", "K", "R" = 2.0);
pub static ROWS8: [KernelSpec; 4] = per_k!(ROWS_BASE, "conv2d_rows8", "K", "R" = 8.0);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC), std::slice::from_ref(&SPEC_C8), &SG, &ROWS, &ROWS2, &ROWS8];

/// Register-blocking variant: 8 pixels x 4 output channels, or x 8 output channels
/// (`conv2d.wgsl`), or 8 pixels x 8 output channels with the weights shared through subgroup
/// broadcasts (`conv2d_sg.wgsl`, only where the engine has subgroups), or one output channel x
/// 16 pixels x 4 rows (`conv2d_rows.wgsl`, for the last layer; Rows2 and Rows8 take 2 and 8 rows,
/// for tuning).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variant {
    C4,
    C8,
    Sg,
    Rows,
    Rows2,
    Rows8,
}

/// Every variant, in the order `ten bench` and `ten tune` list them.
const ALL_VARIANTS: [Variant; 6] = [Variant::C4, Variant::C8, Variant::Sg, Variant::Rows, Variant::Rows2, Variant::Rows8];

impl Variant {
    /// The rule (no tuning): Rows for a single output channel (c4 at 640x512 on lavapipe: 10 ms,
    /// SG 37-41 ms, C4 48-54 ms), else Sg where the engine has subgroups, else C8 for at least 8
    /// output channels, else C4.
    pub fn auto<'a>(engine: impl Into<Caps<'a>>, cout: usize) -> Variant {
        let engine = engine.into();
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

    /// What `conv2d` runs on `shape`: the engine's tuned pick for it where there is one it can
    /// run, else [`Variant::auto`].
    pub fn choose<'a>(engine: impl Into<Caps<'a>>, shape: &Conv2dShape) -> Variant {
        let engine = engine.into();
        engine
            .choice(Tuned::Conv2d, tune_key(shape), (shape.h * shape.w) as u64)
            .and_then(|p| Variant::from_name(&p))
            .filter(|v| Variant::available(engine).contains(v))
            .unwrap_or_else(|| Variant::auto(engine, shape.f.cout))
    }

    /// The variants this engine can run (Sg needs subgroups).
    pub fn available<'a>(engine: impl Into<Caps<'a>>) -> Vec<Variant> {
        let engine = engine.into();
        ALL_VARIANTS.into_iter().filter(|&v| v != Variant::Sg || engine.subgroups()).collect()
    }

    /// The available variants worth timing for a layer with `cout` output channels: the Rows
    /// family (one output channel per invocation, the input read once per channel) only where
    /// cout <= 4.
    pub fn candidates<'a>(engine: impl Into<Caps<'a>>, cout: usize) -> Vec<Variant> {
        Variant::available(engine).into_iter().filter(|&v| v.rows().is_none() || cout <= 4).collect()
    }

    /// Output rows per unit of the Rows family.
    pub fn rows(self) -> Option<usize> {
        match self {
            Variant::Rows => Some(4),
            Variant::Rows2 => Some(2),
            Variant::Rows8 => Some(8),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Variant::C4 => "C4",
            Variant::C8 => "C8",
            Variant::Sg => "SG",
            Variant::Rows => "ROWS",
            Variant::Rows2 => "ROWS2",
            Variant::Rows8 => "ROWS8",
        }
    }

    pub fn from_name(name: &str) -> Option<Variant> {
        ALL_VARIANTS.into_iter().find(|v| v.name() == name)
    }
}

/// The tuning key of a conv2d shape without its size: batch, channels and kernel.
pub fn tune_key(shape: &Conv2dShape) -> ShapeKey {
    ShapeKey { n: shape.n, cin: shape.f.cin, cout: shape.f.cout, k: shape.f.k }
}

/// How a launch numbers its work units (8-px blocks, or 16 px x 4 rows for Rows): 8x8-unit
/// workgroup tiles, or (on images too narrow for tiles to fill their lanes) units row after row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Launch {
    Tiled,
    RowAfterRow,
}

/// The launch of one conv2d call: variant, unit mapping, params and grid.
#[derive(Clone, Copy, Debug)]
pub struct Plan {
    pub spec: &'static KernelSpec,
    pub launch: Launch,
    pub params: Conv2dParams,
    pub grid: [u32; 3],
}

/// Plans `shape` with `variant` (ReLU if `relu`): which pipeline, which mapping, which grid.
/// Tests list the mappings of their shapes with it.
pub fn plan(shape: &Conv2dShape, relu: bool, variant: Variant) -> Plan {
    let Conv2dShape { n, h, w, f } = *shape;
    let l = shape.input();
    // Units of the mapping: 8 px of one row (C4, C8, SG), or 16 px x R rows (the Rows family).
    let (across, down) = match variant.rows() {
        Some(r) => (w.div_ceil(16), h.div_ceil(r)),
        None => (w.div_ceil(8), h),
    };
    let tiles = tiling(across, down);
    let params = Conv2dParams {
        n: n as u32,
        cin: f.cin as u32,
        cout: f.cout as u32,
        h: h as u32,
        w: w as u32,
        k: f.k as u32,
        pitch: l.pitch() as u32,
        rows: l.rows() as u32,
        relu: relu as u32,
        cobs: f.cobs() as u32,
        xblocks: across as u32,
        tiles_x: tiles.map_or(0, |t| t.0) as u32,
    };
    let launch = if tiles.is_some() { Launch::Tiled } else { Launch::RowAfterRow };
    // A count past u32 saturates, and Recorder::dispatch refuses it against the adapter's limit.
    let u = |g: usize| u32::try_from(g).unwrap_or(u32::MAX);
    let (spec, grid) = match variant {
        // Rows: z = output channel; tiles of every image side by side in x, or units row after
        // row over all images.
        Variant::Rows | Variant::Rows2 | Variant::Rows8 => {
            let groups_x = tiles.map_or_else(|| n * across * down, |t| n * t.1 * 64).div_ceil(64);
            let spec = match variant {
                Variant::Rows2 => f.per_k(ROWS2.each_ref()),
                Variant::Rows8 => f.per_k(ROWS8.each_ref()),
                _ => f.per_k(ROWS.each_ref()),
            };
            (spec, [u(groups_x), 1, u(f.cout)])
        }
        // 8-px mappings: z = image x channel group (4 channels for C4, 8 for C8 and SG).
        _ => {
            let groups_x = tiles.map_or_else(|| (across * down).div_ceil(64), |t| t.1);
            let (spec, zper) = match variant {
                Variant::C4 => (&SPEC, f.cobs()),
                Variant::C8 => (&SPEC_C8, f.cobs().div_ceil(2)),
                _ => (f.per_k(SG.each_ref()), f.cobs().div_ceil(2)),
            };
            (spec, [u(groups_x), 1, u(n * zper)])
        }
    };
    Plan { spec, launch, params, grid }
}

/// Y = conv(X, W) + b (ReLU if `relu`), `packed` from `conv2d_pack` for (x.c -> y.c, k), with the
/// variant [`Variant::choose`] picks. Writes only Y's interior; its border must already be zero.
pub fn conv2d(rec: &mut Recorder, x: &GpuTensor, packed: &wgpu::Buffer, k: usize, relu: bool, y: &GpuTensor) -> Result<()> {
    let shape = Conv2dShape::between("conv2d", x.layout, y.layout, k)?;
    let v = Variant::choose(rec.caps(), &shape);
    conv2d_variant(rec, x, packed, k, relu, y, v)
}

/// [`conv2d`] with a chosen variant (tests and benchmarks run every one the engine has).
pub fn conv2d_variant(
    rec: &mut Recorder,
    x: &GpuTensor,
    packed: &wgpu::Buffer,
    k: usize,
    relu: bool,
    y: &GpuTensor,
    variant: Variant,
) -> Result<()> {
    let shape = Conv2dShape::between("conv2d", x.layout, y.layout, k)?;
    let need = shape.f.packed_len() * 16;
    if (packed.size() as usize) < need || (x.buffer.size() as usize) < x.layout.len() * 4 || (y.buffer.size() as usize) < y.layout.len() * 4
    {
        return Err(Error::Shape(format!("conv2d: a buffer is smaller than {shape:?} needs")));
    }
    let p = plan(&shape, relu, variant);
    rec.dispatch(p.spec, &p.params, &[&x.buffer, packed, &y.buffer], p.grid)
}

/// 8x8-unit workgroup tiles over `across` x `down` units of one image: Some((tiles across, tiles
/// in the image)), or None where they would leave more than 1/8 of the lanes idle (narrow
/// images: the launcher then numbers units row after row).
fn tiling(across: usize, down: usize) -> Option<(usize, usize)> {
    let (tx, ty) = (across.div_ceil(8), down.div_ceil(8));
    (tx * ty * 64 * 8 <= across * down * 9).then_some((tx, tx * ty))
}
