//! PSNR and SSIM against known values: a fixed perturbation, and scikit-image's numbers
//! (tests/data/make_metrics_golden.py).

use ten::metrics::{psnr, ssim};
use ten::Plane;

#[test]
fn psnr_of_a_fixed_perturbation() {
    let a = Plane::new(10, 8, vec![100.0 / 255.0; 80]);
    let mut b = a.clone();
    for v in &mut b.data {
        *v += 1.0 / 255.0;
    }
    // MSE 1 level^2: 10 log10(255^2) = 48.1308 dB.
    assert!((psnr(&a, &b, 0) - 48.130804).abs() < 1e-4, "{}", psnr(&a, &b, 0));
    // Only the border differs: excluded, identical.
    let mut c = a.clone();
    c.data[0] = 0.0;
    assert!(psnr(&a, &c, 1).is_infinite());
    assert!(psnr(&a, &c, 0) < 40.0);
}

#[test]
fn psnr_and_ssim_match_scikit_image() {
    let v: serde_json::Value = serde_json::from_str(include_str!("data/metrics_golden.json")).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    for c in cases {
        let (w, h, border) = (c["w"].as_u64().unwrap() as usize, c["h"].as_u64().unwrap() as usize, c["border"].as_u64().unwrap() as usize);
        let p = |k: &str| Plane::new(w, h, c[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32 / 255.0).collect());
        let (a, b) = (p("a"), p("b"));
        let (es, ep) = (c["ssim"].as_f64().unwrap(), c["psnr"].as_f64().unwrap());
        let (gs, gp) = (ssim(&a, &b, border), psnr(&a, &b, border));
        assert!((gs - es).abs() < 1e-6, "SSIM {w}x{h} border {border}: expected {es}, actual {gs}");
        assert!((gp - ep).abs() < 1e-6, "PSNR {w}x{h} border {border}: expected {ep}, actual {gp}");
    }
}
