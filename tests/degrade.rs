//! Noise on the low-resolution input (`ten eval --noise`) and the training mixture (`--mix`):
//! seeded, of the stated strength, and with the clean protocols as the mixture's first copies.

mod common;

use std::path::Path;

use ten::degrade::{add_noise, degrade, Degrade};
use ten::train::data::{load_pairs, Mix};
use ten::Plane;

fn gray_png(path: &Path, w: u32, h: u32) {
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 7 + y * 13 + (x * y) % 11) % 256) as u8])).save(path).unwrap();
}

#[test]
fn add_noise_is_seeded_and_has_the_stated_sigma() {
    let p = Plane::new(301, 207, vec![0.5; 301 * 207]);
    assert_eq!(add_noise(&p, 0.0, 9), p);
    let a = add_noise(&p, 2.0, 9);
    assert_eq!(a, add_noise(&p, 2.0, 9), "same seed, same noise");
    assert_ne!(a, add_noise(&p, 2.0, 10), "another seed, other noise");
    let n = a.data.len() as f64;
    let mean = a.data.iter().map(|&v| v as f64).sum::<f64>() / n;
    let sd = (a.data.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt() * 255.0;
    assert!((mean - 0.5).abs() < 0.002, "mean {mean}");
    assert!((sd - 2.0).abs() < 0.1, "sigma {sd} levels, expected 2");
    // Clamped like a sensor's output.
    let black = add_noise(&Plane::new(64, 64, vec![0.0; 4096]), 5.0, 1);
    assert!(black.data.iter().all(|&v| (0.0..=1.0).contains(&v)));
}

#[test]
fn mix_gives_clean_protocols_first_then_seeded_noisy_copies() {
    let d = tempfile::tempdir().unwrap();
    gray_png(&d.path().join("a.png"), 61, 47);
    gray_png(&d.path().join("b.png"), 40, 52);
    let m = Mix::default();
    assert_eq!(m.noise_min, 0.0);
    let got =
        load_pairs(d.path(), &ten::train::data::Scales::One(ten::image::factor::Factor::int(3)), Degrade::Bicubic, 0, 15, Some((m, 5)))
            .unwrap();
    assert_eq!(got.pairs.len(), 2 * m.variants);
    let hr = ten::imageio::load(&d.path().join("a.png"), Default::default(), ten::imageio::Range::Full).unwrap().luma;
    for (j, how) in [(0, Degrade::Bicubic), (1, Degrade::Gaussian)] {
        let (gt, low) = degrade(&hr, 3, how);
        assert_eq!(got.pairs[j].low, low, "copy {j} is the clean {how:?} protocol");
        assert_eq!(got.pairs[j].gt, gt);
    }
    for j in 2..m.variants {
        assert_ne!(got.pairs[j].low, got.pairs[0].low, "copy {j} is another draw");
        assert_eq!((got.pairs[j].low.w, got.pairs[j].low.h), (20, 15));
    }
    let again =
        load_pairs(d.path(), &ten::train::data::Scales::One(ten::image::factor::Factor::int(3)), Degrade::Bicubic, 0, 15, Some((m, 5)))
            .unwrap();
    assert!(again.pairs.iter().zip(&got.pairs).all(|(a, b)| a.low == b.low), "seeded");
}

/// With a noise floor (`--mix-noise LO..HI`, LO > 0: a model for noisy frames) no copy is clean:
/// copies 0 and 1 are drawn like the others, and every copy's noise, measured against the clean
/// degradation it was drawn from, lies in LO..HI.
#[test]
fn mix_with_a_noise_floor_has_no_clean_copy() {
    let d = tempfile::tempdir().unwrap();
    gray_png(&d.path().join("a.png"), 240, 180);
    // A fixed blur, so the clean degradation behind each copy is one of two known planes.
    let m = Mix { variants: 4, blur: (0.5, 0.5), noise: 3.0, noise_min: 1.5 };
    let got =
        load_pairs(d.path(), &ten::train::data::Scales::One(ten::image::factor::Factor::int(2)), Degrade::Bicubic, 0, 15, Some((m, 5)))
            .unwrap();
    let hr = ten::imageio::load(&d.path().join("a.png"), Default::default(), ten::imageio::Range::Full).unwrap().luma;
    let clean = [degrade(&hr, 2, Degrade::Bicubic).1, degrade(&hr, 2, Degrade::Gaussian).1];
    for (j, pair) in got.pairs.iter().enumerate() {
        // The noise sigma against the nearer clean plane (levels); clamping at 0 and 1 only
        // shrinks it, and this image keeps away from both ends in few pixels.
        let sigma = clean
            .iter()
            .map(|c| {
                let n = c.data.len() as f64;
                (pair.low.data.iter().zip(&c.data).map(|(&a, &b)| ((a - b) as f64).powi(2)).sum::<f64>() / n).sqrt() * 255.0
            })
            .fold(f64::INFINITY, f64::min);
        assert!((1.3..=3.1).contains(&sigma), "copy {j}: noise sigma {sigma:.2} levels, expected 1.5..3");
    }
    let floorless = Mix { noise_min: 0.0, ..m };
    let got = load_pairs(
        d.path(),
        &ten::train::data::Scales::One(ten::image::factor::Factor::int(2)),
        Degrade::Bicubic,
        0,
        15,
        Some((floorless, 5)),
    )
    .unwrap();
    assert_eq!(got.pairs[0].low, clean[0], "without a floor copy 0 is the clean bicubic protocol");
}

#[test]
fn eval_noise_lowers_bicubic_psnr_and_is_reported() {
    let d = tempfile::tempdir().unwrap();
    // A smooth ramp: bicubic is near-perfect on it, so the noise dominates the error.
    image::GrayImage::from_fn(64, 48, |x, y| image::Luma([(x * 3 + y * 2) as u8])).save(d.path().join("a.png")).unwrap();
    let run = |noise: &str| {
        let o = common::cli::bin()
            .args(["eval", "--data", d.path().to_str().unwrap(), "--device", "cpu", "--json", "--quiet", "--noise", noise])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["noise_sigma_levels"].as_f64(), Some(noise.parse().unwrap()));
        v["mean"]["psnr_bicubic"].as_f64().unwrap()
    };
    let (clean, noisy) = (run("0"), run("4"));
    assert!(noisy < clean - 0.5, "noise 4 levels: bicubic {noisy:.2} dB vs clean {clean:.2} dB");
}

