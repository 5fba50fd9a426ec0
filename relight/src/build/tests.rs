//! Tests of lightmap construction: exactness of the full-coefficient relight, determinism, thresholds, codecs,
//! SH lightmaps, bad input.

use iai_io::{
    BlockEncoding, Channels, Codec, DirectionSource, IaiReader, LmapReader, LmapWriteOptions,
    QuantScale, Quantization, ReadOptions, Sparsity,
};

use super::*;
use crate::brute::{
    BruteGrid, brute_force, brute_force_env, brute_force_env_on, quadrature_weights,
};
use crate::grid::GridKind;
use crate::lighting::{LightingBasis, Projector};
use crate::progress::{CountingProgress, NoProgress};
use crate::sample::{GridSampler, Sampling};
use crate::select::{Priority, Selector};
use crate::testutil::{Scene, hdr_env, naive_relight, poke_sample, rel_l2, scratch, write_iai};

fn f64s(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

/// Builds, projects the HDR sky and relights with every coefficient; returns ‖wavelet − eq. 3‖ / ‖eq. 3‖.
fn full_relight_error(grid: Grid, weighting: Weighting, channels: Channels, rotation: f64) -> f64 {
    let (dir, iai_path) = scratch("s.iai");
    let lmap_path = dir.path().join("s.lmap");
    let scene = Scene { channels, ..Scene::new(grid.direction_source()) };
    write_iai(&iai_path, &scene, 31);
    let iai = IaiReader::open(&iai_path).unwrap();
    // The grid's own basis: the default on the six-face grids, whose .iai names them; the octahedral square's
    // .iai holds its texel centres as explicit directions, resampled onto it (each texel its own capture).
    let basis = Some(grid.basis());
    let options = BuildOptions { basis, weighting, block_pixels: 7, ..BuildOptions::default() };
    let report = build_lightmaps(&iai, &lmap_path, &options, &mut NoProgress).unwrap();
    assert_eq!(report.weighting, Some(weighting));
    if let Some(r) = report.resample {
        assert_eq!((r.dark_texels, r.unused_captures), (0, 0), "{grid}: {r:?}");
    }
    let lmap = LmapReader::open(&lmap_path).unwrap();
    // A sun of 1e6 on a sky of 0.01–1.
    let env = hdr_env(512, [0.5, 0.2, 0.6], 0.03);
    let projector = Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap();
    let lighting = projector.project(rotation).unwrap();
    let wavelet = naive_relight(&lmap, &lighting.all_terms());
    let on = BruteGrid::like_lmap(&iai, lmap.header()).unwrap();
    assert_eq!(on.grid, grid);
    let brute = brute_force_env_on(&iai, &env, rotation, Sampling::Area, &on).unwrap();
    rel_l2(&wavelet, &f64s(&brute))
}

#[test]
fn all_coefficients_reproduce_eq3_on_every_grid_and_weighting() {
    for kind in GridKind::EVERY {
        for n in [2, 4, 8] {
            for weighting in [Weighting::Lighting, Weighting::Transport] {
                for channels in [Channels::Rgb, Channels::Mono] {
                    let grid = Grid::new(kind, n).unwrap();
                    let e = full_relight_error(grid, weighting, channels, 0.3);
                    assert!(e <= 1e-5, "{grid} {weighting} {channels:?}: relative L2 {e:e}");
                }
            }
        }
    }
}

#[test]
fn construction_is_deterministic_across_thread_counts() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 4 }), 32);
    let iai = IaiReader::open(&iai_path).unwrap();
    let options = BuildOptions { block_pixels: 3, threshold: 0.01, ..BuildOptions::default() };
    let mut files = Vec::new();
    for threads in [1, 2, 3, 5] {
        let path = dir.path().join(format!("t{threads}.lmap"));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut progress = CountingProgress::default();
        let report =
            pool.install(|| build_lightmaps(&iai, &path, &options, &mut progress)).unwrap();
        assert_eq!(report.tiles_in_flight, 2 * threads);
        assert_eq!(progress.total, iai.covered_pixels() as u64);
        assert_eq!(progress.done, progress.total);
        assert_eq!(progress.calls, report.blocks as u64);
        assert!(progress.finished);
        files.push(std::fs::read(&path).unwrap());
    }
    for f in &files[1..] {
        assert!(f == &files[0], "the file depends on the thread count");
    }
}

#[test]
fn metadata_is_copied_and_extended() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Cubemap { n: 2 }), 33);
    let iai = IaiReader::open(&iai_path).unwrap();
    let path = dir.path().join("s.lmap");
    let options = BuildOptions {
        weighting: Weighting::Transport,
        threshold: 0.25,
        ..BuildOptions::default()
    };
    build_lightmaps(&iai, &path, &options, &mut NoProgress).unwrap();
    let lmap = LmapReader::open(&path).unwrap();
    let meta = &lmap.header().metadata;
    assert_eq!(meta["camera"], "{\"model\":\"pinhole\"}");
    assert_eq!(meta["scene"], "synthetic");
    assert_eq!(meta[IAI_SOURCE_KEY], "testutil");
    assert!(meta[SOURCE_KEY].starts_with("relight "));
    assert_eq!(meta["weighting"], "transport");
    assert_eq!(meta[THRESHOLD_KEY], "0.25");
    assert_eq!(lmap.header().basis, Basis::CubeHaar { n: 2 });
    assert_eq!(lmap.header().mask, iai.header().mask);
    // A_k in the records: the scaling functions have the face's solid angle.
    let a0 = lmap.coefficient(0).support_solid_angle as f64;
    assert!((a0 - 4.0 * std::f64::consts::PI / 6.0).abs() < 1e-6);
}

