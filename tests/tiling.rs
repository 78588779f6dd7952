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
use ten::tiling::plan;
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

#[test]
fn workspace_holds_the_largest_crop_of_its_region() {
    // Regression: a 9x8 source crop for a 19-px region at x4 overflowed the workspace.
    let e = common::engine();
    let weights = Weights::he_init(4, 1);
    let lr = Plane::new(9, 8, common::rand_vec(2, 72, 0.0, 1.0));
    let net = GpuNet::new(e, &weights).unwrap();
    for region in 16..40 {
        let ws = Workspace::new(e, region, 4).unwrap();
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
        let net = GpuNet::new(e, &weights).unwrap();
        let big = Workspace::new(e, w.max(h) * s as usize, s as usize).unwrap();
        let small = Workspace::new(e, region, s as usize).unwrap();
        let a = enhance(e, &net, &big, &lr).unwrap();
        let b = enhance(e, &net, &small, &lr).unwrap();
        prop_assert!(a.data == b.data, "tiled (region {}) differs from untiled for {}x{} x{}", region, w, h, s);
    }
}
