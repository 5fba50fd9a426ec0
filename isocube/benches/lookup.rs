//! Texel lookup (direction → texel index) and its inverse (texel → centre direction) on 1M random unit vectors:
//! the isocube against the cube map and the HEALPix nested hash of `cdshealpix` (depths 4 and 5 bracket N = 32's 6144 texels),
//! in f64 and in the f32 batch path, with a memory-bound floor (read the input, write one `u32`) measured in the same run.
//! The isocube's batches run with each [`Kernel`] this CPU has (portable, and AVX2 + FMA where available); the
//! inverse is measured as a batch (texel index → centre: `texel_centers`, and the same for the cube map written here,
//! in a portable and an AVX2 + FMA build) and one `texel_center` call per texel. The cube map's forward batches are
//! measured as the crate's (portable only: they are not inlinable) and as a transcription written here, in both builds.
//!
//! Run with `cargo bench -p isocube`. Before timing it prints (to stderr) the worst disagreement between the f32 and f64 paths,
//! and a table of the single-core CPU time per direction of the lookups with their ratios, all from one run (from
//! Linux' scheduler statistics, so that waiting for a shared core does not count). `cargo bench -p isocube -- none`
//! prints only that (no criterion benchmark matches "none").
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::{DVec3, Vec3};
use isocube::{Isocube, Kernel};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use std::hint::black_box;
use std::time::Duration;

const COUNT: usize = 1 << 20;
const N: u32 = 32;

/// `COUNT` uniformly distributed unit vectors from a fixed seed (normalised Gaussian triples by Box–Muller).
fn directions() -> Vec<DVec3> {
    let mut rng = Pcg64::seed_from_u64(2007);
    let mut gauss = || {
        let (u, v): (f64, f64) =
            (rng.random_range(f64::EPSILON..1.0), rng.random_range(0.0..std::f64::consts::TAU));
        (-2.0 * u.ln()).sqrt() * v.cos()
    };
    (0..COUNT).map(|_| DVec3::new(gauss(), gauss(), gauss()).normalize()).collect()
}

/// The worst disagreement between the f32 and f64 paths on the benchmark's directions and on a few edge cases.
fn report_f32_vs_f64(dirs: &[DVec3]) {
    for n in [32, 1024] {
        let cube = Isocube::new(n).unwrap();
        let (mut worst_uv, mut mismatches, mut not_neighbours) = (0.0f64, 0, 0);
        for &d in dirs {
            let d32 = d.as_vec3();
            let (f64face, uv64) = cube.face_uv(d32.as_dvec3());
            let (f32face, uv32) = cube.face_uv_f32(d32);
            if f64face == f32face {
                worst_uv = worst_uv.max((uv32.as_dvec2() - uv64).abs().max_element());
            }
            let (t32, t64) = (cube.texel_f32(d32), cube.texel(d32.as_dvec3()));
            if t32 != t64 {
                mismatches += 1;
                not_neighbours += usize::from(!cube.neighbours(t64).contains(&t32));
            }
        }
        eprintln!(
            "isocube N = {n}: f32 vs f64 path on {} directions (the same f32 inputs): worst |Δu|, |Δv| = {worst_uv:.2e}; \
             {mismatches} texels differ, {not_neighbours} of them not neighbours",
            dirs.len()
        );
    }
    let cube = cubemap::Cubemap::new(32).unwrap();
    let (mut worst_uv, mut mismatches) = (0.0f64, 0);
    for &d in dirs {
        let d32 = d.as_vec3();
        let ((f64face, uv64), (f32face, uv32)) =
            (cube.face_uv(d32.as_dvec3()), cube.face_uv_f32(d32));
        if f64face == f32face {
            worst_uv = worst_uv.max((uv32.as_dvec2() - uv64).abs().max_element());
        }
        mismatches += usize::from(cube.texel_f32(d32) != cube.texel(d32.as_dvec3()));
    }
    eprintln!(
        "cubemap N = 32: f32 vs f64 path: worst |Δu|, |Δv| = {worst_uv:.2e}; {mismatches} texels differ"
    );
}

