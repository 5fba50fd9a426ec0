//! Tests of coefficient selection against a full-sort oracle.

use proptest::prelude::*;

use super::*;

/// A coefficient record with the fields selection reads.
fn record(area: f32, l2: [f32; 3], zero: bool) -> CoefficientRecord {
    CoefficientRecord {
        support_solid_angle: area,
        quant_scale: 0.0,
        l2,
        max_abs: 0.0,
        max_abs_error: 0.0,
        l2_error: 0.0,
        nnz: 0,
        stored_bytes: 0,
        nonzero_blocks: 0,
        flags: zero as u32,
        reserved: [0; 2],
    }
}

/// The oracle: every priority computed, sorted fully by (priority descending, k ascending), zeros dropped.
fn oracle(mu: &[[f32; 3]], scale: &[[f64; 3]], count: usize) -> Vec<u32> {
    let mut all: Vec<(f64, u32)> = mu
        .iter()
        .zip(scale)
        .enumerate()
        .map(|(k, (m, s))| {
            ((0..3).map(|c| LUMINANCE[c] * (m[c] as f64).abs() * s[c]).sum(), k as u32)
        })
        .filter(|&(p, _)| p > 0.0)
        .collect();
    all.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap().then(a.1.cmp(&b.1)));
    all.into_iter().take(count).map(|(_, k)| k).collect()
}

fn coefficient() -> impl Strategy<Value = [f32; 3]> {
    // Few distinct magnitudes, so ties are common; zeros too.
    let v = prop_oneof![Just(0.0f32), Just(1.0), Just(-1.0), Just(2.5), -10.0f32..10.0];
    [v.clone(), v.clone(), v]
}

/// Coefficients, areas, lightmap norms, zero flags, and a budget.
type Case = (Vec<[f32; 3]>, Vec<f64>, Vec<[f32; 3]>, Vec<bool>, usize);

