//! The TEN forward pass on the GPU: weights uploaded and packed once (`GpuNet`), a workspace
//! sized once for the largest tile and reused for every tile and frame, and the tiled
//! `enhance` of a low-resolution plane (bicubic + C1..C4 in one submission per tile).

use crate::engine::tensor::{GpuTensor, Layout, Rect};
use crate::engine::{Engine, Recorder};
use crate::error::{Error, Result};
use crate::image::plane::Plane;
use crate::kernels::area::area;
use crate::kernels::bicubic::{bicubic, source_crop_of};
use crate::kernels::conv2d::conv2d;
use crate::kernels::conv2d_pack::conv2d_pack;
use crate::kernels::flat_correct::{flat_correct, TableShape};
use crate::kernels::op::{BicubicShape, Conv2dShape, Resize};
use crate::kernels::winograd::WinogradScratch;
use crate::net::conv::{algo, winograd_kernels, Algo, ConvChoice, WinogradSet};
use crate::net::flat::FlatTable;
use crate::net::model::{channels, slots, Weights, LAYERS, TEN};
use crate::net::tiling::{max_region, shaped, MIN_REGION};

/// One packed-weights buffer per layer, sized for `conv2d`.
pub fn packed_buffers(engine: &Engine) -> Result<Vec<wgpu::Buffer>> {
    TEN.iter().map(|l| engine.storage("packed", (l.f.packed_len() * 16) as u64)).collect()
}

/// The activations of a forward pass over `layout(c)`-shaped tensors: the input, then each
/// layer's output.
pub fn activations(engine: &Engine, layout: impl Fn(usize) -> Layout) -> Result<Vec<GpuTensor>> {
    channels().iter().map(|&c| Ok(GpuTensor { buffer: engine.storage("activation", layout(c).bytes())?, layout: layout(c) })).collect()
}

/// Records the packing of every layer of the flat `params` into `packed`.
pub fn pack(rec: &mut Recorder, params: &wgpu::Buffer, packed: &[wgpu::Buffer]) -> Result<()> {
    for (s, p) in slots().iter().zip(packed) {
        conv2d_pack(rec, params, *s, false, p)?;
    }
    Ok(())
}

/// What the forward pass convolves with: the packed weights of the direct kernels, the flat
/// parameters (Winograd reads its biases there), and, where `choice` may pick Winograd, the
/// transformed filters and their scratch.
pub struct Convs<'a> {
    pub packed: &'a [wgpu::Buffer],
    pub params: &'a wgpu::Buffer,
    pub winograd: Option<(&'a WinogradSet, &'a WinogradScratch)>,
    pub choice: ConvChoice,
    /// Each layer's algorithm decided already (the trainer's, fixed for its run): when given,
    /// `choice` is not consulted.
    pub algos: Option<[Algo; LAYERS]>,
}

impl<'a> Convs<'a> {
    /// The direct kernels only.
    pub fn direct(packed: &'a [wgpu::Buffer], params: &'a wgpu::Buffer) -> Convs<'a> {
        Convs { packed, params, winograd: None, choice: ConvChoice::Direct, algos: None }
    }
}

/// Records layer `i` of the forward pass: `acts[i]` -> `acts[i + 1]`, by the algorithm
/// [`algo`] picks for its shape.
pub fn forward_layer(rec: &mut Recorder, c: &Convs, acts: &[GpuTensor], i: usize) -> Result<()> {
    let (l, x, y, p) = match (TEN.get(i), acts.get(i), acts.get(i + 1), c.packed.get(i)) {
        (Some(l), Some(x), Some(y), Some(p)) => (l, x, y, p),
        _ => return Err(Error::Shape(format!("forward: no layer {i} among {} activations", acts.len()))),
    };
    let shape = Conv2dShape::new(x.layout.n, x.layout.h, x.layout.w, l.f);
    let a = c.algos.map_or_else(|| algo(rec.caps(), c.choice, &shape), |a| a[i]);
    match (a, c.winograd) {
        (Algo::Direct, _) => conv2d(rec, x, p, l.f.k, l.relu, y),
        (Algo::Winograd(m), Some((set, scratch))) => {
            set.convolve(rec, (i, m), (x, y), c.params, Some(slots()[i].offset + l.f.weights()), l.relu, scratch)
        }
        (Algo::Winograd(_), None) => Err(Error::Shape(format!("forward: Winograd asked for layer {i} without its filters"))),
    }
}

