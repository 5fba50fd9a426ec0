//! The batch kernels: every kernel this CPU can run ([`Kernel::portable`], and [`Kernel::avx2_fma`] where the CPU has
//! AVX2 and FMA) against the single lookups, to the bit, on random, adversarial and degenerate input.
use crate::{Error, Isocube, Kernel};
use glam::{DVec3, Vec3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};

/// The kernels to test: portable, and AVX2 + FMA where available.
fn kernels() -> Vec<Kernel> {
    std::iter::once(Kernel::portable()).chain(Kernel::avx2_fma()).collect()
}

/// The bits of a direction, so that −0 and +0 differ.
fn bits(d: DVec3) -> [u64; 3] {
    d.to_array().map(f64::to_bits)
}

/// Checks every kernel's forward batches against the single lookups on `dirs`.
#[track_caller]
fn check_forward(cube: &Isocube, dirs: &[DVec3]) {
    let dirs32: Vec<Vec3> = dirs.iter().map(|d| d.as_vec3()).collect();
    for kernel in kernels() {
        let (mut out, mut out64) = (vec![u32::MAX; dirs.len()], vec![u32::MAX; dirs.len()]);
        cube.texels_with(kernel, &dirs32, &mut out).unwrap();
        cube.texels_f64_with(kernel, dirs, &mut out64).unwrap();
        for k in 0..dirs.len() {
            let (want32, want64) = (cube.texel_index_f32(dirs32[k]), cube.texel_index(dirs[k]));
            assert_eq!(
                out[k] as usize,
                want32,
                "{}: f32 {} (n = {})",
                kernel.name(),
                dirs32[k],
                cube.n()
            );
            assert_eq!(
                out64[k] as usize,
                want64,
                "{}: f64 {} (n = {})",
                kernel.name(),
                dirs[k],
                cube.n()
            );
        }
    }
}

/// Checks every kernel's batch inverse against `texel_center(texel_at(k))` on `indices`, to the bit.
#[track_caller]
fn check_inverse(cube: &Isocube, indices: &[u32]) {
    for kernel in kernels() {
        let mut out = vec![DVec3::NAN; indices.len()];
        cube.texel_centers_with(kernel, indices, &mut out).unwrap();
        for (&k, &got) in indices.iter().zip(&out) {
            let want = cube.texel_center(cube.texel_at(k as usize));
            assert_eq!(
                bits(got),
                bits(want),
                "{}: texel {k} (n = {}): {got} vs {want}",
                kernel.name(),
                cube.n()
            );
        }
    }
}

#[test]
fn the_wide_kernel_is_chosen_exactly_where_the_cpu_has_it() {
    #[cfg(target_arch = "x86_64")]
    let wide = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    let wide = false;
    assert_eq!(Kernel::avx2_fma().is_some(), wide);
    assert_eq!(Kernel::best(), Kernel::avx2_fma().unwrap_or(Kernel::portable()));
    assert_eq!(Kernel::default(), Kernel::best());
    assert_eq!(Kernel::portable().name(), "portable");
    assert_eq!(Kernel::avx2_fma().map(Kernel::name), wide.then_some("avx2+fma"));
    eprintln!(
        "batch kernels tested here: {:?}",
        kernels().iter().map(|k| k.name()).collect::<Vec<_>>()
    );
}

#[test]
fn forward_kernels_agree_with_the_single_lookups_on_random_directions_of_any_length() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x51d);
    // Lengths 2^−540..2^540: inside and outside the fast paths' ranges (|d| within 2^±498 in f64, 2^±49 in f32),
    // and f32 conversions that underflow to zero or overflow to infinity.
    let dirs: Vec<DVec3> = (0..100_003)
        .map(|_| {
            let d = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let e = if rng.random_range(0..4) == 0 {
                rng.random_range(-540..540)
            } else {
                rng.random_range(-60..60)
            };
            d * 2f64.powi(e)
        })
        .collect();
    for n in [1, 3, 32, 1000, Isocube::MAX_N] {
        check_forward(&Isocube::new(n).unwrap(), &dirs);
    }
}

