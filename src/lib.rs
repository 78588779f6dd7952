//! ten: TEN (Thermal Enhancement Network, Choi et al., IROS 2016) super-resolution for thermal
//! and gray images, as WGSL compute shaders scheduled through wgpu, with a plain CPU reference for
//! every kernel.
//!
//! The folders are the layers, and imports run one way, down:
//!
//! | layer | owns | imports |
//! |---|---|---|
//! | CLI (`ten` binary) | parsing, reports, pictures | the library |
//! | [`train`] | the training loop, presets, checkpoints, patches | everything below |
//! | [`quality`] | PSNR/SSIM tables, the registration task | `net`, `image` |
//! | [`io`] | the file batch and raw-stream pipelines | `image`, `util` |
//! | [`net`] | model and weights, forward passes, tiles, flat correction, self-ensemble, tuning, [`Runner`] | `image`, `kernels`, `cpu`, `engine`, `util` |
//! | [`image`] | [`Plane`], image files, degradations, metrics, renderings | `cpu`, `util` |
//! | [`kernels`] + [`cpu`] | one launcher per shader, the op descriptions; the CPU twin of each | `engine`, `util` |
//! | [`engine`] | adapter, device, pipelines, submissions, buffers, tensors | `util` |
//! | [`util`] | atomic file output, the content hash | - |
//!
//! An [`Engine`] is built once and passed to everything (a [`Runner`] builds its own).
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
//! let runner = Runner::new(Device::Cpu, &AdapterChoice::default(), model, ten::runner::DEFAULT_BUDGET_MIB << 20)?;
//! let small = image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(12, 9, |x, y| image::Luma([(x * 20 + y) as u8])));
//! let big = runner.enhance_image(&small, ten::imageio::Range::Auto)?;
//! assert_eq!((big.width(), big.height()), (24, 18));
//! # Ok::<(), ten::Error>(())
//! ```

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

// The layers, lowest first (docs/architecture.md; tests/architecture.rs holds every import to
// this order): util, engine, kernels + cpu, image, net, io, quality, train; the CLI above.
pub mod cpu;
pub mod engine;
pub mod error;
pub mod image;
pub mod io;
pub mod kernels;
pub mod net;
pub mod quality;
pub mod train;
pub mod util;

// The modules under their names before the folders: the paths users and the tests already write
// (`ten::model::Weights`, `ten::batch::run`) stay valid.
pub use engine::tensor;
pub use image::{degrade, imageio, metrics, plane, render};
pub use io::{batch, stream};
pub use kernels::op;
pub use net::{dihedral, flat, model, network, runner, tiling, tune};
pub use quality::{eval, register};
pub use util::{atomic, hash};

pub use engine::{AdapterChoice, Engine};
pub use error::{Error, ErrorKind, Result};
pub use image::factor::{Factor, FactorRange, Target};
pub use model::Weights;
pub use net::conv::ConvChoice;
pub use plane::Plane;
pub use runner::{Device, Runner};
