//! ten: TEN (Thermal Enhancement Network, Choi et al., IROS 2016) super-resolution for thermal
//! and gray images, as WGSL compute shaders scheduled through wgpu, with a plain CPU reference for
//! every kernel.
//!
//! Data flows one way: CLI -> [`network`] / [`train`] -> [`kernels`] -> `shaders/`, with [`cpu`]
//! beside the kernels. An [`Engine`] is built once and passed to everything.

pub mod atomic;
pub mod cpu;
pub mod degrade;
pub mod engine;
pub mod error;
pub mod eval;
pub mod imageio;
pub mod kernels;
pub mod metrics;
pub mod model;
pub mod network;
pub mod plane;
pub mod runner;
pub mod tensor;
pub mod tiling;
pub mod train;

pub use engine::{AdapterChoice, Engine};
pub use error::{Error, Result};
pub use model::Weights;
pub use plane::Plane;
pub use runner::{Device, Runner};
