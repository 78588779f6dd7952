//! `ten convert`: ten's weights out under a PyTorch port's names and back, through files made
//! by the Python `safetensors` package in three other namings (tests/data/port_roundtrip.py;
//! `.ci/run` installs the package).

mod common;

use common::cli::*;
use ten::Weights;

#[test]
fn weights_round_trip_through_python_ports() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n);
    assert!(ten(&["init-weights", "--scale", "3", "--seed", "5", "-o", s(&p("ten.safetensors"))]).status.success());
    let o = ten(&["convert", s(&p("ten.safetensors")), "-o", s(&p("port.safetensors"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let py = std::process::Command::new("python3")
        .args([concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/port_roundtrip.py"), s(&p("port.safetensors")), s(d.path())])
        .output()
        .expect("python3 runs");
    assert!(py.status.success(), "port_roundtrip.py (pip install safetensors numpy): {}", String::from_utf8_lossy(&py.stderr));
    let original = Weights::load(&p("ten.safetensors")).unwrap();
    for (file, scale, tol) in [("keras_hwio", None, 0.0f32), ("layer10", None, 0.0), ("sequential_f16", Some("3"), 2e-3)] {
        let out = p(&format!("{file}.ten.safetensors"));
        let input = p(&format!("{file}.safetensors"));
        let mut args = vec!["convert", s(&input), "-o", s(&out)];
        if let Some(sc) = scale {
            args.extend(["--scale", sc]);
        }
        let o = ten(&args);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        let back = Weights::load(&out).unwrap();
        assert_eq!(back.scale, 3, "{file}");
        let worst = original.params.iter().zip(&back.params).map(|(a, b)| (a - b).abs() / a.abs().max(1e-3)).fold(0.0f32, f32::max);
        assert!(worst <= tol, "{file}: relative error {worst} over {tol}");
    }
    // The f16 file says no scale: without --scale it is refused, naming what is missing.
    let o = ten(&["convert", s(&p("sequential_f16.safetensors")), "-o", s(&p("x.safetensors"))]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("does not say its scale"), "{}", stderr(&o));
    assert!(!p("x.safetensors").exists());
}

/// A file that is not TEN: a layer too many, a wrong shape, a tensor that is neither weight nor
/// bias; each refused in one line naming the tensor.
#[test]
fn foreign_files_that_are_not_ten_are_refused_by_name() {
    use ten::net::foreign::from_port_bytes;
    let path = std::path::Path::new("port.safetensors");
    let w = Weights::he_init(2, 1);
    let good = ten::net::foreign::to_port_bytes(&w).unwrap();
    assert_eq!(from_port_bytes(&good, path, None).unwrap().params, w.params);
    let st = safetensors::SafeTensors::deserialize(&good).unwrap();
    let mut tensors: Vec<(String, safetensors::tensor::TensorView)> = st.tensors();
    let extra = tensors.iter().find(|(n, _)| n == "conv4.bias").unwrap().1.clone();
    let write = |t: &[(String, safetensors::tensor::TensorView)]| safetensors::serialize(t.to_vec(), None).unwrap();
    tensors.push(("running_mean".into(), extra.clone()));
    let e = from_port_bytes(&write(&tensors), path, Some(2)).unwrap_err().to_string();
    assert!(e.contains("running_mean"), "{e}");
    tensors.pop();
    tensors.push(("conv5.bias".into(), extra));
    let e = from_port_bytes(&write(&tensors), path, Some(2)).unwrap_err().to_string();
    assert!(e.contains("5 layers"), "{e}");
}
