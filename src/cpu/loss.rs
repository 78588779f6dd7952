//! cpu::mse: the loss of [`LossOp`] (squared or absolute error inside the margin) and its gradient.

use crate::kernels::op::LossOp;

/// Returns (sum of the counted errors, squared or absolute, in f64; gradient), on plain
/// planes x h x w arrays.
pub fn mse(y: &[f32], g: &[f32], op: LossOp) -> (f64, Vec<f32>) {
    assert_eq!(y.len(), g.len());
    assert_eq!(y.len(), op.planes * op.h * op.w);
    let mut s = 0.0f64;
    let grad = y
        .iter()
        .zip(g)
        .enumerate()
        .map(|(i, (&a, &b))| {
            let r = i % (op.h * op.w);
            if !op.inside(r / op.w, r % op.w) {
                return 0.0;
            }
            let d = a - b;
            if op.l1 {
                s += (d as f64).abs();
                // sign(0) = 0, as WGSL's sign().
                op.grad_scale
                    * if d > 0.0 {
                        1.0
                    } else if d < 0.0 {
                        -1.0
                    } else {
                        0.0
                    }
            } else {
                s += (d as f64) * (d as f64);
                op.grad_scale * d
            }
        })
        .collect();
    (s, grad)
}
