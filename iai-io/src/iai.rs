//! The `.iai` format: an illumination adjustable image, one reference image per light direction.
//!
//! Write with [`IaiWriter`] one reference image at a time; read with [`IaiReader`] (in memory, from bytes, by
//! memory map, or streamed by positioned reads with bounded buffers), by whole image, pixel range or tile of
//! covered pixels across all directions. The byte layout is in
//! `FORMAT.md`.
//!
//! The module is in three parts: `header` (the header and the section layout), `writer` and `reader`; the
//! round-trip tests of the whole format are in `tests.rs`, the writer's and the reader's own beside them.

mod header;
mod reader;
mod writer;

pub use header::{DirectionSource, IAI_MAGIC, IAI_VERSION, IaiHeader};
pub use reader::{IaiReader, ImageView};
pub use writer::IaiWriter;

#[cfg(test)]
mod tests;