#[test]
fn sh_with_transport_weighting_is_refused_not_ignored() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 2 }), 34);
    let iai = IaiReader::open(&iai_path).unwrap();
    let path = dir.path().join("s.lmap");
    let sh = |weighting| BuildOptions {
        basis: Some(Basis::Sh { order: 2 }),
        weighting,
        ..BuildOptions::default()
    };
    let err = build_lightmaps(&iai, &path, &sh(Weighting::Transport), &mut NoProgress).unwrap_err();
    assert!(matches!(&err, Error::Argument { detail } if detail.contains("Haar")), "{err:?}");
    assert!(!path.exists());
    build_lightmaps(&iai, &path, &sh(Weighting::Lighting), &mut NoProgress).unwrap();
}

#[test]
fn zero_lightmaps_are_stored_as_nothing_and_skipped_by_transport_selection() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 8 }), 34);
    let iai = IaiReader::open(&iai_path).unwrap();
    let path = dir.path().join("s.lmap");
    let report = build_lightmaps(&iai, &path, &BuildOptions::default(), &mut NoProgress).unwrap();
    let lmap = LmapReader::open(&path).unwrap();
    let zero: Vec<bool> = lmap.coefficients().iter().map(|r| r.is_zero()).collect();
    let zeros = zero.iter().filter(|z| **z).count();
    // The south cap (face 5, z < −2/3) is under the ground: its 64 lightmaps are all zero, and more below.
    assert!(zero[5 * 64..].iter().all(|z| *z));
    assert_eq!(report.summary.zero_lightmaps, zeros);
    // Light from below: the area scheme spends budget on zero lightmaps, the transport scheme does not.
    let env = iai_io::EnvMap::from_fn(
        iai_io::EnvLayout::LatLong,
        128,
        64,
        iai_io::Orientation::IDENTITY,
        |d| [(1.0 + 5.0 * (-d[2]).max(0.0)) as f32; 3],
    )
    .unwrap();
    let lighting =
        Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap().project(0.0).unwrap();
    let area =
        Selector::for_lmap(Priority::Area, &lmap).select(lighting.coefficients(), 60).unwrap();
    let transport =
        Selector::for_lmap(Priority::Transport, &lmap).select(lighting.coefficients(), 60).unwrap();
    assert!(area.iter().any(|t| zero[t.k as usize]));
    assert!(transport.iter().all(|t| !zero[t.k as usize]));
    let brute = f64s(&brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap());
    let (ea, et) = (
        rel_l2(&naive_relight(&lmap, &area), &brute),
        rel_l2(&naive_relight(&lmap, &transport), &brute),
    );
    assert!(et < ea, "transport-aware selection {et} should beat area {ea} here");
    // The skipped zero lightmaps cost nothing: selecting all non-zero ones is exact.
    let exact = Selector::for_lmap(Priority::Transport, &lmap)
        .select(lighting.coefficients(), usize::MAX)
        .unwrap();
    assert!(exact.len() <= zero.iter().filter(|z| !**z).count());
    assert!(rel_l2(&naive_relight(&lmap, &exact), &brute) < 1e-5);
}

/// The non-zero stored values of a lightmap set.
fn nnz_entries(lmap: &LmapReader) -> f64 {
    let mut v = vec![0.0; lmap.covered_pixels() * lmap.channels()];
    (0..lmap.lightmap_count())
        .map(|k| {
            lmap.read_lightmap_into(k, &mut v).unwrap();
            v.iter().filter(|x| **x != 0.0).count() as f64
        })
        .sum()
}

#[test]
fn threshold_trades_entries_for_error() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 8 }), 35);
    let iai = IaiReader::open(&iai_path).unwrap();
    let env = hdr_env(256, [0.3, 0.3, 0.9], 0.05);
    let brute = f64s(&brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap());
    let mut last = (-1.0, u64::MAX);
    for threshold in [0.0, 0.001, 0.01, 0.05, 0.2] {
        let path = dir.path().join("t.lmap");
        let options = BuildOptions { threshold, ..BuildOptions::default() };
        let report = build_lightmaps(&iai, &path, &options, &mut NoProgress).unwrap();
        let lmap = LmapReader::open(&path).unwrap();
        let lighting =
            Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap().project(0.0).unwrap();
        let e = rel_l2(&naive_relight(&lmap, &lighting.all_terms()), &brute);
        let nnz: u64 = lmap.coefficients().iter().map(|r| r.nnz).sum();
        assert!(report.nonzero_entries > 0 && report.nonzero_entries < report.entries);
        if threshold == 0.0 {
            assert_eq!(report.dropped_entries, 0);
            assert_eq!(report.nonzero_entries as f64, nnz_entries(&lmap));
            assert!(e < 1e-5);
        } else {
            assert!(
                report.dropped_entries > 0 && e >= last.0 && nnz <= last.1,
                "t {threshold}: e {e} nnz {nnz}"
            );
        }
        last = (e, nnz);
    }
    assert!(last.0 > 1e-4, "a 20% threshold changes the image: {}", last.0);
    let bad = BuildOptions { threshold: -1.0, ..BuildOptions::default() };
    assert!(build_lightmaps(&iai, dir.path().join("x.lmap"), &bad, &mut NoProgress).is_err());
}