fn case() -> impl Strategy<Value = Case> {
    (1usize..200).prop_flat_map(|m| {
        (
            prop::collection::vec(coefficient(), m),
            prop::collection::vec(prop_oneof![Just(0.5f64), Just(1.0), 0.0f64..4.0], m),
            prop::collection::vec([0.0f32..3.0, 0.0f32..3.0, 0.0f32..3.0], m),
            prop::collection::vec(prop::bool::weighted(0.2), m),
            0..m + 3,
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn selection_is_the_top_count_of_a_full_sort((mu, areas, norms, zero, count) in case()) {
        let records: Vec<_> = areas.iter().zip(&norms).zip(&zero)
            .map(|((&a, &n), &z)| record(a as f32, if z { [0.0; 3] } else { n }, z))
            .collect();
        for priority in Priority::ALL {
            let scale: Vec<[f64; 3]> = records.iter().map(|r| match priority {
                Priority::Area => [r.support_solid_angle as f64; 3],
                Priority::Magnitude => [1.0; 3],
                Priority::Transport => r.l2.map(f64::from),
            }).collect();
            let want = oracle(&mu, &scale, count);
            let mut by_priority = Selector::from_records(priority, &records, 3).with_order(TermOrder::Priority);
            let got: Vec<u32> = by_priority.select(&mu, count).unwrap().iter().map(|t| t.k).collect();
            prop_assert_eq!(&got, &want, "{}", priority);
            let mut by_index = Selector::from_records(priority, &records, 3);
            let terms = by_index.select(&mu, count).unwrap();
            let mut sorted = want.clone();
            sorted.sort_unstable();
            prop_assert_eq!(terms.iter().map(|t| t.k).collect::<Vec<_>>(), sorted);
            for t in &terms {
                prop_assert_eq!(t.weight, mu[t.k as usize]);
            }
            if priority == Priority::Transport {
                prop_assert!(terms.iter().all(|t| !zero[t.k as usize]), "a zero lightmap was selected");
            }
            // Nested: a smaller budget selects a subset.
            let small: Vec<u32> = by_priority.select(&mu, count / 2).unwrap().iter().map(|t| t.k).collect();
            prop_assert_eq!(&small[..], &got[..small.len()]);
        }
        // Selector::new agrees with from_records for the area scheme (f64 areas exactly representable here
        // only up to f32 rounding, so compare with the f64 oracle).
        let scale: Vec<[f64; 3]> = areas.iter().map(|&a| [a; 3]).collect();
        let got: Vec<u32> = Selector::new(Priority::Area, &areas).unwrap().with_order(TermOrder::Priority)
            .select(&mu, count).unwrap().iter().map(|t| t.k).collect();
        prop_assert_eq!(got, oracle(&mu, &scale, count));
    }
}

#[test]
fn grey_lightmaps_use_channel_zero_norms() {
    let records = [record(1.0, [2.0, 0.0, 0.0], false), record(1.0, [1.0, 0.0, 0.0], false)];
    let mut s =
        Selector::from_records(Priority::Transport, &records, 1).with_order(TermOrder::Priority);
    let terms = s.select(&[[1.0, 1.0, 1.0], [1.5, 1.5, 1.5]], 2).unwrap();
    assert_eq!(terms.iter().map(|t| t.k).collect::<Vec<_>>(), [0, 1]); // 2·1 > 1·1.5
    assert!((s.priority_of(0, [1.0; 3]) - 2.0).abs() < 1e-12);
}

#[test]
fn skipping_and_errors() {
    let mu = [[1.0; 3], [5.0; 3], [2.0; 3]];
    let mut s =
        Selector::new(Priority::Magnitude, &[1.0; 3]).unwrap().skipping(&[false, true, false]);
    let k: Vec<u32> = s.select(&mu, 3).unwrap().iter().map(|t| t.k).collect();
    assert_eq!(k, [0, 2]);
    assert!(s.select(&[[f32::NAN, 0.0, 0.0], [0.0; 3], [0.0; 3]], 1).is_err());
    assert!(s.select(&mu[..2], 1).is_err());
    assert!(Selector::new(Priority::Transport, &[1.0]).is_err());
    assert!(Selector::new(Priority::Area, &[-1.0]).is_err());
    assert!(select_top(&mu, &[1.0; 3], Priority::Area, 0).unwrap().is_empty());
    for p in Priority::ALL {
        assert_eq!(p.as_str().parse::<Priority>().unwrap(), p);
    }
    assert!("largest".parse::<Priority>().is_err());
}

/// Large M, where the selection partitions only the candidates at or above a sampled threshold: the same
/// selection as the full sort, for data that defeats the sample (sorted and reverse-sorted priorities, the top
/// all between sample points, many ties, few positives) as well as for random data.
#[derive(Clone, Copy, Debug)]
enum Layout {
    Random,
    Ascending,
    Descending,
    /// The large priorities only at k ≡ 1 (mod 3·stride), which the fixed-stride sample never reads.
    BetweenSamples,
    /// The large priorities exactly at the sampled k, so the sample overstates the top and fewer than M′
    /// reach its threshold: the selection must fall back to every candidate.
    OnSamples,
    FewPositive,
}

fn large_case() -> impl Strategy<Value = (Vec<[f32; 3]>, usize)> {
    let layout = prop_oneof![
        Just(Layout::Random),
        Just(Layout::Ascending),
        Just(Layout::Descending),
        Just(Layout::BetweenSamples),
        Just(Layout::OnSamples),
        Just(Layout::FewPositive),
    ];
    (4096usize..12_000, 0usize..700, layout, any::<u64>()).prop_map(|(m, count, layout, seed)| {
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let stride = m / 1024;
        let mu = (0..m)
            .map(|k| {
                let v = match layout {
                    Layout::Random => (next() % 50) as f32 - 20.0,
                    Layout::Ascending => k as f32,
                    Layout::Descending => (m - k) as f32,
                    Layout::BetweenSamples if k % (3 * stride) == 1 => 1000.0 + (k % 7) as f32,
                    Layout::BetweenSamples => (next() % 3) as f32,
                    Layout::OnSamples if k % stride == stride / 2 => 1000.0 + (k % 7) as f32,
                    Layout::OnSamples => (next() % 3) as f32,
                    Layout::FewPositive if next() % 64 == 0 => (next() % 5) as f32 + 1.0,
                    Layout::FewPositive => 0.0,
                };
                [v, -0.5 * v, 0.25 * v]
            })
            .collect();
        (mu, count)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn large_selections_are_the_top_count_of_a_full_sort((mu, count) in large_case()) {
        let m = mu.len();
        let areas: Vec<f64> = (0..m).map(|k| 1.0 + (k % 5) as f64 * 0.25).collect();
        let scale: Vec<[f64; 3]> = areas.iter().map(|&a| [a; 3]).collect();
        let want = oracle(&mu, &scale, count);
        let mut s = Selector::new(Priority::Area, &areas).unwrap().with_order(TermOrder::Priority);
        let got: Vec<u32> = s.select(&mu, count).unwrap().iter().map(|t| t.k).collect();
        prop_assert_eq!(got, want);
    }
}

#[test]
fn a_non_finite_coefficient_is_an_error_with_the_prefilter() {
    let mut mu = vec![[1.0f32; 3]; 8192];
    let mut s = Selector::new(Priority::Magnitude, &vec![1.0; 8192]).unwrap();
    assert_eq!(s.select(&mu, 10).unwrap().len(), 10);
    mu[8 * 4] = [f32::INFINITY, 0.0, 0.0]; // a sampled index (stride 8, from 4)
    assert!(s.select(&mu, 10).is_err());
    mu[8 * 4] = [1.0; 3];
    mu[8191] = [0.0, f32::NAN, 0.0]; // not sampled
    assert!(s.select(&mu, 10).is_err());
}