/// CPU time this thread has run, in ns (Linux' scheduler statistics), or `None` elsewhere.
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// CPU time per direction of `pass` over `COUNT` directions, the best of five rounds of 16 passes (the counter ticks in milliseconds).
/// Unlike wall time it excludes the time the thread waits for a core while other jobs run.
fn cpu_ns_per_direction(mut pass: impl FnMut()) -> Option<f64> {
    pass();
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = thread_cpu_ns()?;
        for _ in 0..16 {
            pass();
        }
        best = best.min((thread_cpu_ns()? - start) as f64 / (16 * COUNT) as f64);
    }
    Some(best)
}

/// The cube map's face frames (A, S, T), copied from the `cubemap` crate's source: the centre of face coordinates
/// (a, b) is (A + a·S + b·T)/√(1 + a² + b²). [`check_cube_centers`] verifies the copy against the crate.
const CUBE_FRAMES: [[[f64; 3]; 3]; 6] = [
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]],
    [[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
    [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]],
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
    [[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
];

/// The cube map's batch inverse, texel index → centre, for comparison with [`Isocube::texel_centers`]. The `cubemap`
/// crate has none, and its `texel_center` asserts that the texel is valid, which keeps a loop over it scalar; so this
/// is its arithmetic written out branch-free, in the same form as the isocube's batch (the index split in f64, since
/// integer division does not vectorise; chunks of eight, the lanes apart then interleaved into `out`), giving the
/// same bits as `cube.texel_center(cube.texel_at(k))` ([`check_cube_centers`]). Inlined, so that
/// [`cube_centers_avx2`] can compile it again with AVX2 and FMA.
#[inline(always)]
fn cube_centers(cube: &cubemap::Cubemap, indices: &[u32], out: &mut [DVec3]) {
    const MAGIC: f64 = 4_503_599_627_370_496.0; // 2⁵²
    const CHUNK: usize = 8;
    let floor = |x: f64| {
        let r = (x + MAGIC) - MAGIC;
        if r > x { r - 1.0 } else { r }
    };
    let n = f64::from(cube.n());
    let (n2, inv_n, inv_n2) = (n * n, 1.0 / n, 1.0 / (n * n));
    let centre = |k: u32| {
        let k = f64::from(k);
        let face = floor((k + 0.5) * inv_n2);
        let rest = k - face * n2;
        let j = floor((rest + 0.5) * inv_n);
        let i = rest - j * n;
        let (a, b) = ((2.0 * i + 1.0 - n) / n, (2.0 * j + 1.0 - n) / n);
        let f = (((face + MAGIC).to_bits() - MAGIC.to_bits()) as usize).min(5);
        let [ax, s, t] = CUBE_FRAMES[f];
        let r = (1.0 + a * a + b * b).sqrt();
        [0, 1, 2].map(|c| (ax[c] + a * s[c] + b * t[c]) / r)
    };
    let mut ks = indices.chunks_exact(CHUNK);
    let mut os = out.chunks_exact_mut(CHUNK);
    for (k, o) in (&mut ks).zip(&mut os) {
        let (mut x, mut y, mut z) = ([0.0; CHUNK], [0.0; CHUNK], [0.0; CHUNK]);
        for l in 0..CHUNK {
            [x[l], y[l], z[l]] = centre(k[l]);
        }
        for l in 0..CHUNK {
            o[l] = DVec3::new(x[l], y[l], z[l]);
        }
    }
    for (o, &k) in os.into_remainder().iter_mut().zip(ks.remainder()) {
        *o = DVec3::from_array(centre(k));
    }
}

/// Panics unless [`cube_centers`] (both builds) gives exactly `cube.texel_center(cube.texel_at(k))` for every texel.
fn check_cube_centers(cube: &cubemap::Cubemap) {
    let all: Vec<u32> = (0..cube.len() as u32).collect();
    let want: Vec<DVec3> =
        all.iter().map(|&k| cube.texel_center(cube.texel_at(k as usize))).collect();
    let mut got = vec![DVec3::ZERO; all.len()];
    cube_centers(cube, &all, &mut got);
    assert_eq!(
        got, want,
        "the benchmark's cube-map batch inverse differs from cubemap's texel_center"
    );
    if cube_centers_wide(cube, &all, &mut got) {
        assert_eq!(
            got, want,
            "the benchmark's cube-map batch inverse (avx2) differs from cubemap's"
        );
    }
}

/// [`cube_centers`] compiled with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn cube_centers_avx2(cube: &cubemap::Cubemap, indices: &[u32], out: &mut [DVec3]) {
    cube_centers(cube, indices, out);
}

/// Runs [`cube_centers_avx2`] if the CPU has AVX2 and FMA; `false` (and nothing done) otherwise.
fn cube_centers_wide(cube: &cubemap::Cubemap, indices: &[u32], out: &mut [DVec3]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: both target features of `cube_centers_avx2` were just detected on this CPU.
        unsafe { cube_centers_avx2(cube, indices, out) };
        return true;
    }
    let _ = (cube, indices, out);
    false
}

