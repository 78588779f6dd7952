//! cpu::winograd: the convolution of `cpu::conv2d` (same padding, bias and ReLU) computed by
//! Winograd's minimal filtering F(m x m, r x r) in f64, from the transform matrices the GPU
//! kernels use (`kernels::cook_toom::Transform`, the one source of them).

use crate::kernels::cook_toom::Transform;
use crate::kernels::op::{Conv2dShape, Filter};

/// [`crate::cpu::conv2d`] by Winograd F(m x m, k x k): tiles of m x m outputs from (m + k - 1)^2
/// inputs (zero outside the image; tiles overhang the right and bottom edges), every step in f64.
pub fn winograd(x: &[f32], w: &[f32], b: &[f32], s: Conv2dShape, relu: bool, m: usize) -> Vec<f32> {
    let Conv2dShape { n, h, w: wd, f } = s;
    let Filter { cin, cout, k } = f;
    assert_eq!(x.len(), n * cin * h * wd);
    let t = Transform::new(m, k);
    let a = t.alpha;
    let p = (k as isize - 1) / 2;
    let u: Vec<Vec<f64>> =
        (0..cout * cin).map(|i| t.filter(&w[i * k * k..(i + 1) * k * k].iter().map(|&v| v as f64).collect::<Vec<_>>())).collect();
    let mut out = vec![0.0f32; n * cout * h * wd];
    let (tx, ty) = (wd.div_ceil(m), h.div_ceil(m));
    for ni in 0..n {
        for tyi in 0..ty {
            for txi in 0..tx {
                let (x0, y0) = ((txi * m) as isize - p, (tyi * m) as isize - p);
                // V = B^T d B per input channel.
                let v: Vec<Vec<f64>> = (0..cin)
                    .map(|ci| {
                        let at = |yy: isize, xx: isize| {
                            if yy < 0 || xx < 0 || yy >= h as isize || xx >= wd as isize {
                                0.0
                            } else {
                                x[((ni * cin + ci) * h + yy as usize) * wd + xx as usize] as f64
                            }
                        };
                        let d: Vec<f64> = (0..a * a).map(|i| at(y0 + (i / a) as isize, x0 + (i % a) as isize)).collect();
                        sandwich(&t.bt, &d, a, a)
                    })
                    .collect();
                for co in 0..cout {
                    let mut mm = vec![0.0; a * a];
                    for ci in 0..cin {
                        for (q, acc) in mm.iter_mut().enumerate() {
                            *acc += u[co * cin + ci][q] * v[ci][q];
                        }
                    }
                    let y = sandwich(&t.at, &mm, m, a);
                    for (i, yv) in y.iter().enumerate() {
                        let (yy, xx) = (tyi * m + i / m, txi * m + i % m);
                        if yy < h && xx < wd {
                            let v = yv + b[co] as f64;
                            out[((ni * cout + co) * h + yy) * wd + xx] = if relu { v.max(0.0) as f32 } else { v as f32 };
                        }
                    }
                }
            }
        }
    }
    out
}

/// L X L^T for L of rows x cols and X of cols x cols: rows x rows.
fn sandwich(l: &[f64], x: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut t = vec![0.0; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            t[i * cols + j] = (0..cols).map(|k| l[i * cols + k] * x[k * cols + j]).sum();
        }
    }
    let mut o = vec![0.0; rows * rows];
    for i in 0..rows {
        for j in 0..rows {
            o[i * rows + j] = (0..cols).map(|k| t[i * cols + k] * l[j * cols + k]).sum();
        }
    }
    o
}

/// The CPU twin of `kernels::winograd::winograd_filter`: layer `slot`'s filters in the flat
/// `params` transformed for F(m x m, k x k), `[alpha^2][outs][ins]`, in f64 then rounded: the
/// layer's own, or with `flip` its input gradient's (flipped by 180 degrees and transposed, so
/// outs = cin and ins = cout).
pub fn winograd_filter(params: &[f32], slot: crate::kernels::op::LayerSlot, m: usize, flip: bool) -> Vec<f32> {
    let f = slot.f;
    let (k, kk) = (f.k, f.k * f.k);
    let w = &params[slot.offset..slot.offset + f.weights()];
    if !flip {
        return Transform::new(m, k).filters(w, f);
    }
    let t = f.transposed();
    let mut flipped = vec![0.0f32; f.weights()];
    for co in 0..f.cout {
        for ci in 0..f.cin {
            for i in 0..kk {
                flipped[(ci * f.cout + co) * kk + i] = w[(co * f.cin + ci) * kk + kk - 1 - i];
            }
        }
    }
    Transform::new(m, k).filters(&flipped, t)
}
