//! The CPU reference of one training step (forward, loss, backward, optimizer) built from the
//! `cpu::` kernels, for tests to hold `Trainer::step` to.

use super::step::{Loss, Opt};
use crate::cpu::{self, ConvShape};
use crate::model::{slots, TEN};

/// Returns (per-pixel MSE before the update, gradient, updated params); `m`, `v` are updated.
#[allow(clippy::too_many_arguments)]
pub fn step(
    params: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    input: &[f32],
    gt: &[f32],
    n: usize,
    p: usize,
    loss: Loss,
    opt: Opt,
) -> (f64, Vec<f32>, Vec<f32>) {
    let ss = slots();
    let shape = |i: usize| ConvShape { n, cin: TEN[i].cin, cout: TEN[i].cout, h: p, w: p, k: TEN[i].k };
    let lw = |i: usize| {
        let s = ss[i];
        (&params[s.offset..s.offset + s.weights()], &params[s.offset + s.weights()..s.offset + s.len()])
    };
    let mut acts = vec![input.to_vec()];
    for i in 0..4 {
        let (w, b) = lw(i);
        let y = cpu::conv2d(&acts[i], w, b, shape(i), TEN[i].relu);
        acts.push(y);
    }
    let count = n * p * p;
    let scale = match loss {
        Loss::Mean => 2.0 / count as f32,
        Loss::Caffe => 1.0 / n as f32,
    };
    let (sum, mut dy) = cpu::mse(&acts[4], gt, scale);
    let mut grad = vec![0.0f32; params.len()];
    for li in (0..4).rev() {
        let s = ss[li];
        let (dw, db) = cpu::conv2d_backward_weight(&acts[li], &dy, shape(li));
        grad[s.offset..s.offset + s.weights()].copy_from_slice(&dw);
        grad[s.offset + s.weights()..s.offset + s.len()].copy_from_slice(&db);
        if li > 0 {
            let dx = cpu::conv2d_backward_input(&dy, lw(li).0, shape(li));
            dy = cpu::relu_backward(&dx, &acts[li]);
        }
    }
    let mut w = params.to_vec();
    match opt {
        Opt::Sgd { lr, momentum, wd } => cpu::sgd(&mut w, &grad, m, lr, momentum, wd),
        Opt::Adam(a) => cpu::adam(&mut w, &grad, m, v, a.lr, a.beta1, a.beta2, a.eps, a.wd, a.t),
    }
    (sum / count as f64, grad, w)
}
