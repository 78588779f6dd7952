//! The TEN forward pass on the GPU: weights uploaded and packed once (`GpuNet`), a workspace
//! sized once for the largest tile and reused for every tile and frame, and the tiled
//! `enhance` of a low-resolution plane (bicubic + C1..C4 in one submission per tile).

use crate::engine::Engine;
use crate::error::{Error, Result};
use crate::kernels::bicubic::{bicubic, source_crop, Rect};
use crate::kernels::conv2d::conv2d;
use crate::kernels::conv2d_pack::{conv2d_pack, packed_len};
use crate::model::{slots, Weights, TEN};
use crate::plane::Plane;
use crate::tensor::{GpuTensor, Layout};
use crate::tiling::{max_region, plan, MIN_REGION};

/// Model weights resident on the device, packed for conv2d.
pub struct GpuNet {
    pub scale: usize,
    pub params: wgpu::Buffer,
    pub packed: Vec<wgpu::Buffer>,
}

impl GpuNet {
    pub fn new(engine: &Engine, w: &Weights) -> Result<GpuNet> {
        let params = engine.upload("params", &w.params)?;
        let packed =
            TEN.iter().map(|l| engine.storage("packed", (packed_len(l.cin, l.cout, l.k) * 16) as u64)).collect::<Result<Vec<_>>>()?;
        Self::repack(engine, &params, &packed)?;
        Ok(GpuNet { scale: w.scale as usize, params, packed })
    }

    /// Re-packs after the flat parameters changed (training).
    pub fn repack(engine: &Engine, params: &wgpu::Buffer, packed: &[wgpu::Buffer]) -> Result<()> {
        engine.run("packing weights", |enc| {
            for (s, p) in slots().iter().zip(packed) {
                conv2d_pack(engine, enc, params, *s, false, p)?;
            }
            Ok(())
        })
    }
}

/// Device buffers for one tile of up to `region` x `region` output pixels.
pub struct Workspace {
    pub region: usize,
    lr: wgpu::Buffer,
    acts: Vec<wgpu::Buffer>,
}

impl Workspace {
    /// `region`: side of the largest tile region; `scale`: the model's scale.
    pub fn new(engine: &Engine, region: usize, scale: usize) -> Result<Workspace> {
        let chans = [1usize, 64, 32, 32, 1];
        let acts =
            chans.iter().map(|&c| engine.storage("activation", Layout::new(1, c, region, region).bytes())).collect::<Result<Vec<_>>>()?;
        // A region of r output pixels reads source taps floor((d+0.5)/s-0.5)-1 ..= +2 over its
        // span: at most ceil(r/s) + 4 per side (found by tests/tiling.rs; r/s + 4 was short).
        let lr_side = region.div_ceil(scale) + 5;
        let lr = engine.storage("lowres", (lr_side * lr_side * 4) as u64)?;
        Ok(Workspace { region, lr, acts })
    }

    /// The largest workspace within `budget` bytes and the adapter's binding limit; an error
    /// (not a crawl through thousands of halo-dominated tiles) when not even a
    /// [`MIN_REGION`]-pixel tile fits.
    pub fn for_budget(engine: &Engine, budget: u64, scale: usize) -> Result<Workspace> {
        let r = max_region(budget, engine.max_binding());
        if r < MIN_REGION {
            let need = (crate::tiling::workspace_floats(MIN_REGION) as u64 * 4).div_ceil(1 << 20);
            let halo = crate::model::RADIUS;
            return Err(Error::Memory(format!(
                "a memory budget of {} MiB cannot hold a {MIN_REGION}x{MIN_REGION}-pixel tile (the smallest useful one: {} px plus the network's {halo}-px halo each side), which needs {need} MiB; raise --memory-budget",
                budget >> 20,
                MIN_REGION - 2 * halo
            )));
        }
        Self::new(engine, r, scale)
    }

    /// The five activation tensors (input, C1..C3 outputs, output) viewing the shared buffers
    /// with the layout of a w x h tile.
    pub fn tensors(&self, w: usize, h: usize) -> Vec<GpuTensor> {
        [1usize, 64, 32, 32, 1]
            .iter()
            .zip(&self.acts)
            .map(|(&c, b)| GpuTensor { buffer: b.clone(), layout: Layout::new(1, c, h, w) })
            .collect()
    }

    pub fn lowres(&self) -> &wgpu::Buffer {
        &self.lr
    }

    /// Runs bicubic + the network on `region` (output coordinates) of the image upscaled from
    /// `lr`; returns the region's output, row-major.
    pub fn forward_region(&self, engine: &Engine, net: &GpuNet, lr: &Plane, region: Rect) -> Result<Vec<f32>> {
        self.run_region(engine, net, lr, region, true)
    }