/// Records the whole forward pass, `acts[0]` -> `acts[LAYERS]`, keeping every activation (the
/// training step reads them back through its backward pass). The one GPU forward pass: tiles
/// and training steps both record it.
pub fn forward(rec: &mut Recorder, c: &Convs, acts: &[GpuTensor]) -> Result<()> {
    (0..LAYERS).try_for_each(|i| forward_layer(rec, c, acts, i))
}

/// Tiles of one chunk of the Winograd scratch a model keeps ([`GpuNet`]): 512 tiles of F(4x4,
/// 5x5) on C2 hold 12 MiB of transformed inputs and products, outside `--memory-budget`.
pub const SCRATCH_TILES: usize = 512;

/// The Winograd scratch for chunks of `tiles` tiles of any of TEN's Winograd layers.
pub fn winograd_scratch(engine: &Engine, tiles: usize) -> Result<WinogradScratch> {
    let w = TEN.iter().filter(|l| winograd_kernels(l.f.k));
    let (cin, cout) = w.fold((1, 1), |(a, b), l| (a.max(l.f.cin), b.max(l.f.cout)));
    WinogradScratch::new(engine, tiles, cin, cout)
}

/// The forward pass on the CPU reference over `n` plain h x w inputs: every activation, input
/// first (the training reference keeps them all; inference takes the last).
pub fn forward_cpu(params: &[f32], input: Vec<f32>, n: usize, h: usize, w: usize) -> Vec<Vec<f32>> {
    let mut acts = vec![input];
    for (l, s) in TEN.iter().zip(slots()) {
        let (wt, b) = (&params[s.offset..s.offset + l.f.weights()], &params[s.offset + l.f.weights()..s.offset + l.f.len()]);
        let y = crate::cpu::conv2d(&acts[acts.len() - 1], wt, b, Conv2dShape::new(n, h, w, l.f), l.relu);
        acts.push(y);
    }
    acts
}

/// Model weights resident on the device, packed for conv2d, with the model's flat-input table
/// (`flat_correct`, see [`crate::net::flat`]).
pub struct GpuNet {
    pub scale: usize,
    /// How the convolutions run ([`GpuNet::with_conv`]; default auto).
    pub conv: ConvChoice,
    /// The filters transformed for Winograd, and the scratch of its chunks (none for `direct`).
    pub winograd: WinogradSet,
    scratch: Option<WinogradScratch>,
    /// The factors the model was trained for ([`Weights::factors`]).
    pub factors: crate::image::factor::FactorRange,
    pub params: wgpu::Buffer,
    pub packed: Vec<wgpu::Buffer>,
    flat: wgpu::Buffer,
    flat_shape: TableShape,
}

impl GpuNet {
    /// The model with its flat-input correction ([`FlatTable::of`]).
    pub fn new(engine: &Engine, w: &Weights) -> Result<GpuNet> {
        Self::with_table(engine, w, &FlatTable::of(w))
    }

    /// The model with `table` as its flat-input correction ([`FlatTable::zero`]: none).
    pub fn with_table(engine: &Engine, w: &Weights, table: &FlatTable) -> Result<GpuNet> {
        let params = engine.upload("params", &w.params)?;
        let packed = packed_buffers(engine)?;
        engine.run("packing weights", |rec| pack(rec, &params, &packed))?;
        let flat = engine.upload("flat table", &table.values)?;
        let flat_shape = TableShape { len: table.values.len(), lo: table.lo, step: table.step };
        let winograd = WinogradSet::new(engine, &w.params)?;
        let scratch = Some(winograd_scratch(engine, SCRATCH_TILES)?);
        let (scale, factors) = (w.scale as usize, w.factors());
        Ok(GpuNet { scale, conv: ConvChoice::Auto, winograd, scratch, factors, params, packed, flat, flat_shape })
    }

    /// The same model running its convolutions as `choice` says (`--conv`); `direct` frees the
    /// Winograd scratch.
    pub fn with_conv(self, choice: ConvChoice) -> GpuNet {
        let scratch = if choice == ConvChoice::Direct { None } else { self.scratch };
        GpuNet { conv: choice, scratch, ..self }
    }

    /// What the forward pass convolves with.
    pub fn convs(&self) -> Convs<'_> {
        Convs {
            packed: &self.packed,
            params: &self.params,
            winograd: self.scratch.as_ref().map(|s| (&self.winograd, s)),
            choice: self.conv,
            algos: None,
        }
    }

    /// The same model without its flat-input correction (a table of zeros of the same shape):
    /// the network as the paper states it, with [`enhance_exact_to`].
    pub fn without_flat(self, engine: &Engine) -> Result<GpuNet> {
        let flat = engine.upload("flat table", &vec![0.0f32; self.flat_shape.len])?;
        Ok(GpuNet { flat, ..self })
    }
}

