//! The shipped models (compiled into the binary) load, carry their provenance, and beat bicubic
//! on an image none of them was trained or selected on (tests/data/camera_256.png, from the
//! test-natural set), on the GPU and on the CPU reference; the model for noisy frames beats both
//! bicubic and the clean model on a synthetic thermal-like scene with sensor noise added.

mod common;

use ten::degrade::{degrade, Degrade};
use ten::metrics::psnr;
use ten::network::{enhance, enhance_cpu, GpuNet, Workspace};
use ten::Weights;

/// Stated margin: every shipped model beats bicubic by at least this on the test image.
const MARGIN_DB: f64 = 0.5;

/// Every shipped model: the photo-trained x2, x3, x4 and the x2 model for noisy frames.
fn all_shipped() -> Vec<(String, Weights)> {
    let mut v: Vec<(String, Weights)> = [2u32, 3, 4].iter().map(|&s| (format!("x{s}"), Weights::shipped(s).unwrap().unwrap())).collect();
    v.push(("x2 noisy".into(), Weights::shipped_noisy(2).expect("no shipped x2 model for noisy frames").unwrap()));
    v
}

fn camera() -> ten::Plane {
    let f = ten::imageio::load(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/camera_256.png")),
        Default::default(),
        ten::imageio::Range::Full,
    )
    .unwrap();
    f.luma
}

/// `../shared/data/train` (60 photos): every shipped model was trained on it and nothing else.
const TRAIN_MANIFEST: &str = "fnv1a64:7b633b43b0367ee9";

#[test]
fn shipped_models_exist_and_carry_provenance() {
    for s in [2u32, 3, 4] {
        let w = Weights::shipped(s).unwrap_or_else(|| panic!("no shipped x{s} model")).unwrap();
        assert_eq!(w.scale, s);
    }
    assert_eq!(Weights::shipped_noisy_scales(), vec![2]);
    for (name, w) in all_shipped() {
        // A trained model says how it was trained; a blend (`ten blend`) says how it was made and
        // keeps both trained models' provenance under a. and b.; either names the data.
        let keys: &[&str] = if w.meta.contains_key("blend") {
            &["command", "commit", "data_manifest", "a.recipe", "a.command", "a.commit", "b.recipe", "b.command", "b.commit"]
        } else {
            &["recipe", "command", "data_manifest", "commit", "step", "val_psnr_bicubic", "val_psnr_model"]
        };
        for k in keys {
            assert!(w.meta.contains_key(*k), "{name}: metadata lacks {k}");
        }
        assert_eq!(w.meta["data_manifest"], TRAIN_MANIFEST, "{name}: shipped models are trained on ../shared/data/train");
    }
    let noisy = Weights::shipped_noisy(2).unwrap().unwrap();
    assert!(noisy.meta["recipe"].contains("noise: 1.0..4.0"), "trained on noisy copies only: {}", noisy.meta["recipe"]);
}

/// A thermal-like scene: warm bodies (ellipses with sharp, 2x2-supersampled edges) on a cool,
/// slowly varying background, with none of a photo's fine texture.
fn thermal_scene(w: usize, h: usize) -> ten::Plane {
    let bodies = [
        (0.3, 0.4, 0.12, 0.25, 0.75),
        (0.62, 0.55, 0.08, 0.3, 0.85),
        (0.8, 0.25, 0.1, 0.07, 0.6),
        (0.45, 0.8, 0.2, 0.06, 0.5),
        (0.15, 0.15, 0.05, 0.05, 0.9),
    ];
    let at = |x: f32, y: f32| {
        let mut v = 0.25 + 0.1 * x + 0.05 * y;
        for &(cx, cy, rx, ry, t) in &bodies {
            let d = ((x - cx) / rx).powi(2) + ((y - cy) / ry).powi(2);
            if d < 1.0 {
                v = t - 0.05 * d;
            }
        }
        v
    };
    let px = |i: usize| {
        let (x, y) = ((i % w) as f32, (i / w) as f32);
        [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]
            .iter()
            .map(|&(ox, oy)| at((x + ox) / w as f32, (y + oy) / h as f32))
            .sum::<f32>()
            / 4.0
    };
    ten::Plane::new(w, h, (0..w * h).map(px).collect())
}

