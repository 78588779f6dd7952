//! cpu::sgd and cpu::adam: the optimizer steps, element by element, as the shaders define them.

/// Caffe's momentum SGD with coupled decay: v = m v + lr (g + wd w); w -= v.
pub fn sgd(w: &mut [f32], g: &[f32], v: &mut [f32], lr: f32, momentum: f32, wd: f32) {
    for i in 0..w.len() {
        v[i] = momentum * v[i] + lr * (g[i] + wd * w[i]);
        w[i] -= v[i];
    }
}

/// Adam (PyTorch's form) at step t (from 1), coupled L2 decay wd.
#[allow(clippy::too_many_arguments)]
pub fn adam(w: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], lr: f32, beta1: f32, beta2: f32, eps: f32, wd: f32, t: u64) {
    let bc1 = (1.0 - (beta1 as f64).powf(t as f64)) as f32;
    let bc2 = (1.0 - (beta2 as f64).powf(t as f64)) as f32;
    for i in 0..w.len() {
        let gi = g[i] + wd * w[i];
        m[i] = beta1 * m[i] + (1.0 - beta1) * gi;
        v[i] = beta2 * v[i] + (1.0 - beta2) * gi * gi;
        w[i] -= lr * (m[i] / bc1) / ((v[i] / bc2).sqrt() + eps);
    }
}
