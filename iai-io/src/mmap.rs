//! Memory-mapped readers: the only module of this crate with `unsafe` code.
//!
//! A memory map exposes the file's bytes directly as `&[u8]`. Rust's aliasing rules require those bytes not to
//! change while borrowed, which no library can guarantee for a file: another process may truncate or rewrite it.
//! The constructors here are therefore `unsafe`, and their callers promise not to modify the file while it is
//! mapped. This crate's own writers never modify a file in place (they write a new file and rename it over the
//! old one, which leaves existing maps of the old file untouched), so mapping files written by this crate and
//! not edited by other programs is sound.

use std::fs::File;
use std::path::Path;

use crate::error::{Error, Result};
use crate::iai::IaiReader;
use crate::limits::ReadOptions;
use crate::lmap::LmapReader;
use crate::storage::Storage;

/// Maps `path` read-only.
///
/// # Safety
/// The file must not be modified or truncated while the map is alive.
unsafe fn map(path: &Path) -> Result<Storage> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    // SAFETY: the caller promises that the file is not modified while mapped (this function's contract).
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
    Ok(Storage::Mapped(map))
}

impl IaiReader {
    /// Opens an `.iai` file by memory map, validating its structure (header, header checksum, section bounds) but
    /// not the reference images' checksums, which `verify_image`/`verify` check on request.
    ///
    /// Reading then touches only the pages of the images and tiles asked for.
    ///
    /// # Safety
    /// The file must not be modified or truncated by anyone while the reader (or any view borrowed from it) is
    /// alive; otherwise reads may observe changing bytes (undefined behaviour) or fault (`SIGBUS`).
    /// Files replaced by this crate's writers (write-then-rename) are safe.
    ///
    /// # Errors
    /// As [`IaiReader::from_bytes`], plus `Error::Io` if the file cannot be opened or mapped.
    pub unsafe fn open_mmap(path: impl AsRef<Path>) -> Result<IaiReader> {
        // SAFETY: the caller upholds this function's contract, which is `open_mmap_with`'s.
        unsafe { IaiReader::open_mmap_with(path, &ReadOptions::structure_only()) }
    }

    /// As [`IaiReader::open_mmap`], with explicit read options (`verify_payload: true` reads every image once).
    ///
    /// # Safety
    /// As [`IaiReader::open_mmap`].
    ///
    /// # Errors
    /// As [`IaiReader::open_mmap`].
    pub unsafe fn open_mmap_with(
        path: impl AsRef<Path>,
        options: &ReadOptions,
    ) -> Result<IaiReader> {
        let path = path.as_ref();
        // SAFETY: the caller promises the file stays unmodified while the reader lives.
        let storage = unsafe { map(path) }?;
        IaiReader::from_storage(storage, path.to_path_buf(), options)
    }
}

impl LmapReader {
    /// Opens an `.lmap` file by memory map, validating its structure (header, header checksum, coefficient table,
    /// every index entry's bounds and size) but not the blocks' checksums, which
    /// `verify_block`/`verify_lightmap`/`verify` check on request, separately from the hot path.
    ///
    /// Rendering with a few lightmaps then touches only their blocks' pages.
    ///
    /// # Safety
    /// The file must not be modified or truncated by anyone while the reader (or any view borrowed from it) is
    /// alive; otherwise reads may observe changing bytes (undefined behaviour) or fault (`SIGBUS`).
    /// Files replaced by this crate's writers (write-then-rename) are safe.
    ///
    /// # Errors
    /// As [`LmapReader::from_bytes`], plus `Error::Io` if the file cannot be opened or mapped.
    pub unsafe fn open_mmap(path: impl AsRef<Path>) -> Result<LmapReader> {
        // SAFETY: the caller upholds this function's contract, which is `open_mmap_with`'s.
        unsafe { LmapReader::open_mmap_with(path, &ReadOptions::structure_only()) }
    }

    /// As [`LmapReader::open_mmap`], with explicit read options.
    ///
    /// # Safety
    /// As [`LmapReader::open_mmap`].
    ///
    /// # Errors
    /// As [`LmapReader::open_mmap`].
    pub unsafe fn open_mmap_with(
        path: impl AsRef<Path>,
        options: &ReadOptions,
    ) -> Result<LmapReader> {
        let path = path.as_ref();
        // SAFETY: the caller promises the file stays unmodified while the reader lives.
        let storage = unsafe { map(path) }?;
        LmapReader::from_storage(storage, path.to_path_buf(), options)
    }
}

/// Drops the pages of `map` from this process's resident set (`madvise(MADV_DONTNEED)` over the whole map): the
/// pages stay in the OS page cache, and a later read faults them back in with the same bytes. Does nothing off
/// Unix.
///
/// # Errors
/// The `madvise` error.
pub(crate) fn release_resident(map: &memmap2::Mmap) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        // SAFETY: `map` is a read-only shared file mapping (memmap2's `Mmap::map`: `PROT_READ`, `MAP_SHARED`).
        // On such a mapping MADV_DONTNEED only removes the page-table entries; every later access refills them
        // from the file, whose bytes the contract of the constructors above (`open_mmap`: the file is not
        // modified while mapped) keeps unchanged — so every slice borrowed from the map, in this thread or
        // another, keeps reading the same bytes. The zero-fill semantics that make the advice unsafe in general
        // apply only to private and anonymous mappings.
        unsafe { map.unchecked_advise(memmap2::UncheckedAdvice::DontNeed) }
    }
    #[cfg(not(unix))]
    {
        let _ = map;
        Ok(())
    }
}
