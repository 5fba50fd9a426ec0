//! Tests of the wavelet basis: support areas, the matrix form, layout queries.

use std::f64::consts::PI;

use haar2d::Kind;
use proptest::prelude::*;

use super::*;
use crate::grid::GridKind;

fn bases() -> Vec<WaveletBasis> {
    let mut v = Vec::new();
    for kind in GridKind::EVERY {
        for n in [1, 2, 4, 8, 16, 32] {
            v.push(WaveletBasis::new(Grid::new(kind, n).unwrap()).unwrap());
        }
    }
    v
}

#[test]
fn finest_level_supports_tile_the_sphere_and_scaling_area_is_face_area() {
    for b in bases() {
        let n = b.n();
        let levels = n.trailing_zeros();
        // Every level's supports tile the faces: each level's areas add up to 4π.
        for level in 0..levels {
            let total: f64 =
                (0..b.len()).filter(|&k| b.level(k) == Some(level)).map(|k| b.area(k)).sum();
            // Three detail kinds share each support.
            assert!(
                (total / 3.0 - 4.0 * PI).abs() < 1e-11,
                "{:?} level {level}: {total}",
                b.grid()
            );
        }
        let faces = b.grid().face_count();
        for face in 0..faces {
            let k = face * n * n;
            assert_eq!(b.level(k), None);
            let face_area: f64 = b.solid_angles()[k..k + n * n].iter().sum();
            assert!((b.area(k) - face_area).abs() < 1e-13, "{:?}", b.grid());
            let want = 4.0 * PI / faces as f64;
            assert!((b.area(k) - want).abs() < 1e-12, "{:?}: {}", b.grid(), b.area(k));
        }
    }
}

#[test]
fn areas_equal_naive_support_sums() {
    for b in bases() {
        for k in 0..b.len() {
            let naive: f64 = b.support_texels(k).map(|t| b.solid_angles()[t]).sum();
            assert!((b.area(k) - naive).abs() <= 1e-13 * naive, "{:?} k {k}", b.grid());
        }
    }
}

#[test]
fn equal_area_grids_have_areas_that_depend_only_on_level() {
    for grid in [Grid::isocube(8).unwrap(), Grid::octahedral(8).unwrap(), Grid::healpix(8).unwrap()]
    {
        let b = WaveletBasis::new(grid).unwrap();
        let texel = 4.0 * PI / b.len() as f64;
        for k in 0..b.len() {
            let side = b.support(k).size as f64;
            assert!((b.area(k) - texel * side * side).abs() < 1e-14, "{grid} k {k}");
        }
    }
    let octa = WaveletBasis::from_basis(Basis::OctaHaar { n: 4 }).unwrap();
    assert_eq!((octa.len(), octa.basis(), octa.face(15)), (16, Basis::OctaHaar { n: 4 }, 0));
    let hpx = WaveletBasis::from_basis(Basis::HealpixHaar { nside: 4 }).unwrap();
    assert_eq!((hpx.len(), hpx.basis(), hpx.face(191)), (192, Basis::HealpixHaar { nside: 4 }, 11));
}

#[test]
fn cubemap_face_centre_and_corner_details_differ_in_area() {
    let b = WaveletBasis::new(Grid::cubemap(32).unwrap()).unwrap();
    // Finest-level details (2×2 supports) at the corner and at the centre of face 0.
    let corner = 16 * 32 + 16; // coefficient (16, 16): support (0, 0) side 2
    let centre = (16 + 8) * 32 + 16 + 8; // coefficient (24, 24): support (16, 16)
    assert_eq!((b.level(corner), b.kind(corner)), (Some(4), Kind::DetailXY));
    let ratio = b.area(centre) / b.area(corner);
    assert!(ratio > 4.5 && ratio < 5.2, "centre/corner area ratio {ratio}");
}

#[test]
fn layout_queries_follow_the_index() {
    let b = WaveletBasis::new(Grid::isocube(4).unwrap()).unwrap();
    let k = 3 * 16 + 2 * 4 + 1; // face 3, row 2, column 1
    assert_eq!(b.face(k), 3);
    assert_eq!(b.support(k), haar2d::Support { x: 2, y: 0, size: 2 });
    assert_eq!(b.level(k), Some(1));
    assert_eq!(b.kind(k), Kind::DetailY);
    assert_eq!(b.basis(), Basis::IsoHaar { n: 4 });
    assert!(WaveletBasis::new(Grid::isocube(3).unwrap()).is_err());
    assert!(WaveletBasis::from_basis(Basis::Sh { order: 2 }).is_err());
}

#[test]
fn matrix_form_is_orthonormal() {
    for kind in GridKind::EVERY {
        let b = WaveletBasis::new(Grid::new(kind, 4).unwrap()).unwrap();
        let m = b.len();
        for k in 0..m {
            for l in 0..m {
                let dot: f64 = (0..m).map(|t| b.value(k, t) * b.value(l, t)).sum();
                let want = if k == l { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-12, "{kind} <{k}, {l}> = {dot}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// The fast transform equals the matrix form μₖ = Σₜ ψₖ(t) f(t), and the inverse undoes it.
    #[test]
    fn forward_matches_matrix_form(values in prop::collection::vec(-1e3f64..1e3, 6 * 64), cube in any::<bool>()) {
        let grid = if cube { Grid::cubemap(8).unwrap() } else { Grid::isocube(8).unwrap() };
        let b = WaveletBasis::new(grid).unwrap();
        let mut fast = values.clone();
        b.forward(&mut fast);
        for k in (0..b.len()).step_by(7) {
            let naive: f64 = b.support_texels(k).map(|t| b.value(k, t) * values[t]).sum();
            prop_assert!((fast[k] - naive).abs() < 1e-9, "k {}: {} vs {}", k, fast[k], naive);
        }
        b.inverse(&mut fast);
        for (a, v) in fast.iter().zip(&values) {
            prop_assert!((a - v).abs() < 1e-9);
        }
    }
}
