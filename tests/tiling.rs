//! Property tests of the tiling logic: for random image sizes and tile cores, the cores partition
//! the output exactly, every region is its core plus the 7-pixel halo clipped to the image, and
//! the bicubic source crop of a region holds every tap it needs; on the GPU, the tiled forward
//! equals the untiled one for random sizes and scales.

mod common;

use proptest::prelude::*;
use ten::kernels::bicubic::source_crop;
use ten::model::RADIUS;
use ten::network::{enhance, GpuNet, Workspace};
use ten::tensor::Rect;
use ten::tiling::{plan, shaped, MAX_SIDE};
use ten::{Plane, Weights};

proptest! {
    #![proptest_config(ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]
    #[test]
    fn tiles_partition_the_output(w in 1usize..300, h in 1usize..300, core in 1usize..80) {
        let tiles = plan(w, h, core);
        let mut cover = vec![0u8; w * h];
        for t in &tiles {
            let (c, r) = (t.core, t.region);
            prop_assert!(c.w >= 1 && c.h >= 1 && c.w <= core && c.h <= core);
            prop_assert_eq!(r.x, c.x.saturating_sub(RADIUS));
            prop_assert_eq!(r.y, c.y.saturating_sub(RADIUS));
            prop_assert_eq!(r.x + r.w, (c.x + c.w + RADIUS).min(w));
            prop_assert_eq!(r.y + r.h, (c.y + c.h + RADIUS).min(h));
            for y in c.y..c.y + c.h {
                for x in c.x..c.x + c.w {
                    cover[y * w + x] += 1;
                }
            }
        }
        prop_assert!(cover.iter().all(|&v| v == 1), "cores must cover every pixel exactly once");
    }

    #[test]
    fn shaped_tiles_partition_keep_and_fit(w in 1usize..400, h in 1usize..400, kx in 0usize..40, ky in 0usize..40, area in 225usize..20000) {
        let keep = Rect { x: kx.min(w - 1), y: ky.min(h - 1), w: w - kx.min(w - 1), h: h - ky.min(h - 1) };
        let fits = |rw: usize, rh: usize| rw * rh <= area.max(15 * 15);
        let tiles = shaped(w, h, keep, fits);
        let mut cover = vec![0u8; w * h];
        for t in &tiles {
            let (c, r) = (t.core, t.region);
            prop_assert!(fits(r.w, r.h), "region {:?} does not fit an area of {}", r, area);
            prop_assert_eq!(r.x, c.x.saturating_sub(RADIUS));
            prop_assert_eq!(r.y + r.h, (c.y + c.h + RADIUS).min(h));
            for y in c.y..c.y + c.h {
                for x in c.x..c.x + c.w {
                    cover[y * w + x] += 1;
                }
            }
        }
        for y in 0..h {
            for x in 0..w {
                let inside = x >= keep.x && y >= keep.y;
                prop_assert_eq!(cover[y * w + x], inside as u8, "pixel ({}, {}) of keep {:?} covered {} times", x, y, keep, cover[y * w + x]);
            }
        }
    }

    #[test]
    fn source_crop_holds_every_bicubic_tap(sw in 1usize..60, sh in 1usize..60, s in 2usize..5, x0 in 0usize..200, y0 in 0usize..200, rw in 1usize..50, rh in 1usize..50) {
        let (w, h) = (sw * s, sh * s);
        let r = Rect { x: x0 % w, y: y0 % h, w: rw.min(w - x0 % w), h: rh.min(h - y0 % h) };
        let c = source_crop(r, s, sw, sh);
        for d in r.x..r.x + r.w {
            let f = ((d as f64 + 0.5) / s as f64 - 0.5).floor() as i64;
            for j in -1..=2 {
                let t = (f + j).clamp(0, sw as i64 - 1) as usize;
                prop_assert!(t >= c.x && t < c.x + c.w, "x tap {} outside crop {:?}", t, c);
            }
        }
        for d in r.y..r.y + r.h {
            let f = ((d as f64 + 0.5) / s as f64 - 0.5).floor() as i64;
            for j in -1..=2 {
                let t = (f + j).clamp(0, sh as i64 - 1) as usize;
                prop_assert!(t >= c.y && t < c.y + c.h, "y tap {} outside crop {:?}", t, c);
            }
        }
    }
}

/// Pixels the network computes per output pixel, and tiles, for a `lw` x `lh` image at x2 in a
/// workspace of lavapipe's 711-px tiles (the default memory budget there).
fn work(lw: usize, lh: usize) -> (f64, usize) {
    let (s, q) = (2, ten::network::BORDER);
    let (w, h) = (lw * s + 2 * q, lh * s + 2 * q);
    let keep = Rect { x: q, y: q, w: lw * s, h: lh * s };
    let plane = |w: usize, h: usize| ten::tensor::Layout::new(1, 1, h, w).plane();
    let tiles = shaped(w, h, keep, |rw, rh| plane(rw, rh) <= plane(711, 711));
    let px: usize = tiles.iter().map(|t| t.region.w * t.region.h).sum();
    (px as f64 / (keep.w * keep.h) as f64, tiles.len())
}

