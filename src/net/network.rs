//! The TEN forward pass on the GPU: weights uploaded and packed once (`GpuNet`), a workspace
//! sized once for the largest tile and reused for every tile and frame, and the tiled
//! `enhance` of a low-resolution plane (bicubic + C1..C4 in one submission per tile).

use crate::engine::tensor::{GpuTensor, Layout, Rect};
use crate::engine::{Engine, Recorder};
use crate::error::{Error, Result};
use crate::image::plane::Plane;
use crate::kernels::bicubic::{bicubic, source_crop};
use crate::kernels::conv2d::conv2d;
use crate::kernels::conv2d_pack::conv2d_pack;
use crate::kernels::flat_correct::{flat_correct, TableShape};
use crate::kernels::op::{BicubicShape, Conv2dShape};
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

/// Records layer `i` of the forward pass: `acts[i]` -> `acts[i + 1]`.
pub fn forward_layer(rec: &mut Recorder, packed: &[wgpu::Buffer], acts: &[GpuTensor], i: usize) -> Result<()> {
    let (l, x, y, p) = match (TEN.get(i), acts.get(i), acts.get(i + 1), packed.get(i)) {
        (Some(l), Some(x), Some(y), Some(p)) => (l, x, y, p),
        _ => return Err(Error::Shape(format!("forward: no layer {i} among {} activations", acts.len()))),
    };
    conv2d(rec, x, p, l.f.k, l.relu, y)
}

/// Records the whole forward pass, `acts[0]` -> `acts[LAYERS]`, keeping every activation (the
/// training step reads them back through its backward pass). The one GPU forward pass: tiles
/// and training steps both record it.
pub fn forward(rec: &mut Recorder, packed: &[wgpu::Buffer], acts: &[GpuTensor]) -> Result<()> {
    (0..LAYERS).try_for_each(|i| forward_layer(rec, packed, acts, i))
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
        Ok(GpuNet { scale: w.scale as usize, params, packed, flat, flat_shape })
    }
}

/// Device buffers for one tile of up to `region` x `region` output pixels, or any other
/// shape that needs no more memory ([`Workspace::fits`]: a wide strip of a wide image).
pub struct Workspace {
    pub region: usize,
    scale: usize,
    lr: wgpu::Buffer,
    acts: Vec<wgpu::Buffer>,
}

impl Workspace {
    /// `region`: side of the largest tile region; `scale`: the model's scale.
    pub fn new(engine: &Engine, region: usize, scale: usize) -> Result<Workspace> {
        let acts = activations(engine, |c| Layout::new(1, c, region, region))?.into_iter().map(|t| t.buffer).collect();
        // A region of r output pixels reads source taps floor((d+0.5)/s-0.5)-1 ..= +2 over its
        // span: at most ceil(r/s) + 4 per side (found by tests/tiling.rs; r/s + 4 was short).
        // Twice the square's crop, so that strip-shaped regions of the same area fit too.
        let lr = engine.storage("lowres", (2 * lr_floats(region, region, scale) * 4) as u64)?;
        Ok(Workspace { region, scale, lr, acts })
    }

    /// Whether a tile region of rw x rh output pixels fits: every activation plane no larger
    /// than the square region's, and its low-resolution crop within the crop buffer.
    pub fn fits(&self, rw: usize, rh: usize) -> bool {
        let plane = |w: usize, h: usize| Layout::new(1, 1, h, w).plane();
        plane(rw, rh) <= plane(self.region, self.region) && (lr_floats(rw, rh, self.scale) * 4) as u64 <= self.lr.size()
    }

    /// The largest workspace within `budget` bytes and the adapter's binding limit; an error
    /// (not a crawl through thousands of halo-dominated tiles) when not even a
    /// [`MIN_REGION`]-pixel tile fits.
    pub fn for_budget(engine: &Engine, budget: u64, scale: usize) -> Result<Workspace> {
        let r = max_region(budget, engine.max_binding());
        if r < MIN_REGION {
            let need = (crate::net::tiling::workspace_floats(MIN_REGION) as u64 * 4).div_ceil(1 << 20);
            let halo = crate::net::model::RADIUS;
            return Err(Error::Memory(format!(
                "a memory budget of {} MiB cannot hold a {MIN_REGION}x{MIN_REGION}-pixel tile (the smallest useful one: {} px plus the network's {halo}-px halo each side), which needs {need} MiB; raise --memory-budget",
                budget >> 20,
                MIN_REGION - 2 * halo
            )));
        }
        Self::new(engine, r, scale)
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
    /// `lr`; returns the region's output, row-major.
    pub fn forward_region(&self, engine: &Engine, net: &GpuNet, lr: &Plane, region: Rect) -> Result<Vec<f32>> {
        let lay = Layout::new(1, 1, region.h, region.w);
        self.run_region(engine, net, lr, region, true, |v| lay.unpad(v))
    }

    /// `forward_region`, or with `convs` false the bicubic kernel alone; lends the output (one
    /// plane, padded [`Layout`]) to `take` while it is mapped.
    fn run_region<T>(
        &self,
        engine: &Engine,
        net: &GpuNet,
        lr: &Plane,
        region: Rect,
        convs: bool,
        take: impl FnOnce(&[f32]) -> T,
    ) -> Result<T> {
        let s = net.scale;
        if !self.fits(region.w, region.h) {
            return Err(Error::Shape(format!("tile {region:?} larger than the workspace ({0}x{0})", self.region)));
        }
        let crop = source_crop(region, s, lr.w, lr.h);
        if (crop.w * crop.h * 4) as u64 > self.lr.size() {
            return Err(Error::Shape(format!("crop {crop:?} larger than the workspace")));
        }
        // The whole plane (one tile per frame) goes up as it is, without a cropped copy.
        if (crop.w, crop.h) == (lr.w, lr.h) {
            engine.write(&self.lr, 0, &lr.data);
        } else {
            engine.write(&self.lr, 0, &lr.crop(crop.x, crop.y, crop.w, crop.h).data);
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
            let shape = BicubicShape { src_w: lr.w, src_h: lr.h, crop, scale: s, dst: (region.x, region.y) };
            bicubic(rec, &self.lr, &shape, &t[0])?;
            if convs {
                forward(rec, &net.packed, &t)?;
                flat_correct(rec, &t[0], &net.flat, net.flat_shape, &t[LAYERS])?;
            }
            Ok(())
        })?;
        engine.read_with(&self.acts[if convs { LAYERS } else { 0 }], 0, lay(1).len(), take)
    }
}

