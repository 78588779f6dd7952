//! conv2d_backward_weight launcher: `shaders/conv2d_backward_weight.wgsl` (per-chunk partial
//! sums) then `shaders/conv2d_backward_weight_reduce.wgsl` (fixed-order sum into the flat
//! gradient buffer at the layer's slot). Deterministic: no atomics.

use super::{groups, KernelSpec};
use wgpu::Buffer;

use crate::engine::tensor::GpuTensor;
use crate::engine::{Caps, Recorder, ShapeKey, Tuned};
use crate::error::{Error, Result};
use crate::kernels::op::LayerSlot;
use crate::kernels::op::{Conv2dShape, Filter};

params! {
    pub struct Conv2dBackwardWeightParams {
        pub n: u32,
        pub cin: u32,
        pub cout: u32,
        pub h: u32,
        pub w: u32,
        pub k: u32,
        pub pitch: u32,
        pub rows: u32,
        pub cobs: u32,
        pub chunks: u32,
        pub per_chunk: u32,
        pub jcount: u32,
    }
}

params! {
    pub struct Conv2dBackwardWeightReduceParams {
        pub cin: u32,
        pub cout: u32,
        pub k: u32,
        pub chunks: u32,
        pub cobs: u32,
        pub jcount: u32,
        pub g_off: u32,
        pub total: u32,
    }
}

/// Stage 1 for k = 5 with the uniform-channel mapping (the shader's defaults); the other
/// pipelines are the same shader with its tap count KT and mapping UCO overridden, so each layer
/// runs exactly k taps per row (see the shader's header for the two mappings).
const BASE: KernelSpec = spec!(
    "conv2d_backward_weight",
    "conv2d_backward_weight.wgsl",
    Conv2dBackwardWeightParams,
    [Read "x": "f32", Read "dy": "f32", ReadWrite "part": "vec4<f32>"],
    prelude: Some(crate::engine::tensor::layout_wgsl)
);
/// The uniform-channel mapping for KT = 3, 5 and 7 taps (k = 1 runs the KT = 3 pipeline).
pub static UNIFORM: [KernelSpec; 3] = [
    KernelSpec { name: "conv2d_backward_weight_k3", constants: &[("KT", 3.0)], ..BASE },
    KernelSpec { name: "conv2d_backward_weight", ..BASE },
    KernelSpec { name: "conv2d_backward_weight_k7", constants: &[("KT", 7.0)], ..BASE },
];
/// The packed mapping (UCO = 0), the same taps.
pub static PACKED: [KernelSpec; 3] = [
    KernelSpec { name: "conv2d_backward_weight_k3_packed", constants: &[("KT", 3.0), ("UCO", 0.0)], ..BASE },
    KernelSpec { name: "conv2d_backward_weight_k5_packed", constants: &[("KT", 5.0), ("UCO", 0.0)], ..BASE },
    KernelSpec { name: "conv2d_backward_weight_k7_packed", constants: &[("KT", 7.0), ("UCO", 0.0)], ..BASE },
];

/// `shaders/conv2d_backward_weight_sg.wgsl`: 8 output channels per invocation, dY shared by
/// subgroup broadcasts; one pipeline per kernel size. Same params and partials.
const SG_BASE: KernelSpec = spec!(
    "conv2d_backward_weight_sg",
    "conv2d_backward_weight_sg.wgsl",
    Conv2dBackwardWeightParams,
    [Read "x4": "vec4<f32>", Read "dy4": "vec4<f32>", ReadWrite "part": "vec4<f32>"],
    constants: &[("K", 5.0)],
    subgroups: true,
    prelude: Some(crate::engine::tensor::layout_wgsl)
);
/// `conv2d_backward_weight_sg` per kernel size: workgroups of 64 (WG's default), then 8
/// (Mapping::SubgroupNarrow), 16 and 32 (for tuning: between the narrow and the full mapping).
pub static SG: [KernelSpec; 4] = per_k!(SG_BASE, "conv2d_backward_weight_sg", "K");
pub static SG8: [KernelSpec; 4] = per_k!(SG_BASE, "conv2d_backward_weight_sg8", "K", "WG" = 8.0);
pub static SG16: [KernelSpec; 4] = per_k!(SG_BASE, "conv2d_backward_weight_sg16", "K", "WG" = 16.0);
pub static SG32: [KernelSpec; 4] = per_k!(SG_BASE, "conv2d_backward_weight_sg32", "K", "WG" = 32.0);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[&UNIFORM, &PACKED, &SG, &SG8, &SG16, &SG32, std::slice::from_ref(&REDUCE_SPEC)];

