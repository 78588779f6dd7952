//! fma_peak launcher: `shaders/fma_peak.wgsl`, the FMA-bound ceiling `ten bench` reports.

use super::KernelSpec;
use crate::engine::Recorder;
use crate::error::Result;

params! {
    pub struct FmaPeakParams {
        pub iters: u32,
        pub seed: f32,
        pub _pad0: u32,
        pub _pad1: u32,
    }
}

pub static SPEC: KernelSpec = spec!("fma_peak", "fma_peak.wgsl", FmaPeakParams, [ReadWrite "out": "f32"]);

/// The module's pipelines, for [`super::all`].
pub static SPECS: &[&[KernelSpec]] = &[std::slice::from_ref(&SPEC)];

/// Records `groups` workgroups of 256 invocations x `iters` iterations; returns its FLOPs.
pub fn fma_peak(rec: &mut Recorder, groups: u32, iters: u32, out: &wgpu::Buffer) -> Result<f64> {
    let p = FmaPeakParams { iters, seed: 1.0, _pad0: 0, _pad1: 0 };
    rec.dispatch(&SPEC, &p, &[out], [groups, 1, 1])?;
    Ok(groups as f64 * 256.0 * iters as f64 * 64.0)
}
