//! Coefficient selection (eqs. 12–13): the M′ most important lighting coefficients of a frame, in O(M).

use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

use iai_io::{CoefficientRecord, LmapReader};

use crate::error::{Error, Result};
use crate::terms::Term;

/// Rec. 709 luminance weights of linear R, G, B: how an RGB coefficient becomes one priority.
pub const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// How a coefficient's importance is measured. With s_k,c the per-coefficient scale below and Y the
/// [`LUMINANCE`] weights, the priority of coefficient k is
///
/// ```math
/// P_k = \sum_{c \in \{R,G,B\}} Y_c\, |\mu_{k,c}|\, s_{k,c}.
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Priority {
    /// The seed paper's area-weighted scheme (eq. 12): s = A_k, the spherical area of the basis function's
    /// support, so P_k is the luminance of |μ_k| times A_k.
    #[default]
    Area,
    /// Plain magnitude, s = 1 (Ng et al. 2003's non-linear approximation of the lighting).
    Magnitude,
    /// Transport-aware, s = ‖λ_k,c‖₂, the L2 norm of lightmap k's channel c (channel 0 for grey lightmaps),
    /// from the `.lmap` coefficient records: |μ_k|·‖λ_k‖ bounds what the term can add to the image, and an
    /// all-zero lightmap has priority 0, so it is never selected.
    Transport,
}

impl Priority {
    /// All schemes.
    pub const ALL: [Priority; 3] = [Priority::Area, Priority::Magnitude, Priority::Transport];

    /// `area`, `magnitude` or `transport`.
    pub fn as_str(self) -> &'static str {
        match self {
            Priority::Area => "area",
            Priority::Magnitude => "magnitude",
            Priority::Transport => "transport",
        }
    }
}

impl fmt::Display for Priority {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Priority {
    type Err = Error;

    /// `area`, `magnitude` or `transport`.
    fn from_str(s: &str) -> Result<Priority> {
        match s {
            "area" => Ok(Priority::Area),
            "magnitude" => Ok(Priority::Magnitude),
            "transport" => Ok(Priority::Transport),
            _ => Err(Error::argument(format!(
                "unknown selection {s:?} (expected area, magnitude or transport)"
            ))),
        }
    }
}

/// The order of the returned terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum TermOrder {
    /// By k ascending (the default): the order of lightmaps in the file, friendly to the renderer's reads.
    #[default]
    Index,
    /// By priority descending, ties by k ascending: a prefix of the list is the selection of a smaller budget.
    Priority,
}

/// Picks the top M′ coefficients of each frame by a [`Priority`], reusing its buffers.
///
/// Exactly the `count` coefficients of largest priority are returned (fewer if fewer have a non-zero
/// priority: a term of priority 0 adds nothing to the image). Ties are broken by smaller k, so the selection
/// is a deterministic function of the coefficients, and the top M′ is contained in the top M″ for M′ < M″.
/// Cost: one O(M) pass over the priorities, keeping those that reach a threshold taken from a fixed sample
/// of them (about 2·M′ + 16·M/1024 candidates; all of them again if fewer than M′ did), `select_nth_unstable`
/// among the candidates, and O(M′ log M′) for the final order.
#[derive(Clone, Debug, PartialEq)]
pub struct Selector {
    priority: Priority,
    order: TermOrder,
    scale: Vec<[f64; 3]>,
    scratch: Vec<(f64, u32)>,
    sample: Vec<f64>,
}

/// From this many coefficients on, [`Selector::select_into`] first takes a threshold from a sample of
/// [`THRESHOLD_SAMPLE`] priorities and partitions only the candidates that reach it (about 2·M′ + 16·M/S
/// of them instead of M).
const PREFILTER_MIN: usize = 4096;

/// Priorities sampled for the threshold (see [`PREFILTER_MIN`]).
const THRESHOLD_SAMPLE: usize = 1024;

