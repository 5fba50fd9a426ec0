//! The `.lmap` format: M lightmaps (one per wavelet or SH coefficient), stored as pixel blocks with an index table.
//!
//! Write with [`LmapWriter`] block row by block row (all lightmaps of block 0, then block 1, …); read with
//! [`LmapReader`], whose [`block`](LmapReader::block) returns a zero-copy [`BlockView`](crate::BlockView) for the renderer's hot
//! loop. The byte layout is in `FORMAT.md`.
//!
//! The module is in three parts: `header` (the header, the on-disk records and the section layout),
//! `writer` and `reader`; the round-trip tests of the whole format are in `tests.rs`, the writer's and the
//! reader's own beside them.

mod frame;
mod header;
mod reader;
mod writer;

pub use frame::{FrameCoding, FramePlan};
pub use header::{
    Basis, BlockEncoding, BlockEntry, CoefficientRecord, LMAP_MAGIC, LMAP_VERSION, LmapHeader,
    MAX_BLOCK_PIXELS, MAX_QUANT_STEP, PcaGrid,
};
pub use reader::LmapReader;
pub use writer::{
    Codec, LmapSummary, LmapWriteOptions, LmapWriter, QuantScale, Quantization, Sparsity,
};

#[cfg(test)]
mod tests;