/// Device buffers for one tile of up to `region` x `region` output pixels, or any other
/// shape that needs no more memory ([`Workspace::fits`]: a wide strip of a wide image), at any
/// factor.
pub struct Workspace {
    pub region: usize,
    lr: wgpu::Buffer,
    acts: Vec<wgpu::Buffer>,
}

impl Workspace {
    /// `region`: side of the largest tile region.
    pub fn new(engine: &Engine, region: usize) -> Result<Workspace> {
        let acts = activations(engine, |c| Layout::new(1, c, region, region))?.into_iter().map(|t| t.buffer).collect();
        // Twice the square's crop, so that strip-shaped regions of the same area fit too.
        let lr = engine.storage("lowres", (2 * lr_floats(region, region) * 4) as u64)?;
        Ok(Workspace { region, lr, acts })
    }

    /// Whether a tile region of rw x rh output pixels fits: every activation plane no larger
    /// than the square region's, and its low-resolution crop within the crop buffer.
    pub fn fits(&self, rw: usize, rh: usize) -> bool {
        let plane = |w: usize, h: usize| Layout::new(1, 1, h, w).plane();
        plane(rw, rh) <= plane(self.region, self.region) && (lr_floats(rw, rh) * 4) as u64 <= self.lr.size()
    }

    /// The largest workspace within `budget` bytes and the adapter's binding limit; an error
    /// (not a crawl through thousands of halo-dominated tiles) when not even a
    /// [`MIN_REGION`]-pixel tile fits.
    pub fn for_budget(engine: &Engine, budget: u64) -> Result<Workspace> {
        let r = max_region(budget, engine.max_binding());
        if r < MIN_REGION {
            let need = (crate::net::tiling::workspace_floats(MIN_REGION) as u64 * 4).div_ceil(1 << 20);
            let halo = crate::net::model::RADIUS;
            return Err(Error::Memory(format!(
                "a memory budget of {} MiB cannot hold a {MIN_REGION}x{MIN_REGION}-pixel tile (the smallest useful one: {} px plus the network's {halo}-px halo each side), which needs {need} MiB; raise {}",
                budget >> 20,
                MIN_REGION - 2 * halo,
                crate::error::Setting("Runner::new's budget")
            )));
        }
        Self::new(engine, r)
    }

    /// The activation tensors (input, each layer's output) viewing the shared buffers with the
    /// layout of a w x h tile.
    pub fn tensors(&self, w: usize, h: usize) -> Vec<GpuTensor> {
        channels().iter().zip(&self.acts).map(|(&c, b)| GpuTensor { buffer: b.clone(), layout: Layout::new(1, c, h, w) }).collect()
    }

    pub fn lowres(&self) -> &wgpu::Buffer {
        &self.lr
    }

    /// Runs bicubic + the network on `region` (output coordinates) of the image upscaled from
    /// `lr` by the model's scale; returns the region's output, row-major.
    pub fn forward_region(&self, engine: &Engine, net: &GpuNet, lr: &Plane, region: Rect) -> Result<Vec<f32>> {
        let lay = Layout::new(1, 1, region.h, region.w);
        let out = Resize::to_size(lr.w * net.scale, lr.h * net.scale);
        self.run_region(engine, net, lr, out, (region, (region.x as i64, region.y as i64)), true, |v| lay.unpad(v))
    }

