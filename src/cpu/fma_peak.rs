//! CPU twin of `shaders/fma_peak.wgsl`: the value each invocation writes (its 8 vec4 chains of
//! `a <- fma(a, m, c)` summed), so that a test sees the ceiling kernel do the work it is timed
//! on.

/// `out[i]` of an `invocations`-wide launch with `iters` iterations from `seed`.
pub fn fma_peak(invocations: usize, iters: u32, seed: f32) -> Vec<f32> {
    let m = [0.999999f32, 0.9999991, 0.9999992, 0.9999993];
    let c = 1e-7f32;
    (0..invocations)
        .map(|i| {
            let s = seed + i as f32 * 1e-7;
            let mut t = [0.0f32; 4];
            for chain in 0..8 {
                for (lane, tl) in t.iter_mut().enumerate() {
                    let mut a = s + chain as f32;
                    for _ in 0..iters {
                        a = a.mul_add(m[lane], c);
                    }
                    *tl += a;
                }
            }
            t[0] + t[1] + t[2] + t[3]
        })
        .collect()
}