/// Low-resolution pixels of edge replication added around an image before the network runs
/// (and the s-times-larger band cropped from its output): ceil(RADIUS / s), so that no output
/// pixel's receptive field reaches the zero padding of the convolutions. Bicubic already
/// replicates edges, so the upscaled interior is unchanged; the network then sees a flat
/// continuation at the image border instead of a step to black, and a flat frame stays flat
/// up to its border.
pub fn border(s: usize) -> usize {
    crate::net::model::RADIUS.div_ceil(s.max(1))
}

/// Most low-resolution floats the bicubic source crop of a rw x rh region holds: a region of r
/// output pixels reads source taps floor((d+0.5)/s-0.5)-1 ..= +2 over its span, at most
/// ceil(r/s) + 4 per side (found by tests/tiling.rs; r/s + 4 was short).
fn lr_floats(rw: usize, rh: usize, s: usize) -> usize {
    (rw.div_ceil(s) + 5) * (rh.div_ceil(s) + 5)
}

/// Enhances `lr` by the model's scale on the GPU, tile by tile (see [`border`]). The tiles
/// cover only the image itself: the border is what their halos read, never an output.
pub fn enhance(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane) -> Result<Plane> {
    let (p, s) = (border(net.scale), net.scale);
    let keep = Rect { x: p * s, y: p * s, w: lr.w * s, h: lr.h * s };
    tiled(engine, net, ws, &lr.pad_edges(p), keep, true)
}

/// The bicubic upscale alone on the GPU (`--method bicubic`), through the same tiles and
/// kernel as [`enhance`]; bicubic replicates edges itself, so no border is added.
pub fn upscale_bicubic(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane) -> Result<Plane> {
    let s = net.scale;
    tiled(engine, net, ws, lr, Rect { x: 0, y: 0, w: lr.w * s, h: lr.h * s }, false)
}

/// Runs `keep` (a rectangle of the image upscaled from `lr`) in tiles shaped by
/// [`crate::net::tiling::shaped`]; returns that rectangle.
fn tiled(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane, keep: Rect, convs: bool) -> Result<Plane> {
    let s = net.scale;
    let (w, h) = (lr.w * s, lr.h * s);
    let mut out = Plane::zeros(keep.w, keep.h);
    for t in shaped(w, h, keep, |rw, rh| ws.fits(rw, rh)) {
        let (r, c) = (t.region, t.core);
        let lay = Layout::new(1, 1, r.h, r.w);
        // The core's rows go straight from the mapped read-back into the output.
        ws.run_region(engine, net, lr, r, convs, |v| {
            for y in 0..c.h {
                let src = lay.index(0, c.y - r.y + y, c.x - r.x);
                let dst = (c.y - keep.y + y) * keep.w + c.x - keep.x;
                out.data[dst..dst + c.w].copy_from_slice(&v[src..src + c.w]);
            }
        })?;
    }
    Ok(out)
}

/// The same network on the CPU reference (whole image, no tiling, the same [`border`], the
/// same flat-input correction).
pub fn enhance_cpu(w: &Weights, lr: &Plane) -> Plane {
    enhance_cpu_with(w, &FlatTable::of(w), lr)
}

/// [`enhance_cpu`] with `table` as the flat-input correction.
pub fn enhance_cpu_with(w: &Weights, table: &FlatTable, lr: &Plane) -> Plane {
    let s = w.scale as usize;
    let p = border(s);
    let up = lr.pad_edges(p).upscale(s);
    let (uw, uh) = (up.w, up.h);
    let mut out = forward_cpu(&w.params, up.data.clone(), 1, uh, uw).pop().unwrap_or_default();
    crate::cpu::flat_correct(&up.data, &table.values, table.lo, table.step, &mut out);
    let q = p * s;
    Plane::new(uw, uh, out).crop(q, q, uw - 2 * q, uh - 2 * q)
}
