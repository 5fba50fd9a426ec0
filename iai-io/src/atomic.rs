//! Atomic file creation: a temporary file in the destination directory, flushed, fsynced and renamed.

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use crate::error::{Error, Result};

/// A file being written under a temporary name in its destination directory.
///
/// `commit` flushes, fsyncs, renames it over the destination and fsyncs the directory.
/// Dropping it without `commit` deletes the temporary file and leaves any previous file at the destination intact.
pub(crate) struct AtomicFile {
    out: BufWriter<NamedTempFile>,
    path: PathBuf,
}

impl AtomicFile {
    /// Creates a temporary file next to `path`.
    pub(crate) fn create(path: &Path) -> Result<AtomicFile> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        // A finished file gets the mode `File::create` would give it (0o666 less the umask), not tempfile's
        // private 0o600: the temporary becomes the user's output file.
        #[cfg(unix)]
        builder.permissions(
            <std::fs::Permissions as std::os::unix::fs::PermissionsExt>::from_mode(0o666),
        );
        let tmp = builder.tempfile_in(&dir).map_err(|e| Error::io(path, e))?;
        Ok(AtomicFile { out: BufWriter::with_capacity(1 << 20, tmp), path: path.to_path_buf() })
    }

    /// The destination path.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// Writes all of `bytes` at the current position.
    pub(crate) fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        self.out.write_all(bytes).map_err(|e| Error::io(&self.path, e))
    }

    /// Writes `bytes` at absolute offset `offset`, then returns to the end of the file.
    pub(crate) fn write_at(&mut self, offset: u64, bytes: &[u8]) -> Result<()> {
        let path = &self.path;
        self.out.seek(SeekFrom::Start(offset)).map_err(|e| Error::io(path, e))?;
        self.out.write_all(bytes).map_err(|e| Error::io(path, e))?;
        self.out.seek(SeekFrom::End(0)).map_err(|e| Error::io(path, e))?;
        Ok(())
    }

    /// The buffered writer, for encoders that need `Write + Seek`.
    pub(crate) fn writer(&mut self) -> &mut BufWriter<NamedTempFile> {
        &mut self.out
    }

    /// Flushes, fsyncs, renames over the destination and fsyncs the directory.
    pub(crate) fn commit(self) -> Result<()> {
        let path = self.path;
        let tmp = self.out.into_inner().map_err(|e| Error::io(&path, e.into_error()))?;
        tmp.as_file().sync_all().map_err(|e| Error::io(&path, e))?;
        tmp.persist(&path).map_err(|e| Error::io(&path, e.error))?;
        sync_parent_dir(&path);
        Ok(())
    }
}

/// Makes the rename durable where the platform allows opening a directory; best effort elsewhere.
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        let _: Option<File> = None;
    }
}

#[cfg(all(test, unix))]
mod tests {
    use std::os::unix::fs::PermissionsExt;

    use super::AtomicFile;

    #[test]
    fn a_committed_file_has_the_mode_of_a_plainly_created_one() {
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let atomic = dir.path().join("atomic");
        let mut f = AtomicFile::create(&atomic).unwrap();
        f.write_all(b"x").unwrap();
        f.commit().unwrap();
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
    }
}
