//! Atomic file output: write into a temporary file beside the destination, then rename, so a
//! crash or a kill never leaves a partial file under the real name.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// The temporary files of the atomic writes in progress, for `remove_in_flight`.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Keeps a temporary path in [`IN_FLIGHT`] while it lives.
struct InFlight(PathBuf);

impl InFlight {
    fn new(p: &Path) -> InFlight {
        if let Ok(mut v) = IN_FLIGHT.lock() {
            v.push(p.to_path_buf());
        }
        InFlight(p.to_path_buf())
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        if let Ok(mut v) = IN_FLIGHT.lock() {
            v.retain(|p| *p != self.0);
        }
    }
}

/// Removes the temporary file of every atomic write in progress: for a process about to exit at
/// once (a second SIGTERM, `util::interrupt`), so that it leaves none behind. A write whose file
/// was removed fails; the destination is never touched.
pub fn remove_in_flight() {
    if let Ok(v) = IN_FLIGHT.lock() {
        for p in v.iter() {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Without `overwrite`, an existing `path` is an error (the one message for it); callers check
/// early to skip work, and `write_with` checks again at write time.
pub fn refuse_existing(path: &Path, overwrite: bool) -> Result<()> {
    if !overwrite && path.exists() {
        return Err(Error::io(
            path,
            std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                format!("exists (pass {} to replace it)", crate::error::Setting("Options.overwrite")),
            ),
        ));
    }
    Ok(())
}

/// Writes what `fill` produces to `path` atomically. Without `overwrite`, an existing `path` is an
/// error and is left untouched.
pub fn write_with(
    path: &Path,
    overwrite: bool,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, format!("output directory {} does not exist", dir.display())),
        ));
    }
    refuse_existing(path, overwrite)?;
    // tempfile's own error names the random temp path; say which directory refused and why.
    let mut tmp = tempfile::Builder::new().prefix(".ten-").suffix(".tmp").tempfile_in(dir).map_err(|e| {
        let why = e.raw_os_error().map(|c| std::io::Error::from_raw_os_error(c).to_string()).unwrap_or_else(|| e.kind().to_string());
        Error::io(path, std::io::Error::new(e.kind(), format!("cannot create a file in {}: {why}", dir.display())))
    })?;
    let _in_flight = InFlight::new(tmp.path());
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    // tempfile creates 0600 files; outputs are ordinary files (0644 before the umask).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644)).map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    if overwrite {
        tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    } else {
        tmp.persist_noclobber(path).map_err(|e| Error::io(path, e.error))?;
    }
    Ok(())
}

pub fn write_bytes(path: &Path, overwrite: bool, bytes: &[u8]) -> Result<()> {
    write_with(path, overwrite, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}
