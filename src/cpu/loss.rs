//! cpu::mse: sum of squared errors and the gradient grad_scale * (y - g).

/// Returns (sum of (y-g)^2 in f64, gradient).
pub fn mse(y: &[f32], g: &[f32], grad_scale: f32) -> (f64, Vec<f32>) {
    assert_eq!(y.len(), g.len());
    let mut s = 0.0f64;
    let grad = y
        .iter()
        .zip(g)
        .map(|(&a, &b)| {
            let d = a - b;
            s += (d as f64) * (d as f64);
            grad_scale * d
        })
        .collect();
    (s, grad)
}
