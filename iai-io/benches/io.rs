//! Throughput of `.iai` and `.lmap` writing and reading, against a plain file copy (and `memcpy`) of the same
//! size measured in the same run, and the renderer's access pattern: 200 selected sparse lightmaps vs all.
//!
//! Run: `cargo bench -p iai-io --bench io`. Report ratios, not absolute numbers: the machine is shared.

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use iai_io::{
    Basis, BlockSum, Channels, Codec, DirectionSource, IaiHeader, IaiReader, IaiWriter, LmapHeader,
    LmapReader, LmapWriteOptions, LmapWriter, SampleType, Simd, Sparsity,
};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// 64×64 RGB: 4096 covered pixels.
const W: u32 = 64;
const P: usize = (W * W) as usize;

fn random(seed: u64, n: usize) -> Vec<f32> {
    let mut r = Pcg64::seed_from_u64(seed);
    (0..n).map(|_| r.random_range(0.0f32..1.0)).collect()
}

/// The baseline: copy a file of `bytes` bytes and fsync the copy, as the writers fsync theirs.
fn copy_fsync(src: &Path, dst: &Path) {
    std::fs::copy(src, dst).unwrap();
    std::fs::File::open(dst).unwrap().sync_all().unwrap();
}

fn iai(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let header =
        IaiHeader::new(W, W, Channels::Rgb, SampleType::F32, DirectionSource::Isocube { n: 8 });
    let m = header.direction_count();
    let image = random(1, header.samples_per_image());
    let path = dir.path().join("a.iai");
    let write = |path: &Path| {
        let mut w = IaiWriter::create(path, &header).unwrap();
        for _ in 0..m {
            w.write_image(black_box(&image)).unwrap();
        }
        w.finish().unwrap();
    };
    write(&path);
    let bytes = std::fs::metadata(&path).unwrap().len();
    let mut g = c.benchmark_group(format!("iai {W}x{W} rgb f32 x {m} directions"));
    g.sample_size(10)
        .measurement_time(std::time::Duration::from_secs(4))
        .throughput(Throughput::Bytes(bytes));
    let copy = dir.path().join("copy");
    g.bench_function("baseline: file copy + fsync", |b| b.iter(|| copy_fsync(&path, &copy)));
    g.bench_function("write (stream + fsync + rename)", |b| {
        b.iter(|| write(&dir.path().join("w.iai")))
    });
    let raw = std::fs::read(&path).unwrap();
    let mut sink = vec![0u8; raw.len()];
    g.bench_function("baseline: memcpy", |b| b.iter(|| sink.copy_from_slice(black_box(&raw))));
    // SAFETY: the benchmark owns the file and does not modify it while mapped.
    #[allow(unsafe_code)]
    let reader = unsafe { IaiReader::open_mmap(&path) }.unwrap();
    let mut out = vec![0.0; header.samples_per_image()];
    g.bench_function("read every image (mmap, warm)", |b| {
        b.iter(|| {
            for i in 0..m {
                reader.read_image_into(i, &mut out).unwrap();
            }
        })
    });
    let tile = 1024;
    let mut out = vec![0.0; tile * 3 * m];
    g.bench_function("read every 1024-pixel tile transposed (mmap, warm)", |b| {
        b.iter(|| {
            for t in (0..P).step_by(tile) {
                reader.read_tile_into(t..t + tile, &mut out).unwrap();
            }
        })
    });
    g.bench_function("open + verify all checksums (in memory)", |b| {
        b.iter(|| IaiReader::open(&path).unwrap())
    });
    g.finish();
}

/// Lightmap values with `density` non-zero pixels, per block laid out `[k][pixel][channel]`.
fn lightmaps(header: &LmapHeader, density: f64, seed: u64) -> impl Iterator<Item = Vec<f32>> + '_ {
    let m = header.lightmap_count();
    let mut r = Pcg64::seed_from_u64(seed);
    (0..header.block_count()).map(move |b| {
        let n = header.block_range(b).len();
        let mut values = Vec::with_capacity(m * n * 3);
        for _ in 0..m * n {
            let on = density >= 1.0 || r.random_bool(density);
            let v = if on { r.random_range(-1.0f32..1.0) } else { 0.0 };
            values.extend_from_slice(&[v, v * 0.5, v * 0.25]);
        }
        values
    })
}

/// Writes pre-computed block rows (see `lightmaps`).
fn write_lmap(
    path: &Path,
    header: &LmapHeader,
    options: &LmapWriteOptions,
    rows: impl Iterator<Item = impl AsRef<[f32]>>,
) {
    let m = header.lightmap_count();
    let mut w = LmapWriter::create(path, header, options).unwrap();
    for (b, row) in rows.enumerate() {
        let row = row.as_ref();
        let q = row.len() / m;
        for k in 0..m {
            w.write_block(k, b, &row[k * q..(k + 1) * q]).unwrap();
        }
    }
    w.finish().unwrap();
}

