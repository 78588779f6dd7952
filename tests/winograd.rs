//! cpu::winograd against cpu::conv2d: every tile variant, odd shapes, tiles that overhang the
//! image, the shipped models' layers; and the transforms' conditioning, which sets the GPU's
//! tolerance.

mod common;

use common::rand_vec;
use ten::cpu;
use ten::op::{Conv2dShape, Filter};

fn check(s: Conv2dShape, m: usize, seed: u64) {
    let (n, cin, cout, h, w, k) = (s.n, s.f.cin, s.f.cout, s.h, s.w, s.f.k);
    let x = rand_vec(seed, n * cin * h * w, -1.0, 1.0);
    let wt = rand_vec(seed + 1, cout * cin * k * k, -0.5, 0.5);
    let b = rand_vec(seed + 2, cout, -0.1, 0.1);
    for relu in [false, true] {
        let want = cpu::conv2d(&x, &wt, &b, s, relu);
        let got = cpu::winograd(&x, &wt, &b, s, relu, m);
        // Both in f64 to the last rounding: 1e-5 absolute on sums of up to 1600 terms of O(1).
        common::assert_close(&format!("winograd F({m},{k}) {n}x{cin}->{cout} {h}x{w} relu {relu}"), &want, &got, 1e-5, 0.0);
    }
}

#[test]
fn winograd_matches_conv2d_for_every_tile_variant_on_odd_shapes() {
    for (m, k) in [(2, 3), (4, 3), (2, 5), (4, 5)] {
        // 13 x 11 is a multiple of neither 2 nor 4: the last tiles overhang both edges.
        let sh = |n, cin, cout, h, w| Conv2dShape::new(n, h, w, Filter::new(cin, cout, k));
        check(sh(2, 5, 3, 13, 11), m, 10 + m as u64 + k as u64);
        check(sh(1, 1, 1, 1, 1), m, 20);
        check(sh(1, 3, 2, 4, 9), m, 30);
    }
}

#[test]
fn winograd_matches_conv2d_on_the_shipped_models_layers() {
    let w = ten::Weights::shipped(2).unwrap().unwrap();
    let x = rand_vec(5, 64 * 17 * 14, 0.0, 1.0);
    for (i, m) in [(1usize, 4usize), (2, 4), (3, 2)] {
        let l = ten::model::TEN[i];
        let (wt, b) = w.layer(i);
        let s = Conv2dShape::new(1, 14, 17, l.f);
        let x = &x[..l.f.cin * 14 * 17];
        common::assert_close(
            &format!("shipped x2 {} F({m},{})", l.name, l.f.k),
            &cpu::conv2d(x, wt, b, s, true),
            &cpu::winograd(x, wt, b, s, true, m),
            1e-5,
            0.0,
        );
    }
}

/// The transforms reproduce the points they come from: A^T's rows are powers of the points
/// (with infinity last), and B^T inverts the Vandermonde matrix (B^T V^T = I).
#[test]
fn transforms_come_from_the_cook_toom_points() {
    for (m, r) in [(2usize, 3usize), (4, 3), (2, 5), (4, 5)] {
        let t = cpu::Transform::new(m, r);
        let a = t.alpha;
        assert_eq!(a, m + r - 1);
        for (j, p) in cpu::POINTS.iter().take(a - 1).enumerate() {
            assert_eq!(t.at[a + j], if m > 1 { *p } else { 1.0 }, "F({m},{r}) A^T row 1, point {j}");
        }
        // B^T V^T is the identity (B^T = V^-T).
        let v = |j: usize, k: usize| {
            if j == a - 1 {
                if k == a - 1 {
                    1.0
                } else {
                    0.0
                }
            } else {
                cpu::POINTS[j].powi(k as i32)
            }
        };
        for i in 0..a {
            for k in 0..a {
                let s: f64 = (0..a).map(|j| t.bt[i * a + j] * v(k, j)).sum();
                assert!((s - if i == k { 1.0 } else { 0.0 }).abs() < 1e-12, "F({m},{r}) B^T V[{i}][{k}] = {s}");
            }
        }
    }
}