    /// `forward_region` of the resize of `lr` to `out`, the region `at` = (its rectangle in the
    /// caller's coordinates, the output coordinates of its top-left pixel), or with `convs`
    /// false the bicubic kernel alone; lends the output (one plane, padded [`Layout`]) to `take`
    /// while it is mapped.
    #[allow(clippy::too_many_arguments)]
    fn run_region<T>(
        &self,
        engine: &Engine,
        net: &GpuNet,
        lr: &Plane,
        out: Resize,
        (region, dst): (Rect, (i64, i64)),
        convs: bool,
        take: impl FnOnce(&[f32]) -> T,
    ) -> Result<T> {
        if !self.fits(region.w, region.h) {
            return Err(Error::Shape(format!("tile {region:?} larger than the workspace ({0}x{0})", self.region)));
        }
        let whole = BicubicShape::resized(lr.w, lr.h, out);
        let crop = source_crop_of(&whole, dst, (region.w, region.h));
        if (crop.w * crop.h * 4) as u64 > self.lr.size() {
            return Err(Error::Shape(format!("crop {crop:?} larger than the workspace")));
        }
        // The whole plane (one tile per frame) goes up as it is, without a cropped copy.
        if (crop.w, crop.h) == (lr.w, lr.h) {
            engine.write(&self.lr, 0, &lr.data)?;
        } else {
            engine.write(&self.lr, 0, &lr.crop(crop.x, crop.y, crop.w, crop.h).data)?;
        }
        let lay = |c: usize| Layout::new(1, c, region.h, region.w);
        let t = self.tensors(region.w, region.h);
        engine.run("forward pass", |rec| {
            // The borders of every conv input must be zero for this tile's layout: clear, then
            // write interiors only. Only the bytes this tile's layout spans (clearing whole
            // workspace buffers made every tile of a small or strip-shaped image cost a
            // full-size tile), only the conv inputs (the output's border is never read), and
            // for bicubic alone only its own output.
            let inputs = if convs { LAYERS } else { 1 };
            for (b, &c) in self.acts.iter().zip(&channels()).take(inputs) {
                rec.clear(b, lay(c).bytes());
            }
            bicubic(rec, &self.lr, &BicubicShape { crop, dst, ..whole }, &t[0])?;
            if convs {
                forward(rec, &net.convs(), &t)?;
                flat_correct(rec, &t[0], &net.flat, net.flat_shape, &t[LAYERS])?;
            }
            Ok(())
        })?;
        engine.read_with(&self.acts[if convs { LAYERS } else { 0 }], 0, lay(1).len(), take)
    }
}

/// Output pixels of edge continuation the network runs on around an image (and that are cropped
/// from its output): its receptive radius, so that no output pixel's receptive field reaches the
/// zero padding of the convolutions. The bicubic front samples them with clamped taps, which
/// continues the edge as replicating the low-resolution image's edge pixels would, so the
/// upscaled interior is unchanged; the network then sees a flat continuation at the image border
/// instead of a step to black, and a flat frame stays flat up to its border.
pub const BORDER: usize = crate::net::model::RADIUS;

/// Most low-resolution floats the bicubic source crop of a rw x rh region holds at any factor
/// of at least 1: r output pixels read at most r + 1 source samples plus [`source_span`]'s 3
/// taps and 1 slack each side.
fn lr_floats(rw: usize, rh: usize) -> usize {
    (rw + 9) * (rh + 9)
}

/// Enhances `lr` by the model's scale on the GPU, tile by tile (see [`BORDER`]).
pub fn enhance(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane) -> Result<Plane> {
    enhance_to(engine, net, ws, lr, (lr.w * net.scale, lr.h * net.scale))
}

/// Enhances `lr` to an output of `out` = (w, h) pixels (any factors) on the GPU, tile by tile.
/// The tiles cover only the image itself: the [`BORDER`] is what their halos read, never an
/// output.
pub fn enhance_to(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane, out: impl Into<Resize>) -> Result<Plane> {
    tiled(engine, net, ws, lr, out.into(), BORDER, true)
}

/// The network as the paper states it (`--paper-exact`): bicubic, then the four convolutions
/// with their zero padding at the image's own edge, no [`BORDER`]; `net` should come from
/// [`GpuNet::without_flat`] (no flat-input correction either). Weights trained elsewhere give
/// the outputs their trainers saw.
pub fn enhance_exact_to(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane, out: impl Into<Resize>) -> Result<Plane> {
    tiled(engine, net, ws, lr, out.into(), 0, true)
}

/// [`enhance_exact_to`] on the CPU reference: the same pass as [`enhance_cpu_with`], with no
/// border and no correction.
pub fn enhance_cpu_exact_to(w: &Weights, lr: &Plane, out: impl Into<Resize>) -> Plane {
    cpu_pass(w, &FlatTable::zero(), lr, out.into(), 0)
}

/// The bicubic upscale alone on the GPU (`--method bicubic`), through the same tiles and
/// kernel as [`enhance`]; bicubic replicates edges itself, so no border is added.
pub fn upscale_bicubic(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane) -> Result<Plane> {
    upscale_bicubic_to(engine, net, ws, lr, (lr.w * net.scale, lr.h * net.scale))
}

/// [`upscale_bicubic`] to an output of `out` pixels.
pub fn upscale_bicubic_to(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane, out: impl Into<Resize>) -> Result<Plane> {
    tiled(engine, net, ws, lr, out.into(), 0, false)
}

