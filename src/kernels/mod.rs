//! GPU kernels: for each shader in `shaders/`, its `#[repr(C)]` params struct, its binding table
//! and its launcher, which checks the op's shape (`crate::kernels::op`), fills the params and
//! computes the grid. Launchers only record into a [`Recorder`](crate::engine::Recorder).
//! [`ALL`] is the registry `Engine::new` is given.
//!
//! The shaders do not declare their `struct Params` nor their bindings: `params!` writes the
//! WGSL struct from the same field list as the Rust one, and `spec!` names each buffer once, so
//! a layout has one source ([`Interface`]).

/// A launcher's params: the `#[repr(C)]` struct (fields of 4-byte scalars, `u32`, `i32` or `f32`,
/// padded to 16 bytes) and, from the same field list, `WGSL`, the shader's `struct Params`.
macro_rules! params {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident: $t:ident,)* }) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name { $($(#[$fm])* pub $f: $t,)* }

        impl $name {
            /// The shader's `struct Params`, field for field.
            pub const WGSL: &'static str = concat!("struct Params {\n", $("    ", stringify!($f), ": ", stringify!($t), ",\n",)* "}\n");
        }
    };
}

/// A [`KernelSpec`] for `shaders/<file>`: its text embedded, binding 0 the params uniform of
/// `$params`, then each buffer `Access "name": "element type"` in binding order; any other field
/// (`constants`, `subgroups`, `prelude`) after the list.
macro_rules! spec {
    ($name:literal, $file:literal, $params:ty, [$($acc:ident $buf:literal: $ty:literal),* $(,)?] $(, $field:ident: $val:expr)* $(,)?) => {
        $crate::engine::KernelSpec {
            name: $name,
            file: $file,
            source: include_str!(concat!("../../shaders/", $file)),
            bindings: &[$crate::engine::Binding::Uniform, $($crate::engine::Binding::$acc),*],
            params_size: std::mem::size_of::<$params>(),
            interface: Some($crate::engine::Interface { params: <$params>::WGSL, buffers: &[$(($buf, $ty)),*] }),
            $($field: $val,)*
            ..$crate::engine::KernelSpec::BLANK
        }
    };
}

pub mod adam;
pub mod bicubic;
pub mod conv2d;
pub mod conv2d_backward_input;
pub mod conv2d_backward_weight;
pub mod conv2d_pack;
pub mod cook_toom;
pub mod flat_correct;
pub mod fma_peak;
pub mod mse;
pub mod op;
pub mod relu_backward;
pub mod sgd;
pub mod winograd;

pub use crate::engine::{Binding, Interface, KernelSpec};

/// Every kernel; `Engine::new(choice, ALL)` builds all of them once.
pub static ALL: &[&KernelSpec] = &[
    &conv2d::SPEC,
    &conv2d::SPEC_C8,
    &conv2d::SPEC_SG_K1,
    &conv2d::SPEC_SG_K3,
    &conv2d::SPEC_SG_K5,
    &conv2d::SPEC_SG_K7,
    &conv2d::SPEC_ROWS_K1,
    &conv2d::SPEC_ROWS_K3,
    &conv2d::SPEC_ROWS_K5,
    &conv2d::SPEC_ROWS_K7,
    &conv2d::SPEC_ROWS2_K1,
    &conv2d::SPEC_ROWS2_K3,
    &conv2d::SPEC_ROWS2_K5,
    &conv2d::SPEC_ROWS2_K7,
    &conv2d::SPEC_ROWS8_K1,
    &conv2d::SPEC_ROWS8_K3,
    &conv2d::SPEC_ROWS8_K5,
    &conv2d::SPEC_ROWS8_K7,
    &conv2d_pack::SPEC,
    &bicubic::SPEC,
    &fma_peak::SPEC,
    &conv2d_backward_weight::SPEC,
    &conv2d_backward_weight::SPEC_K3,
    &conv2d_backward_weight::SPEC_K7,
    &conv2d_backward_weight::SPEC_K3_PACKED,
    &conv2d_backward_weight::SPEC_K5_PACKED,
    &conv2d_backward_weight::SPEC_K7_PACKED,
    &conv2d_backward_weight::SPEC_SG,
    &conv2d_backward_weight::SPEC_SG_K1,
    &conv2d_backward_weight::SPEC_SG_K3,
    &conv2d_backward_weight::SPEC_SG_K7,
    &conv2d_backward_weight::SPEC_SG8_K1,
    &conv2d_backward_weight::SPEC_SG8_K3,
    &conv2d_backward_weight::SPEC_SG8_K5,
    &conv2d_backward_weight::SPEC_SG8_K7,
    &conv2d_backward_weight::SPEC_SG16_K1,
    &conv2d_backward_weight::SPEC_SG16_K3,
    &conv2d_backward_weight::SPEC_SG16_K5,
    &conv2d_backward_weight::SPEC_SG16_K7,
    &conv2d_backward_weight::SPEC_SG32_K1,
    &conv2d_backward_weight::SPEC_SG32_K3,
    &conv2d_backward_weight::SPEC_SG32_K5,
    &conv2d_backward_weight::SPEC_SG32_K7,
    &conv2d_backward_weight::REDUCE_SPEC,
    &relu_backward::SPEC,
    &flat_correct::SPEC,
    &mse::SPEC,
    &sgd::SPEC,
    &adam::SPEC,
    &winograd::SPEC_INPUT,
    &winograd::SPEC_INPUT_2_3,
    &winograd::SPEC_INPUT_4_3,
    &winograd::SPEC_INPUT_2_5,
    &winograd::SPEC_GEMM,
    &winograd::SPEC_GEMM_SG,
    &winograd::SPEC_OUTPUT,
    &winograd::SPEC_OUTPUT_2_3,
    &winograd::SPEC_OUTPUT_4_3,
    &winograd::SPEC_OUTPUT_2_5,
    &winograd::SPEC_FILTER,
    &winograd::SPEC_FILTER_2_3,
    &winograd::SPEC_FILTER_4_3,
    &winograd::SPEC_FILTER_2_5,
];

pub(crate) fn groups(n: usize, per: usize) -> u32 {
    n.div_ceil(per) as u32
}

/// Splits a 1-D grid of `groups` workgroups into x * y with x at most the engine's workgroups
/// per dimension (65,535 unless `EngineOptions::max_workgroups_per_dimension` lowers it).
pub(crate) fn fold<'a>(engine: impl Into<crate::engine::Caps<'a>>, groups: u32) -> [u32; 3] {
    let max = engine.into().limits().max_compute_workgroups_per_dimension.max(1);
    if groups <= max {
        [groups, 1, 1]
    } else {
        [max, groups.div_ceil(max), 1]
    }
}
