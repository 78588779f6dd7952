//! The lowest layer: atomic file output, the project's content hash and median timing. Imports nothing of the
//! crate but its error type.

pub mod atomic;
pub mod hash;
pub mod interrupt;
pub mod timing;