/// A 16-bit frame whose scene spans 255 counts (a raw LWIR frame spans about 120): training and
/// `ten eval` see it stretched min..max, as `enhance` does, so it trains and scores exactly like
/// the 8-bit frame of the same levels instead of as a near-black one.
#[test]
fn sixteen_bit_frames_train_and_evaluate_stretched_like_enhance() {
    let (d8, d16) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let level = |x: u32, y: u32| {
        if x == 0 && y == 0 {
            0
        } else if x == 1 && y == 0 {
            255
        } else {
            (x * 7 + y * 13 + (x * y) % 11) % 256
        }
    };
    image::GrayImage::from_fn(48, 40, |x, y| image::Luma([level(x, y) as u8])).save(d8.path().join("a.png")).unwrap();
    image::ImageBuffer::<image::Luma<u16>, _>::from_fn(48, 40, |x, y| image::Luma([(30_000 + level(x, y)) as u16]))
        .save(d16.path().join("a.png"))
        .unwrap();
    let (p8, p16) = (
        load_pairs(d8.path(), &ten::train::data::Scales::One(ten::image::factor::Factor::int(2)), Degrade::Bicubic, 0, 15, None).unwrap(),
        load_pairs(d16.path(), &ten::train::data::Scales::One(ten::image::factor::Factor::int(2)), Degrade::Bicubic, 0, 15, None).unwrap(),
    );
    let (g8, g16) = (&p8.pairs[0].gt, &p16.pairs[0].gt);
    let worst = g8.data.iter().zip(&g16.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "16-bit ground truth differs from the 8-bit one by {worst} (of 1)");
    let run = |d: &Path| {
        let o = common::cli::ten(&["eval", "--data", common::cli::s(d), "--json", "--device", "cpu"]);
        assert!(o.status.success(), "{}", common::cli::stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (v["mean"]["psnr_bicubic"].as_f64().unwrap(), v["mean"]["psnr_ten"].as_f64().unwrap())
    };
    let ((b8, t8), (b16, t16)) = (run(d8.path()), run(d16.path()));
    assert!((b8 - b16).abs() < 0.01 && (t8 - t16).abs() < 0.01, "8-bit {b8:.3}/{t8:.3} dB, 16-bit {b16:.3}/{t16:.3} dB");
}

/// A smooth frame (a ramp and a slow wave) with seeded noise of known sigma, in [0, 1].
fn noisy_frame(w: usize, h: usize, sigma: f64, seed: u64) -> Plane {
    let clean =
        Plane::new(w, h, (0..w * h).map(|i| 0.3 + 0.4 * (i % w) as f32 / w as f32 + 0.05 * ((i / w) as f32 * 0.05).sin()).collect());
    add_noise(&clean, sigma, seed)
}

#[test]
fn noise_sigma_reads_the_noise_of_smooth_frames() {
    use ten::degrade::noise_sigma;
    for sigma in [1.0, 2.0, 5.0] {
        let got = noise_sigma(&noisy_frame(160, 120, sigma, 3));
        assert!((got - sigma).abs() < 0.1 * sigma, "sigma {sigma} levels read as {got}");
    }
    assert!(noise_sigma(&noisy_frame(160, 120, 0.0, 3)) < 0.05, "a clean smooth frame reads as noisy");
    assert_eq!(noise_sigma(&Plane::new(2, 9, vec![0.5; 18])), 0.0, "too small to measure");
    // Below 16 blocks of 16x16 responses the median over all pixels measures.
    let small = noisy_frame(40, 30, 2.0, 5);
    assert!((noise_sigma(&small) - 2.0).abs() < 0.3, "a 40x30 frame with sigma 2 reads as {}", noise_sigma(&small));
}

/// Texture is not noise: a frame whose left three quarters carry a fine, strong pattern (which
/// the mask does not cancel) and whose right quarter is smooth reads as clean, and with noise
/// of sigma 2 it reads 2 within 15 % (the flattest blocks see the noise alone, but with a
/// quarter of the blocks smooth the 5th percentile of all is a higher one of theirs); the same pattern over
/// the whole frame does read high, which is the estimator's documented limit.
#[test]
fn noise_sigma_is_not_fooled_by_texture_beside_smooth_areas() {
    use ten::degrade::noise_sigma;
    let (w, h) = (192, 128);
    let textured = |x: usize, y: usize| 0.5 + 0.15 * ((x as f32 * 2.1).sin() * (y as f32 * 1.7).cos());
    let smooth = noisy_frame(w, h, 0.0, 1);
    let mixed = Plane::new(w, h, (0..w * h).map(|i| if i % w < 3 * w / 4 { textured(i % w, i / w) } else { smooth.data[i] }).collect());
    let all = Plane::new(w, h, (0..w * h).map(|i| textured(i % w, i / w)).collect());
    let clean = noise_sigma(&mixed);
    assert!(clean < 0.2, "texture beside a smooth quarter reads as {clean} levels of noise");
    let noisy = noise_sigma(&add_noise(&mixed, 2.0, 9));
    assert!((noisy - 2.0).abs() < 0.3, "sigma 2 over texture and a smooth quarter reads as {noisy}");
    assert!(noise_sigma(&all) > 5.0, "texture everywhere reads as {} (the documented limit)", noise_sigma(&all));
}

/// `--mix-noise auto` (the adapt preset): twice the median frame's noise, rounded to 0.1, and 0
/// for clean frames (flat, a ramp, a smooth wave rounded to 8 bits).
#[test]
fn mix_noise_auto_is_twice_the_median_noise_of_the_frames() {
    use ten::train::data::estimate_mix_noise;
    let d = tempfile::tempdir().unwrap();
    for (i, sigma) in [1.0, 1.5, 4.0].iter().enumerate() {
        let p = noisy_frame(96, 80, *sigma, 10 + i as u64);
        image::GrayImage::from_fn(96, 80, |x, y| image::Luma([(p.at(x as usize, y as usize) * 255.0).round() as u8]))
            .save(d.path().join(format!("f{i}.png")))
            .unwrap();
    }
    let est = estimate_mix_noise(d.path()).unwrap();
    assert_eq!(est.frames, 3);
    assert!((est.median_sigma - 1.5).abs() < 0.2, "median sigma {} (frames of 1, 1.5, 4 levels)", est.median_sigma);
    assert!((est.level - 2.0 * est.median_sigma).abs() <= 0.05 + 1e-9, "level {} for median {}", est.level, est.median_sigma);
    let clean = tempfile::tempdir().unwrap();
    image::GrayImage::from_pixel(64, 48, image::Luma([90])).save(clean.path().join("a.png")).unwrap();
    let p = noisy_frame(64, 48, 0.0, 0);
    image::GrayImage::from_fn(64, 48, |x, y| image::Luma([(p.at(x as usize, y as usize) * 255.0).round() as u8]))
        .save(clean.path().join("b.png"))
        .unwrap();
    image::GrayImage::from_fn(64, 48, |x, _| image::Luma([(x * 2) as u8])).save(clean.path().join("c.png")).unwrap();
    assert_eq!(estimate_mix_noise(clean.path()).unwrap().level, 0.0, "clean frames get a noiseless mixture");
    assert!(estimate_mix_noise(&d.path().join("missing")).is_err());
}

/// Both protocols commute with the eight flips and transposes for every scale (the training
/// augmentation and `--method ten-x8` rely on it): degrading a flipped image gives the flipped
/// degraded image. Decimation that kept pixel s/2 of each block broke this at even s.
#[test]
fn degradations_commute_with_flips_and_transposes() {
    use ten::dihedral::{apply, COUNT};
    let gt = Plane::new(48, 36, common::rand_vec(3, 48 * 36, 0.0, 1.0));
    for s in [2, 3, 4] {
        for how in [Degrade::Bicubic, Degrade::Gaussian] {
            let (_, low) = degrade(&gt, s, how);
            for k in 0..COUNT {
                let (_, low_k) = degrade(&apply(&gt, k), s, how);
                let want = apply(&low, k);
                let worst = want.data.iter().zip(&low_k.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
                assert!(worst < 1e-5, "x{s} {how:?}, view {k}: degrading the view differs from the degraded view's view by {worst}");
            }
        }
    }
}
