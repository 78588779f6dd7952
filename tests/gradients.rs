//! The CPU backward passes against central finite differences (losses summed in f64), then the
//! whole network's gradient from the reference training step against finite differences.

mod common;

use common::rand_vec;
use ten::cpu;
use ten::model::{param_count, slots, Weights};
use ten::op::{Conv2dShape, Filter, SgdStep};
use ten::train::reference::{self, Batch};
use ten::train::step::{Loss, Opt};

/// <r, y> in f64.
fn dot(r: &[f32], y: &[f32]) -> f64 {
    r.iter().zip(y).map(|(a, b)| *a as f64 * *b as f64).sum()
}

/// Compares `analytic` with the central difference (loss(at + eps e_i) - loss(at - eps e_i)) / 2eps
/// for every i, and panics at the first mismatch.
fn check_fd(what: &str, analytic: &[f32], at: &[f32], eps: f32, loss: impl Fn(&[f32]) -> f64, atol: f64, rtol: f64) {
    assert_eq!(analytic.len(), at.len(), "{what}: lengths differ");
    for (i, &a) in analytic.iter().enumerate() {
        let (mut p, mut m) = (at.to_vec(), at.to_vec());
        p[i] += eps;
        m[i] -= eps;
        let f = (loss(&p) - loss(&m)) / (2.0 * eps as f64);
        assert!((f - a as f64).abs() <= atol + rtol * f.abs(), "{what}: first mismatch at {i}: finite difference {f}, analytic {a}");
    }
}

const S: Conv2dShape = Conv2dShape { n: 2, h: 5, w: 7, f: Filter::new(3, 4, 3) };

#[test]
fn conv2d_backward_input_matches_finite_differences() {
    for s in [S, Conv2dShape { f: Filter::new(3, 4, 5), ..S }, Conv2dShape { n: 1, f: Filter::new(3, 4, 1), ..S }] {
        let x = rand_vec(1, s.input().count(), -1.0, 1.0);
        let w = rand_vec(2, s.f.weights(), -0.5, 0.5);
        let b = rand_vec(3, s.f.cout, -0.5, 0.5);
        let r = rand_vec(4, s.output().count(), -1.0, 1.0);
        let loss = |x: &[f32]| dot(&r, &cpu::conv2d(x, &w, &b, s, false));
        let dx = cpu::conv2d_backward_input(&r, &w, s);
        // The loss is linear in x: a large step is exact up to f32 rounding of O(1) sums.
        let eps = 0.25f32;
        check_fd(&format!("dX {s:?}"), &dx, &x, eps, loss, 1e-4, 1e-4);
    }
}

#[test]
fn conv2d_backward_weight_matches_finite_differences() {
    for s in [S, Conv2dShape { h: 8, w: 9, f: Filter::new(3, 4, 7), ..S }] {
        let x = rand_vec(5, s.input().count(), -1.0, 1.0);
        let w = rand_vec(6, s.f.weights(), -0.5, 0.5);
        let b = rand_vec(7, s.f.cout, -0.5, 0.5);
        let r = rand_vec(8, s.output().count(), -1.0, 1.0);
        let (dw, db) = cpu::conv2d_backward_weight(&x, &r, s);
        let eps = 0.25f32;
        check_fd(&format!("dW {s:?}"), &dw, &w, eps, |p| dot(&r, &cpu::conv2d(&x, p, &b, s, false)), 1e-4, 1e-4);
        check_fd(&format!("db {s:?}"), &db, &b, eps, |p| dot(&r, &cpu::conv2d(&x, &w, p, s, false)), 1e-4, 1e-4);
    }
}

#[test]
fn mse_and_relu_backward_match_finite_differences() {
    let y = rand_vec(9, 50, 0.0, 1.0);
    let g = rand_vec(10, 50, 0.0, 1.0);
    let eps = 1e-2f32;
    // Squared error over every pixel and inside a 1-px margin of 5x10 planes; absolute error
    // where |y - g| stays clear of the kink by more than eps.
    let g_l1: Vec<f32> = y.iter().zip(&g).map(|(a, b)| if (a - b).abs() < 0.05 { a + 0.1 } else { *b }).collect();
    for (margin, l1, g) in [(0, false, &g), (1, false, &g), (0, true, &g_l1)] {
        let mut op = ten::op::LossOp { planes: 1, h: 5, w: 10, margin, l1, grad_scale: 0.0 };
        let count = op.count() as f64;
        op.grad_scale = if l1 { 1.0 } else { 2.0 } / count as f32;
        let (_, grad) = cpu::mse(&y, g, op);
        let l = |y: &[f32]| cpu::mse(y, g, op).0 / count;
        check_fd(&format!("loss {op:?}"), &grad, &y, eps, l, 1e-6, 1e-4);
    }
    // relu: inputs kept away from the kink by more than eps.
    let x: Vec<f32> = rand_vec(11, 40, -1.0, 1.0).into_iter().map(|v| if v.abs() < 0.05 { v + 0.1 } else { v }).collect();
    let r = rand_vec(12, 40, -1.0, 1.0);
    let mut a = x.clone();
    cpu::relu(&mut a);
    let d = cpu::relu_backward(&r, &a);
    let relu_loss = |v: &[f32]| {
        let mut a = v.to_vec();
        cpu::relu(&mut a);
        dot(&r, &a)
    };
    check_fd("relu", &d, &x, eps, relu_loss, 1e-6, 1e-4);
}

#[test]
fn network_gradient_matches_finite_differences() {
    let (n, p) = (2usize, 9usize);
    let w = Weights::he_init(2, 13);
    let x = rand_vec(14, n * p * p, 0.0, 1.0);
    let g = rand_vec(15, n * p * p, 0.0, 1.0);
    let opt = Opt::Sgd(SgdStep { lr: 0.0, momentum: 0.0, wd: 0.0 });
    let batch = Batch { input: &x, gt: &g, n, p, margin: 0 };
    let loss = |params: &[f32]| {
        let (mut m, mut v) = (vec![0.0; param_count()], vec![0.0; param_count()]);
        reference::step(params, &mut m, &mut v, batch, Loss::Mean, opt).0
    };
    let (mut m, mut v) = (vec![0.0; param_count()], vec![0.0; param_count()]);
    let (_, grad, _) = reference::step(&w.params, &mut m, &mut v, batch, Loss::Mean, opt);
    let gmax = grad.iter().fold(0.0f32, |a, b| a.max(b.abs())) as f64;
    // 8 parameters of every layer, weights and biases, spread over each slot.
    for s in slots() {
        for j in 0..8 {
            let i = s.offset + (j * 7919) % s.f.len();
            let eps = 1e-3f32;
            let (mut a, mut b) = (w.params.clone(), w.params.clone());
            a[i] += eps;
            b[i] -= eps;
            let fd = (loss(&a) - loss(&b)) / (2.0 * eps as f64);
            let an = grad[i] as f64;
            // f32 forward: the loss carries ~1e-7 relative rounding, i.e. ~1e-5 noise in fd.
            assert!(
                (fd - an).abs() <= 2e-3 * gmax + 2e-2 * an.abs(),
                "network dL/dp[{i}] (slot {s:?}): finite difference {fd}, analytic {an}"
            );
        }
    }
}
