//! ten: TEN (Thermal Enhancement Network, Choi et al., IROS 2016) super-resolution for thermal
//! and gray images, as WGSL compute shaders scheduled through wgpu, with a plain CPU reference for
//! every kernel.
//!
//! Data flows one way: CLI -> [`network`] / [`train`] -> [`kernels`] -> `shaders/`, with [`cpu`]
//! beside the kernels. An [`Engine`] is built once and passed to everything.
//!
//! # Example
//!
//! Enhance an image with a model ([`Weights`]: shipped in the binary, or loaded from a file) on
//! the GPU ([`Device::Gpu`]) or, as here, on the CPU reference:
//!
//! ```
//! use ten::{AdapterChoice, Device, Runner, Weights};
//!
//! // A shipped model would be `Weights::shipped(2)`; `Weights::load(path)` reads a file.
//! let model = Weights::he_init(2, 7);
//! let runner = Runner::new(Device::Cpu, &AdapterChoice::default(), model, 512 << 20)?;
//! let small = image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(12, 9, |x, y| image::Luma([(x * 20 + y) as u8])));
//! let big = runner.enhance_image(&small, ten::imageio::Range::Auto)?;
//! assert_eq!((big.width(), big.height()), (24, 18));
//! # Ok::<(), ten::Error>(())
//! ```

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod atomic;
pub mod batch;
pub mod cpu;
pub mod degrade;
pub mod dihedral;
pub mod engine;
pub mod error;
pub mod eval;
pub mod flat;
pub mod hash;
pub mod imageio;
pub mod kernels;
pub mod metrics;
pub mod model;
pub mod network;
pub mod op;
pub mod plane;
pub mod register;
pub mod render;
pub mod runner;
pub mod stream;
pub mod tensor;
pub mod tiling;
pub mod train;
pub mod tune;

pub use engine::{AdapterChoice, Engine};
pub use error::{Error, ErrorKind, Result};
pub use model::Weights;
pub use plane::Plane;
pub use runner::{Device, Runner};