impl Selector {
    /// A selector for [`Priority::Area`] or [`Priority::Magnitude`] over coefficients with support areas
    /// `areas` (steradians, [`LightingTransform::areas`](crate::LightingTransform::areas) or
    /// [`WaveletBasis::areas`](crate::WaveletBasis::areas)).
    ///
    /// # Errors
    /// [`Error::Argument`] for [`Priority::Transport`] (it needs lightmap norms: use [`Selector::for_lmap`] or
    /// [`Selector::from_records`]) or a negative or non-finite area.
    pub fn new(priority: Priority, areas: &[f64]) -> Result<Selector> {
        if priority == Priority::Transport {
            return Err(Error::argument(
                "transport priority needs the lightmaps' norms (Selector::for_lmap)",
            ));
        }
        if let Some(k) = areas.iter().position(|a| !(a.is_finite() && *a >= 0.0)) {
            return Err(Error::argument(format!(
                "support area of coefficient {k} is {}",
                areas[k]
            )));
        }
        let scale = areas
            .iter()
            .map(|&a| match priority {
                Priority::Area => [a; 3],
                _ => [1.0; 3],
            })
            .collect();
        Ok(Selector::with_scale(priority, scale))
    }

    /// A selector from `.lmap` coefficient records: A_k from `support_solid_angle`, ‖λ_k,c‖ from `l2`
    /// (`channels` = the lightmaps' channel count; grey lightmaps use channel 0 for every colour).
    pub fn from_records(
        priority: Priority,
        records: &[CoefficientRecord],
        channels: usize,
    ) -> Selector {
        let scale = records
            .iter()
            .map(|r| match priority {
                Priority::Area => [r.support_solid_angle as f64; 3],
                Priority::Magnitude => [1.0; 3],
                Priority::Transport => {
                    std::array::from_fn(|c| r.l2[if channels == 1 { 0 } else { c }] as f64)
                }
            })
            .collect();
        Selector::with_scale(priority, scale)
    }

    /// A selector with the per-coefficient scales s_k,c of `priority`, in index order, with empty buffers.
    fn with_scale(priority: Priority, scale: Vec<[f64; 3]>) -> Selector {
        Selector {
            priority,
            order: TermOrder::Index,
            scale,
            scratch: Vec::new(),
            sample: Vec::new(),
        }
    }

    /// A selector for the lightmaps of `lmap` (reads only the coefficient table).
    pub fn for_lmap(priority: Priority, lmap: &LmapReader) -> Selector {
        Selector::from_records(priority, lmap.coefficients(), lmap.channels())
    }

    /// Never selects the coefficients `k` with `skip[k]` (e.g. all-zero lightmaps,
    /// [`CoefficientRecord::is_zero`], under the area or magnitude scheme).
    ///
    /// # Panics
    /// If `skip.len()` differs from the number of coefficients.
    pub fn skipping(mut self, skip: &[bool]) -> Selector {
        assert_eq!(skip.len(), self.scale.len(), "one flag per coefficient");
        for (s, &z) in self.scale.iter_mut().zip(skip) {
            if z {
                *s = [0.0; 3];
            }
        }
        self
    }

    /// Returns terms in `order` (default [`TermOrder::Index`]).
    pub fn with_order(mut self, order: TermOrder) -> Selector {
        self.order = order;
        self
    }

    /// The scheme.
    pub fn priority(&self) -> Priority {
        self.priority
    }

    /// The number of coefficients M.
    pub fn len(&self) -> usize {
        self.scale.len()
    }

    /// Whether there are no coefficients.
    pub fn is_empty(&self) -> bool {
        self.scale.is_empty()
    }

    /// The priority of coefficient `k` with value `mu`.
    ///
    /// # Panics
    /// If `k >= len()`.
    pub fn priority_of(&self, k: usize, mu: [f32; 3]) -> f64 {
        priority(mu, self.scale[k])
    }

    /// Selects the top `count` of `coefficients` (one RGB μ per coefficient) into `out` (cleared first).
    ///
    /// # Errors
    /// [`Error::Argument`] if `coefficients.len() != len()`; [`Error::NonFinite`] naming the first coefficient
    /// that is NaN or infinite.
    pub fn select_into(
        &mut self,
        coefficients: &[[f32; 3]],
        count: usize,
        out: &mut Vec<Term>,
    ) -> Result<()> {
        out.clear();
        if coefficients.len() != self.scale.len() {
            return Err(Error::argument(format!(
                "{} coefficients for a selector of {}",
                coefficients.len(),
                self.scale.len()
            )));
        }
        // Only priorities at or above a threshold taken from a sample can be among the top `count` when at
        // least `count` of them are; otherwise every positive priority is a candidate (`threshold` 0).
        let threshold = self.threshold(coefficients, count);
        self.collect(coefficients, threshold)?;
        if self.scratch.len() < count && threshold > 0.0 {
            self.collect(coefficients, 0.0)?;
        }
        if count == 0 {
            self.scratch.clear();
        } else if self.scratch.len() > count {
            self.scratch.select_nth_unstable_by(count, by_priority);
            self.scratch.truncate(count);
        }
        match self.order {
            TermOrder::Index => self.scratch.sort_unstable_by_key(|&(_, k)| k),
            TermOrder::Priority => self.scratch.sort_unstable_by(by_priority),
        }
        out.extend(self.scratch.iter().map(|&(_, k)| Term { k, weight: coefficients[k as usize] }));
        Ok(())
    }