#[test]
fn f16_and_quantized_lightmaps_add_a_measured_error() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Cubemap { n: 4 }), 36);
    let iai = IaiReader::open(&iai_path).unwrap();
    let env = hdr_env(256, [0.3, -0.3, 0.9], 0.05);
    let brute = f64s(&brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap());
    let codecs = [
        (Codec::F32, 1e-5),
        (Codec::F16, 2e-3),
        (Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 1 }), 5e-2),
    ];
    for (codec, bound) in codecs {
        let path = dir.path().join("c.lmap");
        let write = LmapWriteOptions {
            codec: codec.clone(),
            sparsity: Sparsity::Auto,
            zero_threshold: 0.0,
        };
        build_lightmaps(
            &iai,
            &path,
            &BuildOptions { write, ..BuildOptions::default() },
            &mut NoProgress,
        )
        .unwrap();
        let lmap = LmapReader::open(&path).unwrap();
        let lighting =
            Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap().project(0.0).unwrap();
        let e = rel_l2(&naive_relight(&lmap, &lighting.all_terms()), &brute);
        assert!(e < bound, "{codec:?}: {e}");
    }
}

#[test]
fn sh_lightmaps_are_the_quadrature_projection() {
    let grid = Grid::isocube(4).unwrap();
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(grid.direction_source()), 37);
    let iai = IaiReader::open(&iai_path).unwrap();
    let path = dir.path().join("sh.lmap");
    let order = 3;
    let options = BuildOptions { basis: Some(Basis::Sh { order }), ..BuildOptions::default() };
    let report = build_lightmaps(&iai, &path, &options, &mut NoProgress).unwrap();
    assert_eq!((report.weighting, report.grid), (None, grid));
    let lmap = LmapReader::open(&path).unwrap();
    assert_eq!(lmap.header().metadata["quadrature"], "isocube:4");
    assert_eq!(
        LightingBasis::from_lmap(lmap.header()).unwrap(),
        LightingBasis::Sh { order, quadrature: grid }
    );
    // λₖ = Σᵢ Pᵢ Yₖ(ωᵢ) ΔΩᵢ, naively in f64.
    let sh = ShBasis::new(order).unwrap();
    let (p, c, m, k) = (iai.covered_pixels(), iai.channels(), iai.direction_count(), sh.len());
    let mut want = vec![0.0f64; k * p * c];
    let mut image = vec![0.0f32; p * c];
    let mut y = vec![0.0; k];
    for i in 0..m {
        iai.read_image_into(i, &mut image).unwrap();
        sh.eval(grid.texel_center(i), &mut y);
        let w = grid.texel_solid_angle(i);
        for kk in 0..k {
            for (s, &v) in image.iter().enumerate() {
                want[kk * p * c + s] += v as f64 * y[kk] * w;
            }
        }
    }
    let mut got = vec![0.0f32; p * c];
    for kk in 0..k {
        lmap.read_lightmap_into(kk, &mut got).unwrap();
        let scale = want[kk * p * c..(kk + 1) * p * c].iter().map(|v| v.abs()).fold(0.0, f64::max);
        for (s, &g) in got.iter().enumerate() {
            assert!(
                (g as f64 - want[kk * p * c + s]).abs() < 1e-5 * scale.max(1e-3),
                "k {kk} sample {s}"
            );
        }
    }
    // Relit with SH lighting, the smooth part of a scene comes out close to eq. 3 under a smooth sky.
    let env = iai_io::EnvMap::from_fn(
        iai_io::EnvLayout::LatLong,
        128,
        64,
        iai_io::Orientation::IDENTITY,
        |d| [(1.0 + d[2].max(0.0)) as f32; 3],
    )
    .unwrap();
    let lighting =
        Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap().project(0.0).unwrap();
    let relit = naive_relight(&lmap, &lighting.all_terms());
    let brute = f64s(&brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap());
    assert!(rel_l2(&relit, &brute) < 0.3, "{}", rel_l2(&relit, &brute));
}

#[test]
fn explicit_directions_are_resampled_onto_the_default_grid() {
    let (dir, iai_path) = scratch("s.iai");
    let lights: Vec<[f32; 3]> = (0..30)
        .map(|j| {
            let az = j as f64 * 0.7;
            let el = 0.2 + (j % 5) as f64 * 0.25;
            [(el.cos() * az.cos()) as f32, (el.cos() * az.sin()) as f32, el.sin() as f32]
        })
        .collect();
    let scene = Scene {
        width: 3,
        height: 2,
        masked: false,
        ..Scene::new(DirectionSource::Explicit(lights))
    };
    write_iai(&iai_path, &scene, 38);
    let iai = IaiReader::open(&iai_path).unwrap();
    let path = dir.path().join("r.lmap");
    let options = BuildOptions { basis: Some(Basis::IsoHaar { n: 4 }), ..BuildOptions::default() };
    let report = build_lightmaps(&iai, &path, &options, &mut NoProgress).unwrap();
    let rep = report.resample.unwrap();
    assert!(rep.dark_texels > 0 && rep.captures == 30);
    let lmap = LmapReader::open(&path).unwrap();
    assert_eq!(lmap.header().metadata["resample_dark_texels"], rep.dark_texels.to_string());
    // Relit with all coefficients, the lightmaps equal eq. 3 over the resampled transport.
    let grid = Grid::isocube(4).unwrap();
    let resampling = Resampling::for_iai(&iai, &grid, &ResampleOptions::default()).unwrap();
    let env = hdr_env(128, [0.0, 0.5, 0.8], 0.1);
    let radiance = GridSampler::new(grid, &env, Sampling::Area).unwrap().sample(0.0).unwrap();
    let w = quadrature_weights(&grid, &radiance).unwrap();
    let mut cap_w = vec![[0.0; 3]; 30];
    for (t, wt) in w.iter().enumerate() {
        if let Some(s) = resampling.source(t) {
            for c in 0..3 {
                cap_w[s][c] += wt[c];
            }
        }
    }
    let want = f64s(&brute_force(&iai, &cap_w).unwrap());
    let lighting =
        Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap().project(0.0).unwrap();
    assert!(rel_l2(&naive_relight(&lmap, &lighting.all_terms()), &want) < 1e-5);
}

