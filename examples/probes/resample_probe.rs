//! Which resample follows a native model's output (`net::select::Strategy::Native`): on a
//! folder of images, degraded as `ten eval` does (antialiased bicubic, `degrade_by`), the
//! native model of ceil(f) runs on the GPU, and its output is brought to the asked size by each
//! candidate on the CPU: the area downscale (`Plane::area_to`, what ships), bicubic sampled at
//! the output's pixels (`Plane::resize`, OpenCV's INTER_CUBIC, no antialiasing), and the
//! antialiased windowed filters with their support widened by the shrink (Pillow's way):
//! Catmull-Rom cubic, Lanczos-2 and Lanczos-3. Prints the mean PSNR gain over bicubic per
//! factor and filter (dB, border ceil(f), as `ten eval`).
//!   cargo run --release --example resample_probe -- DIR [FACTORS]   (default 1.25,1.5,2.5,3.5)
use ten::degrade::{degrade_by, Degrade};
use ten::metrics::psnr;
use ten::model::Weights;
use ten::plane::Plane;
use ten::runner::Runner;
use ten::{Factor, Target};

/// One axis of an antialiased separable resample: for each output index, (first source index,
/// normalised weights), the kernel `k` of support `a` widened by 1 / scale.
fn taps(src: usize, dst: usize, a: f64, k: &dyn Fn(f64) -> f64) -> Vec<(usize, Vec<f64>)> {
    let scale = dst as f64 / src as f64;
    let wide = (1.0 / scale).max(1.0);
    (0..dst)
        .map(|o| {
            let c = (o as f64 + 0.5) / scale - 0.5;
            let lo = (c - a * wide).floor().max(0.0) as usize;
            let hi = ((c + a * wide).ceil() as usize).min(src - 1);
            let w: Vec<f64> = (lo..=hi).map(|i| k((i as f64 - c) / wide)).collect();
            let s: f64 = w.iter().sum();
            (lo, w.iter().map(|v| v / s).collect())
        })
        .collect()
}

fn windowed(p: &Plane, ow: usize, oh: usize, a: f64, k: &dyn Fn(f64) -> f64) -> Plane {
    let (tx, ty) = (taps(p.w, ow, a, k), taps(p.h, oh, a, k));
    let mut mid = vec![0f64; ow * p.h];
    for y in 0..p.h {
        for (x, (lo, w)) in tx.iter().enumerate() {
            mid[y * ow + x] = w.iter().enumerate().map(|(j, w)| w * f64::from(p.data[y * p.w + lo + j])).sum();
        }
    }
    let mut out = vec![0f32; ow * oh];
    for (y, (lo, w)) in ty.iter().enumerate() {
        for x in 0..ow {
            out[y * ow + x] = w.iter().enumerate().map(|(j, w)| w * mid[(lo + j) * ow + x]).sum::<f64>() as f32;
        }
    }
    Plane::new(ow, oh, out)
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
    }
}

fn cubic(x: f64) -> f64 {
    let (x, a) = (x.abs(), -0.5);
    if x < 1.0 {
        ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
    } else if x < 2.0 {
        ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a
    } else {
        0.0
    }
}

fn main() -> ten::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().expect("usage: resample_probe DIR [FACTORS]");
    let factors = args.next().unwrap_or_else(|| "1.25,1.5,2.5,3.5".into());
    let mut files = ten::imageio::image_files(std::path::Path::new(&dir))?;
    files.sort();
    let engine = || ten::engine::Engine::new(&Default::default(), ten::kernels::all());
    let names = ["area", "bicubic (no antialiasing)", "cubic, antialiased", "lanczos-2, antialiased", "lanczos-3, antialiased"];
    println!("| factor | {} |", names.join(" | "));
    println!("|---{}|", "|---".repeat(names.len()));
    for f in factors.split(',') {
        let factor: Factor = f.parse().map_err(ten::Error::Usage)?;
        let n = (factor.value().ceil() as u32).max(2);
        let w = Weights::shipped(n).expect("the per-scale model is shipped")?;
        let runner = Runner::on(Box::new(engine()?), w, 256 << 20)?.with_target(Target::Factor(Factor::int(n as usize)));
        let border = factor.value().ceil() as usize;
        let mut sums = [0.0f64; 5];
        for file in &files {
            let (gt, low) = degrade_by(&ten::imageio::load_luma(file)?, factor, Degrade::Bicubic);
            let hr = runner.enhance(&low)?;
            let base = psnr(&low.resize(gt.w, gt.h), &gt, border);
            let (ow, oh) = (gt.w, gt.h);
            let outs = [
                hr.area_to(ow, oh),
                hr.resize(ow, oh),
                windowed(&hr, ow, oh, 2.0, &cubic),
                windowed(&hr, ow, oh, 2.0, &|x| if x.abs() < 2.0 { sinc(x) * sinc(x / 2.0) } else { 0.0 }),
                windowed(&hr, ow, oh, 3.0, &|x| if x.abs() < 3.0 { sinc(x) * sinc(x / 3.0) } else { 0.0 }),
            ];
            for (s, o) in sums.iter_mut().zip(&outs) {
                *s += psnr(o, &gt, border) - base;
            }
        }
        let cells: Vec<String> = sums.iter().map(|s| format!("{:+.3}", s / files.len() as f64)).collect();
        println!("| {f} (x{n} model) | {} |", cells.join(" | "));
    }
    Ok(())
}
