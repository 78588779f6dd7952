//! Each GPU kernel against its CPU reference (`<name>_matches_cpu_*`) on seeded random data with
//! odd shapes: 13x7, 1 and 127 channels, kernels 1/3/5/7, sizes that are not multiples of the
//! workgroup or of the 8-pixel register block, borders included.
//!
//! Every buffer has poisoned slack after its logical end (`common::POISON`, as long as the
//! buffer), checked unchanged after the kernel ran and never read into a result (a read turns the
//! result NaN); outputs a kernel must write in full start as poison; the folded 2-D grids run on
//! an engine with a 7-workgroup limit per dimension. `scripts/mutants.sh` holds these tests to a
//! catalogue of plausible shader bugs (docs/testing.md).

mod common;

use common::{assert_close, dirty, engine, rand_vec, read, read_flat, read_flat_on, read_on, tensor, tensor_on, upload, upload_on, POISON};
use std::collections::HashSet;
use std::sync::OnceLock;

use ten::cpu;
use ten::engine::{Engine, EngineOptions, KernelSpec};
use ten::kernels::area::area;
use ten::kernels::bicubic::{bicubic, source_crop};
use ten::kernels::conv2d::{conv2d_variant, plan, Launch, Variant};
use ten::kernels::conv2d_backward_input::{conv2d_backward_input, scratch_len};
use ten::kernels::conv2d_backward_weight::{conv2d_backward_weight_with, partial_len, Mapping};
use ten::kernels::conv2d_pack::conv2d_pack;
use ten::kernels::flat_correct::{flat_correct, TableShape};
use ten::kernels::lanczos::{lanczos, LOBES};
use ten::kernels::{adam, flat_correct as flat_kernel, fma_peak, mse, relu_backward, sgd};
use ten::model::LayerSlot;
use ten::op::{AdamStep, BicubicShape, Conv2dShape, Filter, LossOp, SgdStep};
use ten::tensor::{GpuTensor, Layout, Rect};

/// f32 accumulation on the GPU vs f64 on the CPU: rounding grows like sqrt(terms) (values are
/// O(1)), so the tolerance is 2e-6 * sqrt(terms) absolute plus 1e-5 relative. An indexing error
/// is O(0.1) or larger.
fn tol(terms: usize) -> f32 {
    2e-6 * (terms as f32).sqrt() + 1e-6
}

/// Flat parameter buffer holding one layer at `offset` (sentinels before it), as training has.
fn layer_params(seed: u64, s: Conv2dShape, offset: usize) -> (LayerSlot, Vec<f32>, Vec<f32>, Vec<f32>) {
    let slot = LayerSlot { f: s.f, offset };
    let w = rand_vec(seed, s.f.weights(), -0.5, 0.5);
    let b = rand_vec(seed + 1, s.f.cout, -0.5, 0.5);
    let mut flat = vec![9.0f32; offset];
    flat.extend(&w);
    flat.extend(&b);
    (slot, flat, w, b)
}

/// Runs every variant the engine has on `s` against the CPU; returns the (variant, launch
/// mapping) pairs it ran, so a test can assert which mappings its shapes take.
fn check_conv2d(s: Conv2dShape, relu: bool, seed: u64) -> Vec<(Variant, Launch)> {
    let e = engine();
    let f = s.f;
    let (slot, flat, w, b) = layer_params(seed, s, 3);
    let x = rand_vec(seed + 2, s.input().count(), -1.0, 1.0);
    let expected = cpu::conv2d(&x, &w, &b, s, relu);
    let xt = tensor(s.input(), &x);
    let params = upload("params", &flat);
    // Poison: conv2d_pack must write every packed float, and conv2d read none past them.
    let packed = upload("packed", &vec![POISON; f.packed_len() * 4]);
    // Every selectable variant, whatever `conv2d` would pick for this shape (Sg where the engine
    // has subgroups: `engine_builds_the_subgroup_variant_on_lavapipe` makes sure CI has them).
    let mut ran = Vec::new();
    for v in Variant::available(e) {
        let yt = dirty(s.output());
        e.run("test", |rec| {
            conv2d_pack(rec, &params, slot, false, &packed)?;
            conv2d_variant(rec, &xt, &packed, f.k, relu, &yt, v)
        })
        .unwrap();
        let launch = plan(&s, relu, v).launch;
        assert_close(&format!("conv2d {v:?} {launch:?} {s:?} relu {relu}"), &expected, &read(&yt), tol(f.cin * f.k * f.k), 1e-5);
        ran.push((v, launch));
    }
    read_flat(&packed, f.packed_len() * 4);
    read_flat(&params, flat.len());
    ran
}

#[test]
fn conv2d_matches_cpu_every_launch_mapping() {
    // Every variant under both unit mappings: 8x8-unit workgroup tiles (with N > 1, so the
    // per-image tile offset is exercised) and units row after row. B (64 x 128) tiles for every
    // variant and C (5 x 20) for none; A (16 x 128) tiles the 8-px variants and Rows2 (8 bands of
    // 2 rows) but not Rows (4 bands) or Rows8 (2 bands).
    let cases = [(sh(2, 3, 12, 16, 128, 3), true, 45), (sh(2, 5, 1, 64, 128, 5), false, 46), (sh(3, 4, 9, 5, 20, 7), true, 47)];
    let expect = |v: Variant, i: usize| match (v, i) {
        (_, 1) => Launch::Tiled,
        (_, 2) | (Variant::Rows | Variant::Rows8, 0) => Launch::RowAfterRow,
        _ => Launch::Tiled,
    };
    let mut seen = HashSet::new();
    for (i, (s, relu, seed)) in cases.into_iter().enumerate() {
        for (v, launch) in check_conv2d(s, relu, seed) {
            assert_eq!(launch, expect(v, i), "{v:?} on {s:?} ran the {launch:?} mapping");
            seen.insert((v, launch));
        }
    }
    for v in Variant::available(engine()) {
        for l in [Launch::Tiled, Launch::RowAfterRow] {
            assert!(seen.contains(&(v, l)), "no conv2d test shape runs {v:?} with the {l:?} mapping");
        }
    }
}

#[test]
fn conv2d_matches_cpu_tiled_with_partial_band_tiles_over_several_images() {
    // Two 228x128 images: every variant takes 8x8-unit tiles, and the Rows family's band counts
    // (57, 114 and 29 for 4, 2 and 8 rows) are not multiples of 8, so each image ends in a
    // partial tile row that a tile count rounded down would drop (and misplace the next image).
    let s = sh(2, 3, 1, 228, 128, 3);
    for (v, launch) in check_conv2d(s, true, 48) {
        assert_eq!(launch, Launch::Tiled, "{v:?} on {s:?}");
        if let Some(r) = v.rows() {
            assert_ne!(s.h.div_ceil(r) % 8, 0, "{v:?}: bands must not fill whole tiles");
        }
    }
}

