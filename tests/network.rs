//! The whole TEN forward on the GPU against the CPU reference, tiling against the untiled
//! result, and the identity initialisation against plain bicubic.

mod common;

use common::{assert_close, engine, rand_vec};
use ten::network::{enhance, enhance_cpu, GpuNet, Workspace};
use ten::tiling::shaped;
use ten::{Plane, Weights};

fn lowres(seed: u64, w: usize, h: usize) -> Plane {
    Plane::new(w, h, rand_vec(seed, w * h, 0.0, 1.0))
}

/// Four layers of f32 sums (up to 1600 terms each) against f64: 2e-4 absolute on outputs of O(1).
const NET_TOL: f32 = 2e-4;

#[test]
fn ten_forward_matches_cpu_x2_and_x3() {
    let e = engine();
    for (s, w, h, seed) in [(2u32, 13usize, 7usize, 1u64), (3, 9, 11, 2)] {
        let weights = Weights::he_init(s, seed);
        let lr = lowres(seed + 10, w, h);
        let net = GpuNet::new(e, &weights).unwrap();
        let ws = Workspace::new(e, 64).unwrap();
        let gpu = enhance(e, &net, &ws, &lr).unwrap();
        let cpu = enhance_cpu(&weights, &lr);
        assert_eq!((gpu.w, gpu.h), (w * s as usize, h * s as usize));
        assert_close(&format!("TEN forward x{s} {w}x{h}"), &cpu.data, &gpu.data, NET_TOL, 1e-4);
    }
}

#[test]
fn tiled_forward_equals_untiled() {
    let e = engine();
    let weights = Weights::he_init(2, 5);
    let lr = lowres(6, 37, 23);
    let net = GpuNet::new(e, &weights).unwrap();
    let big = Workspace::new(e, 80).unwrap();
    let small = Workspace::new(e, 27).unwrap();
    // The 74x46 output (90x62 with its border) in tiles of at most a 27x27 region's memory:
    // more than a dozen, every kind of edge.
    let keep = ten::tensor::Rect { x: 8, y: 8, w: 74, h: 46 };
    assert!(shaped(90, 62, keep, |w, h| small.fits(w, h)).len() > 12);
    let whole = enhance(e, &net, &big, &lr).unwrap();
    let tiled = enhance(e, &net, &small, &lr).unwrap();
    // Same arithmetic on the same pixels: the only difference allowed is none at all... except
    // that register blocks start at other x offsets, which does not change per-pixel sums.
    assert_close("tiled vs untiled", &whole.data, &tiled.data, 1e-6, 0.0);
}

#[test]
fn identity_init_starts_at_bicubic() {
    let w = Weights::identity_init(2, 3);
    let lr = lowres(7, 11, 9);
    let out = enhance_cpu(&w, &lr);
    let bic = lr.upscale(2);
    // Only C4's other inputs (scaled by 0.01) add to the identity path.
    assert_close("identity init vs bicubic", &bic.data, &out.data, 0.05, 0.0);
    let mse: f64 = bic.data.iter().zip(&out.data).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>() / bic.data.len() as f64;
    assert!(mse < 1e-4, "identity init MSE vs bicubic {mse}");
}

/// `--method bicubic` on the GPU: the bicubic kernel alone through the same tiles (a workspace
/// small enough to tile a 37x23 x3 output) equals the CPU bicubic.
#[test]
fn upscale_bicubic_matches_cpu_bicubic_through_tiles() {
    let e = engine();
    for (s, w, h) in [(2usize, 37usize, 23usize), (3, 37, 23), (4, 5, 3)] {
        let weights = Weights::he_init(s as u32, 3);
        let lr = lowres(40 + s as u64, w, h);
        let net = GpuNet::new(e, &weights).unwrap();
        let ws = Workspace::new(e, 48).unwrap();
        let gpu = ten::network::upscale_bicubic(e, &net, &ws, &lr).unwrap();
        let cpu = lr.upscale(s);
        assert_eq!((gpu.w, gpu.h), (cpu.w, cpu.h));
        assert_close(&format!("bicubic method x{s} {w}x{h}"), &cpu.data, &gpu.data, 1e-5, 1e-5);
    }
}