    /// The candidates of priority > 0 and ≥ `threshold` into `scratch`, every coefficient checked finite.
    fn collect(&mut self, coefficients: &[[f32; 3]], threshold: f64) -> Result<()> {
        self.scratch.clear();
        for (k, (mu, s)) in coefficients.iter().zip(&self.scale).enumerate() {
            if let Some(c) = mu.iter().position(|v| !v.is_finite()) {
                return Err(Error::non_finite(
                    format!("lighting coefficient {k} channel {c}"),
                    mu[c] as f64,
                ));
            }
            let p = priority(*mu, *s);
            if p > 0.0 && p >= threshold {
                self.scratch.push((p, k as u32));
            }
        }
        Ok(())
    }

    /// A priority that about 2·`count` + 16·M/[`THRESHOLD_SAMPLE`] coefficients reach: the
    /// (2·`count`·S/M + 16)-th largest of S priorities sampled at a fixed stride (0, meaning every positive
    /// priority, for small M or large budgets, and where a sampled coefficient is not finite). Exactness does
    /// not depend on it: if fewer than `count` reach it, the selection is redone from every candidate.
    fn threshold(&mut self, coefficients: &[[f32; 3]], count: usize) -> f64 {
        let m = coefficients.len();
        if count == 0 || m < PREFILTER_MIN || count.saturating_mul(16) > m {
            return 0.0;
        }
        let stride = m / THRESHOLD_SAMPLE;
        self.sample.clear();
        for k in (stride / 2..m).step_by(stride).take(THRESHOLD_SAMPLE) {
            let p = priority(coefficients[k], self.scale[k]);
            if !p.is_finite() {
                return 0.0;
            }
            self.sample.push(p);
        }
        let rank = (2 * count * self.sample.len() / m + 16).min(self.sample.len() - 1);
        let (_, &mut tau, _) = self.sample.select_nth_unstable_by(rank, |a, b| b.total_cmp(a));
        tau
    }

    /// [`Selector::select_into`] into a new vector.
    ///
    /// # Errors
    /// As [`Selector::select_into`].
    pub fn select(&mut self, coefficients: &[[f32; 3]], count: usize) -> Result<Vec<Term>> {
        let mut out = Vec::with_capacity(count.min(coefficients.len()));
        self.select_into(coefficients, count, &mut out)?;
        Ok(out)
    }
}

/// Descending priority, then ascending k: a total order (priorities are finite).
fn by_priority(a: &(f64, u32), b: &(f64, u32)) -> Ordering {
    b.0.total_cmp(&a.0).then(a.1.cmp(&b.1))
}

fn priority(mu: [f32; 3], s: [f64; 3]) -> f64 {
    (0..3).map(|c| LUMINANCE[c] * (mu[c] as f64).abs() * s[c]).sum()
}

/// The top `count` of `coefficients` under the area ([`Priority::Area`]) or magnitude scheme, k ascending:
/// the one-shot form of [`Selector`].
///
/// # Errors
/// As [`Selector::new`] and [`Selector::select_into`].
///
/// # Examples
/// ```
/// use relight::{Priority, select_top};
/// let mu = [[1.0, 1.0, 1.0], [-3.0, -3.0, -3.0], [2.0, 2.0, 2.0], [0.0; 3]];
/// let areas = [1.0, 0.1, 1.0, 5.0];
/// let terms = select_top(&mu, &areas, Priority::Area, 2)?;
/// assert_eq!(terms.iter().map(|t| t.k).collect::<Vec<_>>(), [0, 2]); // 1·1 and 2·1 beat 3·0.1
/// let terms = select_top(&mu, &areas, Priority::Magnitude, 2)?;
/// assert_eq!(terms.iter().map(|t| t.k).collect::<Vec<_>>(), [1, 2]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn select_top(
    coefficients: &[[f32; 3]],
    areas: &[f64],
    priority: Priority,
    count: usize,
) -> Result<Vec<Term>> {
    Selector::new(priority, areas)?.select(coefficients, count)
}

#[cfg(test)]
mod tests;