#[test]
fn engine_builds_the_subgroup_variant_on_lavapipe() {
    // lavapipe has subgroups of 8 (or 16): the Sg variant must be built and chosen there, or the
    // conv2d tests above would not cover it; with TEN_NO_SUBGROUPS=1 (CI's second kernel run)
    // it must not be, or the fallback variants would go untested. CI sets TEN_EXPECT_ADAPTER, so
    // that this runs on lavapipe there (`common::engine` fails on any other adapter).
    let e = engine();
    if common::is_lavapipe(e) {
        let want = !common::no_subgroups();
        assert_eq!(e.subgroups(), want, "subgroup kernels on {} (subgroup_min_size {})", e.describe(), e.info().subgroup_min_size);
        assert_eq!(Variant::auto(e, 32), if want { Variant::Sg } else { Variant::C8 });
    }
    assert_eq!(Variant::auto(e, 1), Variant::Rows);
    assert_eq!(Variant::auto(e, 2), if e.subgroups() { Variant::Sg } else { Variant::C4 });
    let sg = Variant::available(e).contains(&Variant::Sg);
    assert_eq!(sg, e.subgroups());
    assert_eq!(Mapping::available(e).contains(&Mapping::Subgroup), e.subgroups());
    assert_eq!(Mapping::available(e).contains(&Mapping::SubgroupNarrow), e.subgroups());
    if e.subgroups() {
        assert_eq!(Mapping::pick(e, Filter::new(64, 32, 5)), Mapping::Subgroup);
        // C1's weight gradient: 7 (ci, ky) rows, so 8-lane workgroups.
        assert_eq!(Mapping::pick(e, Filter::new(1, 64, 7)), Mapping::SubgroupNarrow);
    }
}

#[test]
fn conv2d_matches_cpu_sg_partial_groups_and_narrow_mapping() {
    // Output channels not a multiple of 8 (odd last group), cobs odd, a 36-px-wide batch (the
    // row-after-row mapping of training patches), 1-px images.
    check_conv2d(sh(3, 5, 12, 36, 36, 5), true, 30);
    check_conv2d(sh(1, 2, 9, 1, 1, 3), false, 31);
    check_conv2d(sh(2, 7, 20, 3, 9, 7), true, 32);
    check_conv2d(sh(1, 3, 8, 11, 8, 1), false, 33);
}

#[test]
fn conv2d_matches_cpu_rows_bands_and_units() {
    // The Rows variant's 16-px x 4-row units: widths at and around 16 and 128 (one tile across),
    // heights not a multiple of 4 or 32, c4's shape on a batch of training-size patches (units
    // row after row across images), and every kernel size.
    check_conv2d(sh(1, 32, 1, 33, 129, 3), false, 40);
    check_conv2d(sh(3, 32, 1, 36, 36, 3), false, 41);
    check_conv2d(sh(1, 5, 2, 7, 15, 5), true, 42);
    check_conv2d(sh(2, 3, 1, 5, 17, 7), false, 43);
    check_conv2d(sh(1, 9, 1, 4, 16, 1), true, 44);
}

fn sh(n: usize, cin: usize, cout: usize, h: usize, w: usize, k: usize) -> Conv2dShape {
    Conv2dShape::new(n, h, w, Filter::new(cin, cout, k))
}

#[test]
fn conv2d_matches_cpu_k1_single_channel_13x7() {
    check_conv2d(sh(1, 1, 1, 7, 13, 1), false, 1);
}

#[test]
fn conv2d_matches_cpu_k3_odd_channels_relu() {
    check_conv2d(sh(2, 3, 5, 7, 13, 3), true, 2);
}

#[test]
fn conv2d_matches_cpu_127_input_channels_k5() {
    check_conv2d(sh(1, 127, 6, 9, 11, 5), false, 3);
}

#[test]
fn conv2d_matches_cpu_127_output_channels_k7() {
    check_conv2d(sh(1, 4, 127, 5, 17, 7), true, 4);
}

#[test]
fn conv2d_matches_cpu_ten_layers_beyond_one_workgroup() {
    // 70 px = 9 register blocks (> 8 per workgroup), 19 rows (> 8): partial workgroups both ways.
    check_conv2d(sh(2, 1, 64, 19, 70, 7), true, 5);
    check_conv2d(sh(1, 64, 32, 19, 70, 5), true, 6);
    check_conv2d(sh(1, 32, 32, 19, 70, 3), true, 7);
    check_conv2d(sh(1, 32, 1, 19, 70, 3), false, 8);
}

fn check_bicubic(w: usize, h: usize, s: usize, planes: usize, seed: u64) {
    let e = engine();
    let src = rand_vec(seed, planes * w * h, 0.0, 1.0);
    let expected = cpu::bicubic(&src, planes, w, h, s);
    let out = dirty(Layout::new(1, planes, h * s, w * s));
    let buf = upload("src", &src);
    e.run("test", |rec| bicubic(rec, &buf, &BicubicShape::whole(w, h, s), &out)).unwrap();
    // Sums of 16 weighted O(1) taps in f32 against f64: 1e-5 absolute.
    assert_close(&format!("bicubic {w}x{h} x{s} planes {planes}"), &expected, &read(&out), 1e-5, 0.0);
    read_flat(&buf, src.len());
}

#[test]
fn bicubic_matches_cpu_13x7_scales_2_3_4() {
    for s in [2, 3, 4] {
        check_bicubic(13, 7, s, 1, 10 + s as u64);
    }
    check_bicubic(1, 1, 3, 2, 20);
    check_bicubic(37, 5, 2, 3, 21);
}

#[test]
fn bicubic_matches_cpu_on_a_tile_of_a_crop() {
    // A 20x11 tile at (9, 5) of the x3 upscale of a 17x9 image, from the crop it needs.
    let e = engine();
    let (w, h, s) = (17usize, 9usize, 3usize);
    let src = rand_vec(30, w * h, 0.0, 1.0);
    let full = cpu::bicubic(&src, 1, w, h, s);
    let tile = Rect { x: 9, y: 5, w: 20, h: 11 };
    let crop = source_crop(tile, s, w, h);
    let mut cd = Vec::new();
    for y in crop.y..crop.y + crop.h {
        cd.extend_from_slice(&src[y * w + crop.x..y * w + crop.x + crop.w]);
    }
    let buf = upload("src", &cd);
    let out = dirty(Layout::new(1, 1, tile.h, tile.w));
    let shape = BicubicShape { crop, dst: (tile.x as i64, tile.y as i64), ..BicubicShape::whole(w, h, s) };
    e.run("test", |rec| bicubic(rec, &buf, &shape, &out)).unwrap();
    let mut expected = Vec::new();
    for y in tile.y..tile.y + tile.h {
        expected.extend_from_slice(&full[y * w * s + tile.x..y * w * s + tile.x + tile.w]);
    }
    assert_close("bicubic tile", &expected, &read(&out), 1e-5, 0.0);
}

/// The area downscale of a seeded w x h plane to ow x oh on the GPU into a poisoned output.
fn gpu_area(src: &[f32], (w, h): (usize, usize), (ow, oh): (usize, usize)) -> Vec<f32> {
    let (buf, out) = (upload("src", src), upload("dst", &vec![POISON; ow * oh]));
    engine().run("test", |rec| area(rec, &buf, (w, h), &out, (ow, oh))).unwrap();
    read_flat(&out, ow * oh)
}

