//! cpu::conv2d and its backward passes: direct loops, zero padding (k-1)/2, f64 accumulation.

use crate::kernels::op::{Conv2dShape, Filter};

/// `y[n][co][y][x] = b[co] + sum_ci,ky,kx x[n][ci][y+ky-p][x+kx-p] w[co][ci][ky][kx]` (ReLU if asked).
pub fn conv2d(x: &[f32], w: &[f32], b: &[f32], s: Conv2dShape, relu: bool) -> Vec<f32> {
    let Conv2dShape { n, h, w: wd, f: Filter { cin, cout, k } } = s;
    assert_eq!(x.len(), n * cin * h * wd);
    assert_eq!(w.len(), cout * cin * k * k);
    assert_eq!(b.len(), cout);
    let p = (k as isize - 1) / 2;
    let mut out = vec![0.0f32; n * cout * h * wd];
    let mut acc = vec![0.0f64; h * wd];
    for ni in 0..n {
        for co in 0..cout {
            acc.fill(b[co] as f64);
            for ci in 0..cin {
                let xp = &x[(ni * cin + ci) * h * wd..][..h * wd];
                for ky in 0..k {
                    for kx in 0..k {
                        let wv = w[((co * cin + ci) * k + ky) * k + kx] as f64;
                        let dy = ky as isize - p;
                        let dx = kx as isize - p;
                        for yy in 0..h {
                            let sy = yy as isize + dy;
                            if sy < 0 || sy >= h as isize {
                                continue;
                            }
                            for xx in 0..wd {
                                let sx = xx as isize + dx;
                                if sx < 0 || sx >= wd as isize {
                                    continue;
                                }
                                acc[yy * wd + xx] += wv * xp[sy as usize * wd + sx as usize] as f64;
                            }
                        }
                    }
                }
            }
            let o = &mut out[(ni * cout + co) * h * wd..][..h * wd];
            for (d, a) in o.iter_mut().zip(&acc) {
                *d = if relu { a.max(0.0) as f32 } else { *a as f32 };
            }
        }
    }
    out
}

/// `dx[n][ci][y][x] = sum_co,ky,kx dy[n][co][y-ky+p][x-kx+p] w[co][ci][ky][kx]`.
pub fn conv2d_backward_input(dy: &[f32], w: &[f32], s: Conv2dShape) -> Vec<f32> {
    let Conv2dShape { n, h, w: wd, f: Filter { cin, cout, k } } = s;
    assert_eq!(dy.len(), n * cout * h * wd);
    let p = (k as isize - 1) / 2;
    let mut dx = vec![0.0f64; n * cin * h * wd];
    for ni in 0..n {
        for co in 0..cout {
            let g = &dy[(ni * cout + co) * h * wd..][..h * wd];
            for ci in 0..cin {
                let d = &mut dx[(ni * cin + ci) * h * wd..][..h * wd];
                for ky in 0..k {
                    for kx in 0..k {
                        let wv = w[((co * cin + ci) * k + ky) * k + kx] as f64;
                        // Output (y, x) read input (y+ky-p, x+kx-p): scatter back.
                        for yy in 0..h {
                            let sy = yy as isize + ky as isize - p;
                            if sy < 0 || sy >= h as isize {
                                continue;
                            }
                            for xx in 0..wd {
                                let sx = xx as isize + kx as isize - p;
                                if sx < 0 || sx >= wd as isize {
                                    continue;
                                }
                                d[sy as usize * wd + sx as usize] += wv * g[yy * wd + xx] as f64;
                            }
                        }
                    }
                }
            }
        }
    }
    dx.into_iter().map(|v| v as f32).collect()
}

/// (dW, db): `dW[co][ci][ky][kx] = sum_n,y,x dy[n][co][y][x] x[n][ci][y+ky-p][x+kx-p]`, `db = sum dy`.
pub fn conv2d_backward_weight(x: &[f32], dy: &[f32], s: Conv2dShape) -> (Vec<f32>, Vec<f32>) {
    let Conv2dShape { n, h, w: wd, f: Filter { cin, cout, k } } = s;
    assert_eq!(x.len(), n * cin * h * wd);
    assert_eq!(dy.len(), n * cout * h * wd);
    let p = (k as isize - 1) / 2;
    let mut dw = vec![0.0f64; cout * cin * k * k];
    let mut db = vec![0.0f64; cout];
    for ni in 0..n {
        for co in 0..cout {
            let g = &dy[(ni * cout + co) * h * wd..][..h * wd];
            db[co] += g.iter().map(|&v| v as f64).sum::<f64>();
            for ci in 0..cin {
                let xp = &x[(ni * cin + ci) * h * wd..][..h * wd];
                for ky in 0..k {
                    for kx in 0..k {
                        let mut a = 0.0f64;
                        for yy in 0..h {
                            let sy = yy as isize + ky as isize - p;
                            if sy < 0 || sy >= h as isize {
                                continue;
                            }
                            for xx in 0..wd {
                                let sx = xx as isize + kx as isize - p;
                                if sx < 0 || sx >= wd as isize {
                                    continue;
                                }
                                a += g[yy * wd + xx] as f64 * xp[sy as usize * wd + sx as usize] as f64;
                            }
                        }
                        dw[((co * cin + ci) * k + ky) * k + kx] += a;
                    }
                }
            }
        }
    }
    (dw.into_iter().map(|v| v as f32).collect(), db.into_iter().map(|v| v as f32).collect())
}

pub fn relu(x: &mut [f32]) {
    for v in x {
        *v = v.max(0.0);
    }
}

/// `grad * (act > 0)`, act being the ReLU's output.
pub fn relu_backward(grad: &[f32], act: &[f32]) -> Vec<f32> {
    grad.iter().zip(act).map(|(&g, &a)| if a > 0.0 { g } else { 0.0 }).collect()
}
