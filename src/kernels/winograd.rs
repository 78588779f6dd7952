//! winograd launcher: a convolution (bias and ReLU fused) by Winograd's minimal filtering
//! F(m x m, r x r), as three kernels per chunk of tiles: `shaders/winograd_input.wgsl` (V = B^T d
//! B), `shaders/winograd_gemm.wgsl` (M = U V at every transform position) and
//! `shaders/winograd_output.wgsl` (Y = A^T M A + b). The filters are transformed once on the host
//! ([`WinogradFilters`], from `kernels::cook_toom::Transform`, the one source of the matrices); the scratch
//! ([`WinogradScratch`]) holds V and M for the tiles it was made for, so any image runs in chunks.
//! The same result as `conv2d` within the tolerance the transforms' conditioning sets
//! (docs/kernels.md); CPU twin: `cpu::winograd`.

use super::{groups, KernelSpec};
use crate::engine::tensor::GpuTensor;
use crate::engine::{Engine, Recorder};
use crate::error::{Error, Result};
use crate::kernels::cook_toom::Transform;
use crate::kernels::op::{Conv2dShape, Filter, LayerSlot};

params! {
    /// The params of `winograd_input.wgsl` and `winograd_output.wgsl` (one layout for both):
    /// `channels` is cin for the input transform and cout for the output transform.
    pub struct WinogradTileParams {
        pub channels: u32,
        pub h: u32,
        pub w: u32,
        pub pitch: u32,
        pub rows: u32,
        pub bias: u32,
        pub tiles_x: u32,
        pub tiles_y: u32,
        pub tiles: u32,
        pub t0: u32,
        pub tc: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
        pub relu: u32,
        pub bias_offset: u32,
    }
}

params! {
    /// The params of `winograd_filter.wgsl`: the layer's channels, its weights' offset in the flat
    /// parameters, and whether to transform the input gradient's flipped, transposed filters.
    pub struct WinogradFilterParams {
        pub cin: u32,
        pub cout: u32,
        pub offset: u32,
        pub flip: u32,
    }
}

params! {
    pub struct WinogradGemmParams {
        pub cin: u32,
        pub cout: u32,
        pub tc: u32,
        pub _pad0: u32,
    }
}

/// The generated part of the transform kernels of F(m, r) ([`Transform::wgsl`]).
fn prelude<const M: usize, const R: usize>() -> String {
    Transform::new(M, R).wgsl()
}

/// One pipeline of `$base` per F(m, r) there are kernels for, in [`TRANSFORMS`]' order, named
/// `<name>_<m>_<r>`, each with its transform generated in.
macro_rules! per_transform {
    ($base:expr, $name:literal) => {
        [
            KernelSpec { name: concat!($name, "_2_3"), prelude: Some(prelude::<2, 3>), ..$base },
            KernelSpec { name: concat!($name, "_4_3"), prelude: Some(prelude::<4, 3>), ..$base },
            KernelSpec { name: concat!($name, "_2_5"), prelude: Some(prelude::<2, 5>), ..$base },
            KernelSpec { name: concat!($name, "_4_5"), prelude: Some(prelude::<4, 5>), ..$base },
        ]
    };
}

/// The (m, r) of F(m x m, r x r) there are kernels for: the order of [`INPUT`], [`OUTPUT`] and
/// [`FILTER`].
pub const TRANSFORMS: [(usize, usize); 4] = [(2, 3), (4, 3), (2, 5), (4, 5)];

/// `winograd_input.wgsl` (V = B^T d B) per transform.
pub static INPUT: [KernelSpec; 4] =
    per_transform!(spec!("", "winograd_input.wgsl", WinogradTileParams, [Read "x": "vec4<f32>", ReadWrite "v": "f32"]), "winograd_input");
/// `winograd_output.wgsl` (Y = A^T M A + b) per transform.
pub static OUTPUT: [KernelSpec; 4] = per_transform!(
    spec!("", "winograd_output.wgsl", WinogradTileParams, [Read "mm": "f32", Read "params": "f32", ReadWrite "y": "f32"]),
    "winograd_output"
);
/// `winograd_filter.wgsl` (U = G g G^T, on the device) per transform.
pub static FILTER: [KernelSpec; 4] = per_transform!(
    spec!("", "winograd_filter.wgsl", WinogradFilterParams, [Read "params": "f32", ReadWrite "u": "f32"]),
    "winograd_filter"
);

pub static SPEC_GEMM: KernelSpec =
    spec!("winograd_gemm", "winograd_gemm.wgsl", WinogradGemmParams, [Read "u": "f32", Read "v": "vec4<f32>", ReadWrite "m": "vec4<f32>"]);