#[test]
fn area_matches_cpu_on_odd_shapes() {
    // x2 -> 1.5, x3 -> 2.5, x4 -> 3.5 at odd sides, wider than a workgroup, one row, one column,
    // the same size, and a large ratio (7.3) whose boxes span many pixels.
    for (i, &(w, h, ow, oh)) in
        [(26, 14, 19, 10), (39, 21, 32, 17), (52, 28, 45, 24), (13, 1, 7, 1), (1, 13, 1, 9), (9, 7, 9, 7), (73, 22, 10, 3)]
            .iter()
            .enumerate()
    {
        let src = rand_vec(400 + i as u64, w * h, 0.0, 1.0);
        let what = format!("area {w}x{h} -> {ow}x{oh}");
        assert_close(&what, &cpu::area(&src, (w, h), (ow, oh)), &gpu_area(&src, (w, h), (ow, oh)), 2e-6, 1e-6);
    }
}

#[test]
fn area_matches_opencv_golden_values() {
    let v: serde_json::Value = serde_json::from_str(include_str!("data/area_golden.json")).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 9);
    for c in cases {
        let n = |k: &str| c[k].as_u64().unwrap() as usize;
        let (w, h, ow, oh) = (n("w"), n("h"), n("out_w"), n("out_h"));
        let f = |k: &str| c[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<f32>>();
        let (src, dst) = (f("src"), f("dst"));
        // OpenCV sums in f32 with its own order: 2e-6 on [0, 1] data.
        assert_close(&format!("cpu::area vs OpenCV {w}x{h} -> {ow}x{oh}"), &dst, &cpu::area(&src, (w, h), (ow, oh)), 2e-6, 0.0);
        assert_close(&format!("area GPU vs OpenCV {w}x{h} -> {ow}x{oh}"), &dst, &gpu_area(&src, (w, h), (ow, oh)), 2e-6, 0.0);
    }
}

#[test]
fn area_refuses_an_upscale_and_an_empty_side() {
    let (buf, out) = (upload("src", &[0.5; 64]), upload("dst", &[0.0; 64]));
    for (src, dst) in [((4, 4), (5, 4)), ((4, 4), (4, 5)), ((4, 4), (0, 2)), ((8, 8), (4, 4))] {
        let r = engine().run("test", |rec| area(rec, &buf, src, &out, dst));
        // 8x8 from a 64-float source fits; the others are refused by shape.
        assert_eq!(r.is_ok(), src == (8, 8), "area {src:?} -> {dst:?}: {r:?}");
    }
}

fn gpu_lanczos(src: &[f32], (w, h): (usize, usize), (ow, oh): (usize, usize), lobes: u32) -> Vec<f32> {
    let (buf, out) = (upload("src", src), upload("dst", &vec![POISON; ow * oh]));
    engine().run("test", |rec| lanczos(rec, &buf, (w, h), &out, (ow, oh), lobes)).unwrap();
    read_flat(&out, ow * oh)
}

#[test]
fn lanczos_matches_cpu_on_odd_shapes() {
    // x2 -> 1.5, x3 -> 2.5, x4 -> 3.5 at odd sides, wider than a workgroup, x2 -> 1.1 (the widest
    // taps a native model needs), one row, one column, the same size, a large ratio (7.3) whose
    // taps span many pixels; the shipped lobe count, one lobe and three.
    for (i, &(w, h, ow, oh)) in [
        (26, 14, 19, 10),
        (39, 21, 32, 17),
        (52, 28, 45, 24),
        (40, 22, 22, 12),
        (13, 1, 7, 1),
        (1, 13, 1, 9),
        (9, 7, 9, 7),
        (73, 22, 10, 3),
    ]
    .iter()
    .enumerate()
    {
        let src = rand_vec(500 + i as u64, w * h, 0.0, 1.0);
        for lobes in [LOBES, 1, 3] {
            let what = format!("lanczos-{lobes} {w}x{h} -> {ow}x{oh}");
            assert_close(&what, &cpu::lanczos(&src, (w, h), (ow, oh), lobes), &gpu_lanczos(&src, (w, h), (ow, oh), lobes), 1e-5, 1e-5);
        }
    }
}

