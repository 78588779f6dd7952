//! The lowest layer: atomic file output and the project's content hash. Imports nothing of the
//! crate but its error type.

pub mod atomic;
pub mod hash;
