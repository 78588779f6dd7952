//! CPU twin of `shaders/flat_correct.wgsl`: y <- y - h(x) on plain planes, h read from a table of
//! `table.len()` values from `lo` in steps of `step` (linear interpolation, end values held).

/// h at `x`: the interpolation the shader does, in the same order of operations.
pub fn flat_lookup(table: &[f32], lo: f32, step: f32, x: f32) -> f32 {
    let n = table.len();
    let t = ((x - lo) / step).clamp(0.0, (n - 1) as f32);
    let j = (t.floor() as usize).min(n - 2);
    let f = t - j as f32;
    table[j] + f * (table[j + 1] - table[j])
}

pub fn flat_correct(x: &[f32], table: &[f32], lo: f32, step: f32, y: &mut [f32]) {
    assert_eq!(x.len(), y.len(), "flat_correct: x and y differ in length");
    for (yv, &xv) in y.iter_mut().zip(x) {
        *yv -= flat_lookup(table, lo, step, xv);
    }
}
