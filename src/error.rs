//! The one error type of the library: every variant says what went wrong and where, and
//! [`Error::kind`] sorts the variants into the kinds a caller acts on (a usage mistake, a bad
//! input or weights file, the device, memory, a diverged run, a broken internal contract).

use std::path::PathBuf;
use std::sync::OnceLock;

/// A setting an error message asks its reader to change, spelled as the library's API names it
/// (`Config.patch`, `Options.overwrite`, `Device::Cpu`). A front end installs its own names
/// once with [`name_settings`] (the `ten` command line names its flags), so the library speaks
/// of its API and the CLI of its flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Setting(pub &'static str);

static NAMES: OnceLock<fn(Setting) -> String> = OnceLock::new();

/// How messages name a [`Setting`] from now on in this process (the first call wins).
pub fn name_settings(names: fn(Setting) -> String) {
    let _ = NAMES.set(names);
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match NAMES.get() {
            Some(names) => f.write_str(&names(*self)),
            None => write!(f, "`{}`", self.0),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(
        "no GPU adapter found ({detail}); install a Vulkan driver (Debian/Ubuntu: `apt-get install mesa-vulkan-drivers`) or use {}",
        Setting("Device::Cpu")
    )]
    NoAdapter { detail: String },
    /// An adapter asked for by index or name that is not there: never a reason to fall back to
    /// the CPU, since the run named a device.
    #[error("no adapter {wanted} ({}): found {found:?}; `ten devices` lists them", Setting("AdapterChoice.name"))]
    AdapterNotFound { wanted: String, found: Vec<String> },
    #[error("adapter {adapter}: cannot create a device: {reason}")]
    Device { adapter: String, reason: String },
    #[error("GPU error during {what}: {message}")]
    Gpu { what: String, message: String },
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// An input image (or an output image that cannot be written) is unusable.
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
    /// Buffers or tiles that do not fit the kernel they are given to: a caller of the library
    /// broke a kernel's contract.
    #[error("shape: {0}")]
    Shape(String),
    /// An option or argument outside its valid range, or options that do not go together.
    #[error("{0}")]
    Usage(String),
    #[error("memory: {0}")]
    Memory(String),
    /// The training loss became NaN or infinite.
    #[error("training diverged at step {step} (loss {loss}); lower {}", Setting("Config.lr"))]
    Diverged { step: u64, loss: f64 },
    /// A poisoned lock, a serialisation failure, a state the code does not expect.
    #[error("internal error: {0}")]
    Internal(String),
}

/// What kind of failure an [`Error`] is: what a caller matches on to decide what to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The command line or a config is wrong; retrying the same call fails the same way.
    Usage,
    /// An input file (image, directory, stream) is missing, unreadable or unusable.
    Input,
    /// A weights file is missing, malformed or for another model.
    Weights,
    /// No adapter, or the device failed or was lost.
    Device,
    /// Host or device memory would not suffice.
    OutOfMemory,
    /// Training diverged.
    Diverged,
    /// A bug: a broken contract inside the library.
    Internal,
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

    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::NoAdapter { .. } | Error::Device { .. } | Error::Gpu { .. } | Error::DeviceLost(_) => ErrorKind::Device,
            Error::Image { .. } | Error::Io { .. } => ErrorKind::Input,
            Error::Weights { .. } => ErrorKind::Weights,
            Error::Usage(_) | Error::AdapterNotFound { .. } => ErrorKind::Usage,
            Error::Memory(_) => ErrorKind::OutOfMemory,
            Error::Diverged { .. } => ErrorKind::Diverged,
            Error::Shape(_) | Error::Internal(_) => ErrorKind::Internal,
        }
    }

    /// The process exit code for this error: 2 for usage errors (clap's convention), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        if self.kind() == ErrorKind::Usage {
            2
        } else {
            1
        }
    }
}
