//! The crate's one error type.

use std::fmt;
use std::path::PathBuf;

/// The result type of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Where in a file an error was found.
///
/// Each variant names a part of a format described in `FORMAT.md`, or a position in a picture or a text file.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Part {
    /// The fixed 128-byte header at the start of an `.iai` or `.lmap` file.
    FixedHeader,
    /// The postcard-encoded metadata section.
    Metadata,
    /// The coverage mask section.
    Mask,
    /// The explicit direction list of an `.iai` file.
    Directions,
    /// The per-image checksum table of an `.iai` file.
    ChecksumTable,
    /// Reference image `index` (0-based, in direction order) of an `.iai` file.
    Image {
        /// The image's index, in direction order.
        index: usize,
    },
    /// The per-coefficient table of an `.lmap` file, at lightmap `lightmap` if known.
    CoefficientTable {
        /// The lightmap whose record is at fault.
        lightmap: Option<usize>,
    },
    /// The block index table of an `.lmap` file.
    IndexTable,
    /// The light-vector section of a PCA `.lmap` file, at vector (lightmap) `vector` if known.
    LightVectors {
        /// The light vector (lightmap) index k at fault.
        vector: Option<usize>,
    },
    /// The colour-frame section of an `.lmap` file, at covered pixel `pixel` if known.
    ColourFrames {
        /// The covered pixel whose frame is at fault.
        pixel: Option<usize>,
    },
    /// Pixel block `block` of lightmap `lightmap` in an `.lmap` file.
    Block {
        /// The lightmap (coefficient) index k.
        lightmap: usize,
        /// The pixel block index b.
        block: usize,
    },
    /// One sample of a picture; `x` counts columns from the left, `y` rows from the top.
    Sample {
        /// Column, from the left.
        x: u32,
        /// Row, from the top.
        y: u32,
        /// Channel index (0 = R or Y).
        channel: u32,
    },
    /// Line `line` (1-based) of a text file.
    Line {
        /// 1-based line number.
        line: usize,
    },
    /// The file as a whole (for example its length or its picture header).
    File,
}

impl fmt::Display for Part {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Part::FixedHeader => write!(f, "fixed header"),
            Part::Metadata => write!(f, "metadata"),
            Part::Mask => write!(f, "coverage mask"),
            Part::Directions => write!(f, "direction list"),
            Part::ChecksumTable => write!(f, "checksum table"),
            Part::Image { index } => write!(f, "reference image {index}"),
            Part::CoefficientTable { lightmap: None } => write!(f, "coefficient table"),
            Part::CoefficientTable { lightmap: Some(k) } => {
                write!(f, "coefficient table entry of lightmap {k}")
            }
            Part::IndexTable => write!(f, "block index table"),
            Part::LightVectors { vector: None } => write!(f, "light vectors"),
            Part::LightVectors { vector: Some(k) } => write!(f, "light vector {k}"),
            Part::ColourFrames { pixel: None } => write!(f, "colour frames"),
            Part::ColourFrames { pixel: Some(p) } => write!(f, "colour frame of covered pixel {p}"),
            Part::Block { lightmap, block } => write!(f, "lightmap {lightmap} block {block}"),
            Part::Sample { x, y, channel } => {
                write!(f, "pixel (x {x}, y {y}) channel {channel}")
            }
            Part::Line { line } => write!(f, "line {line}"),
            Part::File => write!(f, "file"),
        }
    }
}

