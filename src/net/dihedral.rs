//! The eight symmetries of the square (the dihedral group D4) on planes, and the geometric
//! self-ensemble built on them (`--method ten-x8`).
//!
//! Symmetry `k` in 0..8 transposes when bit 2 is set, then mirrors left-right (bit 0), then
//! top-bottom (bit 1); [`inverse`] undoes it (the same steps in reverse order, each its own
//! inverse). Bicubic upscaling, the edge border and the flat-input correction commute with all
//! eight (symmetric kernel, pixel-centre grid, edge replication), so only the network's learned
//! filters tell them apart: averaging its outputs over the eight views of a frame, each mapped
//! back, cancels part of its orientation-dependent error (Timofte et al., "Seven ways to improve
//! example-based single image super resolution", CVPR 2016). The views are permutations and the
//! mean is eight additions per output pixel, next to about 64,000 multiply-adds of the network,
//! so both stay on the host.

use crate::image::plane::Plane;

/// Number of symmetries.
pub const COUNT: u8 = 8;

/// Plane `p` under symmetry `k` (0..8; 0 is the identity). A transpose swaps width and height.
pub fn apply(p: &Plane, k: u8) -> Plane {
    steps(k).iter().fold(p.clone(), |t, f| f(&t))
}

/// Undoes [`apply`]: `inverse(&apply(p, k), k) == *p`.
pub fn inverse(p: &Plane, k: u8) -> Plane {
    steps(k).iter().rev().fold(p.clone(), |t, f| f(&t))
}

/// One flip or transpose of a plane.
type Step = fn(&Plane) -> Plane;

/// Symmetry `k` as its steps, in order: transpose (bit 2), mirror x (bit 0), mirror y (bit 1).
/// Each step undoes itself, so the inverse runs them backwards.
fn steps(k: u8) -> Vec<Step> {
    let all: [(u8, Step); 3] = [(4, transpose), (1, mirror_x), (2, mirror_y)];
    all.into_iter().filter(|(bit, _)| k & bit != 0).map(|(_, f)| f).collect()
}

fn transpose(p: &Plane) -> Plane {
    let mut d = Vec::with_capacity(p.data.len());
    for x in 0..p.w {
        d.extend((0..p.h).map(|y| p.data[y * p.w + x]));
    }
    Plane::new(p.h, p.w, d)
}

fn mirror_x(p: &Plane) -> Plane {
    let mut d = p.data.clone();
    for row in d.chunks_exact_mut(p.w.max(1)) {
        row.reverse();
    }
    Plane::new(p.w, p.h, d)
}

fn mirror_y(p: &Plane) -> Plane {
    let mut d = Vec::with_capacity(p.data.len());
    for y in (0..p.h).rev() {
        d.extend_from_slice(&p.data[y * p.w..(y + 1) * p.w]);
    }
    Plane::new(p.w, p.h, d)
}

/// The self-ensemble of `f` (an upscaler) on `lr`: the mean over the eight symmetries k of
/// inverse(f(apply(lr, k)), k), summed in the order k = 0..8. Fails with `f`'s first error.
pub fn ensemble<E>(lr: &Plane, mut f: impl FnMut(&Plane) -> Result<Plane, E>) -> Result<Plane, E> {
    ensemble_views(lr, |v, _| f(v))
}

/// [`ensemble`] with `f` told which symmetry each view is (an upscaler to a fixed size gives a
/// transposed view, k & 4, the transposed size).
pub fn ensemble_views<E>(lr: &Plane, mut f: impl FnMut(&Plane, u8) -> Result<Plane, E>) -> Result<Plane, E> {
    let mut sum: Option<Plane> = None;
    for k in 0..COUNT {
        let out = inverse(&f(&apply(lr, k), k)?, k);
        match &mut sum {
            None => sum = Some(out),
            Some(s) => s.data.iter_mut().zip(&out.data).for_each(|(a, b)| *a += b),
        }
    }
    let mut s = sum.unwrap_or_else(|| Plane::zeros(0, 0));
    let n = f32::from(COUNT);
    s.data.iter_mut().for_each(|v| *v /= n);
    Ok(s)
}