/// The cube map's forward batch written out here (its `core_f32`/`core_f64`, `cell_*` and batch loop, transcribed
/// from the `cubemap` crate, whose batches are not inlinable), so that it too can be compiled for AVX2 + FMA:
/// [`cube_texels_avx2`]. Transcribed as the isocube's batch is written for AVX2 (components apart, the face as wide as
/// the lanes); [`check_cube_texels`] verifies it against `Cubemap::texels` and `texels_f64` to the index.
macro_rules! cube_forward {
    ($name:ident, $f:ty, $u:ty, $vec:ty, $single:ident, $lo:expr, $hi:expr, $magic:expr) => {
        #[inline(always)]
        fn $name(cube: &cubemap::Cubemap, dirs: &[$vec], out: &mut [u32]) {
            const CHUNK: usize = 8;
            let n = cube.n();
            let (nf, top) = (n as $f, (n - 1) as $f);
            let cell = |c: $f| -> u32 {
                let x = c * nf;
                let x = if x > 0.0 { x } else { 0.0 };
                let x = if x < top { x } else { top };
                let t = x + $magic;
                let k = (t.to_bits() - <$f>::to_bits($magic)) as u32;
                k - u32::from(t - $magic > x)
            };
            let core = |x: $f, y: $f, z: $f| {
                let n2 = x * x + y * y + z * z;
                let ok = ($lo..=$hi).contains(&n2);
                let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
                let xm = (ax >= ay) & (ax >= az);
                let ym = !xm & (ay >= az);
                let neg = if xm {
                    x < 0.0
                } else if ym {
                    y < 0.0
                } else {
                    z < 0.0
                };
                let ma = if xm {
                    ax
                } else if ym {
                    ay
                } else {
                    az
                };
                let sc = if xm {
                    if neg { z } else { -z }
                } else if ym | !neg {
                    x
                } else {
                    -x
                };
                let tc = if ym { if neg { -z } else { z } } else { -y };
                let face: $u = if xm {
                    0
                } else if ym {
                    2
                } else {
                    4
                } + <$u>::from(neg);
                let half_inv = 0.5 / ma;
                let u = (0.5 + sc * half_inv).max(0.0).min(1.0);
                let v = (0.5 + tc * half_inv).max(0.0).min(1.0);
                (ok, face, u, v)
            };
            let mut ds = dirs.chunks_exact(CHUNK);
            let mut os = out.chunks_exact_mut(CHUNK);
            for (d, o) in (&mut ds).zip(&mut os) {
                let x: [$f; CHUNK] = std::array::from_fn(|k| d[k].x);
                let y: [$f; CHUNK] = std::array::from_fn(|k| d[k].y);
                let z: [$f; CHUNK] = std::array::from_fn(|k| d[k].z);
                let mut ok = true;
                for k in 0..CHUNK {
                    let (good, face, u, v) = core(x[k], y[k], z[k]);
                    o[k] = (face as u32 * n + cell(v)) * n + cell(u);
                    ok &= good;
                }
                if !ok {
                    for k in 0..CHUNK {
                        o[k] = cube.$single(d[k]) as u32;
                    }
                }
            }
            for (o, &d) in os.into_remainder().iter_mut().zip(ds.remainder()) {
                *o = cube.$single(d) as u32;
            }
        }
    };
}