/// The area downscale of `hr` to `out` = (w, h) pixels on the GPU (`kernels::area`): what
/// follows a native model's output where a run asks for a smaller factor
/// ([`crate::net::select::Strategy::Native`]). The CPU twin is [`Plane::area_to`].
pub fn downscale_area(engine: &Engine, hr: &Plane, (w, h): (usize, usize)) -> Result<Plane> {
    let src = engine.upload("area source", &hr.data)?;
    let dst = engine.storage("area output", (w * h * 4) as u64)?;
    engine.run("area downscale", |rec| area(rec, &src, (hr.w, hr.h), &dst, (w, h)))?;
    Ok(Plane::new(w, h, engine.read(&dst, 0, w * h)?))
}

/// The antialiased Lanczos downscale (`kernels::lanczos`, `lobes` lobes) of `hr` to `out` =
/// (w, h) pixels on the GPU: what follows a native model's output by default where a run asks
/// for a smaller factor. The CPU twin is [`Plane::lanczos_to`].
pub fn downscale_lanczos(engine: &Engine, hr: &Plane, (w, h): (usize, usize), lobes: u32) -> Result<Plane> {
    let src = engine.upload("lanczos source", &hr.data)?;
    let dst = engine.storage("lanczos output", (w * h * 4) as u64)?;
    engine.run("lanczos downscale", |rec| crate::kernels::lanczos::lanczos(rec, &src, (hr.w, hr.h), &dst, (w, h), lobes))?;
    Ok(Plane::new(w, h, engine.read(&dst, 0, w * h)?))
}

/// Runs the `out`-sized resize of `lr` with a border of `q` pixels each side in tiles shaped by
/// [`crate::net::tiling::shaped`]; returns the image without the border.
fn tiled(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane, out: Resize, q: usize, convs: bool) -> Result<Plane> {
    let keep = Rect { x: q, y: q, w: out.w, h: out.h };
    let mut img = Plane::zeros(keep.w, keep.h);
    for t in shaped(out.w + 2 * q, out.h + 2 * q, keep, |rw, rh| ws.fits(rw, rh)) {
        let (r, c) = (t.region, t.core);
        let lay = Layout::new(1, 1, r.h, r.w);
        let dst = (r.x as i64 - q as i64, r.y as i64 - q as i64);
        // The core's rows go straight from the mapped read-back into the output.
        ws.run_region(engine, net, lr, out, (r, dst), convs, |v| {
            for y in 0..c.h {
                let src = lay.index(0, c.y - r.y + y, c.x - r.x);
                let at = (c.y - keep.y + y) * keep.w + c.x - keep.x;
                img.data[at..at + c.w].copy_from_slice(&v[src..src + c.w]);
            }
        })?;
    }
    Ok(img)
}

/// The same network on the CPU reference (whole image, no tiling, the same [`BORDER`], the
/// same flat-input correction).
pub fn enhance_cpu(w: &Weights, lr: &Plane) -> Plane {
    enhance_cpu_to(w, lr, (lr.w * w.scale as usize, lr.h * w.scale as usize))
}

/// [`enhance_cpu`] to an output of `out` pixels.
pub fn enhance_cpu_to(w: &Weights, lr: &Plane, out: impl Into<Resize>) -> Plane {
    enhance_cpu_with(w, &FlatTable::of(w), lr, out)
}

/// [`enhance_cpu_to`] with `table` as the flat-input correction.
pub fn enhance_cpu_with(w: &Weights, table: &FlatTable, lr: &Plane, out: impl Into<Resize>) -> Plane {
    cpu_pass(w, table, lr, out.into(), BORDER)
}

/// The CPU pass of [`tiled`]: the `out`-sized resize of `lr` with a border of `q` pixels each
/// side, the network, the correction by `table`; the image without the border.
fn cpu_pass(w: &Weights, table: &FlatTable, lr: &Plane, out: Resize, q: usize) -> Plane {
    let (uw, uh) = (out.w + 2 * q, out.h + 2 * q);
    let up = crate::cpu::bicubic_region(&lr.data, 1, (lr.w, lr.h), out, (-(q as i64), -(q as i64)), (uw, uh));
    let mut y = forward_cpu(&w.params, up.clone(), 1, uh, uw).pop().unwrap_or_default();
    crate::cpu::flat_correct(&up, &table.values, table.lo, table.step, &mut y);
    Plane::new(uw, uh, y).crop(q, q, out.w, out.h)
}
