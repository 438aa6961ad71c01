//! Notices the output file being removed or replaced while a run writes it.
//!
//! The writer keeps the file open, so a removed file goes on accepting frames that
//! nobody will ever read (the inode is freed when the run ends), and a replaced one is
//! silently abandoned. The guard holds a second, read-only handle on the file the writer
//! created and compares it with what the path names before every commit. When they
//! differ it writes the committed content back (from its own handle: the removed inode
//! is still readable through it) to the path, or beside it when the path now names
//! another file, so the run stops with the reason and a readable file.

#[cfg(unix)]
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// A read-only handle on the output file and its identity.
#[derive(Debug)]
pub(crate) struct FileGuard {
    file: std::fs::File,
    #[cfg(unix)]
    id: (u64, u64),
}

impl FileGuard {
    /// Opens `path` (just created by the writer).
    pub(crate) fn open(path: &Path) -> std::io::Result<FileGuard> {
        let file = std::fs::File::open(path)?;
        #[cfg(unix)]
        let id = {
            use std::os::unix::fs::MetadataExt;
            let m = file.metadata()?;
            (m.dev(), m.ino())
        };
        Ok(FileGuard {
            file,
            #[cfg(unix)]
            id,
        })
    }

    /// `Ok` while `path` still names the file; otherwise writes its content back and
    /// returns the reason (for [`super::OutputError::Unusable`]).
    #[cfg(unix)]
    pub(crate) fn check(&mut self, path: &Path) -> Result<(), String> {
        use std::os::unix::fs::MetadataExt;
        let (what, target): (&str, PathBuf) = match std::fs::metadata(path) {
            Ok(m) if (m.dev(), m.ino()) == self.id => return Ok(()),
            Ok(_) => ("replaced by another file", recovered_path(path)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => ("removed", path.to_path_buf()),
            Err(e) => return Err(format!("cannot check the output file: {e}")),
        };
        Err(match self.restore(&target) {
            Ok(()) => format!(
                "the output file was {what} during the run; the frames committed until then \
                 are written back to {} (keep other programs off a running output)",
                target.display()
            ),
            Err(e) => format!(
                "the output file was {what} during the run, and writing its committed frames \
                 back to {} failed: {e}",
                target.display()
            ),
        })
    }

    /// Elsewhere the identity of a file is not portable: no check.
    #[cfg(not(unix))]
    pub(crate) fn check(&mut self, _path: &Path) -> Result<(), String> {
        Ok(())
    }

    #[cfg(unix)]
    fn restore(&mut self, target: &Path) -> std::io::Result<()> {
        let mut bytes = Vec::new();
        self.file.seek(SeekFrom::Start(0))?;
        self.file.read_to_end(&mut bytes)?;
        let mut out = std::fs::File::create(target)?;
        out.write_all(&bytes)?;
        out.sync_all()
    }
}

/// `run.h5` -> `run.recovered.h5`.
#[cfg(unix)]
fn recovered_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "output".into(), |s| s.to_string_lossy().into_owned());
    path.with_file_name(format!("{stem}.recovered.h5"))
}
