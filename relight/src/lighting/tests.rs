//! Tests of lighting projection and reconstruction: Parseval, exact reconstruction, eq. 15, SH projection.

use std::f64::consts::PI;

use iai_io::{Channels, EnvLayout, Orientation, PcaGrid};

use super::*;
use crate::dense::DenseSet;
use crate::grid::GridKind;
use crate::metrics::{lighting_error, lighting_error_dense};
use crate::select::{Priority, Selector, TermOrder};
use crate::testutil::hdr_env;

fn haar_bases(n: u32) -> Vec<LightingBasis> {
    let mut v = Vec::new();
    for kind in GridKind::ALL {
        for weighting in [Weighting::Lighting, Weighting::Transport] {
            v.push(LightingBasis::Haar { grid: Grid::new(kind, n).unwrap(), weighting });
        }
    }
    v
}

fn sky() -> EnvMap {
    hdr_env(256, [0.4, -0.3, 0.8], 0.05)
}

#[test]
fn parseval_holds_for_the_lighting_transform() {
    let env = sky();
    for basis in haar_bases(8) {
        let p = Projector::new(&basis, &env, Sampling::Area).unwrap();
        let lighting = p.project(0.7).unwrap();
        let omega = p.transform().solid_angles();
        let weigh = matches!(basis, LightingBasis::Haar { weighting: Weighting::Lighting, .. });
        for c in 0..3 {
            let texels: f64 = lighting
                .radiance()
                .iter()
                .zip(omega)
                .map(|(l, w)| (if weigh { l[c] * w } else { l[c] }).powi(2))
                .sum();
            let coeffs: f64 = lighting.coefficients().iter().map(|m| (m[c] as f64).powi(2)).sum();
            assert!(
                (coeffs / texels - 1.0).abs() < 1e-6,
                "{basis:?} channel {c}: {coeffs} vs {texels}"
            );
        }
    }
}

#[test]
fn all_terms_reconstruct_the_samples() {
    let env = sky();
    for basis in haar_bases(8) {
        let p = Projector::new(&basis, &env, Sampling::Area).unwrap();
        let lighting = p.project(-1.0).unwrap();
        let mut back = vec![[0.0; 3]; lighting.radiance().len()];
        p.transform().reconstruct(&lighting.all_terms(), &mut back).unwrap();
        let max = lighting.radiance().iter().flat_map(|l| *l).fold(0.0, f64::max);
        assert!(max > 1e5, "the sun is in the map");
        for (a, b) in back.iter().zip(lighting.radiance()) {
            for c in 0..3 {
                // μ is stored in f32: the error is f32 rounding of the largest coefficients.
                assert!((a[c] - b[c]).abs() < 1e-6 * max, "{basis:?}: {a:?} vs {b:?}");
            }
        }
        assert!(lighting_error(p.transform(), &lighting, &lighting.all_terms()).unwrap() < 1e-12);
    }
}

/// Eq. 15 on the grid's samples for the nested selections of the area scheme, M′ = 1..=M.
fn nested_errors(basis: &LightingBasis, env: &EnvMap) -> Vec<f64> {
    let p = Projector::new(basis, env, Sampling::Area).unwrap();
    let lighting = p.project(0.2).unwrap();
    let mut sel = Selector::new(Priority::Area, p.transform().areas())
        .unwrap()
        .with_order(TermOrder::Priority);
    let all = sel.select(lighting.coefficients(), usize::MAX).unwrap();
    (1..=all.len()).map(|m| lighting_error(p.transform(), &lighting, &all[..m]).unwrap()).collect()
}

