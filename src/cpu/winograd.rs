//! cpu::winograd: the convolution of `cpu::conv2d` (same padding, bias and ReLU) computed by
//! Winograd's minimal filtering F(m x m, r x r) in f64, from the same transform matrices the GPU
//! kernels use ([`Transform`]); and the matrices themselves, generated here from Cook-Toom
//! interpolation points (the one source of them).
//!
//! With alpha = m + r - 1 points (alpha - 1 finite points a_j and the point at infinity), the
//! linear convolution of a polynomial of m coefficients with one of r coefficients is evaluated
//! at the points, multiplied pointwise and interpolated back: conv = V_alpha^-1 [(V_m x) . (V_r
//! g)], where V_n is the alpha x n Vandermonde matrix of the points (row [1, a, .., a^(n-1)], and
//! [0, .., 0, 1] for infinity). The correlation a convolution layer computes is its transpose in
//! x: y = V_m^T [(V_r g) . (V_alpha^-T d)], so A^T = V_m^T (m x alpha), G = V_r (alpha x r) and
//! B^T = V_alpha^-T (alpha x alpha); in 2-D, Y = A^T [(G g G^T) . (B^T d B)] A
//! (Lavin and Gray, "Fast Algorithms for Convolutional Neural Networks", CVPR 2016). The points
//! are those of Lavin's wincnn: 0, 1, -1, 2, -2, 1/2, -1/2 in that order, as many as needed.

use crate::kernels::op::{Conv2dShape, Filter};

/// The finite interpolation points, in the order they are taken (wincnn's).
pub const POINTS: [f64; 7] = [0.0, 1.0, -1.0, 2.0, -2.0, 0.5, -0.5];

/// The transform matrices of F(m x m, r x r), row-major, in f64.
#[derive(Clone, Debug, PartialEq)]
pub struct Transform {
    pub m: usize,
    pub r: usize,
    pub alpha: usize,
    /// A^T, m x alpha.
    pub at: Vec<f64>,
    /// G, alpha x r.
    pub g: Vec<f64>,
    /// B^T, alpha x alpha.
    pub bt: Vec<f64>,
}

/// alpha x n Vandermonde matrix of the first alpha - 1 [`POINTS`] and infinity.
fn vandermonde(alpha: usize, n: usize) -> Vec<f64> {
    let mut v = vec![0.0; alpha * n];
    for (j, a) in POINTS.iter().take(alpha - 1).enumerate() {
        for k in 0..n {
            v[j * n + k] = a.powi(k as i32);
        }
    }
    v[(alpha - 1) * n + n - 1] = 1.0;
    v
}

/// The inverse of the n x n matrix `a` by Gauss-Jordan elimination with partial pivoting.
fn invert(a: &[f64], n: usize) -> Vec<f64> {
    let mut m = a.to_vec();
    let mut inv: Vec<f64> = (0..n * n).map(|i| if i / n == i % n { 1.0 } else { 0.0 }).collect();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i * n + c].abs().total_cmp(&m[j * n + c].abs())).unwrap_or(c);
        for k in 0..n {
            m.swap(c * n + k, p * n + k);
            inv.swap(c * n + k, p * n + k);
        }
        let d = m[c * n + c];
        for k in 0..n {
            m[c * n + k] /= d;
            inv[c * n + k] /= d;
        }
        for i in (0..n).filter(|&i| i != c) {
            let f = m[i * n + c];
            for k in 0..n {
                m[i * n + k] -= f * m[c * n + k];
                inv[i * n + k] -= f * inv[c * n + k];
            }
        }
    }
    inv
}

impl Transform {
    /// F(m x m, r x r) for m >= 1 and odd r, with m + r - 1 <= 8 (the points there are).
    pub fn new(m: usize, r: usize) -> Transform {
        let alpha = m + r - 1;
        assert!(m >= 1 && r >= 1 && alpha <= POINTS.len() + 1, "F({m}, {r}) needs {alpha} points");
        let vm = vandermonde(alpha, m);
        let at: Vec<f64> = (0..m * alpha).map(|i| vm[(i % alpha) * m + i / alpha]).collect();
        let g = vandermonde(alpha, r);
        let vinv = invert(&vandermonde(alpha, alpha), alpha);
        let bt: Vec<f64> = (0..alpha * alpha).map(|i| vinv[(i % alpha) * alpha + i / alpha]).collect();
        Transform { m, r, alpha, at, g, bt }
    }

    /// U = G g G^T (alpha x alpha) of one r x r filter.
    pub fn filter(&self, g: &[f64]) -> Vec<f64> {
        let (a, r) = (self.alpha, self.r);
        let mut t = vec![0.0; a * r];
        for i in 0..a {
            for j in 0..r {
                t[i * r + j] = (0..r).map(|k| self.g[i * r + k] * g[k * r + j]).sum();
            }
        }
        let mut u = vec![0.0; a * a];
        for i in 0..a {
            for j in 0..a {
                u[i * a + j] = (0..r).map(|k| t[i * r + k] * self.g[j * r + k]).sum();
            }
        }
        u
    }

    /// The filters of a layer transformed, laid out `[alpha * alpha][cout][cin]` (the GPU's
    /// `winograd_gemm` reads them so), as f32.
    pub fn filters(&self, w: &[f32], f: Filter) -> Vec<f32> {
        let aa = self.alpha * self.alpha;
        let mut out = vec![0.0f32; aa * f.cout * f.cin];
        for co in 0..f.cout {
            for ci in 0..f.cin {
                let base = (co * f.cin + ci) * f.k * f.k;
                let g: Vec<f64> = w[base..base + f.k * f.k].iter().map(|&v| v as f64).collect();
                for (p, v) in self.filter(&g).into_iter().enumerate() {
                    out[(p * f.cout + co) * f.cin + ci] = v as f32;
                }
            }
        }
        out
    }
}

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
