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
    // Direct kernels: their per-pixel sums do not depend on where a tile starts (Winograd's
    // do, by rounding: tests/conv.rs holds it to the whole image within 1e-4).
    let net = GpuNet::new(e, &weights).unwrap().with_conv(ten::ConvChoice::Direct);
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

/// Any output size: x2.5, 8/3 and a non-square resize (independent x and y factors) on the GPU
/// against the CPU reference, each the size asked for.
#[test]
fn ten_forward_matches_cpu_at_any_factor() {
    use ten::network::{enhance_cpu_to, enhance_to};
    let e = engine();
    for (w, h, ow, oh, seed) in [(13usize, 7usize, 33usize, 18usize, 3u64), (9, 6, 24, 16, 4), (10, 8, 27, 13, 5), (11, 9, 17, 14, 6)] {
        let weights = Weights::he_init(2, seed);
        let lr = lowres(seed + 20, w, h);
        let net = GpuNet::new(e, &weights).unwrap();
        let ws = Workspace::new(e, 64).unwrap();
        let gpu = enhance_to(e, &net, &ws, &lr, (ow, oh)).unwrap();
        let cpu = enhance_cpu_to(&weights, &lr, (ow, oh));
        assert_eq!((gpu.w, gpu.h, cpu.w, cpu.h), (ow, oh, ow, oh));
        assert_close(&format!("TEN forward {w}x{h} -> {ow}x{oh}"), &cpu.data, &gpu.data, NET_TOL, 1e-4);
    }
}

/// The runner's targets: a factor rounds each side, a size is exact, a width or a height keeps
/// the aspect; a target past x8 (or below x1) is refused with the sizes named.
#[test]
fn runner_targets_give_the_sizes_asked_for() {
    use ten::{Factor, Target};
    let lr = lowres(30, 10, 7);
    let r = ten::Runner::cpu(Weights::he_init(2, 1), None);
    for (t, want) in [
        (Target::Factor("2.5".parse::<Factor>().unwrap()), (25, 18)),
        (Target::Factor("8/3".parse::<Factor>().unwrap()), (27, 19)),
        (Target::Size(31, 12), (31, 12)),
        (Target::Width(15), (15, 11)),
        (Target::Height(21), (30, 21)),
    ] {
        let r = ten::Runner::cpu(Weights::he_init(2, 1), None).with_target(t);
        let out = r.upscale(&lr, ten::runner::Method::Ten).unwrap();
        assert_eq!((out.w, out.h), want, "{t}");
        let bic = r.upscale(&lr, ten::runner::Method::Bicubic).unwrap();
        assert_eq!((bic.w, bic.h), want, "{t} bicubic");
    }
    let err = r.with_target(Target::Size(90, 14)).upscale(&lr, ten::runner::Method::Ten).unwrap_err().to_string();
    assert!(err.contains("10x7 to 90x14"), "{err}");
}

/// `--paper-exact`: the GPU and CPU paths agree; against the default without its flat-input
/// correction, only the pixels within the receptive radius of the edge differ (the zero padding
/// they see instead of the border).
#[test]
fn paper_exact_runs_on_zero_padding_on_gpu_and_cpu_alike() {
    use ten::network::{enhance_cpu_exact_to, enhance_exact_to, enhance_to};
    let e = engine();
    let weights = Weights::shipped(2).unwrap().unwrap();
    let lr = lowres(40, 19, 13);
    // Direct kernels, so that the two passes' interiors agree to rounding.
    let net = GpuNet::new(e, &weights).unwrap().without_flat(e).unwrap().with_conv(ten::ConvChoice::Direct);
    let ws = Workspace::new(e, 24).unwrap();
    let gpu = enhance_exact_to(e, &net, &ws, &lr, (47, 33)).unwrap();
    let cpu = enhance_cpu_exact_to(&weights, &lr, (47, 33));
    assert_close("paper-exact TEN 19x13 -> 47x33", &cpu.data, &gpu.data, NET_TOL, 1e-4);
    let unflat = GpuNet::with_table(e, &weights, &ten::flat::FlatTable::zero()).unwrap().with_conv(ten::ConvChoice::Direct);
    let default = enhance_to(e, &unflat, &ws, &lr, (47, 33)).unwrap();
    let diff = |x: usize, y: usize| (default.data[y * 47 + x] - gpu.data[y * 47 + x]).abs();
    let edge = (0..47).map(|x| diff(x, 0)).fold(0.0f32, f32::max);
    let r = ten::model::RADIUS;
    let inner = (r..47 - r).flat_map(|x| (r..33 - r).map(move |y| (x, y))).map(|(x, y)| diff(x, y)).fold(0.0f32, f32::max);
    assert!(edge > 1e-3 && inner < 1e-6, "edge difference {edge}, interior {inner}");
}
