//! Allocation limits and read options shared by the readers.

/// Caps on what a reader allocates because a file says so.
///
/// Sizes of `.iai`/`.lmap` sections are additionally bounded by the file's real length, so a lying header cannot
/// make a reader allocate more than the file holds; `max_alloc` caps reading a whole file into memory and decoding
/// pictures, whose decoded size can legitimately exceed their compressed size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The largest single allocation, in bytes. Default: 8 GiB (a 256×256 RGB f32 IAI of 6144 directions is 4.8 GB).
    pub max_alloc: u64,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits { max_alloc: 8 << 30 }
    }
}

impl Limits {
    /// No limit at all (still bounded by file sizes where the format allows).
    pub const NONE: Limits = Limits { max_alloc: u64::MAX };
}

/// How `.iai` and `.lmap` readers validate a file.
///
/// Structure (header, header checksum, section bounds, index table) is always validated.
/// Payload checksums (per reference image, per lightmap block) are verified at open when `verify_payload` is set;
/// otherwise call `verify*` explicitly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadOptions {
    /// Allocation caps.
    pub limits: Limits,
    /// Verify every payload checksum (and every sparse index) when opening. Default: `true`.
    pub verify_payload: bool,
    /// The largest buffer, in bytes, a streaming reader (`IaiReader::open_streaming`) reads payload into per call
    /// (per thread reading): its verification pass, image reads and tile staging are done in pieces of at most
    /// this size, so its memory is bounded by it and by the caller's own output buffers, whatever the file's size.
    /// Values below 64 count as 64. Readers in memory or by memory map ignore it. Default: 1 MiB
    /// ([`ReadOptions::DEFAULT_BUFFER_BYTES`]).
    pub buffer_bytes: usize,
}

impl Default for ReadOptions {
    fn default() -> ReadOptions {
        ReadOptions {
            limits: Limits::default(),
            verify_payload: true,
            buffer_bytes: ReadOptions::DEFAULT_BUFFER_BYTES,
        }
    }
}

impl ReadOptions {
    /// The default [`buffer_bytes`](ReadOptions::buffer_bytes): 1 MiB, a few reference images of a 256×256 RGB f16
    /// `.iai` per verification read, and a tile's runs of 16 images at a time.
    pub const DEFAULT_BUFFER_BYTES: usize = 1 << 20;

    /// Structure only: payload checksums are left to explicit `verify*` calls (the memory-map default).
    pub fn structure_only() -> ReadOptions {
        ReadOptions { verify_payload: false, ..ReadOptions::default() }
    }
}
