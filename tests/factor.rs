//! Factors and the degradations at any factor: parsing, the sizes they give, and that a whole
//! factor gives exactly the integer protocol's sizes and pixels.

mod common;

use ten::degrade::{decimate, decimate_to, degrade, degrade_by, downscale_aa, downscale_to, Degrade};
use ten::{Factor, FactorRange, Plane};

#[test]
fn factors_parse_as_numbers_or_fractions_within_their_range() {
    let f = |s: &str| s.parse::<Factor>();
    assert_eq!(f("2").unwrap().integer(), Some(2));
    assert_eq!(f("2.5").unwrap().value(), 2.5);
    assert!((f("8/3").unwrap().value() - 8.0 / 3.0).abs() < 1e-15);
    assert_eq!(f("8/3").unwrap().to_string(), "2.6667");
    for bad in ["1", "0.5", "8.01", "9", "x2", "2/0", "nan", ""] {
        let e = f(bad).unwrap_err();
        assert!(e.contains(bad) || bad.is_empty(), "{bad}: {e}");
    }
    let r: FactorRange = "1.5..4".parse().unwrap();
    assert_eq!((r.lo.value(), r.hi.value(), r.single()), (1.5, 4.0, None));
    assert_eq!(r.to_string(), "1.5..4");
    assert!("4..1.5".parse::<FactorRange>().is_err());
    assert_eq!("3".parse::<FactorRange>().unwrap().single(), Some(Factor::int(3)));
}

#[test]
fn sizes_round_and_whole_factors_are_exact() {
    let f: Factor = "2.5".parse().unwrap();
    assert_eq!((f.out_len(13), f.out_len(7), f.low_len(101), f.low_len(100)), (33, 18, 40, 40));
    let third: Factor = "8/3".parse().unwrap();
    // 24 / (8/3) is 9 exactly, though f64 division may fall a hair below.
    assert_eq!((third.low_len(24), third.out_len(9)), (9, 24));
    for s in 2..=8usize {
        let f = Factor::int(s);
        for n in [1usize, 7, 64, 641] {
            assert_eq!((f.out_len(n), f.low_len(n)), (n * s, n / s));
        }
    }
}

#[test]
fn degradations_at_a_whole_factor_are_the_integer_protocol() {
    let hr = Plane::new(61, 47, common::rand_vec(5, 61 * 47, 0.0, 1.0));
    for s in [2usize, 3, 4] {
        for how in [Degrade::Bicubic, Degrade::Gaussian] {
            assert_eq!(degrade(&hr, s, how), degrade_by(&hr, Factor::int(s), how), "x{s} {how:?}");
        }
        let gt = hr.crop(0, 0, hr.w / s * s, hr.h / s * s);
        assert_eq!(downscale_aa(&gt, s), downscale_to(&gt, gt.w / s, gt.h / s));
        assert_eq!(decimate(&gt, s), decimate_to(&gt, gt.w / s, gt.h / s));
    }
}

/// At x2.5 the low-resolution side is floor(side / 2.5) and the ground truth round(that x 2.5);
/// a flat image stays flat through both protocols (weights normalised, bilinear centres), and a
/// ramp keeps its mean (no shift: the samples sit at the centres of their footprints).
#[test]
fn degradations_at_any_factor_keep_flat_images_flat_and_centres_centred() {
    let f: Factor = "2.5".parse().unwrap();
    let flat = Plane::new(53, 31, vec![0.4; 53 * 31]);
    for how in [Degrade::Bicubic, Degrade::Gaussian] {
        let (gt, lr) = degrade_by(&flat, f, how);
        assert_eq!((gt.w, gt.h, lr.w, lr.h), (53, 30, 21, 12), "{how:?}");
        assert!(lr.data.iter().all(|v| (v - 0.4).abs() < 1e-6), "{how:?}");
    }
    // A ramp in x: the mean of a decimation equals the ramp's mean (up to edge clamping).
    let w = 50;
    let ramp = Plane::new(w, 4, (0..w * 4).map(|i| (i % w) as f32 / w as f32).collect());
    let lr = decimate_to(&ramp, 20, 2);
    for (o, v) in lr.data[..20].iter().enumerate() {
        let centre = (o as f64 + 0.5) * 2.5 - 0.5;
        assert!((*v as f64 - centre / w as f64).abs() < 1e-6, "sample {o}: {v} vs the ramp at {centre}");
    }
}