#[test]
fn eq15_is_zero_with_all_terms_and_monotone_where_parseval_applies() {
    let env = hdr_env(128, [0.1, 0.7, 0.3], 0.1);
    for basis in haar_bases(4) {
        let e = nested_errors(&basis, &env);
        assert!(*e.last().unwrap() < 1e-12, "{basis:?}: {}", e.last().unwrap());
        assert!(e[0] > 1e-3, "{basis:?}: one term is not enough");
        let orthogonal = match basis {
            LightingBasis::Haar { grid, weighting } => {
                grid.kind() == GridKind::Isocube || weighting == Weighting::Transport
            }
            _ => unreachable!(),
        };
        if orthogonal {
            // The residual of radiance is H⁻¹ of the dropped coefficients (over a constant ΔΩ on the isocube):
            // by Parseval it can only shrink as terms are added.
            for (m, w) in e.windows(2).enumerate() {
                assert!(
                    w[1] <= w[0] * (1.0 + 1e-9) + 1e-15,
                    "{basis:?}: M′ {} → {}: {} > {}",
                    m + 1,
                    m + 2,
                    w[1],
                    w[0]
                );
            }
        } else {
            // Cube map with ΔΩ on the lighting: radiance residual = H⁻¹(dropped)/ΔΩ, not orthogonal; still falls.
            let m = e.len();
            assert!(e[m / 2] < e[m / 16], "{basis:?}: {} vs {}", e[m / 2], e[m / 16]);
        }
    }
}

#[test]
fn dense_error_is_the_discretisation_floor_and_falls_with_n() {
    let env = iai_io::EnvMap::from_fn(EnvLayout::LatLong, 512, 256, Orientation::IDENTITY, |d| {
        let v = 1.0 + 0.8 * d[0] + 0.5 * (3.0 * d[1]).sin() * d[2];
        [v as f32; 3]
    })
    .unwrap();
    let dense = DenseSet::fibonacci(20_000).unwrap();
    let mut reference = vec![[0.0; 3]; dense.len()];
    dense.sample_env(&env, 0.4, &mut reference).unwrap();
    for kind in GridKind::ALL {
        let mut last = f64::INFINITY;
        for n in [4, 8, 16] {
            let basis = LightingBasis::Haar {
                grid: Grid::new(kind, n).unwrap(),
                weighting: Weighting::Lighting,
            };
            let p = Projector::new(&basis, &env, Sampling::Area).unwrap();
            let lighting = p.project(0.4).unwrap();
            let dense = dense.clone().with_grid(&basis.grid());
            let e = lighting_error_dense(p.transform(), &lighting.all_terms(), &dense, &reference)
                .unwrap();
            assert!(e > 0.0 && e < last / 2.0, "{kind} N {n}: {e} after {last}");
            last = e;
        }
    }
}

#[test]
fn sh_projection_of_simple_lighting() {
    let grid = Grid::isocube(16).unwrap();
    let basis = LightingBasis::Sh { order: 4, quadrature: grid };
    let constant =
        iai_io::EnvMap::from_fn(EnvLayout::LatLong, 256, 128, Orientation::IDENTITY, |_| [2.0; 3])
            .unwrap();
    let p = Projector::new(&basis, &constant, Sampling::Area).unwrap();
    let l = p.project(0.0).unwrap();
    let mu0 = l.coefficients()[0][0] as f64;
    assert!((mu0 - 2.0 * (4.0 * PI).sqrt()).abs() < 1e-5 * mu0);
    for mu in &l.coefficients()[1..] {
        assert!((mu[0] as f64).abs() < 3e-3 * mu0, "{mu:?}");
    }
    // A degree-2 sky is reproduced by order 4 up to the grid quadrature's error.
    let smooth =
        iai_io::EnvMap::from_fn(EnvLayout::LatLong, 512, 256, Orientation::IDENTITY, |d| {
            [(1.5 + d[2] + 0.5 * d[0] * d[1]) as f32; 3]
        })
        .unwrap();
    let p = Projector::new(&basis, &smooth, Sampling::Area).unwrap();
    let l = p.project(0.3).unwrap();
    let dense = DenseSet::fibonacci(5000).unwrap();
    let mut reference = vec![[0.0; 3]; dense.len()];
    dense.sample_env(&smooth, 0.3, &mut reference).unwrap();
    let e = lighting_error_dense(p.transform(), &l.all_terms(), &dense, &reference).unwrap();
    assert!(e < 1e-5, "SH dense error {e}");
    let e = lighting_error(p.transform(), &l, &l.all_terms()).unwrap();
    assert!(e < 1e-4, "SH grid error {e}");
}