cube_forward!(cube_texels_f32, f32, u32, Vec3, texel_index_f32, 1e-30, 1e30, 8_388_608.0f32);
cube_forward!(
    cube_texels_f64,
    f64,
    u64,
    DVec3,
    texel_index,
    1e-300,
    1e300,
    4_503_599_627_370_496.0f64
);

/// [`cube_texels_f32`] and [`cube_texels_f64`] compiled with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn cube_texels_avx2(cube: &cubemap::Cubemap, dirs: &[Vec3], dirs64: &[DVec3], out: &mut [u32]) {
    if dirs64.is_empty() {
        cube_texels_f32(cube, dirs, out);
    } else {
        cube_texels_f64(cube, dirs64, out);
    }
}

/// Runs the cube map's forward batch compiled for AVX2 + FMA over `dirs64` if it is not empty, else over `dirs`, if the
/// CPU has both features; `false` (and nothing done) otherwise.
fn cube_texels_wide(
    cube: &cubemap::Cubemap,
    dirs: &[Vec3],
    dirs64: &[DVec3],
    out: &mut [u32],
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: both target features of `cube_texels_avx2` were just detected on this CPU.
        unsafe { cube_texels_avx2(cube, dirs, dirs64, out) };
        return true;
    }
    let _ = (cube, dirs, dirs64, out);
    false
}

/// Panics unless the benchmark's cube-map forward batches (both builds) give the indices of `Cubemap::texels` and
/// `texels_f64` on `dirs` and on degenerate directions.
fn check_cube_texels(cube: &cubemap::Cubemap, dirs: &[DVec3]) {
    let mut dirs = dirs.to_vec();
    dirs.extend([
        DVec3::ZERO,
        DVec3::NAN,
        DVec3::new(1e-200, 0.0, 0.0),
        DVec3::INFINITY,
        DVec3::NEG_Z,
    ]);
    let dirs32: Vec<Vec3> = dirs.iter().map(|d| d.as_vec3()).collect();
    let (mut want, mut got) = (vec![0u32; dirs.len()], vec![0u32; dirs.len()]);
    cube.texels_f64(&dirs, &mut want).unwrap();
    cube_texels_f64(cube, &dirs, &mut got);
    assert!(got == want, "the benchmark's cube-map f64 batch differs from cubemap's");
    if cube_texels_wide(cube, &[], &dirs, &mut got) {
        assert!(got == want, "the benchmark's cube-map f64 batch (avx2) differs from cubemap's");
    }
    cube.texels(&dirs32, &mut want).unwrap();
    cube_texels_f32(cube, &dirs32, &mut got);
    assert!(got == want, "the benchmark's cube-map f32 batch differs from cubemap's");
    if cube_texels_wide(cube, &dirs32, &[], &mut got) {
        assert!(got == want, "the benchmark's cube-map f32 batch (avx2) differs from cubemap's");
    }
}

/// Random texel indices below 6N², from a fixed seed.
fn random_indices(len: usize) -> Vec<u32> {
    let mut rng = Pcg64::seed_from_u64(8);
    (0..COUNT).map(|_| rng.random_range(0..len as u32)).collect()
}

/// `a / b` as "1.23", or blank when either is missing.
fn ratio(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) => format!("{:.2}", a / b),
        _ => "-".into(),
    }
}

/// `ns` as "1.23", or "-" when missing.
fn ns(x: Option<f64>) -> String {
    x.map_or("-".into(), |x| format!("{x:.2}"))
}

