//! Weights: the architecture's counts, He initialisation, the safetensors round trip, and the
//! loader's rejection of every malformed file with a message naming the file and the reason.

use std::path::Path;

use ten::model::{macs_per_pixel, param_count, slots, Weights};

#[test]
fn architecture_counts_match_the_paper() {
    assert_eq!(macs_per_pixel(), 63_840);
    assert_eq!(param_count(), 64 * 49 + 64 + 32 * 64 * 25 + 32 + 32 * 32 * 9 + 32 + 32 * 9 + 1);
}

#[test]
fn he_init_is_seeded_and_has_the_right_spread() {
    let a = Weights::he_init(2, 42);
    assert_eq!(a.params, Weights::he_init(2, 42).params, "same seed, same weights");
    assert_ne!(a.params, Weights::he_init(2, 43).params);
    for (i, s) in slots().iter().enumerate() {
        let (w, b) = a.layer(i);
        let var = w.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / w.len() as f64;
        let expect = 2.0 / (s.f.cin * s.f.k * s.f.k) as f64;
        // Sample variance of n normals: relative error ~ sqrt(2/n); n >= 288.
        assert!((var / expect - 1.0).abs() < 6.0 * (2.0 / w.len() as f64).sqrt(), "layer {i}: variance {var}, expected {expect}");
        assert!(b.iter().all(|&v| v == 0.0));
    }
}

#[test]
fn safetensors_round_trip_keeps_weights_and_metadata() {
    let mut w = Weights::he_init(3, 1);
    w.meta.insert("recipe".into(), "test".into());
    let extra = vec![("opt.m".to_string(), vec![1.0, 2.0])];
    let bytes = w.to_bytes(&extra).unwrap();
    let (back, ex) = Weights::from_bytes(&bytes, Path::new("mem")).unwrap();
    assert_eq!(back.scale, 3);
    assert_eq!(back.params, w.params);
    assert_eq!(back.meta.get("recipe").map(String::as_str), Some("test"));
    assert_eq!(ex, extra);
}

/// Builds a file from named tensors (dtype, shape, raw bytes) and metadata.
fn file(tensors: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)>, meta: &[(&str, &str)]) -> Vec<u8> {
    let views: Vec<(String, safetensors::tensor::TensorView)> =
        tensors.iter().map(|(n, d, s, b)| (n.clone(), safetensors::tensor::TensorView::new(*d, s.clone(), b).unwrap())).collect();
    let m = meta.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    safetensors::serialize(views, Some(m)).unwrap()
}

fn good_tensors() -> Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> {
    let w = Weights::he_init(2, 0);
    let mut v = Vec::new();
    for (i, s) in slots().iter().enumerate() {
        let (wt, b) = w.layer(i);
        let n = format!("c{}", i + 1);
        v.push((format!("{n}.weight"), safetensors::Dtype::F32, vec![s.f.cout, s.f.cin, s.f.k, s.f.k], bytemuck::cast_slice(wt).to_vec()));
        v.push((format!("{n}.bias"), safetensors::Dtype::F32, vec![s.f.cout], bytemuck::cast_slice(b).to_vec()));
    }
    v
}

const META: &[(&str, &str)] = &[("format_version", "1"), ("scale", "2")];

fn rejects(bytes: &[u8], needle: &str) {
    match Weights::from_bytes(bytes, Path::new("bad.safetensors")) {
        Ok(_) => panic!("accepted a file that should fail with {needle:?}"),
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("bad.safetensors") && m.contains(needle), "message {m:?} lacks {needle:?}");
        }
    }
}

#[test]
fn loader_accepts_the_reference_file() {
    assert!(Weights::from_bytes(&file(good_tensors(), META), Path::new("ok")).is_ok());
}

#[test]
fn loader_rejects_truncated_files() {
    let b = file(good_tensors(), META);
    rejects(&b[..b.len() - 100], "not a valid safetensors");
    rejects(&b[..5], "not a valid safetensors");
    rejects(b"", "not a valid safetensors");
}

#[test]
fn loader_rejects_wrong_names_shapes_dtypes_and_values() {
    let mut t = good_tensors();
    t[2].0 = "conv2.weight".into();
    rejects(&file(t, META), "missing tensor c2.weight");

    let mut t = good_tensors();
    t[0].2 = vec![64, 1, 49];
    rejects(&file(t, META), "shape");

    let mut t = good_tensors();
    // The right shape in half precision.
    t[1] = ("c1.bias".into(), safetensors::Dtype::F16, vec![64], vec![0u8; 128]);
    rejects(&file(t, META), "expected F32");

    for bad in [f32::NAN, f32::INFINITY] {
        let mut t = good_tensors();
        t[4].3[0..4].copy_from_slice(&bad.to_le_bytes());
        rejects(&file(t, META), "non-finite");
    }

    let mut t = good_tensors();
    t.push(("extra.weight".into(), safetensors::Dtype::F32, vec![1], vec![0; 4]));
    rejects(&file(t, META), "unexpected tensor extra.weight");
}

#[test]
fn loader_rejects_missing_or_wrong_metadata() {
    rejects(&file(good_tensors(), &[("scale", "2")]), "format_version");
    rejects(&file(good_tensors(), &[("format_version", "9"), ("scale", "2")]), "format_version 9");
    rejects(&file(good_tensors(), &[("format_version", "1")]), "no scale");
    rejects(&file(good_tensors(), &[("format_version", "1"), ("scale", "x")]), "not a number");
}

/// `Weights::blend` is (1 - t) a + t b parameter by parameter: a at 0, b at 1; it keeps both
/// models' metadata under `a.` and `b.` and the data manifest only where both share it.
#[test]
fn blend_interpolates_parameter_by_parameter() {
    let mut a = Weights::he_init(2, 1);
    let mut b = Weights::he_init(2, 2);
    a.meta.insert("data_manifest".into(), "fnv1a64:1".into());
    b.meta.insert("data_manifest".into(), "fnv1a64:1".into());
    a.meta.insert("step".into(), "800".into());
    assert_eq!(Weights::blend(&a, &b, 0.0).unwrap().params, a.params);
    assert_eq!(Weights::blend(&a, &b, 1.0).unwrap().params, b.params);
    let m = Weights::blend(&a, &b, 0.25).unwrap();
    for (i, ((x, y), z)) in a.params.iter().zip(&b.params).zip(&m.params).enumerate() {
        let want = 0.75 * x + 0.25 * y;
        assert!((z - want).abs() <= 1e-6 * want.abs().max(1.0), "param {i}: expected {want}, got {z} (a {x}, b {y}, t 0.25)");
    }
    assert_eq!(m.scale, 2);
    assert_eq!(m.meta.get("a.step").map(String::as_str), Some("800"));
    assert_eq!(m.meta.get("data_manifest").map(String::as_str), Some("fnv1a64:1"));
    assert!(m.meta["blend"].contains("t = 0.25"), "{:?}", m.meta);
    b.meta.insert("data_manifest".into(), "fnv1a64:2".into());
    assert!(!Weights::blend(&a, &b, 0.5).unwrap().meta.contains_key("data_manifest"), "different data, no manifest");
    let e = Weights::blend(&a, &Weights::he_init(3, 1), 0.5).unwrap_err().to_string();
    assert!(e.contains("x2") && e.contains("x3"), "{e}");
    assert!(Weights::blend(&a, &b, 1.5).is_err() && Weights::blend(&a, &b, f32::NAN).is_err());
}