/// How invocations map to work: the UCO constant of `conv2d_backward_weight.wgsl`, or its
/// subgroup variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mapping {
    /// One group of 4 output channels per workgroup: dY loads shared by the subgroup.
    UniformChannels,
    /// (channel group, row) pairs packed into lanes: for layers with few rows (C1 where the engine
    /// has no subgroups).
    Packed,
    /// `conv2d_backward_weight_sg.wgsl`: 8 channels per workgroup, dY broadcast across lanes
    /// (needs the engine's subgroups).
    Subgroup,
    /// The subgroup shader with workgroups of 8 (one (ci, ky) row per lane): for layers with at
    /// most 8 rows (C1: 7), where 64-lane workgroups would leave 57 lanes idle.
    SubgroupNarrow,
    /// The subgroup shader with workgroups of 16 or 32 (tuning candidates).
    Subgroup16,
    Subgroup32,
}

/// Every mapping, in the order `ten tune` lists them.
const ALL_MAPPINGS: [Mapping; 6] =
    [Mapping::UniformChannels, Mapping::Packed, Mapping::Subgroup, Mapping::SubgroupNarrow, Mapping::Subgroup16, Mapping::Subgroup32];

impl Mapping {
    /// The default, by the layer's (ci, ky) row count: at most 8 -> SubgroupNarrow (C1's weight
    /// gradient 62-87 -> 19-27 ms per training step on lavapipe), under 32 -> Packed, more ->
    /// Subgroup; without subgroups, Packed under 32 rows and UniformChannels above.
    pub fn pick<'a>(engine: impl Into<Caps<'a>>, f: Filter) -> Mapping {
        let engine = engine.into();
        if f.cin * f.k <= 8 && engine.subgroups() {
            Mapping::SubgroupNarrow
        } else if f.cin * f.k < 32 {
            Mapping::Packed
        } else if engine.subgroups() {
            Mapping::Subgroup
        } else {
            Mapping::UniformChannels
        }
    }

    /// What `conv2d_backward_weight` runs for filters `f` on a batch of `n` images of `pixels`
    /// each: the engine's tuned pick where there is one it can run, else [`Mapping::pick`].
    pub fn choose<'a>(engine: impl Into<Caps<'a>>, n: usize, f: Filter, pixels: usize) -> Mapping {
        let engine = engine.into();
        engine
            .choice(Tuned::Conv2dBackwardWeight, tune_key(n, f), pixels as u64)
            .and_then(|p| Mapping::from_name(&p))
            .filter(|m| Mapping::available(engine).contains(m))
            .unwrap_or_else(|| Mapping::pick(engine, f))
    }

    /// The mappings this engine can run (the subgroup ones need its subgroups).
    pub fn available<'a>(engine: impl Into<Caps<'a>>) -> Vec<Mapping> {
        let engine = engine.into();
        ALL_MAPPINGS.into_iter().filter(|m| m.workgroup().is_none() || engine.subgroups()).collect()
    }

    /// Workgroup size of the subgroup mappings.
    pub fn workgroup(self) -> Option<usize> {
        match self {
            Mapping::Subgroup => Some(64),
            Mapping::SubgroupNarrow => Some(8),
            Mapping::Subgroup16 => Some(16),
            Mapping::Subgroup32 => Some(32),
            Mapping::UniformChannels | Mapping::Packed => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Mapping::UniformChannels => "UCO",
            Mapping::Packed => "PACKED",
            Mapping::Subgroup => "SG64",
            Mapping::SubgroupNarrow => "SG8",
            Mapping::Subgroup16 => "SG16",
            Mapping::Subgroup32 => "SG32",
        }
    }

    pub fn from_name(name: &str) -> Option<Mapping> {
        ALL_MAPPINGS.into_iter().find(|m| m.name() == name)
    }
}

/// The tuning key of a weight gradient without its size: batch and filters.
pub fn tune_key(n: usize, f: Filter) -> ShapeKey {
    ShapeKey { n, cin: f.cin, cout: f.cout, k: f.k }
}

/// The stage-1 pipeline for filters `f` under mapping `m`. The subgroup shader has one per k;
/// the UCO shader runs k = 1 with its k = 3 pipeline (taps 1, 2 read inside the plane and are
/// never reduced).
fn spec_for(f: Filter, m: Mapping) -> &'static KernelSpec {
    match m {
        Mapping::Subgroup => f.per_k(SG.each_ref()),
        Mapping::SubgroupNarrow => f.per_k(SG8.each_ref()),
        Mapping::Subgroup16 => f.per_k(SG16.each_ref()),
        Mapping::Subgroup32 => f.per_k(SG32.each_ref()),
        Mapping::UniformChannels => f.per_k([&UNIFORM[0], &UNIFORM[0], &UNIFORM[1], &UNIFORM[2]]),
        Mapping::Packed => f.per_k([&PACKED[0], &PACKED[0], &PACKED[1], &PACKED[2]]),
    }
}

