//! The `.lmap` header and on-disk records: the basis, [`LmapHeader`], the block encodings, the fixed 32-byte
//! [`BlockEntry`] and 64-byte [`CoefficientRecord`], the fixed 128-byte header and the canonical section layout,
//! which the writer and the reader share.

use std::ops::Range;
use std::path::Path;

use crate::block::ColourFrame;
use crate::error::{Error, Result};
use crate::types::{Channels, Mask, Metadata};
use crate::wire::{self, FIXED_LEN};

/// The magic bytes of an `.lmap` file: `\x89LMP\r\n\x1a\n`.
pub const LMAP_MAGIC: [u8; 8] = *b"\x89LMP\r\n\x1a\n";

/// The `.lmap` format version this crate writes and reads.
pub const LMAP_VERSION: u32 = 1;

/// The largest block size: in-block indices are at most 16 bits.
pub const MAX_BLOCK_PIXELS: u32 = 65536;

/// The basis whose coefficients the lightmaps belong to, which fixes M and the meaning of index k.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Basis {
    /// Haar wavelets on the six faces of the isocube map of resolution n (M = 6n²); k = face·n² + row·n + column
    /// in the Mallat layout of each face.
    IsoHaar {
        /// Texels per face edge, a power of two ≥ 1.
        n: u32,
    },
    /// Haar wavelets on the six faces of the cube map of resolution n (M = 6n²), same indexing.
    CubeHaar {
        /// Texels per face edge, a power of two ≥ 1.
        n: u32,
    },
    /// Real spherical harmonics of degree l = 0..=order (M = (order + 1)²), k = l² + l + m.
    Sh {
        /// The highest degree.
        order: u32,
    },
    /// Principal components of the transport on a grid of G = 6n² texels (M = rank): lightmap k is the
    /// eigen-image σ_k·u_k and [`LmapHeader::light_vectors`] row k the light vector v_k, k in order of
    /// decreasing σ_k.
    Pca {
        /// The grid the transport and the light vectors are sampled on.
        grid: PcaGrid,
        /// Texels per face edge of the grid, ≥ 1 (any, not only powers of two).
        n: u32,
        /// The number of components K, 1..=6n².
        rank: u32,
    },
    /// Haar wavelets on the one face of the equal-area octahedral square of resolution n (Clarberg 2008; M = n²),
    /// k = row·n + column in the Mallat layout of the face.
    OctaHaar {
        /// Texels per edge of the square, a power of two ≥ 1.
        n: u32,
    },
    /// Haar wavelets on each of the 12 base pixels of the nested HEALPix grid (Górski et al. 2005; M = 12·Nside²),
    /// k = face·Nside² + row·Nside + column in the Mallat layout of each face (column along the base pixel's
    /// south→east axis, row along its south→west axis).
    HealpixHaar {
        /// Cells per edge of a base pixel, a power of two ≥ 1.
        nside: u32,
    },
}

/// The grid of a [`Basis::Pca`]'s light vectors: the texel order of the `isocube` or `cubemap` crate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PcaGrid {
    /// The equal-area isocube.
    Isocube,
    /// The cube map.
    Cubemap,
}

impl Basis {
    /// The number of coefficients M, or `None` on overflow.
    pub fn coefficient_count(&self) -> Option<u64> {
        match *self {
            Basis::IsoHaar { n } | Basis::CubeHaar { n } => grid_texels(n),
            Basis::Sh { order } => (order as u64 + 1).checked_mul(order as u64 + 1),
            Basis::Pca { rank, .. } => Some(rank as u64),
            Basis::OctaHaar { n } => (n as u64).checked_mul(n as u64),
            Basis::HealpixHaar { nside } => {
                (nside as u64).checked_mul(nside as u64).and_then(|s| s.checked_mul(12))
            }
        }
    }

    /// The length G of each light vector: 6n² for [`Basis::Pca`] (`None` on overflow), 0 for the other bases,
    /// whose lighting coefficients need no stored vectors.
    pub fn light_vector_len(&self) -> Option<u64> {
        match *self {
            Basis::Pca { n, .. } => grid_texels(n),
            _ => Some(0),
        }
    }