/// Single-core CPU time per direction of the lookups, printed before criterion's wall-clock runs: isocube (portable
/// and AVX2 + FMA kernels) against the cube map, forward in f64 and f32 and inverse, with the ratios, all from one run.
fn report_cpu_time(dirs: &[DVec3], dirs32: &[Vec3]) {
    let iso = Isocube::new(N).unwrap();
    let cube = cubemap::Cubemap::new(N).unwrap();
    let (portable, wide) = (Kernel::portable(), Kernel::avx2_fma());
    let mut out = vec![0u32; COUNT];
    eprintln!(
        "isocube kernels: portable, and {} on this CPU (the batch calls without a kernel use {})",
        wide.map_or("no avx2+fma", |_| "avx2+fma"),
        Kernel::best().name()
    );
    let floor = cpu_ns_per_direction(|| {
        for (o, d) in out.iter_mut().zip(black_box(dirs32)) {
            *o = d.x.to_bits();
        }
        black_box(&mut out);
    });
    let layer = cdshealpix::nested::get(5);
    let healpix = cpu_ns_per_direction(|| {
        for (o, d) in out.iter_mut().zip(black_box(dirs)) {
            let (lon, lat) = cdshealpix::sph_geom::coo3d::lonlat_of(d.x, d.y, d.z);
            *o = layer.hash(lon, lat) as u32;
        }
        black_box(&mut out);
    });

    // (name, isocube portable, isocube wide, cube map portable, cube map wide)
    type Row = (&'static str, Option<f64>, Option<f64>, Option<f64>, Option<f64>);
    let mut rows: Vec<Row> = Vec::new();
    let mut run_f64 = |k: Kernel| {
        cpu_ns_per_direction(|| {
            iso.texels_f64_with(k, black_box(dirs), black_box(&mut out)).unwrap()
        })
    };
    let (p, w) = (run_f64(portable), wide.and_then(&mut run_f64));
    check_cube_texels(&cube, dirs);
    let c = cpu_ns_per_direction(|| cube.texels_f64(black_box(dirs), black_box(&mut out)).unwrap());
    let cw = wide.and_then(|_| {
        cpu_ns_per_direction(|| {
            assert!(cube_texels_wide(&cube, &[], black_box(dirs), black_box(&mut out)))
        })
    });
    rows.push(("forward f64 batch (texels_f64)", p, w, c, cw));
    let mut run_f32 = |k: Kernel| {
        cpu_ns_per_direction(|| iso.texels_with(k, black_box(dirs32), black_box(&mut out)).unwrap())
    };
    let (p, w) = (run_f32(portable), wide.and_then(&mut run_f32));
    let c = cpu_ns_per_direction(|| cube.texels(black_box(dirs32), black_box(&mut out)).unwrap());
    let cw = wide.and_then(|_| {
        cpu_ns_per_direction(|| {
            assert!(cube_texels_wide(&cube, black_box(dirs32), &[], black_box(&mut out)))
        })
    });
    rows.push(("forward f32 batch (texels)", p, w, c, cw));
    // The transcription's portable build, to show it is as fast as the crate's.
    let t64 = cpu_ns_per_direction(|| cube_texels_f64(&cube, black_box(dirs), black_box(&mut out)));
    let t32 =
        cpu_ns_per_direction(|| cube_texels_f32(&cube, black_box(dirs32), black_box(&mut out)));

    let indices = random_indices(iso.len());
    check_cube_centers(&cube);
    let mut centres = vec![DVec3::ZERO; COUNT];
    let mut run_inv = |k: Kernel| {
        cpu_ns_per_direction(|| {
            iso.texel_centers_with(k, black_box(&indices), black_box(&mut centres)).unwrap()
        })
    };
    let (p, w) = (run_inv(portable), wide.and_then(&mut run_inv));
    let c =
        cpu_ns_per_direction(|| cube_centers(&cube, black_box(&indices), black_box(&mut centres)));
    let cw = wide.and_then(|_| {
        cpu_ns_per_direction(|| {
            assert!(cube_centers_wide(&cube, black_box(&indices), black_box(&mut centres)));
        })
    });
    rows.push(("inverse batch (texel_centers)", p, w, c, cw));
    let iso_texels: Vec<isocube::Texel> =
        indices.iter().map(|&k| iso.texel_at(k as usize)).collect();
    let cube_texels: Vec<cubemap::Texel> =
        indices.iter().map(|&k| cube.texel_at(k as usize)).collect();
    let p = cpu_ns_per_direction(|| {
        for (o, &t) in centres.iter_mut().zip(black_box(&iso_texels)) {
            *o = iso.texel_center(t);
        }
        black_box(&mut centres);
    });
    let c = cpu_ns_per_direction(|| {
        for (o, &t) in centres.iter_mut().zip(black_box(&cube_texels)) {
            *o = cube.texel_center(t);
        }
        black_box(&mut centres);
    });
    rows.push(("inverse per texel (texel_center loop)", p, None, c, None));

    eprintln!(
        "cpu time per direction (ns, one core, best of 5 × 16 passes over {COUNT}; N = {N}); floor (read f32, write u32) {}, \
         HEALPix xyz depth 5 (f64) {}",
        ns(floor),
        ns(healpix)
    );
    eprintln!(
        "the benchmark's cube-map forward batches, portable build (vs the crate's in the table): f64 {}, f32 {}",
        ns(t64),
        ns(t32)
    );
    eprintln!(
        "| ns per direction, CPU | isocube portable | isocube avx2+fma | cubemap portable | cubemap avx2+fma | \
         iso portable / cube | iso avx2+fma / cube portable | iso avx2+fma / cube avx2+fma | iso portable / avx2+fma |"
    );
    eprintln!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (name, p, w, c, cw) in rows {
        eprintln!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
            ns(p),
            ns(w),
            ns(c),
            ns(cw),
            ratio(p, c),
            ratio(w, c),
            ratio(w, cw),
            ratio(p, w)
        );
    }
}