/// `winograd_gemm_sg.wgsl`: the same products with the weights broadcast across the subgroup
/// (engines with subgroups).
pub static SPEC_GEMM_SG: KernelSpec = spec!(
    "winograd_gemm_sg", "winograd_gemm_sg.wgsl", WinogradGemmParams, [Read "u": "f32", Read "v": "vec4<f32>", ReadWrite "m": "f32"],
    subgroups: true
);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[&INPUT, &OUTPUT, &FILTER, std::slice::from_ref(&SPEC_GEMM), std::slice::from_ref(&SPEC_GEMM_SG)];

/// The pipelines of one F(m, k): its input, output and filter transforms.
struct Variant {
    input: &'static KernelSpec,
    output: &'static KernelSpec,
    filter: &'static KernelSpec,
}

/// The pipelines of F(m, k), if there are kernels for it.
fn specs(m: usize, k: usize) -> Option<Variant> {
    let i = TRANSFORMS.iter().position(|&t| t == (m, k))?;
    Some(Variant { input: &INPUT[i], output: &OUTPUT[i], filter: &FILTER[i] })
}

/// The output tile sizes m there are kernels for, with 3x3 and 5x5 filters.
pub const TILES: [usize; 2] = [2, 4];

/// One layer's filters transformed for F(m x m, k x k): U (`[alpha^2][cout][cin]`), on the
/// device (the data transforms are generated into their kernels).
pub struct WinogradFilters {
    pub m: usize,
    pub f: Filter,
    pub alpha: usize,
    pub u: wgpu::Buffer,
}

impl WinogradFilters {
    /// Transforms the filters `w` (`[cout][cin][k][k]`) of `f` for tiles of m x m.
    pub fn new(engine: &Engine, w: &[f32], f: Filter, m: usize) -> Result<WinogradFilters> {
        if specs(m, f.k).is_none() || w.len() != f.weights() {
            return Err(Error::Shape(format!("winograd: F({m}, {}) for {f:?} with {} weights", f.k, w.len())));
        }
        let t = Transform::new(m, f.k);
        let u = engine.upload("winograd filters", &t.filters(w, f))?;
        Ok(WinogradFilters { m, f, alpha: t.alpha, u })
    }

    /// Room for the transformed filters of a convolution with filters `f` (zeros until
    /// [`winograd_filter`] writes them).
    pub fn storage(engine: &Engine, f: Filter, m: usize) -> Result<WinogradFilters> {
        if specs(m, f.k).is_none() {
            return Err(Error::Shape(format!("winograd: no kernels for F({m}, {})", f.k)));
        }
        let alpha = m + f.k - 1;
        let u = engine.storage("winograd filters", (alpha * alpha * f.cout * f.cin * 4) as u64)?;
        Ok(WinogradFilters { m, f, alpha, u })
    }
}

/// Records the transform of layer `slot`'s filters in the flat `params` into `wf` on the device:
/// the layer's own (`flip` false; `wf.f` is the layer's filter) or, with `flip`, those of its
/// input gradient, the filters flipped and transposed (`wf.f` is the layer's filter transposed).
pub fn winograd_filter(rec: &mut Recorder, params: &wgpu::Buffer, slot: LayerSlot, flip: bool, wf: &WinogradFilters) -> Result<()> {
    let want = if flip { slot.f.transposed() } else { slot.f };
    let spec =
        specs(wf.m, slot.f.k).ok_or_else(|| Error::Shape(format!("winograd_filter: no kernels for F({}, {})", wf.m, slot.f.k)))?.filter;
    if wf.f != want {
        return Err(Error::Shape(format!("winograd_filter: filters {:?} for {slot:?} (flip {flip})", wf.f)));
    }
    let p = WinogradFilterParams { cin: slot.f.cin as u32, cout: slot.f.cout as u32, offset: slot.offset as u32, flip: flip as u32 };
    rec.dispatch(spec, &p, &[params, &wf.u], [groups(slot.f.cin * slot.f.cout, 64), 1, 1])
}

/// V and M of one chunk of tiles, sized for layers of up to `cin` and `cout` channels and
/// transforms of up to alpha = 8.
pub struct WinogradScratch {
    v: wgpu::Buffer,
    m: wgpu::Buffer,
}

impl WinogradScratch {
    /// Room for `tiles` tiles (rounded up to a multiple of 4) of layers of up to `cin` input and
    /// `cout` output channels.
    pub fn new(engine: &Engine, tiles: usize, cin: usize, cout: usize) -> Result<WinogradScratch> {
        let tiles = tiles.max(4).div_ceil(4) * 4;
        // The largest transform: alpha = one more than the finite Cook-Toom points.
        let positions = (crate::kernels::cook_toom::POINTS.len() + 1).pow(2);
        let v = engine.storage("winograd V", (positions * cin * tiles * 4) as u64)?;
        let m = engine.storage("winograd M", (positions * cout * tiles * 4) as u64)?;
        Ok(WinogradScratch { v, m })
    }