#[test]
fn bases_come_from_lmap_headers() {
    let mut h = LmapHeader::new(Basis::CubeHaar { n: 4 }, 2, 2, Channels::Rgb, 16, vec![1.0; 96]);
    assert_eq!(
        LightingBasis::from_lmap(&h).unwrap(),
        LightingBasis::Haar { grid: Grid::cubemap(4).unwrap(), weighting: Weighting::Lighting }
    );
    h.metadata.insert("weighting".into(), "transport".into());
    assert_eq!(
        LightingBasis::from_lmap(&h).unwrap(),
        LightingBasis::Haar { grid: Grid::cubemap(4).unwrap(), weighting: Weighting::Transport }
    );
    h.metadata.insert("weighting".into(), "sideways".into());
    assert!(LightingBasis::from_lmap(&h).is_err());
    let mut h = LmapHeader::new(Basis::Sh { order: 3 }, 2, 2, Channels::Rgb, 16, vec![1.0; 16]);
    h.metadata.insert(QUADRATURE_KEY.into(), "cubemap:8".into());
    let b = LightingBasis::from_lmap(&h).unwrap();
    assert_eq!(b, LightingBasis::Sh { order: 3, quadrature: Grid::cubemap(8).unwrap() });
    assert_eq!(b.coefficient_count(), 16);
    assert_eq!(b.basis().unwrap(), Basis::Sh { order: 3 });
}

/// A PCA header with light vectors that are an orthonormal rotation of the texel basis: the transform reads
/// them, μ_k = Σᵢ v_k[i] Lᵢ wᵢ, and all K = M terms reconstruct the sampled radiance; the transform cannot be
/// made without the vectors.
#[test]
fn pca_transforms_come_from_lmap_headers_and_reconstruct_with_every_term() {
    let grid = Grid::cubemap(1).unwrap();
    let basis = Basis::Pca { grid: PcaGrid::Cubemap, n: 1, rank: 6 };
    let mut h = LmapHeader::new(basis, 2, 2, Channels::Rgb, 16, vec![4.0 * PI as f32; 6]);
    // Pairs of texels (2j, 2j + 1) rotated by 45°.
    let r = std::f32::consts::FRAC_1_SQRT_2;
    h.light_vectors = vec![0.0; 36];
    for j in 0..3 {
        let (a, b) = (2 * j, 2 * j + 1);
        h.light_vectors[a * 6 + a] = r;
        h.light_vectors[a * 6 + b] = r;
        h.light_vectors[b * 6 + a] = r;
        h.light_vectors[b * 6 + b] = -r;
    }
    let env = hdr_env(128, [0.3, 0.4, 0.8], 0.1);
    for weighting in [Weighting::Lighting, Weighting::Transport] {
        h.metadata.insert("weighting".into(), weighting.as_str().into());
        let b = LightingBasis::from_lmap(&h).unwrap();
        assert_eq!(b, LightingBasis::Pca { grid, rank: 6, weighting });
        assert_eq!((b.basis().unwrap(), b.grid(), b.coefficient_count()), (basis, grid, 6));
        assert!(matches!(LightingTransform::new(&b), Err(Error::Argument { .. })));
        let p = Projector::for_lmap(&h, &env, Sampling::Area).unwrap();
        assert_eq!(p.transform().areas(), &[4.0 * PI; 6]);
        let l = p.project(0.4).unwrap();
        let w =
            |i: usize| if weighting == Weighting::Lighting { grid.solid_angles()[i] } else { 1.0 };
        let l0 = l.radiance();
        let mu0 = r as f64 * (l0[0][0] * w(0) + l0[1][0] * w(1));
        assert!((l.coefficients()[0][0] as f64 - mu0).abs() <= 1e-6 * mu0.abs());
        let mut back = vec![[0.0; 3]; 6];
        p.transform().reconstruct(&l.all_terms(), &mut back).unwrap();
        // μ is stored as f32: the sun's share of each μ_k rounds at 2⁻²⁴ of the brightest texel.
        let peak = l.radiance().iter().flatten().fold(0.0f64, |a, &b| a.max(b.abs()));
        for (a, b) in back.iter().zip(l.radiance()) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-6 * peak, "{a:?} {b:?}");
            }
        }
    }
    // The first K' components: the same first K' coefficients, at K' dot products.
    let full = Projector::for_lmap(&h, &env, Sampling::Area).unwrap();
    let cut = full.transform().truncated(4).unwrap();
    assert_eq!((cut.len(), cut.basis().coefficient_count()), (4, 4));
    let cut = Projector::from_transform(cut, &env, Sampling::Area).unwrap();
    let (a, b) = (full.project(0.7).unwrap(), cut.project(0.7).unwrap());
    assert_eq!(&a.coefficients()[..4], b.coefficients());
    for rank in [0, 7] {
        assert!(matches!(full.transform().truncated(rank), Err(Error::Argument { .. })));
    }
    let haar = LightingBasis::Haar { grid, weighting: Weighting::Lighting };
    assert!(LightingTransform::new(&haar).unwrap().truncated(1).is_err());
    h.light_vectors.pop();
    assert!(LightingTransform::for_lmap(&h).is_err());
}

