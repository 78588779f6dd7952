//! cpu::sgd and cpu::adam: the optimizer steps, element by element, as the shaders define them.

use crate::kernels::op::{AdamStep, SgdStep};

/// Caffe's momentum SGD with coupled decay: v = m v + lr (g + wd w); w -= v.
pub fn sgd(w: &mut [f32], g: &[f32], v: &mut [f32], step: SgdStep) {
    let SgdStep { lr, momentum, wd } = step;
    for i in 0..w.len() {
        v[i] = momentum * v[i] + lr * (g[i] + wd * w[i]);
        w[i] -= v[i];
    }
}

/// Adam (PyTorch's form) at step `step.t` (from 1), coupled L2 decay `step.wd`.
pub fn adam(w: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], step: AdamStep) {
    let AdamStep { lr, beta1, beta2, eps, wd, .. } = step;
    let (bc1, bc2) = step.corrections();
    for i in 0..w.len() {
        let gi = g[i] + wd * w[i];
        m[i] = beta1 * m[i] + (1.0 - beta1) * gi;
        v[i] = beta2 * v[i] + (1.0 - beta2) * gi * gi;
        w[i] -= lr * (m[i] / bc1) / ((v[i] / bc2).sqrt() + eps);
    }
}