#[test]
fn nan_in_an_iai_is_reported_and_nothing_is_written() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 2 }), 39);
    let mut bytes = std::fs::read(&iai_path).unwrap();
    poke_sample(&mut bytes, 13, f32::INFINITY);
    let iai = IaiReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap();
    let path = dir.path().join("bad.lmap");
    // Verification, before anything is written, names the image.
    match build_lightmaps(&iai, &path, &BuildOptions::default(), &mut NoProgress).unwrap_err() {
        Error::File(e) => assert!(e.to_string().contains("reference image 13"), "{e}"),
        other => panic!("{other:?}"),
    }
    assert!(!path.exists());
    // Past it (taken as verified), the transform's own scan still names the sample.
    iai.assume_verified();
    for basis in [None, Some(Basis::Sh { order: 2 }), Some(Basis::CubeHaar { n: 2 })] {
        let err = build_lightmaps(
            &iai,
            &path,
            &BuildOptions { basis, ..BuildOptions::default() },
            &mut NoProgress,
        )
        .unwrap_err();
        match err {
            Error::NonFinite { what, .. } => {
                assert!(what.contains("covered pixel 0, channel 0"), "{what}");
                if basis.is_none() {
                    assert!(what.contains("reference image 13"), "{what}");
                }
            }
            other => panic!("{other:?}"),
        }
        assert!(!path.exists());
    }
    // Unsupported resolutions.
    let iai = IaiReader::open(&iai_path).unwrap();
    let odd = BuildOptions { basis: Some(Basis::IsoHaar { n: 3 }), ..BuildOptions::default() };
    assert!(matches!(
        build_lightmaps(&iai, &path, &odd, &mut NoProgress),
        Err(Error::Resolution { .. })
    ));
    assert!(!path.exists());
}

/// The out-of-core path: an `.iai` streamed by positioned reads with a reader buffer far below the file's size
/// (64 bytes and 1000 bytes against 94 KB in f16, 188 KB in f32) builds `.lmap`s byte-identical to the in-memory build, for a Haar basis on
/// the file's grid, one resampled onto another grid, and SH; brute force gives the same bits too.
#[test]
fn streaming_with_a_small_buffer_builds_byte_identical_lightmaps() {
    let (dir, iai_path) = scratch("s.iai");
    for sample_type in [iai_io::SampleType::F16, iai_io::SampleType::F32] {
        let scene = Scene {
            width: 17,
            height: 12,
            sample_type,
            ..Scene::new(DirectionSource::Isocube { n: 4 })
        };
        write_iai(&iai_path, &scene, 40);
        let file_len = std::fs::metadata(&iai_path).unwrap().len();
        let memory = IaiReader::open(&iai_path).unwrap();
        let env = hdr_env(64, [0.3, -0.4, 0.8], 0.1);
        let brute = brute_force_env(&memory, &env, 0.4, Sampling::Area).unwrap();
        for buffer_bytes in [64, 1000] {
            assert!((buffer_bytes as u64) * 50 < file_len, "{file_len} bytes");
            let options = ReadOptions { buffer_bytes, ..ReadOptions::structure_only() };
            let streaming = IaiReader::open_streaming(&iai_path, &options).unwrap();
            assert!(streaming.is_streaming() && !streaming.is_verified());
            for basis in [None, Some(Basis::CubeHaar { n: 4 }), Some(Basis::Sh { order: 3 })] {
                let options = BuildOptions { basis, block_pixels: 50, ..BuildOptions::default() };
                let want = dir.path().join("memory.lmap");
                let got = dir.path().join("streaming.lmap");
                build_lightmaps(&memory, &want, &options, &mut NoProgress).unwrap();
                build_lightmaps(&streaming, &got, &options, &mut NoProgress).unwrap();
                assert!(
                    std::fs::read(&want).unwrap() == std::fs::read(&got).unwrap(),
                    "{sample_type:?}, buffer {buffer_bytes}, basis {basis:?}: the .lmap differs"
                );
            }
            assert!(streaming.is_verified(), "the build verified the payload as it streamed");
            let streamed = brute_force_env(&streaming, &env, 0.4, Sampling::Area).unwrap();
            assert!(
                brute.iter().zip(&streamed).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{sample_type:?}, buffer {buffer_bytes}: brute force differs"
            );
        }
    }
}

