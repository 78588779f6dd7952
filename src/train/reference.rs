//! The CPU reference of one training step (forward, loss, backward, optimizer) built from the
//! `cpu::` kernels and `network::forward_cpu`, for tests to hold `Trainer::step` to.

use super::step::{Loss, Opt};
use crate::cpu;
use crate::kernels::op::Conv2dShape;
use crate::net::model::{slots, LAYERS};

/// A batch of `n` plain 1 x p x p patches and their ground truth; pixels within `margin` of a
/// patch's edge carry no loss.
#[derive(Clone, Copy, Debug)]
pub struct Batch<'a> {
    pub input: &'a [f32],
    pub gt: &'a [f32],
    pub n: usize,
    pub p: usize,
    pub margin: usize,
}

/// Returns (per-pixel loss before the update, as `Trainer::step` reports it; gradient; updated
/// params); `m`, `v` are updated.
pub fn step(params: &[f32], m: &mut [f32], v: &mut [f32], batch: Batch, loss: Loss, opt: Opt) -> (f64, Vec<f32>, Vec<f32>) {
    let Batch { input, gt, n, p, margin } = batch;
    let ss = slots();
    let acts = crate::net::network::forward_cpu(params, input.to_vec(), n, p, p);
    let op = loss.op(n, p, p, margin);
    let count = op.count().max(1);
    let (sum, mut dy) = cpu::mse(&acts[LAYERS], gt, op);
    let mut grad = vec![0.0f32; params.len()];
    for li in (0..LAYERS).rev() {
        let (s, f) = (ss[li], ss[li].f);
        let shape = Conv2dShape::new(n, p, p, f);
        let (dw, db) = cpu::conv2d_backward_weight(&acts[li], &dy, shape);
        grad[s.offset..s.offset + f.weights()].copy_from_slice(&dw);
        grad[s.offset + f.weights()..s.offset + f.len()].copy_from_slice(&db);
        if li > 0 {
            let dx = cpu::conv2d_backward_input(&dy, &params[s.offset..s.offset + f.weights()], shape);
            dy = cpu::relu_backward(&dx, &acts[li]);
        }
    }
    let mut w = params.to_vec();
    match opt {
        Opt::Sgd(step) => cpu::sgd(&mut w, &grad, m, step),
        Opt::Adam(a) => cpu::adam(&mut w, &grad, m, v, a),
    }
    (sum / count as f64, grad, w)
}
