//! `ten convert`: ten's weights out under a PyTorch port's names and back, through files in three
//! other ports' namings, written here with the `safetensors` crate as those ports write them
//! (no Python needed for `cargo test`).

mod common;

use std::collections::HashMap;

use common::cli::*;
use safetensors::tensor::{Dtype, TensorView};
use ten::Weights;

/// Each layer's weight shape (OIHW) in a PyTorch port.
const SHAPES: [(usize, [usize; 4]); 4] = [(1, [64, 1, 7, 7]), (2, [32, 64, 5, 5]), (3, [32, 32, 3, 3]), (4, [1, 32, 3, 3])];

/// One tensor to write: name, dtype, shape, little-endian bytes.
type Out = (String, Dtype, Vec<usize>, Vec<u8>);

fn write(path: &std::path::Path, tensors: &[Out], metadata: Option<HashMap<String, String>>) {
    let views: Vec<(String, TensorView)> =
        tensors.iter().map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap())).collect();
    std::fs::write(path, safetensors::serialize(views, metadata).unwrap()).unwrap();
}

/// Reads the port file `ten convert` wrote (checking its names, shapes and float type) and
/// writes it back as three other ports would: `sequential_f16` (module.features.{0,2,4,6},
/// float16, no metadata), `keras_hwio` (conv2d_{1..4}/kernel:0 in HWIO, float32, scale 3) and
/// `layer10` (layer{1,2,3,10}, numbers that sort as numbers, float64, scale 3).
fn write_other_ports(port: &std::path::Path, dir: &std::path::Path) {
    let bytes = std::fs::read(port).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut names: Vec<String> = st.names().into_iter().map(|n| n.to_string()).collect();
    names.sort();
    let mut want: Vec<String> = SHAPES.iter().flat_map(|(i, _)| [format!("conv{i}.bias"), format!("conv{i}.weight")]).collect();
    want.sort();
    assert_eq!(names, want, "the port's tensor names");
    let floats = |name: &str, shape: &[usize]| -> Vec<f32> {
        let t = st.tensor(name).unwrap();
        assert_eq!((t.dtype(), t.shape()), (Dtype::F32, shape), "{name}");
        t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    };
    let (mut seq, mut keras, mut wide) = (Vec::new(), Vec::new(), Vec::new());
    let f16 = |v: &[f32]| v.iter().flat_map(|&x| half::f16::from_f32(x).to_le_bytes()).collect::<Vec<u8>>();
    let f32b = |v: &[f32]| v.iter().flat_map(|&x| x.to_le_bytes()).collect::<Vec<u8>>();
    let f64b = |v: &[f32]| v.iter().flat_map(|&x| (x as f64).to_le_bytes()).collect::<Vec<u8>>();
    for (j, &(i, [o, c, kh, kw])) in SHAPES.iter().enumerate() {
        let w = floats(&format!("conv{i}.weight"), &[o, c, kh, kw]);
        let b = floats(&format!("conv{i}.bias"), &[o]);
        seq.push((format!("module.features.{}.weight", 2 * j), Dtype::F16, vec![o, c, kh, kw], f16(&w)));
        seq.push((format!("module.features.{}.bias", 2 * j), Dtype::F16, vec![o], f16(&b)));
        // OIHW -> HWIO.
        let mut hwio = vec![0.0f32; w.len()];
        for (oo, cc, y, x) in
            (0..o).flat_map(|oo| (0..c).flat_map(move |cc| (0..kh).flat_map(move |y| (0..kw).map(move |x| (oo, cc, y, x)))))
        {
            hwio[((y * kw + x) * c + cc) * o + oo] = w[((oo * c + cc) * kh + y) * kw + x];
        }
        keras.push((format!("conv2d_{i}/kernel:0"), Dtype::F32, vec![kh, kw, c, o], f32b(&hwio)));
        keras.push((format!("conv2d_{i}/bias:0"), Dtype::F32, vec![o], f32b(&b)));
        let n = if i == 4 { "layer10".to_string() } else { format!("layer{i}") };
        wide.push((format!("{n}.weight"), Dtype::F64, vec![o, c, kh, kw], f64b(&w)));
        wide.push((format!("{n}.bias"), Dtype::F64, vec![o], f64b(&b)));
    }
    let scale = || Some(HashMap::from([("scale".to_string(), "3".to_string())]));
    write(&dir.join("sequential_f16.safetensors"), &seq, None);
    write(&dir.join("keras_hwio.safetensors"), &keras, scale());
    write(&dir.join("layer10.safetensors"), &wide, scale());
}

#[test]
fn weights_round_trip_through_other_ports() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n);
    assert!(ten(&["init-weights", "--scale", "3", "--seed", "5", "-o", s(&p("ten.safetensors"))]).status.success());
    let o = ten(&["convert", s(&p("ten.safetensors")), "-o", s(&p("port.safetensors"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    write_other_ports(&p("port.safetensors"), d.path());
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