/// A damaged `.iai` read by streaming is an error before anything is written, as from memory.
#[test]
fn streaming_a_damaged_iai_is_an_error_and_nothing_is_written() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 2 }), 41);
    let mut bytes = std::fs::read(&iai_path).unwrap();
    poke_sample(&mut bytes, 13, f32::NAN);
    std::fs::write(&iai_path, &bytes).unwrap();
    let options = ReadOptions { buffer_bytes: 64, ..ReadOptions::structure_only() };
    let iai = IaiReader::open_streaming(&iai_path, &options).unwrap();
    let path = dir.path().join("bad.lmap");
    match build_lightmaps(&iai, &path, &BuildOptions::default(), &mut NoProgress).unwrap_err() {
        Error::File(e) => assert!(e.to_string().contains("reference image 13"), "{e}"),
        other => panic!("{other:?}"),
    }
    assert!(!path.exists());
    let weights = vec![[1.0; 3]; iai.direction_count()];
    assert!(matches!(brute_force(&iai, &weights), Err(Error::File(_))));
}

/// Sharded builds: K shards (K = 1, 3, and more shards than blocks) merge into the file one build writes, byte for
/// byte, for every codec and for Haar, resampled and SH bases; shards that are not one build's K parts are refused.
#[test]
fn merged_shards_are_the_one_machine_build() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 4 }), 42);
    let iai = IaiReader::open(&iai_path).unwrap();
    let codecs = [
        Codec::F32,
        Codec::F16,
        Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 5 }),
    ];
    let merged = dir.path().join("merged.lmap");
    let whole = dir.path().join("whole.lmap");
    for (basis, codec) in [
        (None, codecs[0].clone()),
        (None, codecs[1].clone()),
        (None, codecs[2].clone()),
        (Some(Basis::CubeHaar { n: 2 }), codecs[1].clone()),
        (Some(Basis::Sh { order: 2 }), codecs[0].clone()),
    ] {
        let write = LmapWriteOptions {
            codec: codec.clone(),
            sparsity: Sparsity::Auto,
            zero_threshold: 0.0,
        };
        let options = BuildOptions {
            basis,
            block_pixels: 4,
            threshold: 0.01,
            write: write.clone(),
            ..BuildOptions::default()
        };
        build_lightmaps(&iai, &whole, &options, &mut NoProgress).unwrap();
        let want = std::fs::read(&whole).unwrap();
        let blocks = LmapReader::open(&whole).unwrap().block_count();
        for count in [1, 3, blocks + 2] {
            let paths: Vec<_> =
                (0..count).map(|i| dir.path().join(format!("part{i}.lmap"))).collect();
            for (i, p) in paths.iter().enumerate().rev() {
                build_shard(&iai, p, &options, Shard::new(i, count).unwrap(), &mut NoProgress)
                    .unwrap();
            }
            let parts: Vec<LmapReader> =
                paths.iter().map(|p| LmapReader::open(p).unwrap()).collect();
            assert_eq!(parts[0].header().metadata["shard"], format!("0/{count}"));
            let refs: Vec<&LmapReader> = parts.iter().rev().collect();
            merge_shards(&refs, &merged, &write).unwrap();
            assert!(
                std::fs::read(&merged).unwrap() == want,
                "{basis:?} {codec:?}, {count} shards: the merged file differs"
            );
            if count == 3 {
                for bad in [&refs[..2], &[refs[0], refs[0], refs[1]][..]] {
                    assert!(matches!(
                        merge_shards(bad, &merged, &write),
                        Err(Error::Argument { .. })
                    ));
                }
            }
        }
    }
    let plain = LmapReader::open(&whole).unwrap();
    assert!(matches!(
        merge_shards(&[&plain], &merged, &LmapWriteOptions::default()),
        Err(Error::Argument { .. })
    ));
    assert_eq!(Shard::parse("2/3").unwrap().blocks(10), 6..10);
    for bad in ["3/3", "1", "a/3", "-1/3", "1/0", "+1/2"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
}

/// Builds PCA lightmaps of rank `rank` on `grid`; returns the reader, the `.iai` and the report.
fn pca_build(
    dir: &Path,
    grid: Grid,
    rank: u32,
    weighting: Weighting,
    channels: Channels,
) -> (LmapReader, IaiReader, BuildReport) {
    let (iai_path, lmap_path) = (dir.join("s.iai"), dir.join(format!("s{rank}.lmap")));
    if !iai_path.exists() {
        write_iai(&iai_path, &Scene { channels, ..Scene::new(grid.direction_source()) }, 31);
    }
    let iai = IaiReader::open(&iai_path).unwrap();
    let basis = LightingBasis::Pca { grid, rank, weighting }.basis().unwrap();
    let options =
        BuildOptions { basis: Some(basis), weighting, block_pixels: 7, ..BuildOptions::default() };
    let report = build_lightmaps(&iai, &lmap_path, &options, &mut NoProgress).unwrap();
    assert_eq!((report.basis, report.grid, report.lightmaps), (basis, grid, rank as usize));
    (LmapReader::open(&lmap_path).unwrap(), iai, report)
}

/// The relight of every PCA component under the HDR sky (sun 1e6 × the sky), against eq. 3.
fn pca_error(lmap: &LmapReader, iai: &IaiReader, rotation: f64) -> f64 {
    let env = hdr_env(512, [0.5, 0.2, 0.6], 0.03);
    let lighting = Projector::for_lmap(lmap.header(), &env, Sampling::Area)
        .unwrap()
        .project(rotation)
        .unwrap();
    let relit = naive_relight(lmap, &lighting.all_terms());
    rel_l2(&relit, &f64s(&brute_force_env(iai, &env, rotation, Sampling::Area).unwrap()))
}

