//! The one error type of the library: every variant says what went wrong and where.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("no GPU adapter found ({detail}); install a Vulkan driver (Debian/Ubuntu: `apt-get install mesa-vulkan-drivers`) or use `--device cpu`")]
    NoAdapter { detail: String },
    #[error("adapter {adapter}: cannot create a device: {reason}")]
    Device { adapter: String, reason: String },
    #[error("GPU error during {what}: {message}")]
    Gpu { what: String, message: String },
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    #[error("{}: {reason}", path.display())]
    Image { path: PathBuf, reason: String },
    #[error("weights {}: {reason}", path.display())]
    Weights { path: PathBuf, reason: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("shape: {0}")]
    Shape(String),
    #[error("{0}")]
    Usage(String),
    #[error("memory: {0}")]
    Memory(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    pub fn image(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Error::Image { path: path.into(), reason: reason.into() }
    }
    pub fn weights(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Error::Weights { path: path.into(), reason: reason.into() }
    }
}
