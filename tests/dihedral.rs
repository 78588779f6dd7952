//! The eight symmetries of `ten::dihedral` and the self-ensemble built on them
//! (`--method ten-x8`): each view undone by its inverse, the ensemble of a network with
//! symmetric filters equal to the network itself (the pipeline around it commutes with every
//! view), GPU and CPU ensembles alike, and flat frames staying flat.

mod common;

use common::{assert_close, engine, rand_vec};
use ten::dihedral::{apply, ensemble, inverse, COUNT};
use ten::model::slots;
use ten::network::{enhance_cpu, GpuNet, Workspace};
use ten::runner::{Method, Runner};
use ten::{Plane, Weights};

fn seeded(w: usize, h: usize, seed: u64) -> Plane {
    Plane::new(w, h, rand_vec(seed, w * h, 0.0, 1.0))
}

#[test]
fn dihedral_inverse_undoes_each_view_and_the_views_differ() {
    for (w, h) in [(1, 1), (5, 3), (4, 7), (6, 6)] {
        let p = seeded(w, h, 7 + w as u64);
        let mut seen: Vec<Plane> = Vec::new();
        for k in 0..COUNT {
            let v = apply(&p, k);
            assert_eq!((v.w, v.h), if k & 4 != 0 { (h, w) } else { (w, h) }, "view {k} of {w}x{h}: size");
            assert_eq!(inverse(&v, k), p, "view {k} of {w}x{h} not undone by its inverse");
            if w * h > 1 {
                assert!(!seen.contains(&v), "view {k} of {w}x{h} repeats an earlier view");
            }
            seen.push(v);
        }
    }
}

#[test]
fn dihedral_views_move_pixels_where_documented() {
    let p = seeded(5, 3, 1);
    let (t, mx, my) = (apply(&p, 4), apply(&p, 1), apply(&p, 2));
    let (tx, ty) = (apply(&p, 5), apply(&p, 6));
    for y in 0..3 {
        for x in 0..5 {
            let v = p.at(x, y);
            assert_eq!(t.at(y, x), v, "transpose at ({x}, {y})");
            assert_eq!(mx.at(4 - x, y), v, "left-right mirror at ({x}, {y})");
            assert_eq!(my.at(x, 2 - y), v, "top-bottom mirror at ({x}, {y})");
            assert_eq!(tx.at(2 - y, x), v, "transpose then left-right at ({x}, {y})");
            assert_eq!(ty.at(y, 4 - x), v, "transpose then top-bottom at ({x}, {y})");
        }
    }
}

/// Every k x k filter averaged over the eight symmetries of its square: the network then
/// commutes with every view.
fn symmetric(mut w: Weights) -> Weights {
    for s in slots() {
        let k = s.f.k;
        for f in 0..s.f.cout * s.f.cin {
            let at = s.offset + f * k * k;
            let filter = Plane::new(k, k, w.params[at..at + k * k].to_vec());
            let mut sum = vec![0.0f32; k * k];
            for g in 0..COUNT {
                sum.iter_mut().zip(&apply(&filter, g).data).for_each(|(a, b)| *a += b / f32::from(COUNT));
            }
            w.params[at..at + k * k].copy_from_slice(&sum);
        }
    }
    w
}

#[test]
fn ensemble_of_a_network_with_symmetric_filters_is_the_network() {
    for s in [2u32, 3] {
        let w = symmetric(Weights::he_init(s, 11 + u64::from(s)));
        let lr = seeded(13, 9, 40 + u64::from(s));
        let single = enhance_cpu(&w, &lr);
        let x8 = ensemble::<()>(&lr, |v| Ok(enhance_cpu(&w, v))).unwrap();
        assert_close(&format!("x{s}: CPU self-ensemble of a symmetric network vs one pass"), &single.data, &x8.data, 2e-5, 1e-4);
    }
}

#[test]
fn ensemble_gpu_matches_cpu_and_differs_from_one_pass() {
    let e = engine();
    let w = Weights::he_init(2, 21);
    let lr = seeded(17, 11, 5);
    let expected = ensemble::<()>(&lr, |v| Ok(enhance_cpu(&w, v))).unwrap();
    let net = GpuNet::new(e, &w).unwrap();
    let ws = Workspace::new(e, 24).unwrap();
    let gpu = ensemble(&lr, |v| ten::network::enhance(e, &net, &ws, v)).unwrap();
    assert_close("GPU vs CPU self-ensemble, 17x11 -> x2, 24-px tiles", &expected.data, &gpu.data, 1e-4, 1e-3);
    let single = enhance_cpu(&w, &lr);
    let moved = single.data.iter().zip(&expected.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(moved > 1e-3, "a He-initialised network's ensemble equals its single pass (max difference {moved})");
}

#[test]
fn ensemble_keeps_flat_frames_flat_with_the_shipped_models() {
    for s in Weights::shipped_scales() {
        let w = Weights::shipped(s).unwrap().unwrap();
        let runner = Runner::cpu(w, None);
        for level in [0.0f32, 128.0, 255.0] {
            let lr = Plane::new(9, 6, vec![level / 255.0; 54]);
            let out = runner.upscale(&lr, Method::TenX8).unwrap();
            assert_eq!((out.w, out.h), (9 * s as usize, 6 * s as usize));
            for (i, v) in out.data.iter().enumerate() {
                assert!((v * 255.0 - level).abs() <= 0.02, "x{s} level {level}: pixel {i} at {} levels", v * 255.0);
            }
        }
    }
}