    pub(super) fn code(&self) -> (u32, u32) {
        match *self {
            Basis::IsoHaar { n } => (0, n),
            Basis::CubeHaar { n } => (1, n),
            Basis::Sh { order } => (2, order),
            Basis::Pca { grid: PcaGrid::Isocube, n, .. } => (3, n),
            Basis::Pca { grid: PcaGrid::Cubemap, n, .. } => (4, n),
            Basis::OctaHaar { n } => (5, n),
            Basis::HealpixHaar { nside } => (6, nside),
        }
    }

    /// The basis of a stored kind and parameter; `lightmap_count` is the rank of a PCA basis (checked against
    /// the other bases' counts by the caller).
    pub(super) fn from_code(kind: u32, param: u32, lightmap_count: u64) -> Option<Basis> {
        let pca = |grid| {
            let rank = u32::try_from(lightmap_count).ok()?;
            let basis = Basis::Pca { grid, n: param, rank };
            basis.is_valid_pca().then_some(basis)
        };
        match kind {
            0 if param.is_power_of_two() => Some(Basis::IsoHaar { n: param }),
            1 if param.is_power_of_two() => Some(Basis::CubeHaar { n: param }),
            2 => Some(Basis::Sh { order: param }),
            3 => pca(PcaGrid::Isocube),
            4 => pca(PcaGrid::Cubemap),
            5 if param.is_power_of_two() => Some(Basis::OctaHaar { n: param }),
            6 if param.is_power_of_two() => Some(Basis::HealpixHaar { nside: param }),
            _ => None,
        }
    }

    /// A PCA basis with n ≥ 1 and 1 ≤ rank ≤ 6n².
    fn is_valid_pca(&self) -> bool {
        match *self {
            Basis::Pca { n, rank, .. } => {
                n >= 1 && rank >= 1 && grid_texels(n).is_some_and(|g| rank as u64 <= g)
            }
            _ => false,
        }
    }
}

/// 6n², or `None` on overflow.
fn grid_texels(n: u32) -> Option<u64> {
    (n as u64).checked_mul(n as u64)?.checked_mul(6)
}

/// Everything about a lightmap set except the lightmaps.
#[derive(Clone, Debug, PartialEq)]
pub struct LmapHeader {
    /// The basis, which fixes M.
    pub basis: Basis,
    /// Image width in pixels, ≥ 1.
    pub width: u32,
    /// Image height in pixels, ≥ 1.
    pub height: u32,
    /// Channels per pixel.
    pub channels: Channels,
    /// Which pixels are stored; `None` stores all.
    pub mask: Option<Mask>,
    /// Covered pixels per block, 1..=65536 (the last block may be shorter). Blocks of ≤ 256 pixels use one-byte
    /// sparse indices. Typical: 256–4096, so a block's accumulator stays in L1/L2.
    pub block_pixels: u32,
    /// The support solid angle A_k of each basis function in steradians, M values (selection priority
    /// |μ_k|·A_k). Use 4π for global functions such as SH and PCA.
    pub support_solid_angles: Vec<f32>,
    /// The light vectors of a [`Basis::Pca`]: K × G finite f32, row-major (value `k·G + t` is v_k at grid texel
    /// t, G = [`Basis::light_vector_len`]); empty for the other bases.
    pub light_vectors: Vec<f32>,
    /// The per-pixel colour frames of a file with [`BlockEncoding::FramePlanes`] blocks: one per covered pixel
    /// (P frames, in covered-pixel order), or empty for a file without the colour-frame section. Only RGB files
    /// have one.
    pub colour_frames: Vec<ColourFrame>,
    /// Free-form metadata.
    pub metadata: Metadata,
}

impl LmapHeader {
    /// A header without mask or metadata.
    pub fn new(
        basis: Basis,
        width: u32,
        height: u32,
        channels: Channels,
        block_pixels: u32,
        support_solid_angles: Vec<f32>,
    ) -> LmapHeader {
        LmapHeader {
            basis,
            width,
            height,
            channels,
            mask: None,
            block_pixels,
            support_solid_angles,
            light_vectors: Vec::new(),
            colour_frames: Vec::new(),
            metadata: Metadata::new(),
        }
    }

    /// The number of lightmaps M (= `support_solid_angles.len()` in a valid header).
    pub fn lightmap_count(&self) -> usize {
        self.support_solid_angles.len()
    }

    /// The number of stored (covered) pixels P.
    pub fn covered_pixels(&self) -> usize {
        match &self.mask {
            Some(m) => m.covered_count(),
            None => self.width as usize * self.height as usize,
        }
    }