#[test]
fn lanczos_matches_pillow_golden_values() {
    let v: serde_json::Value = serde_json::from_str(include_str!("data/lanczos_golden.json")).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!((cases.len(), v["lobes"].as_u64()), (9, Some(3)));
    for c in cases {
        let n = |k: &str| c[k].as_u64().unwrap() as usize;
        let (w, h, ow, oh) = (n("w"), n("h"), n("out_w"), n("out_h"));
        let f = |k: &str| c[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<f32>>();
        let (src, dst) = (f("src"), f("dst"));
        // Pillow keeps its first pass in f32: 1e-5 on [0, 1] data (its overshoot included).
        assert_close(&format!("cpu::lanczos vs Pillow {w}x{h} -> {ow}x{oh}"), &dst, &cpu::lanczos(&src, (w, h), (ow, oh), 3), 1e-5, 0.0);
        assert_close(&format!("lanczos GPU vs Pillow {w}x{h} -> {ow}x{oh}"), &dst, &gpu_lanczos(&src, (w, h), (ow, oh), 3), 1e-5, 0.0);
    }
}

#[test]
fn lanczos_refuses_an_upscale_an_empty_side_and_no_lobes() {
    let (buf, out) = (upload("src", &[0.5; 64]), upload("dst", &[0.0; 64]));
    for (src, dst, lobes) in [((4, 4), (5, 4), 2), ((4, 4), (4, 5), 2), ((4, 4), (0, 2), 2), ((8, 8), (4, 4), 0), ((8, 8), (4, 4), 2)] {
        let r = engine().run("test", |rec| lanczos(rec, &buf, src, &out, dst, lobes));
        // 8x8 from a 64-float source with lobes fits; the others are refused by shape.
        assert_eq!(r.is_ok(), src == (8, 8) && lobes > 0, "lanczos {src:?} -> {dst:?}, {lobes} lobes: {r:?}");
    }
}

#[test]
fn bicubic_matches_opencv_golden_values() {
    let text = include_str!("data/bicubic_golden.json");
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    let e = engine();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 9);
    for c in cases {
        let (w, h, s) = (c["w"].as_u64().unwrap() as usize, c["h"].as_u64().unwrap() as usize, c["scale"].as_u64().unwrap() as usize);
        let f = |k: &str| c[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<f32>>();
        let (src, dst) = (f("src"), f("dst"));
        // OpenCV computes in f32 with its own tap order: 2e-6 on [0, 1] data.
        assert_close(&format!("cpu::bicubic vs OpenCV {w}x{h} x{s}"), &dst, &cpu::bicubic(&src, 1, w, h, s), 2e-6, 0.0);
        let buf = upload("src", &src);
        let out = dirty(Layout::new(1, 1, h * s, w * s));
        e.run("test", |rec| bicubic(rec, &buf, &BicubicShape::whole(w, h, s), &out)).unwrap();
        assert_close(&format!("bicubic GPU vs OpenCV {w}x{h} x{s}"), &dst, &read(&out), 2e-6, 0.0);
    }
}

#[test]
fn bicubic_matches_opencv_golden_values_at_any_size() {
    let v: serde_json::Value = serde_json::from_str(include_str!("data/bicubic_golden.json")).unwrap();
    let e = engine();
    let cases = v["sizes"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    for c in cases {
        let n = |k: &str| c[k].as_u64().unwrap() as usize;
        let (w, h, ow, oh) = (n("w"), n("h"), n("out_w"), n("out_h"));
        let f = |k: &str| c[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<f32>>();
        let (src, dst) = (f("src"), f("dst"));
        // OpenCV computes the source position and the weights in f32: 2e-6 on [0, 1] data.
        assert_close(&format!("cpu::bicubic_to vs OpenCV {w}x{h} -> {ow}x{oh}"), &dst, &cpu::bicubic_to(&src, 1, w, h, ow, oh), 2e-6, 0.0);
        let buf = upload("src", &src);
        let out = dirty(Layout::new(1, 1, oh, ow));
        e.run("test", |rec| bicubic(rec, &buf, &BicubicShape::to_size(w, h, ow, oh), &out)).unwrap();
        assert_close(&format!("bicubic GPU vs OpenCV {w}x{h} -> {ow}x{oh}"), &dst, &read(&out), 2e-6, 0.0);
    }
}

/// A tile of a non-integer, non-square resize that reaches past the image on the top left (the
/// network's border: negative output coordinates, clamped taps), from the crop it needs.
#[test]
fn bicubic_matches_cpu_on_a_border_tile_at_any_factor() {
    let e = engine();
    for (w, h, ow, oh, x0, y0, tw, th) in
        [(17usize, 9usize, 43usize, 15usize, -7i64, -7i64, 30usize, 12usize), (11, 13, 29, 35, 12, -3, 24, 20)]
    {
        let src = rand_vec(31 + w as u64, 2 * w * h, 0.0, 1.0);
        let expected = cpu::bicubic_region(&src, 2, (w, h), (ow, oh).into(), (x0, y0), (tw, th));
        let whole = BicubicShape::to_size(w, h, ow, oh);
        let crop = ten::kernels::bicubic::source_crop_of(&whole, (x0, y0), (tw, th));
        let mut cd = Vec::new();
        for p in 0..2 {
            for y in crop.y..crop.y + crop.h {
                cd.extend_from_slice(&src[p * w * h + y * w + crop.x..p * w * h + y * w + crop.x + crop.w]);
            }
        }
        let buf = upload("src", &cd);
        let out = dirty(Layout::new(1, 2, th, tw));
        let shape = BicubicShape { crop, dst: (x0, y0), ..whole };
        e.run("test", |rec| bicubic(rec, &buf, &shape, &out)).unwrap();
        assert_close(&format!("bicubic tile at ({x0}, {y0}) of {w}x{h} -> {ow}x{oh}"), &expected, &read(&out), 1e-5, 0.0);
    }
}

/// Winograd on the GPU against its CPU twin (and so against `cpu::conv2d`): every tile size,
/// 3x3 and 5x5 filters, odd sizes whose last tiles overhang the image, two images, a scratch
/// small enough that the tiles run in several chunks; the output's border must stay zero and
/// every interior pixel be written (the output starts as poison). Returns the worst error
/// relative to the output's largest magnitude.
fn check_winograd(s: Conv2dShape, m: usize, relu: bool, chunk_tiles: usize, seed: u64) -> f32 {
    use ten::kernels::winograd::{winograd_variant, WinogradFilters, WinogradScratch};
    let e = engine();
    let (_, flat, w, b) = layer_params(seed, s, 5);
    let x = rand_vec(seed + 2, s.input().count(), -1.0, 1.0);
    let expected = cpu::winograd(&x, &w, &b, s, relu, m);
    let direct = cpu::conv2d(&x, &w, &b, s, relu);
    let xt = tensor(s.input(), &x);
    let params = upload("params", &flat);
    let wf = WinogradFilters::new(e, &w, s.f, m).unwrap();
    let scratch = WinogradScratch::new(e, chunk_tiles, s.f.cin, s.f.cout).unwrap();
    // f32 transforms: each output is a sum of alpha^2 x cin products of transformed values whose
    // magnitudes the matrices scale up (F(4, 5)'s points reach 2 and 1/2: entries up to 2^6), so
    // the f32 error grows with the transforms' norms, not with an indexing error's O(1).
    let scale = expected.iter().fold(1.0f32, |a, v| a.max(v.abs()));
    let atol = WINOGRAD_TOL[if m == 4 && s.f.k == 5 { 1 } else { 0 }] * scale;
    // Both products' kernels: the broadcast one (lavapipe has subgroups; CI checks it does,
    // `engine_builds_the_subgroup_variant_on_lavapipe`) and the plain one engines without
    // subgroups run (the only one with TEN_NO_SUBGROUPS=1).
    let mut worst = 0.0f32;
    for sg in [true, false].into_iter().filter(|&sg| !sg || e.subgroups()) {
        let yt = dirty(s.output());
        e.run("test", |rec| winograd_variant(rec, (&xt, &yt), &wf, (&params, Some(5 + s.f.weights())), relu, &scratch, sg)).unwrap();
        let got = read(&yt);
        assert_close(&format!("winograd F({m},{}) sg {sg} {s:?} relu {relu}", s.f.k), &expected, &got, atol, 0.0);
        assert_close(&format!("winograd F({m},{}) sg {sg} vs conv2d {s:?}", s.f.k), &direct, &got, atol, 0.0);
        worst = got.iter().zip(&expected).map(|(g, x)| (g - x).abs() / scale).fold(worst, f32::max);
    }
    worst
}

/// Winograd's tolerance relative to the output's largest magnitude: F(2,3), F(4,3) and F(2,5)
/// (points 0, +-1, +-2), then F(4,5) (points up to +-1/2 as well, the worst conditioned).
const WINOGRAD_TOL: [f32; 2] = [1e-5, 5e-5];

#[test]
fn winograd_matches_cpu_every_tile_size_odd_shapes_and_chunks() {
    let sh = |n, cin, cout, h, w, k| Conv2dShape::new(n, h, w, Filter::new(cin, cout, k));
    for (m, k) in [(2, 3), (4, 3), (2, 5), (4, 5)] {
        check_winograd(sh(2, 5, 6, 13, 11, k), m, true, 8, 60 + m as u64 + k as u64);
        check_winograd(sh(1, 3, 1, 7, 9, k), m, false, 1000, 70 + m as u64);
    }
}

#[test]
fn winograd_matches_cpu_on_the_ten_layers() {
    let sh = |cin, cout, k| Conv2dShape::new(1, 37, 45, Filter::new(cin, cout, k));
    let worst = [
        check_winograd(sh(64, 32, 5), 4, true, 64, 80),
        check_winograd(sh(32, 32, 3), 4, true, 64, 81),
        check_winograd(sh(32, 1, 3), 2, false, 64, 82),
    ];
    eprintln!("winograd worst relative errors on c2 F(4,5), c3 F(4,3), c4 F(2,3): {worst:?}");
}

/// `winograd_filter` on the device against `cpu::winograd_filter`, the layer's own filters and
/// the input gradient's (flipped, transposed); then the input gradient by Winograd through the
/// flipped filters, without a bias, against `cpu::conv2d_backward_input`.
fn check_winograd_filter(s: Conv2dShape, m: usize, seed: u64) {
    use ten::kernels::winograd::{winograd_filter, winograd_variant, WinogradFilters, WinogradScratch};
    let e = engine();
    let (slot, flat, w, _) = layer_params(seed, s, 7);
    let params = upload("params", &flat);
    let alpha = m + s.f.k - 1;
    for flip in [false, true] {
        let f = if flip { s.f.transposed() } else { s.f };
        let len = alpha * alpha * f.cin * f.cout;
        let wf = WinogradFilters { m, f, alpha, u: upload("u", &vec![POISON; len + 64]) };
        e.run("test", |rec| winograd_filter(rec, &params, slot, flip, &wf)).unwrap();
        let got = read_flat(&wf.u, len + 64);
        let expected = cpu::winograd_filter(&flat, slot, m, flip);
        let scale = expected.iter().fold(1.0f32, |a, v| a.max(v.abs()));
        assert_close(&format!("winograd_filter F({m},{}) flip {flip} {:?}", s.f.k, s.f), &expected, &got[..len], 1e-6 * scale, 0.0);
        assert!(got[len..].iter().all(|v| v.to_bits() == POISON.to_bits()), "winograd_filter wrote past its filters");
        if flip {
            let dy = rand_vec(seed + 3, s.output().count(), -1.0, 1.0);
            let expected = cpu::conv2d_backward_input(&dy, &w, s);
            let (dyt, dxt) = (tensor(s.output(), &dy), dirty(s.input()));
            let scratch = WinogradScratch::new(e, 64, f.cin, f.cout).unwrap();
            let sg = e.subgroups();
            e.run("test", |rec| winograd_variant(rec, (&dyt, &dxt), &wf, (&params, None), false, &scratch, sg)).unwrap();
            let scale = expected.iter().fold(1.0f32, |a, v| a.max(v.abs()));
            let atol = WINOGRAD_TOL[if m == 4 && s.f.k == 5 { 1 } else { 0 }] * scale;
            assert_close(&format!("winograd input gradient F({m},{}) {s:?}", s.f.k), &expected, &read(&dxt), atol, 0.0);
        }
    }
}

#[test]
fn winograd_filter_matches_cpu_every_variant_and_the_input_gradient() {
    for (m, k) in [(2, 3), (4, 3), (2, 5), (4, 5)] {
        check_winograd_filter(sh(2, 5, 3, 11, 9, k), m, 90 + (m * k) as u64);
    }
    check_winograd_filter(sh(1, 64, 32, 12, 17, 5), 4, 99);
}

fn check_backward_input(s: Conv2dShape, seed: u64) {
    let e = engine();
    let (slot, flat, w, _) = layer_params(seed, s, 7);
    let dy = rand_vec(seed + 2, s.output().count(), -1.0, 1.0);
    let expected = cpu::conv2d_backward_input(&dy, &w, s);
    let dyt = tensor(s.output(), &dy);
    let dxt = dirty(s.input());
    let params = upload("params", &flat);
    let scratch = upload("scratch", &vec![POISON; scratch_len(slot) * 4]);
    e.run("test", |rec| conv2d_backward_input(rec, &dyt, &params, slot, &scratch, &dxt)).unwrap();
    assert_close(&format!("conv2d_backward_input {s:?}"), &expected, &read(&dxt), tol(s.f.cout * s.f.k * s.f.k), 1e-5);
    read_flat(&scratch, scratch_len(slot) * 4);
}

#[test]
fn conv2d_backward_input_matches_cpu_odd_shapes() {
    check_backward_input(sh(2, 3, 5, 7, 13, 3), 40);
    check_backward_input(sh(1, 127, 2, 9, 11, 5), 41);
    check_backward_input(sh(1, 5, 127, 6, 10, 7), 42);
    check_backward_input(sh(3, 1, 1, 13, 7, 1), 43);
    check_backward_input(sh(2, 64, 32, 12, 36, 5), 44);
}

fn check_backward_weight(s: Conv2dShape, seed: u64) {
    let e = engine();
    let slot = LayerSlot { f: s.f, offset: 5 };
    let x = rand_vec(seed, s.input().count(), -1.0, 1.0);
    let dy = rand_vec(seed + 1, s.output().count(), -1.0, 1.0);
    let (dw, db) = cpu::conv2d_backward_weight(&x, &dy, s);
    let xt = tensor(s.input(), &x);
    let dyt = tensor(s.output(), &dy);
    for m in Mapping::available(e) {
        // Partials poisoned for each mapping, so one that skips a slot cannot pass on what the
        // previous mapping left there.
        let part = upload("part", &vec![POISON; partial_len(s.n, s.f) * 4]);
        let sentinel = vec![7.0f32; slot.offset + s.f.len() + 3];
        let grad = upload("grad", &sentinel);
        e.run("test", |rec| conv2d_backward_weight_with(rec, &xt, &dyt, slot, &part, &grad, m)).unwrap();
        let g = read_flat(&grad, sentinel.len());
        read_flat(&part, partial_len(s.n, s.f) * 4);
        let terms = s.n * s.h * s.w;
        assert_close(&format!("conv2d_backward_weight dW {s:?} {m:?}"), &dw, &g[5..5 + s.f.weights()], tol(terms), 1e-5);
        assert_close(&format!("conv2d_backward_weight db {s:?} {m:?}"), &db, &g[5 + s.f.weights()..5 + s.f.len()], tol(terms), 1e-5);
        assert_close("conv2d_backward_weight leaves the rest of the buffer", &[7.0; 8], &[&g[..5], &g[5 + s.f.len()..]].concat(), 0.0, 0.0);
    }
}

#[test]
fn conv2d_backward_weight_matches_cpu_odd_shapes() {
    check_backward_weight(sh(2, 3, 5, 7, 13, 3), 50);
    check_backward_weight(sh(1, 127, 2, 9, 11, 5), 51);
    check_backward_weight(sh(3, 1, 127, 6, 10, 7), 52);
    check_backward_weight(sh(5, 2, 1, 13, 7, 1), 53);
    check_backward_weight(sh(4, 32, 1, 12, 36, 3), 54);
    // The TEN layers' shapes (C1..C4) on 37x11 patches: every k with every mapping the engine runs.
    check_backward_weight(sh(3, 1, 64, 11, 37, 7), 55);
    check_backward_weight(sh(2, 64, 32, 11, 37, 5), 56);
    check_backward_weight(sh(2, 32, 32, 11, 37, 3), 57);
    // Subgroup mapping edges: channels not a multiple of 8 (odd cobs), widths at every
    // residue mod 8 (the vec4 column steps), several chunks.
    check_backward_weight(sh(3, 11, 12, 5, 8, 5), 58);
    check_backward_weight(sh(2, 9, 20, 4, 6, 3), 59);
    check_backward_weight(sh(1, 4, 9, 3, 14, 7), 60);
    check_backward_weight(sh(2, 5, 3, 2, 1, 1), 61);
}

/// The grid limit of [`folded`]: 7 workgroups per dimension, so 1-D grids of more than 7
/// workgroups fold into two dimensions (as above 65,535 on a real device).
const FOLD_AT: u32 = 7;

/// An engine with only the kernels that fold their grid, limited to [`FOLD_AT`] workgroups per
/// dimension (the shader directory hook still applies).
fn folded() -> &'static Engine {
    static SPECS: [&KernelSpec; 3] = [&relu_backward::SPEC, &mse::SPEC, &flat_kernel::SPEC];
    static E: OnceLock<Engine> = OnceLock::new();
    E.get_or_init(|| {
        let o = EngineOptions { max_workgroups_per_dimension: Some(FOLD_AT), ..EngineOptions::from_env() };
        Engine::with_options(&Default::default(), &SPECS, &o).unwrap()
    })
}

fn check_relu_backward(e: &Engine, l: Layout, seed: u64) {
    let mut a = rand_vec(seed, l.count(), -1.0, 1.0);
    cpu::relu(&mut a);
    let g = rand_vec(seed + 1, l.count(), -1.0, 1.0);
    let expected = cpu::relu_backward(&g, &a);
    let (at, gt) = (tensor_on(e, l, &a), tensor_on(e, l, &g));
    e.run("test", |rec| relu_backward::relu_backward(rec, &at, &gt)).unwrap();
    // A select, no arithmetic: exact.
    assert_close(&format!("relu_backward {l:?}"), &expected, &read_on(e, &gt), 0.0, 0.0);
    read_flat_on(e, &at.buffer, l.len());
}

#[test]
fn relu_backward_matches_cpu() {
    check_relu_backward(engine(), Layout::new(2, 3, 7, 13), 60);
}

#[test]
fn relu_backward_matches_cpu_on_a_folded_grid() {
    // 2 x 9 x 21 x 37 padded is 2 x 9 x 27 x 48: 5,832 vec4s = 23 workgroups, a 7 x 4 grid.
    let l = Layout::new(2, 9, 21, 37);
    assert!(l.len() / 4 > 256 * FOLD_AT as usize, "{l:?} does not fold");
    check_relu_backward(folded(), l, 62);
}

/// Every loss the kernel computes: squared and absolute error, over every pixel and inside
/// margins of 3 and 7 (7 leaves a 0-px interior in 13-px-high planes: nothing counts). dY
/// starts as poison, as a reused buffer would be: the kernel must write every interior element
/// (0 outside the margin).
fn check_mse(e: &Engine, planes: usize, h: usize, w: usize, seed: u64) {
    let l = Layout::new(planes, 1, h, w);
    let y = rand_vec(seed, l.count(), 0.0, 1.0);
    let g = rand_vec(seed + 1, l.count(), 0.0, 1.0);
    for (margin, l1) in [(0, false), (3, false), (0, true), (3, true), (7, false)] {
        let mut op = LossOp { planes, h, w, margin, l1, grad_scale: 0.0 };
        op.grad_scale = 2.0 / op.count().max(1) as f32;
        let (sum, grad) = cpu::mse(&y, &g, op);
        let (yt, gt) = (tensor_on(e, l, &y), tensor_on(e, l, &g));
        let dt = GpuTensor { buffer: upload_on(e, "dY", &l.pad(&vec![POISON; l.count()])), layout: l };
        let n = mse::partial_len(e, l.count());
        let part = upload_on(e, "part", &vec![POISON; n]);
        e.run("test", |rec| mse::mse(rec, &yt, &gt, op, &dt, &part)).unwrap();
        // Per workgroup a fixed-order f32 tree of <= 256 terms of O(1): relative error below
        // 256 * 2^-24 = 1.5e-5 of the sum in the worst case, ~1e-6 in practice.
        let gsum: f64 = read_flat_on(e, &part, n).iter().map(|&v| v as f64).sum();
        assert!((gsum - sum).abs() <= 1e-5 * sum.max(1e-9), "loss sum {op:?}: expected {sum}, actual {gsum}");
        // One product in f32 against f64: 1 ulp.
        assert_close(&format!("loss gradient {op:?}"), &grad, &read_on(e, &dt), 1e-9, 1e-6);
        let counted = grad.iter().filter(|&&v| v != 0.0).count();
        assert!(counted <= op.count(), "{op:?}: {counted} nonzero gradients for {} counted pixels", op.count());
    }
}

#[test]
fn mse_matches_cpu_squared_absolute_and_margins() {
    check_mse(engine(), 3, 13, 37, 70);
}

#[test]
fn mse_matches_cpu_on_a_folded_grid() {
    // 5 x 17 x 90 = 7,650 elements: 30 workgroups, a 7 x 5 grid with 5 idle workgroups.
    assert!(5 * 17 * 90 > 256 * FOLD_AT as usize);
    check_mse(folded(), 5, 17, 90, 72);
}

/// Seeded inputs reaching past both ends of the table (the clamped ends), a seeded table with
/// steps of about 0.1 between neighbours (so an uninterpolated lookup misses by up to 0.05,
/// not by the tolerance), odd sizes and several planes.
fn check_flat_correct(e: &Engine, n: usize, h: usize, w: usize, len: usize, seed: u64) {
    let l = Layout::new(n, 1, h, w);
    let x = rand_vec(seed, l.count(), -0.9, 1.9);
    let y = rand_vec(seed + 1, l.count(), -0.2, 1.2);
    let table = rand_vec(seed + 2, len, -0.1, 0.1);
    // An offset grid: lo and step that are not 0 and 1/(len - 1), so a position without its
    // offset or scale lands on other table entries.
    let (lo, step) = (-0.5f32, 2.0 / (len - 1) as f32);
    let mut expected = y.clone();
    cpu::flat_correct(&x, &table, lo, step, &mut expected);
    let (xt, yt) = (tensor_on(e, l, &x), tensor_on(e, l, &y));
    let tb = upload_on(e, "table", &table);
    e.run("test", |rec| flat_correct(rec, &xt, &tb, TableShape { len, lo, step }, &yt)).unwrap();
    // y - (a + f (b - a)) in f32, values O(1): 1e-6.
    let v = read_flat_on(e, &yt.buffer, l.len());
    assert_close(&format!("flat_correct {l:?} table of {len}"), &expected, &l.unpad(&v), 1e-6, 1e-6);
    read_flat_on(e, &tb, len);
    read_flat_on(e, &xt.buffer, l.len());
}

#[test]
fn flat_correct_matches_cpu_on_odd_sizes_and_past_the_table() {
    for (i, &(n, h, w, len)) in [(1, 1, 1, 2), (1, 23, 37, ten::flat::TABLE_LEN), (3, 5, 130, 17)].iter().enumerate() {
        check_flat_correct(engine(), n, h, w, len, 100 + 10 * i as u64);
    }
}

#[test]
fn flat_correct_matches_cpu_on_a_folded_grid() {
    // 2 x 31 x 77 padded is 2 x 37 x 88 = 6,512 floats: 26 workgroups, a 7 x 4 grid.
    check_flat_correct(folded(), 2, 31, 77, 33, 130);
}

/// Optimizer buffers with poisoned slack: a bounds guard off by one writes the slack.
fn check_sgd(n: usize, seed: u64) {
    let e = engine();
    let mut w = rand_vec(seed, n, -1.0, 1.0);
    let mut v = vec![0.0; n];
    let (wb, vb) = (upload("w", &w), upload("v", &v));
    for step in 0..3 {
        let g = rand_vec(seed + 1 + step, n, -1.0, 1.0);
        let step = SgdStep { lr: 0.01, momentum: 0.9, wd: 0.0005 };
        cpu::sgd(&mut w, &g, &mut v, step);
        let gb = upload("g", &g);
        e.run("test", |rec| sgd::sgd(rec, n, step, &wb, &gb, &vb)).unwrap();
        read_flat(&gb, n);
    }
    // Three steps of a few f32 operations on O(1) values: 1e-6.
    assert_close(&format!("sgd w, {n} weights"), &w, &read_flat(&wb, n), 1e-6, 1e-6);
    assert_close(&format!("sgd v, {n} weights"), &v, &read_flat(&vb, n), 1e-6, 1e-6);
}

#[test]
fn sgd_matches_cpu_over_steps() {
    // 1000 (a partial last workgroup) and 512 (whole workgroups: the guard's edge).
    check_sgd(1000, 80);
    check_sgd(512, 85);
}

/// Adam over three steps; `scale` sets the gradients' size. At 1e-5 the second moment's root
/// (~1e-5) is comparable with eps = 1e-6, so where eps enters the formula decides the step:
/// eps inside the root changes the update by a factor of about 2 (a 5e-4 miss in w), against a
/// tolerance of 1e-6 + 1e-5 |w|.
fn check_adam(n: usize, scale: f32, eps: f32, seed: u64) {
    let e = engine();
    let mut w = rand_vec(seed, n, -1.0, 1.0);
    let (mut m, mut v) = (vec![0.0; n], vec![0.0; n]);
    let (wb, mb, vb) = (upload("w", &w), upload("m", &m), upload("v", &v));
    for t in 1..=3u64 {
        let g = rand_vec(seed + 1 + t, n, -scale, scale);
        let step = AdamStep { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps, wd: 1e-4, t };
        cpu::adam(&mut w, &g, &mut m, &mut v, step);
        let gb = upload("g", &g);
        e.run("test", |rec| adam::adam(rec, n, step, &wb, &gb, &mb, &vb)).unwrap();
    }
    let what = |b: &str| format!("adam {b}, {n} weights, gradients of {scale}, eps {eps}");
    assert_close(&what("w"), &w, &read_flat(&wb, n), 1e-6, 1e-5);
    assert_close(&what("m"), &m, &read_flat(&mb, n), 1e-7 * scale, 1e-5);
    assert_close(&what("v"), &v, &read_flat(&vb, n), 1e-8 * scale * scale, 1e-5);
}

/// The CPU reference the Adam kernel is held to, against values worked out by hand (so that a
/// wrong bias correction, shared by both, cannot pass): a constant gradient moves the weight by
/// lr at every step (the corrected moments are g and g^2 exactly), and gradients 1, -2, 0.5 from
/// w = 0 with lr 0.01 give w = -0.01, -0.0063390, -0.0049721 (t = 1, 2, 3; beta1 0.9, beta2
/// 0.999, eps 1e-8, no decay).
#[test]
fn adam_reference_matches_hand_computed_steps() {
    let step = |t| AdamStep { lr: 0.1, beta1: AdamStep::BETA1, beta2: AdamStep::BETA2, eps: AdamStep::EPS, wd: 0.0, t };
    let (mut w, mut m, mut v) = ([1.0f32, -3.0], [0.0f32; 2], [0.0f32; 2]);
    for t in 1..=3u64 {
        cpu::adam(&mut w, &[0.5, -4.0], &mut m, &mut v, step(t));
        let expected = [1.0 - 0.1 * t as f32, -3.0 + 0.1 * t as f32];
        assert_close(&format!("Adam, constant gradient, t = {t}"), &expected, &w, 1e-6, 0.0);
    }
    let (mut w, mut m, mut v) = ([0.0f32], [0.0f32], [0.0f32]);
    for (t, g, expected) in [(1u64, 1.0f32, -0.01f32), (2, -2.0, -0.006_338_965), (3, 0.5, -0.004_972_058)] {
        cpu::adam(&mut w, &[g], &mut m, &mut v, AdamStep { lr: 0.01, ..step(t) });
        assert_close(&format!("Adam by hand, t = {t}"), &[expected], &w, 1e-7, 0.0);
    }
}

#[test]
fn adam_matches_cpu_over_steps() {
    check_adam(777, 1.0, 1e-8, 90);
    check_adam(512, 1e-5, 1e-6, 95);
}

/// The ceiling kernel does the work it is timed on. Each chain moves by about 1e-6 of its value
/// per iteration (a -> 0.1), so one iteration more or less changes every term by ~1e-6 relative;
/// an fma that rounds once (fused, as on lavapipe, where the result is bit-identical to the CPU's
/// `mul_add` summed in the same order) or twice differs by at most 1 ulp (1.2e-7) per iteration:
/// the tolerance is 2 ulp per iteration. 50 iterations check the chains and the sum.
#[test]
fn fma_peak_matches_cpu() {
    let e = engine();
    for (groups, iters) in [(3u32, 1u32), (1, 2), (3, 50)] {
        let n = groups as usize * 256;
        let out = upload("out", &vec![POISON; n]);
        e.run("test", |rec| fma_peak::fma_peak(rec, groups, iters, &out).map(|_| ())).unwrap();
        let what = format!("fma_peak {groups} x 256 invocations, {iters} iterations");
        assert_close(&what, &cpu::fma_peak(n, iters, 1.0), &read_flat(&out, n), 0.0, 2.4e-7 * iters as f32);
    }
}

/// The development hook: an engine built from a shader directory runs that directory's shader
/// (here relu_backward with the comparison turned round), and a directory without the file is an
/// error naming it.
#[test]
fn engine_builds_its_shaders_from_a_shader_directory() {
    static SPECS: [&KernelSpec; 1] = [&relu_backward::SPEC];
    let dir = tempfile::tempdir().unwrap();
    let src = relu_backward::SPEC.source.replace("act[i] > vec4<f32>(0.0)", "act[i] <= vec4<f32>(0.0)");
    assert_ne!(src, relu_backward::SPEC.source);
    std::fs::write(dir.path().join("relu_backward.wgsl"), &src).unwrap();
    let opts = |d: &std::path::Path| EngineOptions { shader_dir: Some(d.to_path_buf()), ..EngineOptions::default() };
    let e = Engine::with_options(&Default::default(), &SPECS, &opts(dir.path())).unwrap();
    let l = Layout::new(1, 2, 5, 9);
    let mut a = rand_vec(64, l.count(), -1.0, 1.0);
    cpu::relu(&mut a);
    let g = rand_vec(65, l.count(), -1.0, 1.0);
    let (at, gt) = (tensor_on(&e, l, &a), tensor_on(&e, l, &g));
    e.run("test", |rec| relu_backward::relu_backward(rec, &at, &gt)).unwrap();
    let flipped: Vec<f32> = g.iter().zip(&a).map(|(&g, &a)| if a > 0.0 { 0.0 } else { g }).collect();
    assert_close("relu_backward from the shader directory", &flipped, &read_on(&e, &gt), 0.0, 0.0);
    let empty = tempfile::tempdir().unwrap();
    let err = Engine::with_options(&Default::default(), &SPECS, &opts(empty.path())).err().expect("a missing shader is an error");
    assert!(err.to_string().contains("relu_backward.wgsl"), "{err}");
}

#[test]
fn params_survive_many_dispatches_and_bind_groups_are_reused() {
    // (A dispatch outside a submission does not compile: see the doctest on `Recorder`.)
    let e = engine();
    // More dispatches in one submission than an arena chunk holds (64 KiB / 256 B = 256), each
    // with its own params: 300 SGD steps with a different learning rate each, so a params slot
    // read by the wrong dispatch (or a cached bind group at the wrong offset) changes the result.
    let n = 333;
    let mut w = rand_vec(72, n, -1.0, 1.0);
    let mut v = vec![0.0; n];
    let g = rand_vec(73, n, -1.0, 1.0);
    let (wb, vb, gb) = (e.upload("w", &w).unwrap(), e.upload("v", &v).unwrap(), e.upload("g", &g).unwrap());
    let step = |i: usize| SgdStep { lr: 1e-3 * (1 + i % 7) as f32, momentum: 0.9, wd: 0.0 };
    for i in 0..300 {
        cpu::sgd(&mut w, &g, &mut v, step(i));
    }
    e.run("many dispatches", |rec| (0..300).try_for_each(|i| sgd::sgd(rec, n, step(i), &wb, &gb, &vb))).unwrap();
    assert_close("sgd w after 300 dispatches in one submission", &w, &e.read(&wb, 0, n).unwrap(), 1e-4, 1e-4);
    // The same buffers again: every dispatch finds its bind group in the cache.
    let c = e
        .run("cached", |rec| {
            (0..300).try_for_each(|i| sgd::sgd(rec, n, step(i), &wb, &gb, &vb))?;
            Ok(rec.counters())
        })
        .unwrap();
    assert_eq!((c.dispatches, c.bind_groups), (300, 0), "a repeated submission over the same buffers created bind groups");
}

/// The subgroup products cover every tile of a chunk: tile counts of 512 + 1..7 (a chunk of
/// 516 or 520 tiles, 8 per lane and 64 lanes per workgroup), where a grid rounded down to
/// whole groups of 8 tiles leaves the last ones unwritten, and so wrong.
#[test]
fn winograd_matches_cpu_on_tile_counts_just_past_whole_subgroup_groups() {
    for (tx, ty) in [(19, 27), (5, 103), (11, 47), (3, 173)] {
        let (m, k) = (2, 3);
        let s = Conv2dShape::new(1, ty * m, tx * m, Filter::new(3, 4, k));
        assert_ne!((tx * ty) % 8, 0, "a tile count past a multiple of 8");
        check_winograd(s, m, true, 1024, 90 + tx as u64);
    }
}

/// By the exact factor (OpenCV's `resize(src, None, fx=, fy=)`: the source step is 1 / f, not
/// source / output size): 1.5, 2.5, 8/3 and 3.5, wide and tall, and different x and y factors,
/// on the CPU twin and the GPU.
#[test]
fn bicubic_matches_opencv_golden_values_by_the_exact_factor() {
    use ten::op::Resize;
    let v: serde_json::Value = serde_json::from_str(include_str!("data/bicubic_golden.json")).unwrap();
    let e = engine();
    let cases = v["factors"].as_array().unwrap();
    assert_eq!(cases.len(), 9);
    for c in cases {
        let n = |k: &str| c[k].as_u64().unwrap() as usize;
        let (w, h, ow, oh) = (n("w"), n("h"), n("out_w"), n("out_h"));
        let (fx, fy) = (c["fx"].as_f64().unwrap(), c["fy"].as_f64().unwrap());
        let f = |k: &str| c[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<f32>>();
        let (src, dst) = (f("src"), f("dst"));
        let r = Resize::by_factors(ow, oh, fx, fy);
        let what = format!("{w}x{h} by fx {fx:.4} fy {fy:.4} -> {ow}x{oh}");
        assert_close(
            &format!("cpu::bicubic_region vs OpenCV {what}"),
            &dst,
            &cpu::bicubic_region(&src, 1, (w, h), r, (0, 0), (ow, oh)),
            2e-6,
            0.0,
        );
        let buf = upload("src", &src);
        let out = dirty(Layout::new(1, 1, oh, ow));
        e.run("test", |rec| bicubic(rec, &buf, &BicubicShape::resized(w, h, r), &out)).unwrap();
        assert_close(&format!("bicubic GPU vs OpenCV {what}"), &dst, &read(&out), 2e-6, 0.0);
        // Where the sizes do not give the factor exactly, the sizes' mapping is another function
        // (the reason for the fx path).
        if (ow as f64 / w as f64 - fx).abs() > 1e-9 || (oh as f64 / h as f64 - fy).abs() > 1e-9 {
            let by_size = cpu::bicubic_to(&src, 1, w, h, ow, oh);
            let worst = by_size.iter().zip(&dst).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
            assert!(worst > 1e-4, "{what}: the sizes' mapping matches OpenCV's fx too ({worst})");
        }
    }
}

/// A shader from the development hook's directory is compiled with every runtime check wgpu
/// has (the trusted path is only for the text compiled in): one that reads 4096 elements past
/// its buffer gets zeros or the buffer's own last element, never the neighbouring buffer's.
#[test]
fn an_overridden_shader_cannot_read_past_its_buffer() {
    static SPECS: [&KernelSpec; 1] = [&sgd::SPEC];
    let dir = tempfile::tempdir().unwrap();
    let src = sgd::SPEC.source.replace("(g[i] + P.wd * wi)", "(g[i + 4096u] + P.wd * wi)");
    assert_ne!(src, sgd::SPEC.source);
    std::fs::write(dir.path().join("sgd.wgsl"), &src).unwrap();
    let e = Engine::with_options(
        &Default::default(),
        &SPECS,
        &EngineOptions { shader_dir: Some(dir.path().to_path_buf()), ..Default::default() },
    )
    .unwrap();
    assert_eq!(e.trusted(&sgd::SPEC), Some(false), "an overridden shader takes the checked path");
    // (An engine of its own: the test binary's follows TEN_SHADER_DIR, which the mutants set.)
    let own = Engine::with_options(&Default::default(), &SPECS, &EngineOptions::default()).unwrap();
    assert_eq!(own.trusted(&sgd::SPEC), Some(true), "the compiled-in shader takes the trusted one");
    let n = 256;
    let secret = e.upload("before", &vec![777.0; 8192]).unwrap();
    let g: Vec<f32> = (0..n).map(|i| 1.0 + i as f32).collect();
    let gb = e.upload("g", &g).unwrap();
    let after = e.upload("after", &vec![777.0; 8192]).unwrap();
    let (wb, vb) = (e.upload("w", &vec![0.0; n]).unwrap(), e.upload("v", &vec![0.0; n]).unwrap());
    e.run("test", |rec| sgd::sgd(rec, n, SgdStep { lr: 1.0, momentum: 0.0, wd: 0.0 }, &wb, &gb, &vb)).unwrap();
    let v = e.read(&vb, 0, n).unwrap();
    for (i, x) in v.iter().enumerate() {
        assert!(*x == 0.0 || g.contains(x), "v[{i}] = {x}: read from outside g (the neighbours hold 777)");
    }
    drop((secret, after));
}
