//! The flat-input correction (src/net/flat.rs): the `flat_correct` kernel's refusals (its match with
//! the CPU twin is `flat_correct_matches_cpu_*` in tests/kernels.rs), the exact flat response against the forward pass, the table against the response, and flat
//! frames coming out flat for models of any weights.

mod common;

use common::{engine, rand_vec, tensor};
use ten::flat::{response, FlatTable, TABLE_LEN};
use ten::kernels::flat_correct::{flat_correct, TableShape};
use ten::network::{enhance, enhance_cpu, enhance_cpu_with, forward_cpu, GpuNet, Workspace};
use ten::tensor::Layout;
use ten::{Plane, Weights};

#[test]
fn flat_correct_refuses_mismatched_layouts_and_short_tables() {
    let e = engine();
    let (a, b) = (Layout::new(1, 1, 4, 5), Layout::new(1, 1, 5, 4));
    let (xt, yt) = (tensor(a, &[0.0; 20]), tensor(b, &[0.0; 20]));
    let tb = e.upload("table", &[0.0; 4]).unwrap();
    let shape = TableShape { len: 4, lo: 0.0, step: 0.5 };
    let err = e.run("test", |rec| flat_correct(rec, &xt, &tb, shape, &yt)).unwrap_err();
    assert!(err.to_string().contains("flat_correct"), "{err}");
    let xt2 = tensor(b, &[0.0; 20]);
    let long = TableShape { len: 8, ..shape };
    let yt2 = tensor(b, &[0.0; 20]);
    assert!(e.run("test", |rec| flat_correct(rec, &xt2, &tb, long, &yt2)).is_err(), "a table longer than its buffer");
}

/// The identity initialisation with 0.01 (2.55 gray levels) added to C4's bias: a model whose
/// flat response is off by a known amount.
fn offset_model() -> Weights {
    let mut w = Weights::identity_init(2, 9);
    let last = w.params.len() - 1;
    w.params[last] += 0.01;
    w
}

fn models() -> Vec<(String, Weights)> {
    let mut m = vec![
        ("he seed 3".to_string(), Weights::he_init(2, 3)),
        ("identity seed 5".to_string(), Weights::identity_init(3, 5)),
        ("offset".to_string(), offset_model()),
    ];
    for s in Weights::shipped_scales() {
        m.push((format!("shipped x{s}"), Weights::shipped(s).unwrap().unwrap()));
    }
    m
}

/// The exact response equals the CPU forward pass at the centre of a flat 17 x 17 input (its
/// receptive field, 15 x 15, stays clear of the zero padding).
#[test]
fn flat_response_matches_the_forward_pass() {
    for (name, w) in models() {
        for c in [-0.3f32, 0.0, 0.004, 0.25, 0.5, 0.9, 1.0, 1.3] {
            let out = forward_cpu(&w.params, vec![c; 17 * 17], 1, 17, 17).pop().unwrap();
            let (exp, act) = (out[8 * 17 + 8] as f64, response(&w, c as f64));
            assert!((exp - act).abs() <= 1e-5, "{name}, flat {c}: forward pass {exp}, response {act}");
        }
    }
}

/// The interpolated table is within 0.05 gray levels of h(c) = g(c) - c over its range and
/// holds its end values outside it.
#[test]
fn flat_table_follows_the_response() {
    let xs = rand_vec(7, 2000, -0.5, 1.5);
    for (name, w) in models() {
        let t = FlatTable::of(&w);
        let worst = xs.iter().map(|&x| ((t.at(x) as f64 - (response(&w, x as f64) - x as f64)).abs(), x)).fold((0.0, 0.0), |a, b| {
            if b.0 > a.0 {
                b
            } else {
                a
            }
        });
        eprintln!("{name}: table within {:.5} levels", worst.0 * 255.0);
        assert!(worst.0 * 255.0 <= 0.05, "{name}: table off by {:.4} levels at {}", worst.0 * 255.0, worst.1);
        assert_eq!(t.at(-3.0), t.values[0], "{name}: below the table");
        assert_eq!(t.at(9.0), t.values[TABLE_LEN - 1], "{name}: above the table");
    }
}

/// Flat frames come out at their own value, to 0.02 gray levels, at every pixel, for every
/// model (random ones and one with a known offset too), on the GPU and the CPU; without the
/// correction the offset model lifts black by its 2.55 levels.
#[test]
fn flat_frames_come_out_at_their_own_value_for_any_model() {
    let e = engine();
    for (name, w) in models() {
        let net = GpuNet::new(e, &w).unwrap();
        let ws = Workspace::new(e, 200).unwrap();
        for level in [0u8, 1, 37, 128, 254, 255] {
            let v = level as f32 / 255.0;
            let low = Plane::new(19, 11, vec![v; 19 * 11]);
            for (dev, out) in [("GPU", enhance(e, &net, &ws, &low).unwrap()), ("CPU", enhance_cpu(&w, &low))] {
                let (i, worst) =
                    out.data.iter().map(|&o| (o - v).abs() * 255.0).enumerate().fold((0, 0.0f32), |a, b| if b.1 > a.1 { b } else { a });
                assert!(
                    worst <= 0.02,
                    "{name} {dev}, flat {level}: pixel ({}, {}) at {:.4} levels",
                    i % out.w,
                    i / out.w,
                    out.data[i] * 255.0
                );
            }
        }
    }
    let raw = enhance_cpu_with(&offset_model(), &FlatTable::zero(), &Plane::new(19, 11, vec![0.0; 19 * 11]), (38, 22));
    let centre = raw.data[11 * 38 + 19] * 255.0;
    assert!((centre - 2.55).abs() < 0.05, "uncorrected offset model on black: {centre:.3} levels, not 2.55");
}