/// Everything that can go wrong in this crate.
///
/// Every variant names the file (`<memory>` for in-memory input) and, where it applies, the part of it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The operating system failed to read, write, create or rename a file.
    #[error("{}: i/o error", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the magic bytes of the expected format.
    #[error("{}: not a {format} file (magic bytes {found:02x?})", file.display())]
    Magic {
        /// The file.
        file: PathBuf,
        /// The expected format, e.g. `.iai`.
        format: &'static str,
        /// The first bytes found.
        found: Vec<u8>,
    },
    /// The file's format version is not one this crate reads (for example a file from a future version).
    #[error("{}: unsupported format version {found} (expected {expected})", file.display())]
    Version {
        /// The file.
        file: PathBuf,
        /// The version this crate reads.
        expected: u32,
        /// The version in the file.
        found: u32,
    },
    /// The file ends before a part it declares.
    #[error("{}: {part}: truncated: needs bytes up to {needed}, file has {available}", file.display())]
    Truncated {
        /// The file.
        file: PathBuf,
        /// The part that does not fit.
        part: Part,
        /// The byte offset the part needs the file to reach.
        needed: u64,
        /// The file's length in bytes.
        available: u64,
    },
    /// A stored checksum does not match the data.
    #[error("{}: {part}: checksum mismatch: stored {expected:#010x}, computed {found:#010x}", file.display())]
    Checksum {
        /// The file.
        file: PathBuf,
        /// The part whose checksum failed.
        part: Part,
        /// The stored CRC-32.
        expected: u32,
        /// The CRC-32 of the bytes read.
        found: u32,
    },
    /// Corrupt or inconsistent data: a field out of range, sizes that overflow, counts that disagree.
    #[error("{}: {part}: expected {expected}, found {found}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The part at fault.
        part: Part,
        /// What a valid file has there.
        expected: String,
        /// What this file has.
        found: String,
    },
    /// A metadata key whose value `FORMAT.md` defines (such as `camera`) holds a value that does not follow it.
    #[error("{}: metadata key `{key}`: {reason}", file.display())]
    MetadataValue {
        /// The file.
        file: PathBuf,
        /// The key, e.g. `camera`.
        key: String,
        /// What is wrong with the value.
        reason: String,
    },
    /// A non-finite or negative sample in a picture or a reference image, rejected by the read or write options.
    #[error("{}: {part}: bad sample {value} ({reason})", file.display())]
    BadSample {
        /// The file.
        file: PathBuf,
        /// Where the sample is.
        part: Part,
        /// The sample's value.
        value: f32,
        /// Why it was rejected, e.g. `negative radiance`.
        reason: &'static str,
    },
    /// A valid file that uses a feature this crate does not support.
    #[error("{}: unsupported: {what}", file.display())]
    Unsupported {
        /// The file.
        file: PathBuf,
        /// What is unsupported.
        what: String,
    },
    /// A declared size exceeds the configured `Limits`.
    #[error("{}: {what} needs {needed} bytes, over the limit of {limit}", file.display())]
    Limit {
        /// The file.
        file: PathBuf,
        /// What would be allocated.
        what: String,
        /// The bytes it needs.
        needed: u64,
        /// The configured limit.
        limit: u64,
    },
    /// The caller passed arguments that do not fit the header or the protocol (wrong slice length, out-of-order block).
    #[error("{}: invalid argument: {detail}", file.display())]
    Argument {
        /// The file being written or read.
        file: PathBuf,
        /// What was wrong.
        detail: String,
    },
    /// The OpenEXR decoder or encoder failed.
    #[error("{}: openexr error", file.display())]
    Exr {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: exr::error::Error,
    },
    /// The PNG or Radiance HDR decoder or encoder failed.
    #[error("{}: image codec error", file.display())]
    Image {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
}

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Error {
        Error::Io { path: path.into(), source }
    }

    pub(crate) fn invalid(
        file: impl Into<PathBuf>,
        part: Part,
        expected: impl fmt::Display,
        found: impl fmt::Display,
    ) -> Error {
        Error::Invalid {
            file: file.into(),
            part,
            expected: expected.to_string(),
            found: found.to_string(),
        }
    }

    pub(crate) fn argument(file: impl Into<PathBuf>, detail: impl fmt::Display) -> Error {
        Error::Argument { file: file.into(), detail: detail.to_string() }
    }

    /// The part of the file this error points at, if any.
    pub fn part(&self) -> Option<&Part> {
        match self {
            Error::Truncated { part, .. }
            | Error::Checksum { part, .. }
            | Error::Invalid { part, .. }
            | Error::BadSample { part, .. } => Some(part),
            _ => None,
        }
    }
}