fn forward(c: &mut Criterion) {
    let dirs = directions();
    report_f32_vs_f64(&dirs);
    let dirs32: Vec<Vec3> = dirs.iter().map(|d| d.as_vec3()).collect();
    report_cpu_time(&dirs, &dirs32);
    let lonlat: Vec<(f64, f64)> =
        dirs.iter().map(|d| cdshealpix::sph_geom::coo3d::lonlat_of(d.x, d.y, d.z)).collect();
    let iso = Isocube::new(N).unwrap();
    let cube = cubemap::Cubemap::new(N).unwrap();
    let mut out = vec![0u32; COUNT];

    let mut g = c.benchmark_group("forward_f64");
    g.throughput(Throughput::Elements(COUNT as u64));
    g.bench_function("floor_read_write", |b| {
        b.iter(|| {
            for (o, d) in out.iter_mut().zip(black_box(&dirs)) {
                *o = d.x.to_bits() as u32;
            }
            black_box(&mut out);
        })
    });
    for k in kernels() {
        g.bench_function(BenchmarkId::new("isocube", k.name()), |b| {
            b.iter(|| iso.texels_f64_with(k, black_box(&dirs), black_box(&mut out)))
        });
    }
    g.bench_function("cubemap", |b| {
        b.iter(|| cube.texels_f64(black_box(&dirs), black_box(&mut out)))
    });
    g.bench_function(BenchmarkId::new("cubemap_bench", "portable"), |b| {
        b.iter(|| cube_texels_f64(&cube, black_box(&dirs), black_box(&mut out)))
    });
    if Kernel::avx2_fma().is_some() {
        g.bench_function(BenchmarkId::new("cubemap_bench", "avx2+fma"), |b| {
            b.iter(|| cube_texels_wide(&cube, &[], black_box(&dirs), black_box(&mut out)))
        });
    }
    for depth in [4u8, 5] {
        let layer = cdshealpix::nested::get(depth);
        g.bench_function(BenchmarkId::new("healpix_xyz", depth), |b| {
            b.iter(|| {
                for (o, d) in out.iter_mut().zip(black_box(&dirs)) {
                    let (lon, lat) = cdshealpix::sph_geom::coo3d::lonlat_of(d.x, d.y, d.z);
                    *o = layer.hash(lon, lat) as u32;
                }
                black_box(&mut out);
            })
        });
    }
    let layer = cdshealpix::nested::get(5);
    g.bench_function(BenchmarkId::new("healpix_lonlat", 5), |b| {
        b.iter(|| {
            for (o, &(lon, lat)) in out.iter_mut().zip(black_box(&lonlat)) {
                *o = layer.hash(lon, lat) as u32;
            }
            black_box(&mut out);
        })
    });
    g.finish();

    let mut g = c.benchmark_group("forward_f32_batch");
    g.throughput(Throughput::Elements(COUNT as u64));
    g.bench_function("floor_read_write", |b| {
        b.iter(|| {
            for (o, d) in out.iter_mut().zip(black_box(&dirs32)) {
                *o = d.x.to_bits();
            }
            black_box(&mut out);
        })
    });
    for k in kernels() {
        g.bench_function(BenchmarkId::new("isocube", k.name()), |b| {
            b.iter(|| iso.texels_with(k, black_box(&dirs32), black_box(&mut out)))
        });
    }
    g.bench_function("cubemap", |b| {
        b.iter(|| cube.texels(black_box(&dirs32), black_box(&mut out)))
    });
    g.bench_function(BenchmarkId::new("cubemap_bench", "portable"), |b| {
        b.iter(|| cube_texels_f32(&cube, black_box(&dirs32), black_box(&mut out)))
    });
    if Kernel::avx2_fma().is_some() {
        g.bench_function(BenchmarkId::new("cubemap_bench", "avx2+fma"), |b| {
            b.iter(|| cube_texels_wide(&cube, black_box(&dirs32), &[], black_box(&mut out)))
        });
    }
    g.finish();
}