#[test]
fn mismatches_and_overflow_are_errors() {
    let env = iai_io::EnvMap::from_fn(EnvLayout::LatLong, 32, 16, Orientation::IDENTITY, |_| {
        [f32::MAX; 3]
    })
    .unwrap();
    let a =
        LightingBasis::Haar { grid: Grid::isocube(4).unwrap(), weighting: Weighting::Transport };
    let b =
        LightingBasis::Haar { grid: Grid::cubemap(4).unwrap(), weighting: Weighting::Transport };
    let pa = Projector::new(&a, &env, Sampling::Point).unwrap();
    let pb = Projector::new(&b, &env, Sampling::Point).unwrap();
    let mut lb = pb.new_lighting();
    assert!(matches!(pa.project_into(0.0, &mut lb), Err(Error::Mismatch { .. })));
    // Face sums of f32::MAX overflow f32 coefficients (they are computed in f64).
    assert!(matches!(pa.project(0.0), Err(Error::NonFinite { .. })));
    let t = pa.transform();
    let mut out = vec![[0.0; 3]; 96];
    let bad = [Term { k: 96, weight: [1.0; 3] }];
    assert!(t.reconstruct(&bad, &mut out).is_err());
    // NaN radiance (e.g. from analytic lighting) is an error naming the texel, not a NaN coefficient.
    let mut radiance = vec![[1.0; 3]; 96];
    radiance[17][2] = f64::NAN;
    let mut l = pa.new_lighting();
    match t.forward(&radiance, &mut l) {
        Err(Error::NonFinite { what, .. }) => {
            assert!(what.contains("texel 17 channel 2"), "{what}")
        }
        other => panic!("{other:?}"),
    }
    // Environment maps cannot hold NaN: iai-io rejects them when the map is made.
    let mut px = vec![1.0f32; 32 * 16 * 3];
    px[100] = f32::NAN;
    assert!(
        iai_io::EnvMap::from_pixels(EnvLayout::LatLong, 32, 16, px, Orientation::IDENTITY).is_err()
    );
}

/// PCA names an `.lmap` basis on the isocube and the cube map only: on the octahedral square and HEALPix,
/// `LightingBasis::basis` is an `Unsupported` error, not a panic.
#[test]
fn pca_bases_on_grids_without_an_lmap_kind_are_errors() {
    let weighting = Weighting::Transport;
    let on = |grid| LightingBasis::Pca { grid, rank: 4, weighting }.basis();
    let expected = Basis::Pca { grid: PcaGrid::Cubemap, n: 2, rank: 4 };
    assert_eq!(on(Grid::cubemap(2).unwrap()).unwrap(), expected);
    for grid in [Grid::octahedral(4).unwrap(), Grid::healpix(2).unwrap()] {
        let err = on(grid).unwrap_err();
        assert!(matches!(err, Error::Unsupported { .. }), "{grid}: {err}");
        assert!(err.to_string().contains(&grid.to_string()), "{err}");
    }
}