    /// The number of pixel blocks, ⌈P / block_pixels⌉.
    pub fn block_count(&self) -> usize {
        self.covered_pixels().div_ceil(self.block_pixels.max(1) as usize)
    }

    /// The covered-pixel indices of block `b`.
    pub fn block_range(&self, b: usize) -> Range<usize> {
        let bp = self.block_pixels as usize;
        let p = self.covered_pixels();
        (b * bp).min(p)..((b + 1) * bp).min(p)
    }

    pub(super) fn validate(&self, file: &Path) -> Result<()> {
        // A writer must not write what a reader refuses.
        crate::registered::check_registered(file, &self.metadata)?;
        let arg = |d: String| Err(Error::argument(file, d));
        if self.width == 0 || self.height == 0 {
            return arg(format!("image size {}x{} is empty", self.width, self.height));
        }
        if let Some(m) = &self.mask
            && (m.width(), m.height()) != (self.width, self.height)
        {
            return arg(format!(
                "mask is {}x{}, image {}x{}",
                m.width(),
                m.height(),
                self.width,
                self.height
            ));
        }
        if self.covered_pixels() == 0 {
            return arg("the mask covers no pixel".into());
        }
        if self.block_pixels == 0 || self.block_pixels > MAX_BLOCK_PIXELS {
            return arg(format!("block_pixels {} not in 1..=65536", self.block_pixels));
        }
        match self.basis {
            Basis::IsoHaar { n }
            | Basis::CubeHaar { n }
            | Basis::OctaHaar { n }
            | Basis::HealpixHaar { nside: n }
                if !n.is_power_of_two() =>
            {
                return arg(format!("Haar resolution {n} is not a power of two"));
            }
            Basis::Pca { n, rank, .. } if !self.basis.is_valid_pca() => {
                return arg(format!("PCA rank {rank} not in 1..=6n² for n = {n}"));
            }
            _ => {}
        }
        let vector_values =
            self.basis.light_vector_len().and_then(|g| g.checked_mul(self.lightmap_count() as u64));
        if vector_values != Some(self.light_vectors.len() as u64) {
            return arg(format!(
                "{} light-vector values for {:?}, which needs {:?}",
                self.light_vectors.len(),
                self.basis,
                vector_values
            ));
        }
        if let Some(i) = self.light_vectors.iter().position(|v| !v.is_finite()) {
            return arg(format!("light-vector value {i} is {}", self.light_vectors[i]));
        }
        if self.basis.coefficient_count() != Some(self.support_solid_angles.len() as u64) {
            return arg(format!(
                "{} support solid angles for {:?}, which has {:?} coefficients",
                self.support_solid_angles.len(),
                self.basis,
                self.basis.coefficient_count()
            ));
        }
        if let Some(k) = self.support_solid_angles.iter().position(|a| !a.is_finite() || *a < 0.0) {
            return arg(format!(
                "support solid angle of lightmap {k} is {}",
                self.support_solid_angles[k]
            ));
        }
        if !self.colour_frames.is_empty() {
            if self.channels != Channels::Rgb {
                return arg("colour frames in a grey file".into());
            }
            if self.colour_frames.len() != self.covered_pixels() {
                return arg(format!(
                    "{} colour frames for {} covered pixels",
                    self.colour_frames.len(),
                    self.covered_pixels()
                ));
            }
            if let Some(p) = self.colour_frames.iter().position(|f| !f.is_valid()) {
                return arg(format!(
                    "colour frame of covered pixel {p} is not orthonormal: {:?}",
                    self.colour_frames[p]
                ));
            }
        }
        Ok(())
    }

    pub(super) fn index_bytes(&self) -> usize {
        if self.block_pixels <= 256 { 1 } else { 2 }
    }
}

/// How one block is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum BlockEncoding {
    /// Nothing stored: all zero.
    Zero = 0,
    /// Dense f32.
    DenseF32 = 1,
    /// Dense f16.
    DenseF16 = 2,
    /// Sparse indices + f32 values.
    SparseF32 = 3,
    /// Sparse indices + f16 values.
    SparseF16 = 4,
    /// Sparse indices + i8 quantized values and a scale.
    QuantizedI8 = 5,
    /// Dense fixed point along each pixel's [`ColourFrame`]: three coordinate planes of signed integers of 0,
    /// 4, 8, 12 or 16 bits (the widths in the index entry) at one step (the entry's scale); value =
    /// step · (q₀ e₁ + q₁ e₂ + q₂ n). RGB files with the colour-frame section only.
    FramePlanes = 6,
}