/// On a thermal-like scene with seeded noise of sigma 2 levels on its low-resolution input, the
/// model for noisy frames beats bicubic and the clean x2 model by the margin (measured: +4.6
/// and +1.7 dB), on the GPU and the CPU reference; and `--model auto`'s measurement sends the
/// noisy input to it and the clean one to the clean model. On a sharp photo the clean model
/// stays ahead even with noise (texture is worth more sharpening than the noise costs; README,
/// Quality), and on a blurred ground truth the noisy model, trained to undo blur, oversharpens.
#[test]
fn noisy_model_beats_bicubic_and_the_clean_model_on_noisy_input() {
    let (gt, low) = degrade(&thermal_scene(256, 192), 2, Degrade::Bicubic);
    let noisy_low = ten::degrade::add_noise(&low, 2.0, 3);
    let pb = psnr(&noisy_low.upscale(2), &gt, 2);
    let (noisy, clean) = (Weights::shipped_noisy(2).unwrap().unwrap(), Weights::shipped(2).unwrap().unwrap());
    let e = common::engine();
    let ws = Workspace::new(e, 300).unwrap();
    let pc = psnr(&enhance_cpu(&clean, &noisy_low), &gt, 2);
    let net = GpuNet::new(e, &noisy).unwrap();
    for (dev, out) in [("GPU", enhance(e, &net, &ws, &noisy_low).unwrap()), ("CPU reference", enhance_cpu(&noisy, &noisy_low))] {
        let pn = psnr(&out, &gt, 2);
        eprintln!("noise 2, {dev}: bicubic {pb:.2} dB, clean model {pc:.2}, noisy model {pn:.2}");
        assert!(pn - pb >= MARGIN_DB, "{dev}: noisy model {pn:.2} dB vs bicubic {pb:.2}, less than +{MARGIN_DB} dB");
        assert!(pn - pc >= MARGIN_DB, "{dev}: noisy model {pn:.2} dB vs the clean model {pc:.2}, less than +{MARGIN_DB} dB");
    }
    let measured = (ten::degrade::noise_sigma(&noisy_low), ten::degrade::noise_sigma(&low));
    assert!(measured.0 >= ten::runner::NOISY_FROM && measured.1 < ten::runner::NOISY_FROM, "measured noise {measured:?}");
}

#[test]
fn shipped_models_beat_bicubic_on_gpu_and_cpu() {
    let hr = camera();
    for s in [2u32, 3, 4] {
        let (gt, low) = degrade(&hr, s as usize, Degrade::Bicubic);
        let pb = psnr(&low.upscale(s as usize), &gt, s as usize);
        let w = Weights::shipped(s).unwrap().unwrap();
        let e = common::engine();
        let net = GpuNet::new(e, &w).unwrap();
        let ws = Workspace::new(e, 300).unwrap();
        let outs = [("GPU", enhance(e, &net, &ws, &low).unwrap()), ("CPU reference", enhance_cpu(&w, &low))];
        for (dev, out) in outs {
            let pt = psnr(&out, &gt, s as usize);
            eprintln!("x{s} {dev}: bicubic {pb:.2} dB, TEN {pt:.2} dB");
            assert!(pt - pb >= MARGIN_DB, "x{s} on {dev}: TEN {pt:.2} dB vs bicubic {pb:.2} dB, less than +{MARGIN_DB} dB");
        }
    }
}

/// What each shipped model scores on `tests/data/camera_256.png` (bicubic degradation at the
/// factor, border of ceil(factor) px), by the CPU reference: PSNR in dB. A retrained, blended or
/// damaged model moves its figure; whoever ships a new model updates its pin here (with the
/// gain its model card claims).
const PINS: &[(&str, &str, f64)] = &[
    ("x2", "2", PIN_X2),
    ("x3", "3", PIN_X3),
    ("x4", "4", PIN_X4),
    ("x2-noisy", "2", PIN_X2_NOISY),
    ("multi", "2.5", PIN_MULTI),
    ("multi-noisy", "2.5", PIN_MULTI_NOISY),
];
const PIN_X2: f64 = 31.4267;
const PIN_X3: f64 = 27.4239;
const PIN_X4: f64 = 25.5394;
const PIN_X2_NOISY: f64 = 30.8758;
const PIN_MULTI: f64 = 28.4291;
const PIN_MULTI_NOISY: f64 = 28.0177;

