//! The network: TEN's architecture and weights (`model`), the GPU and CPU forward passes
//! (`network`), the choice of convolution algorithm (`conv`), the flat-input correction (`flat`), tiles (`tiling`), the self-ensemble
//! (`dihedral`), kernel autotuning (`tune`) and `Runner`, one image in and one out on the GPU or
//! the CPU reference. Imports `image`, `kernels`, `cpu`, `engine` and `util`; never the jobs
//! above it (`io`, `quality`, `train`).

pub mod conv;
pub mod dihedral;
pub mod flat;
pub mod foreign;
pub mod model;
pub mod network;
pub mod runner;
pub mod select;
pub mod tiling;
pub mod tune;
