//! Large lookup tables on huge pages: [`HugeBuffer`].

use std::ops::{Deref, DerefMut};

/// A zero-initialised array of plain values in anonymous memory advised onto transparent huge pages
/// (`madvise(MADV_HUGEPAGE)`), for the samplers' tables: a frame reads them at scattered places across tens of
/// MB, which 4 KiB pages cover with more pages than the TLB holds (on the project's machine the lighting bench
/// measured a frame at N = 64 1.13–1.17× faster with them, the lookups' prefetch and the kept accumulator
/// together; docs/results/lighting.md). The advice is a hint: where the kernel declines it, or
/// on systems without it, the memory is on ordinary pages; where the mapping itself fails, the array is on the
/// heap. Either way it reads and writes as a slice.
pub(super) enum HugeBuffer<T: bytemuck::Pod> {
    Mapped(memmap2::MmapMut, std::marker::PhantomData<T>),
    Heap(Vec<T>),
}

/// Below this many bytes a table is allocated on the heap: a huge page is 2 MiB.
const MIN_MAPPED_BYTES: usize = 1 << 21;

impl<T: bytemuck::Pod> HugeBuffer<T> {
    /// `len` zero values (all-zero bytes, which is zero for every `Pod` number type).
    pub(super) fn zeroed(len: usize) -> HugeBuffer<T> {
        let bytes = len.saturating_mul(std::mem::size_of::<T>());
        if bytes >= MIN_MAPPED_BYTES
            && std::mem::align_of::<T>() <= 4096
            && let Ok(map) = memmap2::MmapMut::map_anon(bytes)
        {
            // A hint only (ignored where unsupported); given before any page is touched, so the first writes
            // fault in huge pages.
            let _ = map.advise(memmap2::Advice::HugePage);
            return HugeBuffer::Mapped(map, std::marker::PhantomData);
        }
        HugeBuffer::Heap(vec![T::zeroed(); len])
    }

    /// A copy of `values`.
    pub(super) fn from_slice(values: &[T]) -> HugeBuffer<T> {
        let mut buffer = HugeBuffer::zeroed(values.len());
        buffer.copy_from_slice(values);
        buffer
    }
}

impl<T: bytemuck::Pod> Deref for HugeBuffer<T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        match self {
            // A page-aligned mapping of a whole number of `T`s: the cast cannot fail.
            HugeBuffer::Mapped(map, _) => bytemuck::cast_slice(&map[..]),
            HugeBuffer::Heap(v) => v,
        }
    }
}

impl<T: bytemuck::Pod> DerefMut for HugeBuffer<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        match self {
            HugeBuffer::Mapped(map, _) => bytemuck::cast_slice_mut(&mut map[..]),
            HugeBuffer::Heap(v) => v,
        }
    }
}

impl<T: bytemuck::Pod> Clone for HugeBuffer<T> {
    fn clone(&self) -> HugeBuffer<T> {
        HugeBuffer::from_slice(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_and_large_buffers_read_back_what_was_written() {
        for len in [0, 5, 100_000, (MIN_MAPPED_BYTES / 24) + 7] {
            let mut b = HugeBuffer::<[f64; 3]>::zeroed(len);
            assert_eq!(b.len(), len);
            assert!(b.iter().all(|v| *v == [0.0; 3]));
            for (i, v) in b.iter_mut().enumerate() {
                *v = [i as f64, -(i as f64), 0.5];
            }
            let copy = b.clone();
            assert_eq!(&copy[..], &b[..]);
            assert_eq!(matches!(b, HugeBuffer::Mapped(..)), len * 24 >= MIN_MAPPED_BYTES);
        }
        let f = HugeBuffer::from_slice(&[[1.0f32; 3]; 3]);
        assert_eq!(&f[..], &[[1.0f32; 3]; 3]);
    }
}