#[test]
fn full_rank_pca_reproduces_eq3_on_both_grids_and_weightings() {
    for kind in GridKind::ALL {
        for n in [2, 4] {
            for weighting in [Weighting::Lighting, Weighting::Transport] {
                for channels in [Channels::Rgb, Channels::Mono] {
                    let dir = tempfile::tempdir().unwrap();
                    let grid = Grid::new(kind, n).unwrap();
                    let m = grid.texel_count() as u32;
                    let (lmap, iai, report) = pca_build(dir.path(), grid, m, weighting, channels);
                    let pca = report.pca.as_ref().unwrap();
                    assert!(pca.exact && pca.passes == 1);
                    assert_eq!(lmap.header().light_vectors.len(), (m * m) as usize);
                    assert_eq!(lmap.header().metadata["weighting"], weighting.as_str());
                    let e = pca_error(&lmap, &iai, 0.3);
                    assert!(e <= 1e-5, "{grid} {weighting} {channels:?}: relative L2 {e:e}");
                }
            }
        }
    }
}

/// ‖λ_k‖ = σ_k (the records' norms), Σ_k σ_k² + the tail = ‖T‖_F², and the relit error under a fixed lighting
/// never grows with K: it is Σ_{k≥K} σ_k² (v_kᵀ(L∘ΔΩ))², a sum that loses terms as K grows.
#[test]
fn truncated_pca_error_falls_with_rank_and_norms_are_the_singular_values() {
    let dir = tempfile::tempdir().unwrap();
    let grid = Grid::isocube(4).unwrap();
    let mut last = f64::INFINITY;
    let full = pca_build(dir.path(), grid, 96, Weighting::Lighting, Channels::Rgb).2;
    let sigma = full.pca.unwrap().singular_values;
    for rank in [1, 4, 16, 40, 96] {
        let (lmap, iai, report) =
            pca_build(dir.path(), grid, rank, Weighting::Lighting, Channels::Rgb);
        let pca = report.pca.unwrap();
        for (k, r) in lmap.coefficients().iter().enumerate() {
            let norm = r.l2.iter().map(|&x| x as f64 * x as f64).sum::<f64>().sqrt();
            assert!((norm - pca.singular_values[k]).abs() <= 1e-4 * sigma[0], "‖λ_{k}‖ {norm}");
            assert!((pca.singular_values[k] - sigma[k]).abs() <= 1e-3 * sigma[k] + 1e-6 * sigma[0]);
        }
        let kept: f64 = pca.singular_values.iter().map(|s| s * s).sum();
        let tail: f64 = sigma[rank as usize..].iter().map(|s| s * s).sum();
        assert!((pca.energy - kept - tail).abs() <= 1e-4 * pca.energy, "rank {rank}");
        let e = pca_error(&lmap, &iai, 0.3);
        assert!(e <= last * (1.0 + 1e-6) + 1e-7, "rank {rank}: {e:e} after {last:e}");
        last = e;
    }
    assert!(last <= 1e-5);
}

#[test]
fn pca_construction_is_deterministic_across_thread_counts() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Cubemap { n: 4 }), 32);
    let iai = IaiReader::open(&iai_path).unwrap();
    let basis = Basis::Pca { grid: PcaGrid::Cubemap, n: 4, rank: 6 };
    let options = BuildOptions { basis: Some(basis), block_pixels: 3, ..BuildOptions::default() };
    let mut files = Vec::new();
    for threads in [1, 2, 3] {
        let path = dir.path().join(format!("t{threads}.lmap"));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut progress = CountingProgress::default();
        let report =
            pool.install(|| build_lightmaps(&iai, &path, &options, &mut progress)).unwrap();
        let pca = report.pca.unwrap();
        assert!(!pca.exact && pca.passes == 4);
        // The factorisation's passes and the lightmaps' one.
        assert_eq!(progress.total, 5 * iai.covered_pixels() as u64);
        assert_eq!(progress.done, progress.total);
        files.push(std::fs::read(&path).unwrap());
    }
    assert!(files.iter().all(|f| f == &files[0]), "the file depends on the thread count");
}

#[test]
fn pca_on_explicit_directions_resamples_and_relights_as_brute_force_on_the_grid() {
    let (dir, iai_path) = scratch("s.iai");
    let scene = Scene::new(DirectionSource::Explicit(
        crate::testutil::light_dirs(&DirectionSource::Isocube { n: 3 })
            .iter()
            .map(|d| [d.x as f32, d.y as f32, d.z as f32])
            .collect(),
    ));
    write_iai(&iai_path, &scene, 5);
    let iai = IaiReader::open(&iai_path).unwrap();
    let basis = Basis::Pca { grid: PcaGrid::Isocube, n: 2, rank: 24 };
    let options = BuildOptions { basis: Some(basis), ..BuildOptions::default() };
    let lmap_path = dir.path().join("s.lmap");
    let report = build_lightmaps(&iai, &lmap_path, &options, &mut NoProgress).unwrap();
    assert!(report.resample.is_some());
    let lmap = LmapReader::open(&lmap_path).unwrap();
    let env = hdr_env(256, [0.1, 0.8, 0.5], 0.05);
    let lighting =
        Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap().project(0.2).unwrap();
    let relit = naive_relight(&lmap, &lighting.all_terms());
    let on = crate::brute::BruteGrid::like_lmap(&iai, lmap.header()).unwrap();
    let brute = crate::brute::brute_force_env_on(&iai, &env, 0.2, Sampling::Area, &on).unwrap();
    let e = rel_l2(&relit, &f64s(&brute));
    assert!(e <= 1e-5, "{e:e}");
}