/// Every shipped model, run by the CPU reference at its factor (the multi-scale ones at x2.5),
/// scores its pin within 0.05 dB: losing part of a model's gain fails here, where the floors
/// above (bicubic + 0.5 dB) would still pass. Every shipped name has a pin.
#[test]
fn each_shipped_model_scores_its_pinned_psnr() {
    let names = Weights::shipped_names();
    let pinned: Vec<&str> = PINS.iter().map(|p| p.0).collect();
    assert!(names.iter().all(|n| pinned.contains(&n.as_str())), "shipped {names:?}, pinned {pinned:?}: pin every shipped model");
    let hr = camera();
    let (mut report, mut off) = (Vec::new(), Vec::new());
    for &(name, f, pin) in PINS {
        let w = Weights::shipped_named(name).unwrap_or_else(|| panic!("{name} is pinned but not shipped")).unwrap();
        let factor: ten::Factor = f.parse().unwrap();
        let (gt, low) = ten::degrade::degrade_by(&hr, factor, Degrade::Bicubic);
        let out = ten::network::enhance_cpu_to(&w, &low, (gt.w, gt.h));
        let p = psnr(&out, &gt, factor.value().ceil() as usize);
        report.push(format!("{name} x{f}: {p:.4} dB (pinned {pin:.4})"));
        if (p - pin).abs() > 0.05 {
            off.push(format!("{name} at x{f} scores {p:.4} dB on camera_256, pinned {pin:.4}"));
        }
    }
    eprintln!("{report:#?}");
    assert!(off.is_empty(), "off their pins by more than 0.05 dB: {off:#?}");
}

/// A flat frame stays flat up to its border: every output pixel equals the frame's interior
/// value within 0.05 gray levels (the border no longer sees the convolutions' zero padding), for
/// every shipped model (the one for noisy frames too), for black, mid-gray and white, on the GPU and the CPU, and the interior
/// within half a level of the input (the flat-input correction, src/net/flat.rs, removes the
/// offset of 0.9 to 2.3 levels on black the models have without it).
#[test]
fn flat_frames_stay_flat_up_to_the_border() {
    let e = common::engine();
    for (name, w) in all_shipped() {
        let s = w.scale;
        let net = GpuNet::new(e, &w).unwrap();
        let ws = Workspace::new(e, 300).unwrap();
        for (level, max_offset) in [(0u8, 0.5f32), (128, 0.5), (255, 0.5)] {
            let v = level as f32 / 255.0;
            let low = ten::Plane::new(23, 17, vec![v; 23 * 17]);
            for (dev, out) in [("GPU", enhance(e, &net, &ws, &low).unwrap()), ("CPU reference", enhance_cpu(&w, &low))] {
                assert_eq!((out.w, out.h), (23 * s as usize, 17 * s as usize));
                let at = |i: usize| out.data[i].clamp(0.0, 1.0) * 255.0;
                let centre = at(out.h / 2 * out.w + out.w / 2);
                let offset = (centre - level as f32).abs();
                assert!(offset <= max_offset, "{name} {dev}, flat {level}: interior at {centre:.3}, more than {max_offset} levels off");
                let (i, worst) =
                    (0..out.data.len()).map(|i| (i, (at(i) - centre).abs())).fold((0, 0.0f32), |a, b| if b.1 > a.1 { b } else { a });
                assert!(
                    worst <= 0.05,
                    "{name} {dev}, flat {level}: pixel ({}, {}) at {:.3} differs from the interior ({centre:.3}) by {worst:.3} levels",
                    i % out.w,
                    i / out.w,
                    at(i)
                );
            }
        }
    }
}