/// The renderer's loop: for each block, sum the `selected` lightmaps' blocks with the block kernels.
fn render(reader: &LmapReader, selected: &[usize], acc: &mut [f32]) {
    let mut sum = BlockSum::new(reader.header().block_pixels as usize, Simd::Best);
    let weights = vec![[0.5, 0.25, 0.125]; selected.len()];
    let mut views = Vec::with_capacity(selected.len());
    for b in 0..reader.block_count() {
        let range = reader.block_range(b);
        views.clear();
        views.extend(selected.iter().map(|&k| reader.block(k, b)));
        sum.sum_into(&views, &weights, &mut acc[range.start * 3..range.end * 3]);
    }
}

fn lmap(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    for (name, codec, density) in
        [("dense f32", Codec::F32, 1.0), ("sparse f16 5%", Codec::F16, 0.05)]
    {
        let header =
            LmapHeader::new(Basis::IsoHaar { n: 8 }, W, W, Channels::Rgb, 1024, vec![0.01; 384]);
        let options = LmapWriteOptions { codec, sparsity: Sparsity::Auto, zero_threshold: 0.0 };
        let path = dir.path().join("a.lmap");
        let rows: Vec<Vec<f32>> = lightmaps(&header, density, 2).collect();
        write_lmap(&path, &header, &options, rows.iter());
        let bytes = std::fs::metadata(&path).unwrap().len();
        let mut g = c.benchmark_group(format!("lmap {W}x{W} rgb x 384, {name}"));
        g.sample_size(10)
            .measurement_time(std::time::Duration::from_secs(4))
            .throughput(Throughput::Bytes(bytes));
        let copy = dir.path().join("copy");
        g.bench_function("baseline: file copy + fsync", |b| b.iter(|| copy_fsync(&path, &copy)));
        g.bench_function("write (encode + stream + fsync + rename)", |b| {
            b.iter(|| write_lmap(&dir.path().join("w.lmap"), &header, &options, rows.iter()))
        });
        let raw = std::fs::read(&path).unwrap();
        let mut sink = vec![0u8; raw.len()];
        g.bench_function("baseline: memcpy", |b| b.iter(|| sink.copy_from_slice(black_box(&raw))));
        // SAFETY: the benchmark owns the file and does not modify it while mapped.
        #[allow(unsafe_code)]
        let reader = unsafe { LmapReader::open_mmap(&path) }.unwrap();
        let all: Vec<usize> = (0..384).collect();
        let mut acc = vec![0.0; P * 3];
        g.bench_function("accumulate every lightmap (mmap, warm)", |b| {
            b.iter(|| render(&reader, &all, &mut acc))
        });
        g.finish();
    }
    // Selection: 200 of 6144 sparse lightmaps vs all 6144.
    let m = 6144;
    let header =
        LmapHeader::new(Basis::IsoHaar { n: 32 }, W, W, Channels::Rgb, 1024, vec![0.01; m]);
    let options =
        LmapWriteOptions { codec: Codec::F16, sparsity: Sparsity::Auto, zero_threshold: 0.0 };
    let path = dir.path().join("big.lmap");
    write_lmap(&path, &header, &options, lightmaps(&header, 0.02, 2));
    // SAFETY: the benchmark owns the file and does not modify it while mapped.
    #[allow(unsafe_code)]
    let reader = unsafe { LmapReader::open_mmap(&path) }.unwrap();
    let mut r = Pcg64::seed_from_u64(3);
    let mut order: Vec<usize> = (0..m).collect();
    for i in 0..200 {
        let j = r.random_range(i..m);
        order.swap(i, j);
    }
    let mut selected = order[..200].to_vec();
    selected.sort_unstable();
    let all: Vec<usize> = (0..m).collect();
    let mut acc = vec![0.0; P * 3];
    let mut g = c.benchmark_group(format!("lmap {W}x{W} rgb x 6144, sparse f16 2%"));
    g.sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    for (label, set) in [("200 selected", &selected), ("all 6144", &all)] {
        g.throughput(Throughput::Elements(set.len() as u64));
        g.bench_with_input(BenchmarkId::new("accumulate lightmaps", label), set, |b, set| {
            b.iter(|| render(&reader, set, &mut acc))
        });
    }
    g.finish();
}

criterion_group!(benches, iai, lmap);
criterion_main!(benches);