impl BlockEncoding {
    /// Every encoding, in code order.
    pub const ALL: [BlockEncoding; 7] = [
        BlockEncoding::Zero,
        BlockEncoding::DenseF32,
        BlockEncoding::DenseF16,
        BlockEncoding::SparseF32,
        BlockEncoding::SparseF16,
        BlockEncoding::QuantizedI8,
        BlockEncoding::FramePlanes,
    ];

    /// The encoding of a stored code.
    pub fn from_code(code: u32) -> Option<BlockEncoding> {
        BlockEncoding::ALL.get(code as usize).copied()
    }

    pub(super) fn value_size(self) -> usize {
        match self {
            BlockEncoding::Zero | BlockEncoding::QuantizedI8 | BlockEncoding::FramePlanes => 1,
            BlockEncoding::DenseF32 | BlockEncoding::SparseF32 => 4,
            BlockEncoding::DenseF16 | BlockEncoding::SparseF16 => 2,
        }
    }

    pub(super) fn is_sparse(self) -> bool {
        matches!(
            self,
            BlockEncoding::SparseF32 | BlockEncoding::SparseF16 | BlockEncoding::QuantizedI8
        )
    }
}

/// One entry of the block index table (32 bytes, little-endian): where block b of lightmap k is and how.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct BlockEntry {
    /// Absolute byte offset of the payload, a multiple of 64; 0 for a zero block.
    pub offset: u64,
    /// Payload length in bytes; 0 for a zero block.
    pub len: u32,
    /// Stored pixels: the block's pixel count for dense blocks, the index count for sparse ones, 0 for zero.
    pub nnz: u32,
    /// The `BlockEncoding` code.
    pub encoding: u32,
    /// CRC-32 (IEEE) of the payload bytes; 0 for a zero block.
    pub crc: u32,
    /// The quantization step for `QuantizedI8` and `FramePlanes`, else 0.
    pub scale: f32,
    /// `FramePlanes`: the widths in bits of planes 0, 1, 2 (bytes 0, 1, 2; byte 3 zero), see
    /// [`BlockEntry::plane_widths`]. Zero for every other encoding.
    pub reserved: u32,
}

impl BlockEntry {
    /// The entry's encoding (valid in any entry of an opened file).
    pub fn encoding(&self) -> BlockEncoding {
        BlockEncoding::from_code(self.encoding).unwrap_or(BlockEncoding::Zero)
    }

    /// The plane widths of a `FramePlanes` entry (bytes 0..3 of `reserved`).
    pub fn plane_widths(&self) -> [u8; 3] {
        let b = self.reserved.to_le_bytes();
        [b[0], b[1], b[2]]
    }
}

/// Per-lightmap metadata (64 bytes, little-endian), readable without touching any payload.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct CoefficientRecord {
    /// The basis function's support solid angle A_k in steradians (supplied by the writer's caller).
    pub support_solid_angle: f32,
    /// The per-lightmap quantization step (`QuantScale::PerLightmap`), else 0.
    pub quant_scale: f32,
    /// The L2 norm √(Σ_p v²) of the lightmap's input values per channel (unused channels 0).
    pub l2: [f32; 3],
    /// The largest |value| of the input.
    pub max_abs: f32,
    /// The largest |stored − input| over the lightmap (0 for lossless storage).
    pub max_abs_error: f32,
    /// √(Σ (stored − input)²) over all pixels and channels.
    pub l2_error: f32,
    /// Stored pixels with at least one non-zero stored channel.
    pub nnz: u64,
    /// Payload bytes of the lightmap's blocks (excluding alignment padding).
    pub stored_bytes: u64,
    /// Blocks that are not `Zero`.
    pub nonzero_blocks: u32,
    /// Bit 0: every block is zero (the lightmap is stored as nothing). Other bits zero.
    pub flags: u32,
    /// Zero.
    pub reserved: [u32; 2],
}

impl CoefficientRecord {
    /// Whether the lightmap is all zero (stored as nothing).
    pub fn is_zero(&self) -> bool {
        self.flags & 1 != 0
    }
}

