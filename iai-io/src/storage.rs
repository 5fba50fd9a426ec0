//! The bytes a reader works on: an owned, 64-byte-aligned buffer or a memory map; and positioned reads of an open
//! file, for the readers that stream.

use std::fs::File;
use std::io::Read;
use std::ops::Deref;
use std::path::Path;

use crate::error::{Error, Result};
use crate::limits::Limits;

/// One 64-byte, 64-aligned chunk: the unit of `AlignedBytes`, so that every 64-aligned offset in the file is
/// 64-aligned in memory too.
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C, align(64))]
struct Chunk64([u8; 64]);

/// An owned byte buffer whose start is 64-byte aligned.
pub(crate) struct AlignedBytes {
    chunks: Vec<Chunk64>,
    len: usize,
}

impl AlignedBytes {
    /// A zeroed buffer of `len` bytes.
    fn zeroed(len: usize) -> AlignedBytes {
        AlignedBytes { chunks: vec![Chunk64([0; 64]); len.div_ceil(64)], len }
    }

    /// Copies `bytes` into a new aligned buffer.
    pub(crate) fn copy_from(bytes: &[u8]) -> AlignedBytes {
        let mut buf = AlignedBytes::zeroed(bytes.len());
        buf.as_mut_slice().copy_from_slice(bytes);
        buf
    }

    fn as_slice(&self) -> &[u8] {
        &bytemuck::cast_slice::<Chunk64, u8>(&self.chunks)[..self.len]
    }

    fn as_mut_slice(&mut self) -> &mut [u8] {
        &mut bytemuck::cast_slice_mut::<Chunk64, u8>(&mut self.chunks)[..self.len]
    }

    /// Reads a whole file, refusing files larger than `limits.max_alloc`.
    pub(crate) fn read_file(path: &Path, limits: &Limits) -> Result<AlignedBytes> {
        let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
        let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
        if len > limits.max_alloc {
            return Err(Error::Limit {
                file: path.to_path_buf(),
                what: "reading the file into memory".into(),
                needed: len,
                limit: limits.max_alloc,
            });
        }
        let len = usize::try_from(len).map_err(|_| Error::Limit {
            file: path.to_path_buf(),
            what: "reading the file into memory".into(),
            needed: len,
            limit: usize::MAX as u64,
        })?;
        let mut buf = AlignedBytes::zeroed(len);
        file.read_exact(buf.as_mut_slice()).map_err(|e| Error::io(path, e))?;
        Ok(buf)
    }
}

/// The bytes of an open `.iai` or `.lmap` file.
pub(crate) enum Storage {
    /// Read into memory (or copied from a caller's slice).
    Owned(AlignedBytes),
    /// Memory-mapped; see the `mmap` module for the contract.
    Mapped(memmap2::Mmap),
}

impl Deref for Storage {
    type Target = [u8];

    fn deref(&self) -> &[u8] {
        match self {
            Storage::Owned(b) => b.as_slice(),
            Storage::Mapped(m) => m,
        }
    }
}

impl Storage {
    /// Whether the bytes are a memory map (whose resident pages [`release_resident`](Storage::release_resident)
    /// can drop).
    pub(crate) fn is_mapped(&self) -> bool {
        matches!(self, Storage::Mapped(_))
    }

    /// Drops a memory map's pages from the process's resident set (they stay in the page cache); nothing for
    /// bytes in memory, which are the process's own.
    pub(crate) fn release_resident(&self) -> std::io::Result<()> {
        match self {
            Storage::Owned(_) => Ok(()),
            Storage::Mapped(m) => crate::mmap::release_resident(m),
        }
    }
}

/// Reads exactly `buf.len()` bytes of `file` at byte `offset`, without moving a shared cursor, so threads may read
/// one `File` at once (`pread` on Unix, `seek_read` on Windows).
///
/// # Errors
/// The I/O error; `UnexpectedEof` if the file ends first.
pub(crate) fn read_exact_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
    }
    #[cfg(windows)]
    {
        let (mut buf, mut offset) = (buf, offset);
        while !buf.is_empty() {
            match std::os::windows::fs::FileExt::seek_read(file, buf, offset) {
                Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                Ok(n) => {
                    buf = &mut buf[n..];
                    offset += n as u64;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
    #[cfg(not(any(unix, windows)))]
    {
        let _ = (file, buf, offset);
        Err(std::io::Error::new(
            std::io::ErrorKind::Unsupported,
            "positioned reads need Unix or Windows",
        ))
    }
}