/// Noise at every factor: on the thermal-like scene with noise of sigma 2 levels, the shipped
/// multi-scale model for noisy frames (which `--model auto` gives noisy frames from x1.5 to x4
/// but x2) beats bicubic by at least 0.5 dB at x2.5, x3, x3.5 and x4, where the clean per-scale
/// models sharpen the noise (GPU; the CPU reference is the same network, held to it elsewhere).
#[test]
fn the_multi_scale_noisy_model_serves_noisy_frames_at_every_factor() {
    use ten::net::select::{noisy_name, Need};
    let noisy = Weights::shipped_named("multi_noisy").expect("ten_multi_noisy.safetensors is shipped").unwrap();
    let e = common::engine();
    let ws = Workspace::new(e, 300).unwrap();
    let net = GpuNet::new(e, &noisy).unwrap();
    for f in ["2.5", "3", "3.5", "4"] {
        let factor: ten::Factor = f.parse().unwrap();
        assert_eq!(noisy_name(Need::Factor(factor)).as_deref(), Some("multi_noisy"), "x{f}");
        let (gt, low) = ten::degrade::degrade_by(&thermal_scene(256, 192), factor, Degrade::Bicubic);
        let low = ten::degrade::add_noise(&low, 2.0, 3);
        let border = factor.value().ceil() as usize;
        let pb = psnr(&low.resize(gt.w, gt.h), &gt, border);
        let pn = psnr(&ten::network::enhance_to(e, &net, &ws, &low, (gt.w, gt.h)).unwrap(), &gt, border);
        eprintln!("noise 2, x{f}: bicubic {pb:.2} dB, multi-scale noisy model {pn:.2}");
        assert!(pn - pb >= 0.5, "x{f}: {pn:.2} dB vs bicubic {pb:.2}");
    }
    assert_eq!(noisy_name(Need::Factor(ten::Factor::int(2))).as_deref(), Some("x2_noisy"), "x2 keeps its own");
}

/// The clean default between and below the shipped factors: `--model auto|clean` runs the
/// per-scale model of the whole factor above (at least x2) and area-downscales its output
/// (`Strategy::Native`, measured on `val/` and `thermal-val/`, docs/results.md); x2, x3 and x4
/// keep their own models; past x4 the x4 model runs, then bicubic the rest of the way; a model
/// asked for by name runs at the factor (direct), as before.
#[test]
fn the_clean_default_between_and_below_the_shipped_factors_is_the_model_above_then_the_downscale() {
    use ten::net::select::{clean_name, select, ModelChoice, Need, Strategy};
    let need = |f: &str| Need::Factor(f.parse().unwrap());
    for (f, n) in [("1.1", 2), ("1.5", 2), ("1.75", 2), ("2.25", 3), ("2.5", 3), ("8/3", 3), ("3.5", 4), ("3.75", 4)] {
        let m = select(None, need(f), &ModelChoice::Auto).unwrap_or_else(|e| panic!("x{f}: {e}"));
        assert_eq!((m.main_name.as_str(), m.strategy), (format!("shipped x{n}").as_str(), Strategy::Native(n)), "x{f}");
        // The model for noisy frames the same way below x3 (x2's own below x2, the multi-scale
        // one above), and at the factor itself from x3 to x4.
        let noisy = if n == 2 { "shipped x2-noisy" } else { "shipped multi-noisy" };
        let st = if n <= 3 { Strategy::Native(n) } else { Strategy::Direct };
        assert_eq!((m.noisy_name.as_deref(), m.noisy_strategy), (Some(noisy), st), "x{f}, noisy frames");
        assert_eq!(clean_name(need(f)), Some(format!("x{n}")), "x{f}");
    }
    for s in ["2", "3", "4"] {
        let m = select(None, need(s), &ModelChoice::Clean).unwrap();
        assert_eq!((m.main_name, m.strategy), (format!("shipped x{s}"), Strategy::Direct), "x{s}");
    }
    for f in ["4.5", "6", "8"] {
        let past = select(None, need(f), &ModelChoice::Clean).unwrap_or_else(|e| panic!("x{f}: {e}"));
        assert_eq!((past.main_name.as_str(), past.strategy), ("shipped x4", Strategy::NativeUp(4)), "x{f}: x4, then bicubic");
    }
    let named = select(None, need("2.5"), &ModelChoice::Named("multi".into())).unwrap();
    assert_eq!((named.main_name.as_str(), named.strategy), ("shipped multi", Strategy::Direct), "by name it runs at the factor");
}

