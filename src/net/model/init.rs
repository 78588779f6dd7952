//! Where a fresh model's weights come from: He initialisation and the identity start, from a
//! seeded ChaCha8 stream (reproducible on every platform).

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{param_count, slots, Weights};

impl Weights {
    /// He (Kaiming normal, fan-in) weights, zero biases, from a ChaCha8 stream seeded by `seed`.
    pub fn he_init(scale: u32, seed: u64) -> Weights {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = vec![0.0f32; param_count()];
        for s in slots() {
            let std = (2.0 / (s.f.cin * s.f.k * s.f.k) as f64).sqrt();
            for v in &mut params[s.offset..s.offset + s.f.weights()] {
                *v = (normal(&mut rng) * std) as f32;
            }
        }
        let mut meta = BTreeMap::new();
        meta.insert("init".into(), format!("he-normal seed {seed}"));
        Weights { scale, params, meta }
    }

    /// He initialisation, then an identity path through channel 0 of every layer (centre tap 1,
    /// the rest of that filter 0; C1 adds 1 and C4 subtracts it again, so bicubic overshoot down
    /// to -1 survives the ReLUs) and the other inputs of C4 scaled by 0.01: the network starts
    /// as (almost exactly) the bicubic upscale instead of noise. The architecture is unchanged;
    /// only the starting point differs (`ten train --init-mode identity`).
    pub fn identity_init(scale: u32, seed: u64) -> Weights {
        let mut w = Self::he_init(scale, seed);
        for (i, s) in slots().iter().enumerate() {
            let f = s.f;
            let kk = f.k * f.k;
            let centre = (f.k / 2) * f.k + f.k / 2;
            // Output channel 0 of this layer reads only input channel 0's centre tap.
            for ci in 0..f.cin {
                for t in 0..kk {
                    w.params[s.offset + ci * kk + t] = if ci == 0 && t == centre { 1.0 } else { 0.0 };
                }
            }
            w.params[s.offset + f.weights()] = match i {
                0 => 1.0,
                3 => -1.0,
                _ => 0.0,
            };
            if i == 3 {
                for v in &mut w.params[s.offset + kk..s.offset + f.weights()] {
                    *v *= 0.01;
                }
            }
        }
        w.meta.insert("init".into(), format!("identity + he-normal seed {seed}"));
        w
    }
}

/// Standard normal by Box-Muller from a reproducible stream.
pub fn normal(rng: &mut impl rand::Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
