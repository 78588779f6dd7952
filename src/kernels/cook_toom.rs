//! Winograd's transforms, the one source of them: F(m x m, r x r)'s matrices A^T, G and B^T,
//! generated in f64 from Cook-Toom interpolation points, shared by the GPU launcher
//! (`kernels::winograd`) and the CPU twin (`cpu::winograd`).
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

use crate::kernels::op::Filter;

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

/// Column `j` and row `i` of an 8 x 8 working tile held row by row (`d[i * 8 + j]`): what the
/// transform kernels hand `apply_*`, written once for the three of them.
pub const TILE_WGSL: &str = "fn tile_column(d: ptr<function, array<f32, 64>>, j: u32) -> array<f32, 8> {
    return array<f32, 8>((*d)[j], (*d)[8u + j], (*d)[16u + j], (*d)[24u + j], (*d)[32u + j], (*d)[40u + j], (*d)[48u + j], (*d)[56u + j]);
}
fn tile_row(d: ptr<function, array<f32, 64>>, i: u32) -> array<f32, 8> {
    let o = i * 8u;
    return array<f32, 8>((*d)[o], (*d)[o + 1u], (*d)[o + 2u], (*d)[o + 3u], (*d)[o + 4u], (*d)[o + 5u], (*d)[o + 6u], (*d)[o + 7u]);
}
";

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

    /// The WGSL of this transform that `winograd_input.wgsl`, `winograd_output.wgsl` and
    /// `winograd_filter.wgsl` are built with (appended to their text, see
    /// `KernelSpec::prelude`): the constants PAD (the activation layout's border,
    /// `engine::tensor::PAD`), ALPHA, MT, HALF and R, `apply_bt` / `apply_at` / `apply_g`,
    /// which apply B^T, A^T and G to one column of 8 floats (entries past alpha, or r, are
    /// ignored; those of the result past alpha, or m, are zero), and [`TILE_WGSL`]'s `tile_column`
    /// and `tile_row`, which the three kernels read their 8 x 8 working tiles through. Only the nonzero coefficients
    /// are written out, as f32 literals: lavapipe then neither loads the matrices (a uniform load
    /// costs it a branch and a broadcast) nor multiplies by 0 or 1.
    pub fn wgsl(&self) -> String {
        let (a, m) = (self.alpha, self.m);
        let apply = |name: &str, mat: &[f64], rows: usize, cols: usize| {
            let entries: Vec<String> =
                (0..8).map(|i| if i < rows { row_expr(&mat[i * cols..(i + 1) * cols]) } else { "0.0".into() }).collect();
            format!(
                "fn {name}(d: array<f32, 8>) -> array<f32, 8> {{\n    return array<f32, 8>(\n        {},\n    );\n}}\n",
                entries.join(",\n        ")
            )
        };
        format!(
            "\n// Generated by kernels::cook_toom::Transform::wgsl for F({m}, {r}) from the points {points:?} and infinity.{pad}const ALPHA: u32 = {a}u;\nconst MT: u32 = {m}u;\nconst HALF: u32 = {half}u;\nconst R: u32 = {r}u;\n{bt}{at}{g}{TILE_WGSL}",
            r = self.r,
            points = &POINTS[..a - 1],
            half = self.r / 2,
            pad = crate::engine::tensor::layout_wgsl(),
            bt = apply("apply_bt", &self.bt, a, a),
            at = apply("apply_at", &self.at, m, a),
            g = apply("apply_g", &self.g, a, self.r),
        )
    }
}

/// Coefficients this small are the inversion's rounding of an exact zero.
const ZERO: f64 = 1e-12;

/// `sum_k row[k] d[k]` as WGSL, zero terms left out and unit ones written without a product.
fn row_expr(row: &[f64]) -> String {
    let mut out = String::new();
    for (k, &c) in row.iter().enumerate().filter(|(_, c)| c.abs() > ZERO) {
        let sign = if c < 0.0 { "-" } else { "+" };
        let mag = c.abs() as f32;
        let term = if mag == 1.0 { format!("d[{k}]") } else { format!("{mag:?} * d[{k}]") };
        if out.is_empty() {
            out = if c < 0.0 { format!("-{term}") } else { term };
        } else {
            out = format!("{out} {sign} {term}");
        }
    }
    if out.is_empty() {
        "0.0".into()
    } else {
        out
    }
}