/// The strategy runs what it says on both backends and with both downscales: the runner's x1.5
/// and x2.5 outputs are the native model's x2 and x3 outputs downscaled (GPU within 1e-4 of the
/// CPU reference, which is exactly its twin's Lanczos-2 or area downscale of the reference
/// output), and they beat bicubic on a crop of the photo by the margin.
#[test]
fn the_native_strategy_is_the_model_above_then_the_downscale() {
    use ten::net::select::{Downscale, Strategy};
    use ten::runner::Runner;
    for (f, n, down) in [("1.5", 2usize, Downscale::Lanczos), ("2.5", 3, Downscale::Lanczos), ("1.5", 2, Downscale::Area)] {
        let factor: ten::Factor = f.parse().unwrap();
        let w = Weights::shipped(n as u32).unwrap().unwrap();
        // A 160x120 crop keeps the CPU reference's x3 pass short.
        let (gt, low) = ten::degrade::degrade_by(&camera().crop(48, 64, 160, 120), factor, Degrade::Bicubic);
        let target = ten::Target::Factor(factor);
        let cpu = Runner::cpu(w.clone(), None).with_target(target).with_strategy(Strategy::Native(n)).with_downscale(down);
        let gpu = Runner::on(Box::new(ten::engine::Engine::new(&Default::default(), ten::kernels::all()).unwrap()), w.clone(), 64 << 20)
            .unwrap()
            .with_target(target)
            .with_strategy(Strategy::Native(n))
            .with_downscale(down);
        let (oc, og) = (cpu.enhance(&low).unwrap(), gpu.enhance(&low).unwrap());
        assert_eq!((oc.w, oc.h), (gt.w, gt.h), "x{f}: output size");
        let native = ten::network::enhance_cpu_to(&w, &low, (low.w * n, low.h * n));
        let twin = match down {
            Downscale::Lanczos => native.lanczos_to(gt.w, gt.h, ten::kernels::lanczos::LOBES),
            Downscale::Area => native.area_to(gt.w, gt.h),
        };
        let what = format!("x{f}, {}", down.name());
        common::assert_close(&format!("{what}: CPU runner vs downscale of the x{n} reference"), &twin.data, &oc.data, 0.0, 0.0);
        common::assert_close(&format!("{what}: GPU runner vs CPU runner"), &oc.data, &og.data, 1e-4, 0.0);
        let border = factor.value().ceil() as usize;
        let pb = psnr(&low.resize(gt.w, gt.h), &gt, border);
        for (dev, out) in [("GPU", &og), ("CPU reference", &oc)] {
            let pt = psnr(out, &gt, border);
            eprintln!("{what} {dev}: bicubic {pb:.2} dB, x{n} + downscale {pt:.2}");
            assert!(pt - pb >= MARGIN_DB, "{what} on {dev}: {pt:.2} dB vs bicubic {pb:.2}");
        }
    }
}

/// Past x4: the x4 model's output, then bicubic the rest of the way (CPU exactly the reference's
/// x4 output resized by `cpu::bicubic`; GPU within 1e-4 of it).
#[test]
fn past_x4_the_x4_model_runs_then_bicubic() {
    use ten::net::select::Strategy;
    use ten::runner::Runner;
    let w = Weights::shipped(4).unwrap().unwrap();
    let factor: ten::Factor = "5".parse().unwrap();
    let (gt, low) = ten::degrade::degrade_by(&camera().crop(48, 64, 160, 120), factor, Degrade::Bicubic);
    let target = ten::Target::Factor(factor);
    let cpu = Runner::cpu(w.clone(), None).with_target(target).with_strategy(Strategy::NativeUp(4));
    let engine = ten::engine::Engine::new(&Default::default(), ten::kernels::all()).unwrap();
    let gpu = Runner::on(Box::new(engine), w.clone(), 64 << 20).unwrap().with_target(target).with_strategy(Strategy::NativeUp(4));
    let (oc, og) = (cpu.enhance(&low).unwrap(), gpu.enhance(&low).unwrap());
    assert_eq!((oc.w, oc.h), (gt.w, gt.h), "output size");
    let twin = ten::network::enhance_cpu_to(&w, &low, (low.w * 4, low.h * 4)).resize(gt.w, gt.h);
    common::assert_close("x5 CPU runner vs bicubic of the x4 reference", &twin.data, &oc.data, 0.0, 0.0);
    common::assert_close("x5 GPU runner vs CPU runner", &oc.data, &og.data, 1e-4, 0.0);
}