#[test]
fn bad_pca_ranks_are_errors() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 2 }), 1);
    let iai = IaiReader::open(&iai_path).unwrap();
    for rank in [0, 25] {
        let basis = Basis::Pca { grid: PcaGrid::Isocube, n: 2, rank };
        let options = BuildOptions { basis: Some(basis), ..BuildOptions::default() };
        let path = dir.path().join("bad.lmap");
        let err = build_lightmaps(&iai, &path, &options, &mut NoProgress).unwrap_err();
        assert!(matches!(err, Error::Argument { .. }), "{err}");
        assert!(!path.exists());
    }
}

/// Builds clustered PCA lightmaps (`clusters` × `rank`) of a `width` × `height` unmasked scene on `grid`.
fn cpca_build(
    dir: &Path,
    grid: Grid,
    (width, height, channels): (u32, u32, Channels),
    clusters: usize,
    rank: u32,
    weighting: Weighting,
) -> Result<(LmapReader, IaiReader, BuildReport)> {
    let (iai_path, lmap_path) = (dir.join("c.iai"), dir.join(format!("c{clusters}x{rank}.lmap")));
    if !iai_path.exists() {
        let scene =
            Scene { width, height, channels, masked: false, ..Scene::new(grid.direction_source()) };
        write_iai(&iai_path, &scene, 17);
    }
    let iai = IaiReader::open(&iai_path).unwrap();
    let basis = LightingBasis::Pca { grid, rank, weighting }.basis().unwrap();
    let options = BuildOptions {
        basis: Some(basis),
        weighting,
        block_pixels: 4,
        pca: PcaOptions { clusters, ..PcaOptions::default() },
        ..BuildOptions::default()
    };
    let report = build_lightmaps(&iai, &lmap_path, &options, &mut NoProgress)?;
    Ok((LmapReader::open(&lmap_path).unwrap(), iai, report))
}

/// With K components per cluster at least the transport's rows, every cluster is reproduced exactly, so the
/// relight of every component is eq. 3 (on both grids and weightings, through the exact and the randomized
/// factorisation); the components are in order of falling σ, ‖λ_j‖ = σ_j, and each pixel is non-zero in at
/// most K of the C·K lightmaps (its cluster's).
#[test]
fn full_rank_clustered_pca_reproduces_eq3() {
    for kind in GridKind::ALL {
        for (n, channels, clusters, rank) in [(2, Channels::Mono, 2, 12), (4, Channels::Rgb, 4, 24)]
        {
            for weighting in [Weighting::Lighting, Weighting::Transport] {
                let dir = tempfile::tempdir().unwrap();
                let grid = Grid::new(kind, n).unwrap();
                let (lmap, iai, report) =
                    cpca_build(dir.path(), grid, (3, 2, channels), clusters, rank, weighting)
                        .unwrap();
                let what = format!("{grid} {weighting} {channels:?}");
                assert_eq!(report.lightmaps, clusters * rank as usize, "{what}");
                assert_eq!(lmap.header().metadata[CLUSTERS_KEY], clusters.to_string());
                let cpca = report.cpca.as_ref().unwrap();
                assert_eq!(cpca.pixels.iter().sum::<usize>(), 6, "{what}");
                let sigma = &report.pca.as_ref().unwrap().singular_values;
                assert!(sigma.windows(2).all(|w| w[0] >= w[1]), "{what}: {sigma:?}");
                for (j, r) in lmap.coefficients().iter().enumerate() {
                    let norm = r.l2.iter().map(|&x| x as f64 * x as f64).sum::<f64>().sqrt();
                    assert!((norm - sigma[j]).abs() <= 1e-4 * sigma[0], "{what}: ‖λ_{j}‖ {norm}");
                }
                let c = channels.count();
                let mut values = vec![0.0; 6 * c];
                let mut nonzero = [0usize; 6];
                for j in 0..lmap.lightmap_count() {
                    lmap.block(j, 0).decode_into(&mut values[..4 * c]);
                    lmap.block(j, 1).decode_into(&mut values[4 * c..]);
                    for (p, px) in values.chunks_exact(c).enumerate() {
                        nonzero[p] += px.iter().any(|&v| v != 0.0) as usize;
                    }
                }
                assert!(nonzero.iter().all(|&z| z <= rank as usize), "{what}: {nonzero:?}");
                let e = pca_error(&lmap, &iai, 0.3);
                assert!(e <= 1e-5, "{what}: relative L2 {e:e}");
            }
        }
    }
}

/// One cluster is plain PCA, byte for byte; more are byte-identical for any thread count.
#[test]
fn clustered_pca_of_one_cluster_is_pca_and_any_is_deterministic() {
    let (dir, iai_path) = scratch("s.iai");
    write_iai(&iai_path, &Scene::new(DirectionSource::Isocube { n: 4 }), 32);
    let iai = IaiReader::open(&iai_path).unwrap();
    let basis = Basis::Pca { grid: PcaGrid::Isocube, n: 4, rank: 6 };
    let build = |clusters: usize, threads: usize, name: &str| {
        let options = BuildOptions {
            basis: Some(basis),
            block_pixels: 5,
            pca: PcaOptions { clusters, ..PcaOptions::default() },
            ..BuildOptions::default()
        };
        let path = dir.path().join(name);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let report =
            pool.install(|| build_lightmaps(&iai, &path, &options, &mut NoProgress)).unwrap();
        (std::fs::read(&path).unwrap(), report)
    };
    let (plain, _) = build(1, 2, "plain.lmap");
    let pca = {
        let options =
            BuildOptions { basis: Some(basis), block_pixels: 5, ..BuildOptions::default() };
        let path = dir.path().join("pca.lmap");
        build_lightmaps(&iai, &path, &options, &mut NoProgress).unwrap();
        std::fs::read(&path).unwrap()
    };
    assert!(plain == pca, "clusters = 1 is not plain PCA");
    let files: Vec<(Vec<u8>, BuildReport)> =
        [1, 2, 3].iter().map(|&t| build(3, t, &format!("c{t}.lmap"))).collect();
    let report = &files[0].1;
    assert_eq!(report.basis, Basis::Pca { grid: PcaGrid::Isocube, n: 4, rank: 18 });
    assert!(files.iter().all(|f| f.0 == files[0].0), "the file depends on the thread count");
    let objective = &report.cpca.as_ref().unwrap().objective;
    assert!(objective.last() <= objective.first(), "{objective:?}");
}

