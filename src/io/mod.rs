//! The pipelines over many inputs: the load/compute/save batch over files (`batch`), raw frame
//! streams (`stream`), the shards of a job array (`shard`) and the audit manifest (`manifest`), and where a batch's outputs go
//! (`outputs`).
//! They take the enhancer as a closure, so they import `image`, `util` and (for a model's hash)
//! `net::model`, never the runner.

pub mod batch;
pub mod manifest;
pub mod outputs;
pub mod shard;
pub mod stream;