    /// Tiles a chunk of a layer with `cin` and `cout` channels and transform size `alpha` may
    /// hold in this scratch (a multiple of 4).
    fn chunk(&self, alpha: usize, cin: usize, cout: usize) -> usize {
        let fit = |bytes: u64, c: usize| bytes as usize / (alpha * alpha * c.max(1) * 4);
        fit(self.v.size(), cin).min(fit(self.m.size(), cout)) / 4 * 4
    }
}

/// `conv2d` of `x` through the transformed filters `wf` (plus the bias at `bias` of `params`,
/// if any; ReLU if asked) into `y`, by Winograd, chunk by chunk; the products by `winograd_gemm_sg`
/// where the engine has subgroups, else `winograd_gemm`.
#[allow(clippy::too_many_arguments)]
pub fn winograd(
    rec: &mut Recorder,
    x: &GpuTensor,
    wf: &WinogradFilters,
    params: &wgpu::Buffer,
    bias: Option<usize>,
    relu: bool,
    y: &GpuTensor,
    scratch: &WinogradScratch,
) -> Result<()> {
    let sg = rec.caps().subgroups();
    winograd_variant(rec, (x, y), wf, (params, bias), relu, scratch, sg)
}

/// [`winograd`] with the products' kernel chosen by the caller (`subgroups`: the broadcast one,
/// which needs an engine with subgroups): tests run both.
pub fn winograd_variant(
    rec: &mut Recorder,
    (x, y): (&GpuTensor, &GpuTensor),
    wf: &WinogradFilters,
    (params, bias): (&wgpu::Buffer, Option<usize>),
    relu: bool,
    scratch: &WinogradScratch,
    sg: bool,
) -> Result<()> {
    if sg && !rec.caps().subgroups() {
        return Err(Error::Shape("winograd: the subgroup products need an engine with subgroups".into()));
    }
    let s = Conv2dShape::between("winograd", x.layout, y.layout, wf.f.k)?;
    if s.f != wf.f {
        return Err(Error::Shape(format!("winograd: filters {:?} for tensors of {:?}", wf.f, s.f)));
    }
    let (m, a) = (wf.m, wf.alpha);
    let Variant { input, output, .. } =
        specs(m, s.f.k).ok_or_else(|| Error::Shape(format!("winograd: no kernels for F({m}, {})", s.f.k)))?;
    let (tiles_x, tiles_y) = (s.w.div_ceil(m), s.h.div_ceil(m));
    let tiles = s.n * tiles_x * tiles_y;
    let chunk = scratch.chunk(a, s.f.cin, s.f.cout);
    if chunk < 4 {
        return Err(Error::Shape(format!("winograd: the scratch holds no chunk of {:?}", s.f)));
    }
    let (xl, yl) = (x.layout, y.layout);
    let mut t0 = 0;
    while t0 < tiles {
        let tc = chunk.min((tiles - t0).div_ceil(4) * 4);
        let at = |l: crate::engine::tensor::Layout, channels: usize| WinogradTileParams {
            channels: channels as u32,
            h: s.h as u32,
            w: s.w as u32,
            pitch: l.pitch() as u32,
            rows: l.rows() as u32,
            bias: bias.is_some() as u32,
            tiles_x: tiles_x as u32,
            tiles_y: tiles_y as u32,
            tiles: tiles as u32,
            t0: t0 as u32,
            tc: tc as u32,
            _pad0: 0,
            _pad1: 0,
            _pad2: 0,
            relu: relu as u32,
            bias_offset: bias.unwrap_or(0) as u32,
        };
        let pi = at(xl, s.f.cin);
        rec.dispatch(input, &pi, &[&x.buffer, &scratch.v], [groups(tc, 64), s.f.cin as u32, 1])?;
        let pg = WinogradGemmParams { cin: s.f.cin as u32, cout: s.f.cout as u32, tc: tc as u32, _pad0: 0 };
        if sg {
            rec.dispatch(
                &SPEC_GEMM_SG,
                &pg,
                &[&wf.u, &scratch.v, &scratch.m],
                [groups(s.f.cout, 8), groups(tc.div_ceil(8), 64), (a * a) as u32],
            )?;
        } else {
            rec.dispatch(&SPEC_GEMM, &pg, &[&wf.u, &scratch.v, &scratch.m], [groups(s.f.cout, 8), groups(tc / 4, 64), (a * a) as u32])?;
        }
        let po = at(yl, s.f.cout);
        rec.dispatch(output, &po, &[&scratch.m, params, &y.buffer], [groups(tc, 64), s.f.cout as u32, 1])?;
        t0 += tc;
    }
    Ok(())
}