#[test]
fn bad_clustered_pca_arguments_are_errors_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let grid = Grid::isocube(2).unwrap();
    // 0 clusters, more clusters than the 6 pixels, more components than the 24 texels, 0 components.
    for (clusters, rank) in [(0, 4), (7, 1), (3, 9), (2, 0)] {
        let err = cpca_build(
            dir.path(),
            grid,
            (3, 2, Channels::Rgb),
            clusters,
            rank,
            Weighting::Lighting,
        )
        .err()
        .unwrap_or_else(|| panic!("{clusters} × {rank} built"));
        assert!(matches!(err, Error::Argument { .. }), "{err}");
        assert!(!dir.path().join(format!("c{clusters}x{rank}.lmap")).exists());
    }
}

#[test]
fn colour_frame_lightmaps_stay_within_their_budget_and_relight_like_f16() {
    let (dir, iai_path) = scratch("s.iai");
    let scene = Scene { width: 24, height: 12, ..Scene::new(DirectionSource::Isocube { n: 4 }) };
    write_iai(&iai_path, &scene, 37);
    let iai = IaiReader::open(&iai_path).unwrap();
    let env = hdr_env(256, [0.3, -0.3, 0.9], 0.05);
    let brute = f64s(&brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap());
    let exact_path = dir.path().join("f32.lmap");
    let exact = BuildOptions {
        write: LmapWriteOptions { codec: Codec::F32, ..LmapWriteOptions::default() },
        block_pixels: 64,
        ..BuildOptions::default()
    };
    build_lightmaps(&iai, &exact_path, &exact, &mut NoProgress).unwrap();
    let path = dir.path().join("frame.lmap");
    let options = BuildOptions { colour_frame: Some(FRAME_GAMMA), ..exact.clone() };
    let mut progress = CountingProgress::default();
    let report = build_lightmaps(&iai, &path, &options, &mut progress).unwrap();
    let p = 2 * report.covered_pixels as u64;
    assert_eq!((progress.total, progress.done), (p, p), "two passes");
    assert!(
        report.summary.blocks_by_encoding[BlockEncoding::FramePlanes as usize] > 0,
        "{report:?}"
    );
    let (f32s, lmap) = (LmapReader::open(&exact_path).unwrap(), LmapReader::open(&path).unwrap());
    assert_eq!(lmap.header().colour_frames.len(), lmap.covered_pixels());
    // Per lightmap: L2 error ≤ √(1 + γ) × its own f16 rounding error.
    let n = lmap.covered_pixels() * 3;
    let (mut a, mut b) = (vec![0f32; n], vec![0f32; n]);
    for k in 0..lmap.lightmap_count() {
        f32s.read_lightmap_into(k, &mut a).unwrap();
        lmap.read_lightmap_into(k, &mut b).unwrap();
        let err: f64 = a.iter().zip(&b).map(|(&x, &y)| (x as f64 - y as f64).powi(2)).sum();
        let f16: f64 =
            a.iter().map(|&x| (half::f16::from_f32(x).to_f32() as f64 - x as f64).powi(2)).sum();
        assert!(
            err <= (1.0 + FRAME_GAMMA) * f16 * (1.0 + 1e-9) + 1e-300,
            "k {k}: {err:e} vs {f16:e}"
        );
    }
    // All terms: as close to eq. 3 as f16 lightmaps are (2e-3 above), and the renderer sums what decodes.
    let lighting =
        Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap().project(0.0).unwrap();
    let naive = naive_relight(&lmap, &lighting.all_terms());
    assert!(rel_l2(&naive, &brute) < 2e-3, "{}", rel_l2(&naive, &brute));
    let renderer = crate::render::Renderer::new(&lmap);
    let mut out = vec![0f32; renderer.output_len()];
    renderer.render_into(&lighting.all_terms(), &mut out).unwrap();
    assert!(rel_l2(&f64s(&out), &naive) < 1e-5, "{}", rel_l2(&f64s(&out), &naive));
    // Grey files and shards are refused, and nothing is written.
    let grey_path = dir.path().join("grey.iai");
    write_iai(&grey_path, &Scene { channels: Channels::Mono, ..scene }, 3);
    let grey = IaiReader::open(&grey_path).unwrap();
    let bad = dir.path().join("bad.lmap");
    assert!(build_lightmaps(&grey, &bad, &options, &mut NoProgress).is_err());
    assert!(build_shard(&iai, &bad, &options, Shard::new(0, 2).unwrap(), &mut NoProgress).is_err());
    assert!(!bad.exists());
}
