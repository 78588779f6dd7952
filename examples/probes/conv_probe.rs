//! conv_probe: times conv2d on arbitrary shapes (not only TEN's four layers), every variant the
//! engine can run, best of a few runs, to separate what a layer's shape costs from what its
//! kernel costs. `cargo run --release --example conv_probe -- 320x256 1:64:7 32:64:7 ...`
//! (CIN:COUT:K; batch 1). A lab tool: not part of `ten`.

use std::time::Instant;

use ten::kernels::conv2d::{conv2d_variant, Variant};
use ten::kernels::conv2d_pack::conv2d_pack;
use ten::model::LayerSlot;
use ten::op::{Conv2dShape, Filter};
use ten::tensor::{GpuTensor, Layout};
use ten::{AdapterChoice, Engine};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (size, shapes) = args.split_first().ok_or("usage: conv_probe WxH CIN:COUT:K ...")?;
    let (w, h) = size.split_once('x').ok_or("size: WxH")?;
    let (w, h): (usize, usize) = (w.parse()?, h.parse()?);
    let e = Engine::new(&AdapterChoice::default(), ten::kernels::all())?;
    println!("{}\n{w}x{h}, best of 5 runs", e.describe());
    println!("{:<20} {:>6} {:>10} {:>10}", "shape", "var", "ms", "GFLOP/s");
    for s in shapes {
        let v: Vec<usize> = s.split(':').map(|t| t.parse()).collect::<Result<_, _>>()?;
        let [cin, cout, k] = v[..] else { return Err(format!("shape {s}: CIN:COUT:K").into()) };
        let slot = LayerSlot { f: Filter::new(cin, cout, k), offset: 0 };
        let params = e.upload("params", &(0..slot.f.len()).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect::<Vec<_>>())?;
        let packed = e.storage("packed", (slot.f.packed_len() * 16) as u64)?;
        let (xl, yl) = (Layout::new(1, cin, h, w), Layout::new(1, cout, h, w));
        let x = GpuTensor {
            buffer: e.upload("x", &xl.pad(&(0..cin * h * w).map(|i| (i % 251) as f32 / 251.0).collect::<Vec<_>>()))?,
            layout: xl,
        };
        let y = GpuTensor { buffer: e.storage("y", yl.bytes())?, layout: yl };
        e.run("pack", |rec| conv2d_pack(rec, &params, slot, false, &packed))?;
        for var in Variant::candidates(&e, cout) {
            let mut best = f64::MAX;
            for _ in 0..6 {
                let t = Instant::now();
                e.run("conv", |rec| conv2d_variant(rec, &x, &packed, k, true, &y, var))?;
                best = best.min(t.elapsed().as_secs_f64());
            }
            let gf = Conv2dShape::new(1, h, w, slot.f).flops() / best / 1e9;
            println!("{s:<20} {:>6} {:>10.2} {gf:>10.1}", var.name(), best * 1e3);
        }
    }
    Ok(())
}
