//! The pipelines over many inputs: the load/compute/save batch over files (`batch`) and raw frame
//! streams (`stream`). They take the enhancer as a closure, so they import `image` and `util`,
//! not the network.

pub mod batch;
pub mod stream;
