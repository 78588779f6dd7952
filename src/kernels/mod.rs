//! GPU kernels: for each shader in `shaders/`, its `#[repr(C)]` params struct, its binding table
//! and its launcher, which checks the op's shape (`crate::kernels::op`), fills the params and
//! computes the grid. Launchers only record into a [`Recorder`](crate::engine::Recorder).
//! [`all`] is the registry `Engine::new` is given: each module lists its own pipelines.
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
        {
        // `..BLANK` fills what the call leaves out; a call that gives every field makes it a
        // no-op, which clippy would flag.
        #[allow(clippy::needless_update)]
        let spec = $crate::engine::KernelSpec {
            name: $name,
            file: $file,
            source: include_str!(concat!("../../shaders/", $file)),
            bindings: &[$crate::engine::Binding::Uniform, $($crate::engine::Binding::$acc),*],
            params_size: std::mem::size_of::<$params>(),
            interface: Some($crate::engine::Interface { params: <$params>::WGSL, buffers: &[$(($buf, $ty)),*] }),
            $($field: $val,)*
            ..$crate::engine::KernelSpec::BLANK
        };
        spec
        }
    };
}

/// One pipeline of `$base` per kernel size k = 1, 3, 5, 7 (index `Filter::per_k`), named
/// `<name>_k<k>`, with the pipeline constant `$k` set to k and any other constants given.
macro_rules! per_k {
    ($base:expr, $name:literal, $k:literal $(, $c:literal = $v:literal)*) => {
        [
            $crate::engine::KernelSpec { name: concat!($name, "_k1"), constants: &[($k, 1.0) $(, ($c, $v))*], ..$base },
            $crate::engine::KernelSpec { name: concat!($name, "_k3"), constants: &[($k, 3.0) $(, ($c, $v))*], ..$base },
            $crate::engine::KernelSpec { name: concat!($name, "_k5"), constants: &[($k, 5.0) $(, ($c, $v))*], ..$base },
            $crate::engine::KernelSpec { name: concat!($name, "_k7"), constants: &[($k, 7.0) $(, ($c, $v))*], ..$base },
        ]
    };
}

pub mod adam;
pub mod area;
pub mod bicubic;
pub mod conv2d;
pub mod conv2d_backward_input;
pub mod conv2d_backward_weight;
pub mod conv2d_pack;
pub mod cook_toom;
pub mod flat_correct;
pub mod fma_peak;
pub mod lanczos;
pub mod mse;
pub mod op;
pub mod relu_backward;
pub mod sgd;
pub mod winograd;

pub use crate::engine::{Binding, Interface, KernelSpec};

/// Every kernel: each module's pipelines (its `SPECS`, kept beside their definitions), built
/// once by `Engine::new(choice, kernels::all())`.
pub fn all() -> &'static [&'static KernelSpec] {
    static ALL: std::sync::LazyLock<Vec<&'static KernelSpec>> = std::sync::LazyLock::new(|| {
        [
            conv2d::SPECS,
            conv2d_pack::SPECS,
            bicubic::SPECS,
            area::SPECS,
            lanczos::SPECS,
            fma_peak::SPECS,
            conv2d_backward_weight::SPECS,
            relu_backward::SPECS,
            flat_correct::SPECS,
            mse::SPECS,
            sgd::SPECS,
            adam::SPECS,
            winograd::SPECS,
        ]
        .into_iter()
        .flatten()
        .flat_map(|family| family.iter())
        .collect()
    });
    &ALL
}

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
