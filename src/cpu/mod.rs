//! The CPU reference: plain, obviously correct loops for every GPU kernel, under the kernel's own
//! name, on plain NCHW f32 (no padded layout), accumulating in f64 where sums are long. Tests hold
//! the GPU kernels to these; `--device cpu` runs them.

mod area;
mod bicubic;
mod conv2d;
mod flat;
mod fma_peak;
mod lanczos;
mod loss;
mod optim;
mod winograd;

pub use crate::kernels::cook_toom::{Transform, POINTS};
pub use area::area;
pub use bicubic::{bicubic, bicubic_region, bicubic_to};
pub use conv2d::{conv2d, conv2d_backward_input, conv2d_backward_weight, relu, relu_backward};
pub use flat::{flat_correct, flat_lookup};
pub use fma_peak::fma_peak;
pub use lanczos::lanczos;
pub use loss::mse;
pub use optim::{adam, sgd};
pub use winograd::{winograd, winograd_filter};