/// An output size whose x factor is past the model's own and whose y factor is short of it
/// (here 5 and 3 with the x4 model): the x4 output grows to the wider side by bicubic, then the
/// Lanczos downscale takes it to the height (CPU exactly that on the reference's x4 output; GPU
/// within 1e-4 of it), and the runner says so ([`Runner::strategy_of`]).
#[test]
fn an_aspect_change_across_the_native_factor_grows_then_downscales() {
    use ten::net::select::Strategy;
    use ten::runner::Runner;
    let w = Weights::shipped(4).unwrap().unwrap();
    let low = camera().crop(48, 64, 40, 30);
    let target = ten::Target::Size(200, 90);
    let cpu = Runner::cpu(w.clone(), None).with_target(target).with_strategy(Strategy::NativeUp(4));
    let engine = ten::engine::Engine::new(&Default::default(), ten::kernels::all()).unwrap();
    let gpu = Runner::on(Box::new(engine), w.clone(), 64 << 20).unwrap().with_target(target).with_strategy(Strategy::NativeUp(4));
    let out = target.checked_resize(40, 30).unwrap();
    assert_eq!(cpu.strategy_of((40, 30), out, false), Strategy::NativeUpDown(4));
    assert_eq!(
        cpu.strategy_of((40, 30), target.checked_resize(40, 30).unwrap(), true),
        Strategy::NativeUpDown(4),
        "no model for noisy frames: the main one's"
    );
    let (oc, og) = (cpu.enhance(&low).unwrap(), gpu.enhance(&low).unwrap());
    assert_eq!((oc.w, oc.h, og.w, og.h), (200, 90, 200, 90), "output sizes");
    let twin = ten::network::enhance_cpu_to(&w, &low, (160, 120)).resize(200, 120).lanczos_to(200, 90, ten::kernels::lanczos::LOBES);
    common::assert_close("200x90 CPU runner vs bicubic then Lanczos of the x4 reference", &twin.data, &oc.data, 0.0, 0.0);
    common::assert_close("200x90 GPU runner vs CPU runner", &oc.data, &og.data, 1e-4, 0.0);
    // The other ways a native factor meets a frame's size.
    let at = |ow, oh| cpu.strategy_of((40, 30), ten::Target::Size(ow, oh).checked_resize(40, 30).unwrap(), false);
    assert_eq!((at(160, 120), at(150, 100), at(170, 130)), (Strategy::Direct, Strategy::Native(4), Strategy::NativeUp(4)));
}

/// The clean multi-scale model, asked for by name, still beats bicubic at x2.5 and x3.5 on the
/// photo by the margin, GPU and CPU reference.
#[test]
fn the_multi_scale_model_by_name_beats_bicubic_between_the_whole_factors() {
    let multi = Weights::shipped_named("multi").expect("ten_multi.safetensors is shipped").unwrap();
    let e = common::engine();
    let ws = Workspace::new(e, 400).unwrap();
    let net = GpuNet::new(e, &multi).unwrap();
    for f in ["2.5", "3.5"] {
        let factor: ten::Factor = f.parse().unwrap();
        let (gt, low) = ten::degrade::degrade_by(&camera(), factor, Degrade::Bicubic);
        let border = factor.value().ceil() as usize;
        let pb = psnr(&low.resize(gt.w, gt.h), &gt, border);
        let outs = [
            ("GPU", ten::network::enhance_to(e, &net, &ws, &low, (gt.w, gt.h)).unwrap()),
            ("CPU reference", ten::network::enhance_cpu_to(&multi, &low, (gt.w, gt.h))),
        ];
        for (dev, out) in outs {
            let pm = psnr(&out, &gt, border);
            eprintln!("x{f} {dev}: bicubic {pb:.2} dB, multi-scale model {pm:.2}");
            assert!(pm - pb >= MARGIN_DB, "x{f} on {dev}: {pm:.2} dB vs bicubic {pb:.2}");
        }
    }
}