/// Tiles follow the image's shape: a strip is one row of wide tiles, a column one column, and
/// what is left over the output pixels is the 7-px halo each output row or column needs (the
/// network's receptive radius), not tile seams. A 640x512 output runs as one tile.
#[test]
fn tiles_follow_the_shape_of_the_image() {
    let (frame, n) = work(320, 256);
    assert_eq!(n, 1, "a 640x512 output in {n} tiles");
    assert!(frame < 1.06, "640x512: {frame:.3} computed pixels per output pixel");
    for (lw, lh) in [(65536, 2), (2, 65536)] {
        let (ratio, n) = work(lw, lh);
        let halo = (4.0 + 2.0 * RADIUS as f64) / 4.0;
        assert!(n <= (2 * 65536 + 40usize).div_ceil(MAX_SIDE - 2 * RADIUS), "{lw}x{lh}: {n} tiles");
        assert!(ratio <= halo * 1.01, "{lw}x{lh}: {ratio:.3} computed pixels per output pixel, halo alone {halo:.3}");
    }
    let (ratio, n) = work(8192, 16);
    assert!(n <= 2 && ratio <= (32.0 + 14.0) / 32.0 * 1.01, "8192x16: {n} tiles, {ratio:.3} per output pixel");
}

#[test]
fn workspace_holds_the_largest_crop_of_its_region() {
    // Regression: a 9x8 source crop for a 19-px region at x4 overflowed the workspace.
    let e = common::engine();
    let weights = Weights::he_init(4, 1);
    let lr = Plane::new(9, 8, common::rand_vec(2, 72, 0.0, 1.0));
    let net = GpuNet::new(e, &weights).unwrap();
    for region in 16..40 {
        let ws = Workspace::new(e, region).unwrap();
        enhance(e, &net, &ws, &lr).unwrap_or_else(|err| panic!("region {region}: {err}"));
    }
}

proptest! {
    // Fixed seed: CI runs the same cases every time.
    #![proptest_config(ProptestConfig { cases: 6, rng_seed: proptest::test_runner::RngSeed::Fixed(20161009), ..ProptestConfig::default() })]
    #[test]
    fn tiled_equals_untiled_on_the_gpu(w in 3usize..40, h in 3usize..30, s in 2u32..5, region in 16usize..40, seed in 0u64..1000) {
        let e = common::engine();
        let weights = Weights::he_init(s, seed);
        let lr = Plane::new(w, h, common::rand_vec(seed + 1, w * h, 0.0, 1.0));
        // Direct kernels: exact whatever a tile's origin (Winograd's rounding depends on it:
        // tests/conv.rs).
        let net = GpuNet::new(e, &weights).unwrap().with_conv(ten::ConvChoice::Direct);
        // The reference holds the whole output and its border in one tile, or it is tiled too.
        let (ow, oh) = (w * s as usize, h * s as usize);
        let q = ten::network::BORDER;
        let big = Workspace::new(e, ow.max(oh) + 2 * q).unwrap();
        prop_assert!(big.fits(ow + 2 * q, oh + 2 * q), "the untiled reference is one tile");
        let small = Workspace::new(e, region).unwrap();
        let a = enhance(e, &net, &big, &lr).unwrap();
        let b = enhance(e, &net, &small, &lr).unwrap();
        prop_assert!(a.data == b.data, "tiled (region {}) differs from untiled for {}x{} x{}", region, w, h, s);
    }

    #[test]
    fn tiled_equals_untiled_at_any_factor(w in 3usize..30, h in 3usize..24, fx in 1.2f64..4.0, fy in 1.2f64..4.0, region in 16usize..40, seed in 0u64..1000) {
        let e = common::engine();
        let weights = Weights::he_init(2, seed);
        let lr = Plane::new(w, h, common::rand_vec(seed + 1, w * h, 0.0, 1.0));
        let out = (((w as f64) * fx).round() as usize, ((h as f64) * fy).round() as usize);
        let net = GpuNet::new(e, &weights).unwrap().with_conv(ten::ConvChoice::Direct);
        let q = ten::network::BORDER;
        let big = Workspace::new(e, out.0.max(out.1) + 2 * q).unwrap();
        prop_assert!(big.fits(out.0 + 2 * q, out.1 + 2 * q), "the untiled reference is one tile");
        let small = Workspace::new(e, region).unwrap();
        let a = ten::network::enhance_to(e, &net, &big, &lr, out).unwrap();
        let b = ten::network::enhance_to(e, &net, &small, &lr, out).unwrap();
        prop_assert!(a.data == b.data, "tiled (region {}) differs from untiled for {}x{} -> {:?}", region, w, h, out);
    }
}
