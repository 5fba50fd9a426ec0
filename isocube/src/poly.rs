//! Polynomial kernels for the two angles the mapping needs: (4/π)·atan on a face and sin/cos of a quarter turn.
//!
//! Both directions of the mapping need one angle per call: the forward map turns the ratio of the two horizontal components into a position along a face edge ((4/π)·atan), the inverse turns it back (sin and cos of w·π/4 for w ∈ [−1, 1]).
//! The C library's `atan`, `sin` and `cos` handle any argument; ours only ever see these small ranges, where a short polynomial is as accurate (within an ulp or two) and several times faster, and, having no branches, vectorises in the batch loops.
//!
//! The coefficients are Chebyshev fits (mpmath `chebyfit` at 60 digits) of
//! g(y) = (4/π)·atan(√y)/√y on 0 ≤ y ≤ tan²(π/8) (degree 11 for f64, fit error 1.6e-18; degree 4 for f32, 2.4e-8),
//! sin(π√y/4)/√y on 0 ≤ y ≤ 1 (degree 6, 2.5e-18) and cos(π√y/4) on 0 ≤ y ≤ 1 (degree 7, 3.0e-20), rounded to the nearest f64 or f32.
//! The unit tests compare them with the C library on dense grids.
//!
//! Evaluation follows Estrin's scheme, whose dependency chains are shorter than Horner's (the batch loops are bound by latency), with the leading term added last so that the rest's rounding hardly shows; multiply and add are separate, since `mul_add` would be a slow library call on the baseline x86-64 target, which has no FMA.

/// g(y) = (4/π)·atan(√y)/√y on 0 ≤ y ≤ tan²(π/8), lowest degree first.
const ATAN_F64: [f64; 12] = [
    1.2732395447351628,
    -0.42441318157838487,
    0.2546479089462799,
    -0.18189136345129195,
    0.1414710558636348,
    -0.11574889314407025,
    0.09793816295200183,
    -0.08483533733777557,
    0.07444476661415464,
    -0.06410891559538259,
    0.04833886711631351,
    -0.022670535831656992,
];

/// The f32 fit of the same g(y), degree 4 (fit error 2.4e-8, below the f32 rounding of the result).
const ATAN_F32: [f32; 5] = [1.2732395, -0.4244062, 0.2543179, -0.17632446, 0.1015573];

/// sin(π√y/4)/√y on 0 ≤ y ≤ 1, lowest degree first.
const SIN_F64: [f64; 7] = [
    std::f64::consts::FRAC_PI_4,
    -0.08074551218828054,
    0.002490394570188844,
    -3.657620415891387e-05,
    3.133616225433416e-07,
    -1.7571500746983935e-09,
    6.877360573166326e-12,
];

/// cos(π√y/4) on 0 ≤ y ≤ 1, lowest degree first.
const COS_F64: [f64; 8] = [
    1.0,
    -0.30842513753404244,
    0.01585434424381542,
    -0.00032599188692673765,
    3.590860446027952e-06,
    -2.4611364033652597e-08,
    1.1500512028217341e-10,
    -3.8581890073416675e-13,
];

/// tan(π/8) = √2 − 1, the reduction threshold of the atan kernels.
const TAN_PI_8_F64: f64 = 0.414_213_562_373_095_03;
const TAN_PI_8_F32: f32 = 0.414_213_57;

/// c₁ + c₂y + c₃y² + c₄y³ by Estrin's scheme (two levels instead of Horner's three). The batch loops are bound by
/// latency, so the shorter dependency chains of Estrin's scheme pay.
macro_rules! tail4 {
    ($c:expr, $y:expr) => {{
        let (c, y) = (&$c, $y);
        (c[1] + c[2] * y) + (y * y) * (c[3] + c[4] * y)
    }};
}

/// c₁ + c₂y + … + c₁₁y¹⁰ by Estrin's scheme (four levels instead of Horner's ten).
macro_rules! tail11 {
    ($c:expr, $y:expr) => {{
        let (c, y) = (&$c, $y);
        let y2 = y * y;
        let y4 = y2 * y2;
        let p0 = (c[1] + c[2] * y) + y2 * (c[3] + c[4] * y);
        let p1 = (c[5] + c[6] * y) + y2 * (c[7] + c[8] * y);
        let p2 = (c[9] + c[10] * y) + y2 * c[11];
        p0 + y4 * (p1 + y4 * p2)
    }};
}

macro_rules! atan_quarter {
    ($name:ident, $f:ty, $poly:ident, $coef:expr, $tan:expr) => {
        /// (4/π)·atan(`num`/`den`) ∈ [−1, 1], for `den` ≥ |`num`| and `den` ≥ the smallest normal number (0 when both are zero).
        ///
        /// Exact (±1) when |`num`| = `den` > 0: the reduction atan(q) = π/4 + atan((q − 1)/(q + 1)) then evaluates the polynomial at 0.
        #[inline(always)]
        pub(crate) fn $name(num: $f, den: $f) -> $f {
            let a = num.abs();
            // One branch on `big` for all three values: a second one after the polynomial would let LLVM's jump
            // threading duplicate the division and the polynomial into both arms, which vectorised code then runs both of.
            let (top, bottom, offset) =
                if a > $tan * den { (a - den, a + den, 1.0) } else { (a, den, 0.0) };
            // Only x = y = 0 (the pole) has `bottom` = 0; the floor also moves subnormal `den`, but those lie within
            // 1e-308 rad of the pole, where the ring radius that multiplies the result is as small.
            let q = top / bottom.max(<$f>::MIN_POSITIVE);
            // q·g(q²) as q·c₀ + q³·tail(q²): the leading term carries all but 5 % of the value, so the tail's
            // rounding hardly shows.
            let y = q * q;
            let w = (q * $coef[0] + (q * y) * $poly!($coef, y)) + offset;
            w.copysign(num)
        }
    };
}

atan_quarter!(atan_quarter_f64, f64, tail11, ATAN_F64, TAN_PI_8_F64);
atan_quarter!(atan_quarter_f32, f32, tail4, ATAN_F32, TAN_PI_8_F32);

/// (sin(w·π/4), cos(w·π/4)) for w ∈ [−1, 1].
#[inline(always)]
pub(crate) fn sincos_quarter(w: f64) -> (f64, f64) {
    // Estrin's scheme, for a short dependency chain; the leading terms are added last, so the rest's rounding hardly shows.
    let (s, c) = (&SIN_F64, &COS_F64);
    let y = w * w;
    let (y2, y4) = (y * y, y * y * y * y);
    let sin_tail = (s[1] + s[2] * y) + y2 * (s[3] + s[4] * y) + y4 * (s[5] + s[6] * y);
    let cos_tail =
        (c[1] + c[2] * y) + y2 * (c[3] + c[4] * y) + y4 * ((c[5] + c[6] * y) + y2 * c[7]);
    (w * s[0] + (w * y) * sin_tail, c[0] + y * cos_tail)
}