fn inverse(c: &mut Criterion) {
    let iso = Isocube::new(N).unwrap();
    let cube = cubemap::Cubemap::new(N).unwrap();
    let texels = random_indices(iso.len());
    let iso_texels: Vec<isocube::Texel> =
        texels.iter().map(|&k| iso.texel_at(k as usize)).collect();
    let cube_texels: Vec<cubemap::Texel> =
        texels.iter().map(|&k| cube.texel_at(k as usize)).collect();
    let mut out = vec![DVec3::ZERO; COUNT];

    let mut g = c.benchmark_group("inverse_f64");
    g.throughput(Throughput::Elements(COUNT as u64));
    g.bench_function("isocube", |b| {
        b.iter(|| {
            for (o, &t) in out.iter_mut().zip(black_box(&iso_texels)) {
                *o = iso.texel_center(t);
            }
            black_box(&mut out);
        })
    });
    for k in kernels() {
        g.bench_function(BenchmarkId::new("isocube_batch", k.name()), |b| {
            b.iter(|| iso.texel_centers_with(k, black_box(&texels), black_box(&mut out)))
        });
    }
    g.bench_function(BenchmarkId::new("cubemap_batch", "portable"), |b| {
        b.iter(|| cube_centers(&cube, black_box(&texels), black_box(&mut out)))
    });
    if Kernel::avx2_fma().is_some() {
        g.bench_function(BenchmarkId::new("cubemap_batch", "avx2+fma"), |b| {
            b.iter(|| cube_centers_wide(&cube, black_box(&texels), black_box(&mut out)))
        });
    }
    g.bench_function("cubemap", |b| {
        b.iter(|| {
            for (o, &t) in out.iter_mut().zip(black_box(&cube_texels)) {
                *o = cube.texel_center(t);
            }
            black_box(&mut out);
        })
    });
    let layer = cdshealpix::nested::get(5);
    g.bench_function(BenchmarkId::new("healpix_lonlat", 5), |b| {
        b.iter(|| {
            for (o, &k) in out.iter_mut().zip(black_box(&texels)) {
                let (lon, lat) = layer.center(u64::from(k));
                *o = DVec3::new(lon, lat, 0.0);
            }
            black_box(&mut out);
        })
    });
    g.bench_function(BenchmarkId::new("healpix_xyz", 5), |b| {
        b.iter(|| {
            for (o, &k) in out.iter_mut().zip(black_box(&texels)) {
                let (lon, lat) = layer.center(u64::from(k));
                let (sl, cl) = lat.sin_cos();
                *o = DVec3::new(cl * lon.cos(), cl * lon.sin(), sl);
            }
            black_box(&mut out);
        })
    });
    g.finish();
}

/// The isocube kernels this CPU can run: portable, and AVX2 + FMA where available.
fn kernels() -> Vec<Kernel> {
    std::iter::once(Kernel::portable()).chain(Kernel::avx2_fma()).collect()
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = forward, inverse }
criterion_main!(benches);