/// The largest quantization step: f32::MAX / 128 (exact), so that every stored byte, −128 included, decodes to
/// a finite value. Readers reject larger steps.
pub const MAX_QUANT_STEP: f32 = f32::MAX / 128.0;

/// The fixed 128-byte header (see FORMAT.md).
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub(super) struct LmapFixed {
    pub(super) magic: [u8; 8],
    pub(super) endian: u32,
    pub(super) version: u32,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) channels: u32,
    pub(super) basis_kind: u32,
    pub(super) basis_param: u32,
    pub(super) block_pixels: u32,
    pub(super) lightmap_count: u64,
    pub(super) covered_pixels: u64,
    pub(super) block_count: u64,
    pub(super) index_bytes: u32,
    pub(super) has_mask: u32,
    pub(super) meta_len: u64,
    pub(super) mask_offset: u64,
    pub(super) coeff_offset: u64,
    pub(super) index_offset: u64,
    pub(super) data_offset: u64,
    pub(super) file_len: u64,
    /// Bit 0: the colour-frame section is present. Other bits zero.
    pub(super) flags: u32,
    pub(super) header_crc: u32,
}

const _: () = assert!(std::mem::size_of::<LmapFixed>() == FIXED_LEN);
const _: () = assert!(std::mem::size_of::<BlockEntry>() == 32);
const _: () = assert!(std::mem::size_of::<CoefficientRecord>() == 64);

#[derive(Clone, Copy, Debug)]
pub(super) struct Layout {
    pub(super) mask_offset: u64,
    pub(super) mask_len: u64,
    pub(super) coeff_offset: u64,
    pub(super) index_offset: u64,
    /// The light-vector section (PCA), `vectors_len` bytes; 0 and 0 for the other bases.
    pub(super) vectors_offset: u64,
    pub(super) vectors_len: u64,
    /// The colour-frame section, `frames_len` bytes; 0 and 0 without one.
    pub(super) frames_offset: u64,
    pub(super) frames_len: u64,
    pub(super) data_offset: u64,
}

/// The canonical layout; `g` is the light-vector length ([`Basis::light_vector_len`], 0 but for PCA), `frames`
/// the number of colour frames (P with the colour-frame section, else 0).
#[allow(clippy::too_many_arguments)]
pub(super) fn layout(
    width: u32,
    height: u32,
    has_mask: bool,
    m: u64,
    nb: u64,
    meta_len: u64,
    g: u64,
    frames: u64,
) -> Option<Layout> {
    let mut pos = (FIXED_LEN as u64).checked_add(meta_len)?;
    let (mut mask_offset, mut mask_len) = (0, 0);
    if has_mask {
        pos = wire::align_up(pos, 8)?;
        mask_offset = pos;
        mask_len = (width as u64 * height as u64).div_ceil(8);
        pos = pos.checked_add(mask_len)?;
    }
    let coeff_offset = wire::align_up(pos, 64)?;
    let index_offset = coeff_offset.checked_add(m.checked_mul(64)?)?;
    let index_end = index_offset.checked_add(m.checked_mul(nb)?.checked_mul(32)?)?;
    let vectors_len = m.checked_mul(g)?.checked_mul(4)?;
    let (vectors_offset, vectors_end) = if vectors_len == 0 {
        (0, index_end)
    } else {
        let o = wire::align_up(index_end, 64)?;
        (o, o.checked_add(vectors_len)?)
    };
    let frames_len = frames.checked_mul(24)?;
    let (frames_offset, frames_end) = if frames_len == 0 {
        (0, vectors_end)
    } else {
        let o = wire::align_up(vectors_end, 64)?;
        (o, o.checked_add(frames_len)?)
    };
    let data_offset = wire::align_up(frames_end, 64)?;
    Some(Layout {
        mask_offset,
        mask_len,
        coeff_offset,
        index_offset,
        vectors_offset,
        vectors_len,
        frames_offset,
        frames_len,
        data_offset,
    })
}

/// Payload length of a sparse block.
pub(super) fn sparse_len(
    nnz: usize,
    index_bytes: usize,
    channels: usize,
    value_size: usize,
) -> usize {
    (nnz * index_bytes).next_multiple_of(4) + nnz * channels * value_size
}
