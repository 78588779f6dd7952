//! The network's response to flat input, and the table that takes it out of every output.
//!
//! On a flat image of value c every activation is flat too (the border of edge replication,
//! [`crate::net::network::BORDER`], keeps the convolutions' zero padding out of every output pixel's
//! receptive field), so the network's output is one number g(c), computed exactly here by
//! running each layer on per-channel constants (a k x k filter on a flat input is its tap sum).
//! A trained model has g(c) != c: the shipped x2 model lifts black to about 1 gray level, an
//! offset learned from photos that are almost never black. [`FlatTable`] tabulates
//! h(c) = g(c) - c, and the `flat_correct` kernel subtracts h(bicubic) from the network's output
//! pixel by pixel: a flat frame then comes out at exactly its own value, and elsewhere the
//! output loses the offset the network would add to a flat patch of the local brightness.
//! h is continuous and piecewise linear (one kink wherever a channel's ReLU switches), so a
//! 4097-entry table over [-0.5, 1.5] with linear interpolation is exact between kinks and
//! within 0.01 gray levels next to one (tests/flat.rs; 0.004 on the shipped models). On the
//! validation sets the correction moves the shipped models' gain by -0.0002 to +0.0075 dB.

use crate::net::model::{Weights, TEN};

/// Inputs covered by the table: bicubic overshoot of a [0, 1] image stays well inside.
pub const TABLE_LO: f32 = -0.5;
pub const TABLE_HI: f32 = 1.5;
pub const TABLE_LEN: usize = 4097;

/// The network's output on a flat image of value `c` (in [0, 1] units), in f64.
pub fn response(w: &Weights, c: f64) -> f64 {
    respond(&tap_sums(w), w, c)
}

/// Each layer's filters summed over their taps, `[layer][o * cin + ci]`: what a k x k filter
/// does to a flat input. Computed once per table, not once per input value.
fn tap_sums(w: &Weights) -> Vec<Vec<f64>> {
    TEN.iter()
        .enumerate()
        .map(|(i, l)| {
            let kk = l.f.k * l.f.k;
            w.layer(i).0.chunks(kk).map(|taps| taps.iter().map(|&v| v as f64).sum()).collect()
        })
        .collect()
}

fn respond(sums: &[Vec<f64>], w: &Weights, c: f64) -> f64 {
    let mut a = vec![c];
    for (i, l) in TEN.iter().enumerate() {
        let (s, b) = (&sums[i], w.layer(i).1);
        let cin = l.f.cin;
        a = (0..l.f.cout)
            .map(|o| {
                let v = (0..cin).map(|ci| a[ci] * s[o * cin + ci]).sum::<f64>() + b[o] as f64;
                if l.relu {
                    v.max(0.0)
                } else {
                    v
                }
            })
            .collect();
    }
    a[0]
}

/// h(c) = g(c) - c at `TABLE_LEN` evenly spaced inputs from `lo` to `lo + step * (len - 1)`;
/// [`FlatTable::at`] interpolates linearly and holds the end values outside.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatTable {
    pub lo: f32,
    pub step: f32,
    pub values: Vec<f32>,
}

impl FlatTable {
    /// The table of model `w`.
    pub fn of(w: &Weights) -> FlatTable {
        let sums = tap_sums(w);
        let mut t = Self::zero();
        for (i, v) in t.values.iter_mut().enumerate() {
            let c = t.lo as f64 + i as f64 * t.step as f64;
            *v = (respond(&sums, w, c) - c) as f32;
        }
        t
    }

    /// A table of zeros: no correction (the raw network, for `GpuNet::with_table` and
    /// `enhance_cpu_with`).
    pub fn zero() -> FlatTable {
        let step = (TABLE_HI - TABLE_LO) / (TABLE_LEN - 1) as f32;
        FlatTable { lo: TABLE_LO, step, values: vec![0.0; TABLE_LEN] }
    }

    /// h at `x`, interpolated as `shaders/flat_correct.wgsl` does.
    pub fn at(&self, x: f32) -> f32 {
        crate::cpu::flat_lookup(&self.values, self.lo, self.step, x)
    }
}
