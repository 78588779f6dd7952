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

/// A file being written atomically: a temporary file beside `path` (registered in
/// [`remove_in_flight`], so a stop by signal removes it), renamed over `path` by [`AtomicFile::commit`]
/// after an fsync; dropped without a commit, it is removed and `path` is never touched. Its
/// permissions are what the user's umask makes of 0666, as for any file a program creates.
pub struct AtomicFile {
    tmp: tempfile::NamedTempFile,
    path: PathBuf,
    _in_flight: InFlight,
}

impl AtomicFile {
    /// Starts the write of `path`: its folder must exist, and without `overwrite` `path` must
    /// not.
    pub fn create(path: &Path, overwrite: bool) -> Result<AtomicFile> {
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
        let mut b = tempfile::Builder::new();
        b.prefix(".ten-").suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // Created with mode 0666 & !umask (tempfile's own default is 0600).
            b.permissions(std::fs::Permissions::from_mode(0o666));
        }
        // tempfile's own error names the random temp path; say which directory refused and why.
        let tmp = b.tempfile_in(dir).map_err(|e| {
            let why = e.raw_os_error().map(|c| std::io::Error::from_raw_os_error(c).to_string()).unwrap_or_else(|| e.kind().to_string());
            Error::io(path, std::io::Error::new(e.kind(), format!("cannot create a file in {}: {why}", dir.display())))
        })?;
        let in_flight = InFlight::new(tmp.path());
        Ok(AtomicFile { tmp, path: path.to_path_buf(), _in_flight: in_flight })
    }

    /// The temporary file, to write into.
    pub fn file_mut(&mut self) -> &mut std::fs::File {
        self.tmp.as_file_mut()
    }

    /// A second handle on the temporary file, owned (for a writer on another thread).
    pub fn handle(&self) -> Result<std::fs::File> {
        self.tmp.as_file().try_clone().map_err(|e| Error::io(&self.path, e))
    }

    /// Syncs the file and renames it over `path` (without `overwrite`, only if `path` still
    /// does not exist), then syncs the folder so the rename itself is durable.
    pub fn commit(self, overwrite: bool) -> Result<()> {
        let path = self.path.clone();
        self.tmp.as_file().sync_all().map_err(|e| Error::io(&path, e))?;
        let kept = if overwrite { self.tmp.persist(&path) } else { self.tmp.persist_noclobber(&path) };
        kept.map_err(|e| Error::io(&path, e.error))?;
        #[cfg(unix)]
        if let Some(dir) = path.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d }) {
            // Best effort: a folder that cannot be opened for reading still got the file.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

/// Writes what `fill` produces to `path` atomically ([`AtomicFile`]). Without `overwrite`, an
/// existing `path` is an error and is left untouched.
pub fn write_with(
    path: &Path,
    overwrite: bool,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> Result<()>,
) -> Result<()> {
    let mut f = AtomicFile::create(path, overwrite)?;
    {
        let mut w = std::io::BufWriter::new(f.file_mut());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    f.commit(overwrite)
}

pub fn write_bytes(path: &Path, overwrite: bool, bytes: &[u8]) -> Result<()> {
    write_with(path, overwrite, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}