pub static REDUCE_SPEC: KernelSpec = spec!(
    "conv2d_backward_weight_reduce",
    "conv2d_backward_weight_reduce.wgsl",
    Conv2dBackwardWeightReduceParams,
    [Read "part": "vec4<f32>", ReadWrite "grad": "f32"]
);

/// Number of image chunks for a layer: enough workgroups to fill the device (about 256), never
/// more than the batch. Depends on shapes only, so the summation order is fixed.
pub fn chunks(n: usize, f: Filter) -> usize {
    let blocks = f.cobs() * f.cin * f.k;
    256usize.div_ceil(blocks).clamp(1, n.max(1))
}

/// vec4s of the partials buffer for a batch of `n`.
pub fn partial_len(n: usize, f: Filter) -> usize {
    let c = chunks(n, f);
    c * f.cobs() * f.cin * f.k * 8 + c * f.cobs()
}

/// Writes dL/dW and dL/db of the layer (input `x`, output gradient `dy`) into `grad` at the
/// layer's slot. `part` must hold `partial_len` vec4s.
pub fn conv2d_backward_weight(
    rec: &mut Recorder,
    x: &GpuTensor,
    dy: &GpuTensor,
    slot: LayerSlot,
    part: &Buffer,
    grad: &Buffer,
) -> Result<()> {
    let l = x.layout;
    let m = Mapping::choose(rec.caps(), l.n, slot.f, l.h * l.w);
    conv2d_backward_weight_with(rec, x, dy, slot, part, grad, m)
}

/// [`conv2d_backward_weight`] with a chosen mapping (tests run every one the engine has).
pub fn conv2d_backward_weight_with(
    rec: &mut Recorder,
    x: &GpuTensor,
    dy: &GpuTensor,
    slot: LayerSlot,
    part: &wgpu::Buffer,
    grad: &wgpu::Buffer,
    mapping: Mapping,
) -> Result<()> {
    let shape = Conv2dShape::between("conv2d_backward_weight", x.layout, dy.layout, slot.f.k)?;
    let f = slot.f;
    if shape.f != f {
        return Err(Error::Shape(format!("conv2d_backward_weight: X {:?}, dY {:?} for {slot:?}", x.layout, dy.layout)));
    }
    let c = chunks(shape.n, f);
    if (part.size() as usize) < partial_len(shape.n, f) * 16 || (grad.size() as usize) < (slot.offset + f.len()) * 4 {
        return Err(Error::Shape(format!("conv2d_backward_weight: buffers too small for {slot:?}")));
    }
    let (cobs, jcount) = (f.cobs(), f.cin * f.k);
    let xl = x.layout;
    let p = Conv2dBackwardWeightParams {
        n: shape.n as u32,
        cin: f.cin as u32,
        cout: f.cout as u32,
        h: shape.h as u32,
        w: shape.w as u32,
        k: f.k as u32,
        pitch: xl.pitch() as u32,
        rows: xl.rows() as u32,
        cobs: cobs as u32,
        chunks: c as u32,
        per_chunk: shape.n.div_ceil(c) as u32,
        jcount: jcount as u32,
    };
    let grid = match mapping {
        Mapping::UniformChannels => [groups(jcount, 64), cobs as u32, c as u32],
        Mapping::Subgroup | Mapping::SubgroupNarrow | Mapping::Subgroup16 | Mapping::Subgroup32 => {
            [groups(jcount, mapping.workgroup().unwrap_or(64)), cobs.div_ceil(2) as u32, c as u32]
        }
        Mapping::Packed => [groups(cobs * jcount, 64), c as u32, 1],
    };
    rec.dispatch(spec_for(f, mapping), &p, &[&x.buffer, &dy.buffer, part], grid)?;
    let r = Conv2dBackwardWeightReduceParams {
        cin: f.cin as u32,
        cout: f.cout as u32,
        k: f.k as u32,
        chunks: c as u32,
        cobs: cobs as u32,
        jcount: jcount as u32,
        g_off: slot.offset as u32,
        total: f.len() as u32,
    };
    rec.dispatch(&REDUCE_SPEC, &r, &[part, grad], [groups(f.len(), 64), 1, 1])
}