#[test]
fn forward_kernels_agree_on_texel_edges_seams_and_degenerate_directions() {
    let cube = Isocube::new(32).unwrap();
    // Directions on and within an ulp of every texel edge of one row and column of each face, the seams, the zone
    // circles and the poles, where any difference of rounding between the kernels would change the texel.
    let mut dirs = Vec::new();
    for face in 0..6u8 {
        for k in 0..=64 {
            let c = f64::from(k) / 64.0;
            for uv in [glam::DVec2::new(c, 0.37), glam::DVec2::new(0.61, c)] {
                let d = cube.dir(face, uv);
                dirs.push(d);
                for step in [f64::next_down, f64::next_up] {
                    dirs.push(DVec3::from_array(d.to_array().map(step)));
                }
            }
        }
    }
    dirs.extend([
        DVec3::ZERO,
        DVec3::NAN,
        DVec3::new(1.0, f64::NAN, 0.0),
        DVec3::new(f64::INFINITY, 0.0, 1.0),
        DVec3::new(f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY),
        DVec3::new(0.0, 0.0, -1e-310),
        DVec3::new(f64::MAX, -f64::MAX, 1.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(-1.0, 1.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(3.0f64.sqrt(), 2.0f64.sqrt(), 2.0),
    ]);
    check_forward(&cube, &dirs);
    check_forward(&Isocube::new(7).unwrap(), &dirs);
}

#[test]
fn inverse_kernels_agree_with_texel_center_to_the_bit() {
    // Every texel for small N (odd, even, powers of two and not), and for large N the first and last texels of
    // every face and row boundary near the split points plus random ones.
    for n in (1..=40).chain([64, 100, 255]) {
        let cube = Isocube::new(n).unwrap();
        let all: Vec<u32> = (0..cube.len() as u32).collect();
        check_inverse(&cube, &all);
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0xce11);
    for n in [1000, 4097, Isocube::MAX_N] {
        let cube = Isocube::new(n).unwrap();
        let (len, n2) = (cube.len() as u32, n * n);
        let mut indices: Vec<u32> = (0..100_000).map(|_| rng.random_range(0..len)).collect();
        for f in 0..6 {
            for k in [f * n2, f * n2 + n - 1, f * n2 + n, (f + 1) * n2 - n, (f + 1) * n2 - 1] {
                indices.push(k);
            }
        }
        check_inverse(&cube, &indices);
    }
}

#[test]
fn batch_errors_leave_out_untouched() {
    let cube = Isocube::new(3).unwrap();
    for kernel in kernels() {
        let mut out = [DVec3::ONE; 2];
        let e = cube.texel_centers_with(kernel, &[0], &mut out);
        assert_eq!(e, Err(Error::LengthMismatch { dirs: 1, out: 2 }));
        let e = cube.texel_centers_with(kernel, &[53, 54], &mut out);
        assert_eq!(e, Err(Error::Index { index: 54, len: 54 }));
        assert_eq!(e.unwrap_err().to_string(), "texel index 54 is out of range 0..54");
        assert_eq!(
            cube.texel_centers_with(kernel, &[7, u32::MAX], &mut out),
            Err(Error::Index { index: u32::MAX, len: 54 })
        );
        assert_eq!(out, [DVec3::ONE; 2]);
        assert_eq!(cube.texel_centers_with(kernel, &[], &mut []), Ok(()));
        let mut idx = [9u32; 2];
        assert_eq!(
            cube.texels_with(kernel, &[Vec3::X], &mut idx),
            Err(Error::LengthMismatch { dirs: 1, out: 2 })
        );
        assert_eq!(
            cube.texels_f64_with(kernel, &[DVec3::X; 3], &mut idx),
            Err(Error::LengthMismatch { dirs: 3, out: 2 })
        );
        assert_eq!(idx, [9, 9]);
    }
}

/// Directions, mostly ordinary, sometimes degenerate or extreme.
fn direction() -> impl Strategy<Value = DVec3> {
    prop_oneof![
        8 => (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -40i32..40)
            .prop_map(|(x, y, z, e)| DVec3::new(x, y, z) * 2f64.powi(e)),
        1 => prop::sample::select(vec![
            DVec3::ZERO, DVec3::NAN, DVec3::INFINITY, DVec3::NEG_Z, DVec3::new(1e-200, 0.0, 0.0), DVec3::splat(1e200),
        ]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2_000))]

    #[test]
    fn kernels_agree_on_any_batch(n in 1u32..=2048, dirs in prop::collection::vec(direction(), 0..40)) {
        let cube = Isocube::new(n).unwrap();
        check_forward(&cube, &dirs);
        let indices: Vec<u32> = dirs.iter().map(|&d| cube.texel_index(d) as u32).collect();
        check_inverse(&cube, &indices);
    }
}