    /// `forward_region`, or with `convs` false the bicubic kernel alone (its output read back).
    fn run_region(&self, engine: &Engine, net: &GpuNet, lr: &Plane, region: Rect, convs: bool) -> Result<Vec<f32>> {
        let s = net.scale;
        if region.w > self.region || region.h > self.region {
            return Err(Error::Shape(format!("tile {region:?} larger than the workspace ({})", self.region)));
        }
        let crop = source_crop(region, s, lr.w, lr.h);
        let data = lr.crop(crop.x, crop.y, crop.w, crop.h).data;
        if (data.len() * 4) as u64 > self.lr.size() {
            return Err(Error::Shape(format!("crop {crop:?} larger than the workspace")));
        }
        engine.write(&self.lr, 0, &data);
        let lay = |c: usize| Layout::new(1, c, region.h, region.w);
        let t = self.tensors(region.w, region.h);
        engine.run("forward pass", |enc| {
            // The borders of every conv input must be zero for this tile's layout: clear, then
            // write interiors only. Only the bytes this tile's layout spans (clearing whole
            // workspace buffers made every tile of a small or strip-shaped image cost a
            // full-size tile), only the conv inputs (the output's border is never read), and
            // for bicubic alone only its own output.
            let inputs = if convs { 4 } else { 1 };
            for (b, &c) in self.acts.iter().zip(&[1usize, 64, 32, 32]).take(inputs) {
                enc.clear_buffer(b, 0, Some(lay(c).bytes().min(b.size())));
            }
            bicubic(engine, enc, &self.lr, lr.w, lr.h, crop, s, region.x, region.y, &t[0])?;
            if convs {
                for (i, l) in TEN.iter().enumerate() {
                    conv2d(engine, enc, &t[i], &net.packed[i], l.k, l.relu, &t[i + 1])?;
                }
            }
            Ok(())
        })?;
        let out = engine.read(&self.acts[if convs { 4 } else { 0 }], 0, lay(1).len())?;
        Ok(lay(1).unpad(&out))
    }
}

/// Low-resolution pixels of edge replication added around an image before the network runs
/// (and the s-times-larger band cropped from its output): ceil(RADIUS / s), so that no output
/// pixel's receptive field reaches the zero padding of the convolutions. Bicubic already
/// replicates edges, so the upscaled interior is unchanged; the network then sees a flat
/// continuation at the image border instead of a step to black, and a flat frame stays flat
/// up to its border.
pub fn border(s: usize) -> usize {
    crate::model::RADIUS.div_ceil(s.max(1))
}

/// Enhances `lr` by the model's scale on the GPU, tile by tile (see [`border`]).
pub fn enhance(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane) -> Result<Plane> {
    let p = border(net.scale);
    let out = enhance_padded(engine, net, ws, &lr.pad_edges(p))?;
    let q = p * net.scale;
    Ok(out.crop(q, q, out.w - 2 * q, out.h - 2 * q))
}

/// The bicubic upscale alone on the GPU (`--method bicubic`), through the same tiles and
/// kernel as [`enhance`]; bicubic replicates edges itself, so no border is added.
pub fn upscale_bicubic(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane) -> Result<Plane> {
    tiled(engine, net, ws, lr, false)
}

fn enhance_padded(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane) -> Result<Plane> {
    tiled(engine, net, ws, lr, true)
}

fn tiled(engine: &Engine, net: &GpuNet, ws: &Workspace, lr: &Plane, convs: bool) -> Result<Plane> {
    let s = net.scale;
    let (w, h) = (lr.w * s, lr.h * s);
    let core = ws.region.saturating_sub(2 * crate::model::RADIUS).max(1);
    let mut out = Plane::zeros(w, h);
    for t in plan(w, h, core) {
        let r = t.region;
        let v = ws.run_region(engine, net, lr, r, convs)?;
        for y in 0..t.core.h {
            let sy = t.core.y + y - r.y;
            let sx = t.core.x - r.x;
            let dst = (t.core.y + y) * w + t.core.x;
            out.data[dst..dst + t.core.w].copy_from_slice(&v[sy * r.w + sx..sy * r.w + sx + t.core.w]);
        }
    }
    Ok(out)
}

/// The same network on the CPU reference (whole image, no tiling, the same [`border`]).
pub fn enhance_cpu(w: &Weights, lr: &Plane) -> Plane {
    let s = w.scale as usize;
    let p = border(s);
    let up = lr.pad_edges(p).upscale(s);
    let mut x = up.data;
    for (i, l) in TEN.iter().enumerate() {
        let (wt, b) = w.layer(i);
        x = crate::cpu::conv2d(&x, wt, b, crate::cpu::ConvShape { n: 1, cin: l.cin, cout: l.cout, h: up.h, w: up.w, k: l.k }, l.relu);
    }
    let q = p * s;
    Plane::new(up.w, up.h, x).crop(q, q, up.w - 2 * q, up.h - 2 * q)
}
