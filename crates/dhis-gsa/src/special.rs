//! Special functions behind the inverse CDFs of [`crate::Distribution`]: the error-function
//! family (Cody's CALERF), the standard normal CDF and its logarithm as scipy 1.17 computes them
//! (`scipy.special.ndtr`, `log_ndtr`), the inverse of the log-CDF (`ndtri_exp`), and the two
//! log-space helpers of `scipy.stats.truncnorm`.

use std::f64::consts::{FRAC_1_SQRT_2, PI};

use crate::normal::norm_ppf;

/// erf(x), Cody's CALERF with `JINT = 0`.
pub(crate) fn erf(x: f64) -> f64 {
    calerf(x, Kind::Erf)
}

/// erfc(x) = 1 − erf(x), Cody's CALERF with `JINT = 1`; 0 for x ≥ 26.543.
pub(crate) fn erfc(x: f64) -> f64 {
    calerf(x, Kind::Erfc)
}

/// erfcx(x) = exp(x²) erfc(x), Cody's CALERF with `JINT = 2`; +∞ below −26.628.
pub(crate) fn erfcx(x: f64) -> f64 {
    calerf(x, Kind::Erfcx)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Erf,
    Erfc,
    Erfcx,
}

// W. J. Cody, "Rational Chebyshev approximations for the error function", Math. Comp. 23
// (1969), 631–638, as coded in his SPECFUN packet CALERF (netlib, March 1990), digits as printed.
#[expect(clippy::excessive_precision, reason = "CALERF digits as published")]
const CA: [f64; 5] = [
    3.16112374387056560e00,
    1.13864154151050156e02,
    3.77485237685302021e02,
    3.20937758913846947e03,
    1.85777706184603153e-1,
];
#[expect(clippy::excessive_precision, reason = "CALERF digits as published")]
const CB: [f64; 4] = [2.36012909523441209e01, 2.44024637934444173e02, 1.28261652607737228e03, 2.84423683343917062e03];
#[expect(clippy::excessive_precision, reason = "CALERF digits as published")]
const CC: [f64; 9] = [
    5.64188496988670089e-1,
    8.88314979438837594e00,
    6.61191906371416295e01,
    2.98635138197400131e02,
    8.81952221241769090e02,
    1.71204761263407058e03,
    2.05107837782607147e03,
    1.23033935479799725e03,
    2.15311535474403846e-8,
];
#[expect(clippy::excessive_precision, reason = "CALERF digits as published")]
const CD: [f64; 8] = [
    1.57449261107098347e01,
    1.17693950891312499e02,
    5.37181101862009858e02,
    1.62138957456669019e03,
    3.29079923573345963e03,
    4.36261909014324716e03,
    3.43936767414372164e03,
    1.23033935480374942e03,
];
#[expect(clippy::excessive_precision, reason = "CALERF digits as published")]
const CP: [f64; 6] = [
    3.05326634961232344e-1,
    3.60344899949804439e-1,
    1.25781726111229246e-1,
    1.60837851487422766e-2,
    6.58749161529837803e-4,
    1.63153871373020978e-2,
];
#[expect(clippy::excessive_precision, reason = "CALERF digits as published")]
const CQ: [f64; 5] = [
    2.56852019228982242e00,
    1.87295284992346725e00,
    5.27905102951428412e-1,
    6.05183413124413191e-2,
    2.33520497626869185e-3,
];
#[expect(clippy::excessive_precision, reason = "CALERF digits as published")]
const SQRPI: f64 = 5.6418958354775628695e-1;
const THRESH: f64 = 0.46875;
const XNEG: f64 = -26.628;
const XSMALL: f64 = 1.11e-16;
const XBIG: f64 = 26.543;
const XHUGE: f64 = 6.71e7;
const XMAX: f64 = 2.53e307;

/// exp(−y²) computed as exp(−ỹ²) exp(−(y − ỹ)(y + ỹ)) with ỹ = y rounded down to 1/16, which
/// keeps the relative error of the product at a few ulps (Cody's device).
fn exp_neg_sq(y: f64) -> f64 {
    let ysq = (y * 16.0).trunc() / 16.0;
    let del = (y - ysq) * (y + ysq);
    (-ysq * ysq).exp() * (-del).exp()
}

fn calerf(x: f64, kind: Kind) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let y = x.abs();
    let mut result;
    if y <= THRESH {
        let ysq = if y > XSMALL { y * y } else { 0.0 };
        let mut num = CA[4] * ysq;
        let mut den = ysq;
        for i in 0..3 {
            num = (num + CA[i]) * ysq;
            den = (den + CB[i]) * ysq;
        }
        result = x * (num + CA[3]) / (den + CB[3]);
        if kind != Kind::Erf {
            result = 1.0 - result;
        }
        if kind == Kind::Erfcx {
            result *= ysq.exp();
        }
        return result;
    } else if y <= 4.0 {
        let mut num = CC[8] * y;
        let mut den = y;
        for i in 0..7 {
            num = (num + CC[i]) * y;
            den = (den + CD[i]) * y;
        }
        result = (num + CC[7]) / (den + CD[7]);
        if kind != Kind::Erfcx {
            result *= exp_neg_sq(y);
        }
    } else {
        result = 0.0;
        let tail = if y >= XBIG {
            if kind != Kind::Erfcx || y >= XMAX {
                false
            } else if y >= XHUGE {
                result = SQRPI / y;
                false
            } else {
                true
            }
        } else {
            true
        };
        if tail {
            let ysq = 1.0 / (y * y);
            let mut num = CP[5] * ysq;
            let mut den = ysq;
            for i in 0..4 {
                num = (num + CP[i]) * ysq;
                den = (den + CQ[i]) * ysq;
            }
            result = ysq * (num + CP[4]) / (den + CQ[4]);
            result = (SQRPI - result) / y;
            if kind != Kind::Erfcx {
                result *= exp_neg_sq(y);
            }
        }
    }
    match kind {
        Kind::Erf => {
            result = (0.5 - result) + 0.5;
            if x < 0.0 { -result } else { result }
        }
        Kind::Erfc => {
            if x < 0.0 {
                2.0 - result
            } else {
                result
            }
        }
        Kind::Erfcx => {
            if x < 0.0 {
                if x < XNEG {
                    f64::INFINITY
                } else {
                    let e = 1.0 / exp_neg_sq(x);
                    (e + e) - result
                }
            } else {
                result
            }
        }
    }
}

/// Φ(a), the standard normal CDF, structured like Cephes/xsf `ndtr`: `½ + ½ erf(a/√2)` near 0,
/// `½ erfc(|a|/√2)` (reflected for a > 0) elsewhere.
pub(crate) fn ndtr(a: f64) -> f64 {
    if a.is_nan() {
        return f64::NAN;
    }
    let x = a * FRAC_1_SQRT_2;
    let z = x.abs();
    if z < FRAC_1_SQRT_2 {
        0.5 + 0.5 * erf(x)
    } else {
        let y = 0.5 * erfc(z);
        if x > 0.0 { 1.0 - y } else { y }
    }
}

/// ln Φ(a) without underflow, as xsf `log_ndtr`: `ln(erfcx(−t)/2) − t²` with `t = a/√2` for
/// a < −1, `ln1p(−erfc(t)/2)` otherwise.
pub(crate) fn log_ndtr(a: f64) -> f64 {
    let t = a * FRAC_1_SQRT_2;
    if a < -1.0 { (erfcx(-t) / 2.0).ln() - t * t } else { (-erfc(t) / 2.0).ln_1p() }
}

/// The inverse of [`log_ndtr`]: x with ln Φ(x) = y, for y ≤ 0, with the branches of scipy's
/// `ndtri_exp`: `−Φ⁻¹(−expm1(y))` above ln(1 − e⁻²), `Φ⁻¹(exp(y))` in the middle, and a
/// log-space tail below y = −700 where exp(y) would lose precision or underflow (scipy switches
/// to its tail formula below y = −2; both are accurate approximations of the same function).
pub(crate) fn ndtri_exp(y: f64) -> f64 {
    if y.is_nan() || y > 0.0 {
        return f64::NAN;
    }
    if y == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    if y > (-(-2.0f64).exp()).ln_1p() {
        -norm_ppf(-y.exp_m1())
    } else if y >= -700.0 {
        norm_ppf(y.exp())
    } else {
        ndtri_exp_far_tail(y)
    }
}

/// x with ln Φ(x) = y for y < −700: the asymptotic start x₀ = −√(−2y − ln(−4πy)) polished by
/// Newton steps on ln Φ(x) − y, whose derivative φ(x)/Φ(x) = exp(ln φ(x) − ln Φ(x)).
fn ndtri_exp_far_tail(y: f64) -> f64 {
    let ln_sqrt_2pi = 0.5 * (2.0 * PI).ln();
    let mut x = -(-2.0 * y - (-4.0 * PI * y).ln()).sqrt();
    for _ in 0..8 {
        let f = log_ndtr(x) - y;
        let slope = (-0.5 * x * x - ln_sqrt_2pi - log_ndtr(x)).exp();
        let step = f / slope;
        x -= step;
        if step.abs() <= 1e-16 * x.abs() {
            break;
        }
    }
    x
}

/// ln(e^p + e^q) as `scipy.special.logsumexp([p, q])`: `ln1p(e^(min − max)) + max`.
pub(crate) fn log_sum(p: f64, q: f64) -> f64 {
    let (hi, lo) = if p >= q { (p, q) } else { (q, p) };
    if hi == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    (lo - hi).exp().ln_1p() + hi
}

/// ln(e^p − e^q) for p > q as scipy's `_log_diff`, a complex `logsumexp([p, q + πi])`: numpy's
/// complex `log1p(s)` is `ln |1 + s|`, with `s = e^(q − p) (cos π + i sin π)`.
fn log_diff(p: f64, q: f64) -> f64 {
    let e = (q - p).exp();
    let (re, im) = (-e, e * PI.sin());
    (1.0 + re).hypot(im).ln() + p
}

/// ln(Φ(b) − Φ(a)) for a < b, as scipy's `_log_gauss_mass`: both bounds in the left tail
/// (b ≤ 0), both in the right tail (a > 0, by symmetry), or straddling 0 (`ln1p(−Φ(a) − Φ(−b))`).
pub(crate) fn log_gauss_mass(a: f64, b: f64) -> f64 {
    if b <= 0.0 {
        log_diff(log_ndtr(b), log_ndtr(a))
    } else if a > 0.0 {
        log_diff(log_ndtr(-a), log_ndtr(-b))
    } else {
        (-ndtr(a) - ndtr(-b)).ln_1p()
    }
}

/// Quantile `q ∈ (0, 1)` of the standard normal truncated to [a, b], as scipy's
/// `truncnorm._ppf`: from the left bound in log space when a < 0, from the right one otherwise.
pub(crate) fn truncnorm_ppf_standard(q: f64, a: f64, b: f64) -> f64 {
    let mass = log_gauss_mass(a, b);
    if a < 0.0 {
        ndtri_exp(log_sum(log_ndtr(a), q.ln() + mass))
    } else {
        -ndtri_exp(log_sum(log_ndtr(-b), (-q).ln_1p() + mass))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(x, scipy value)` pairs printed with `repr()` from scipy 1.17.1.
    fn check(name: &str, f: fn(f64) -> f64, cases: &[(f64, f64)], rel: f64) {
        for &(x, want) in cases {
            let got = f(x);
            let ok = if want.is_finite() { (got - want).abs() <= rel * want.abs() } else { got == want };
            assert!(ok, "{name}({x}) = {got:e}, scipy {want:e}, rel {:e}", ((got - want) / want).abs());
        }
    }

    #[test]
    fn erfc_and_erfcx_match_scipy() {
        // scipy.special.erfc / erfcx (scipy 1.17.1, Faddeeva package), printed with repr().
        let erfc_cases = [
            (-3.0, 1.9999779095030015),
            (-0.3, 1.3286267594591274),
            (0.1, 0.8875370839817152),
            (0.46875, 0.507386526782062),
            (0.5, 0.4795001221869535),
            (2.0, 0.004677734981047266),
            (4.0, 1.541725790028002e-08),
            (5.5, 7.357847917974398e-15),
            (10.0, 2.0884875837625446e-45),
            (26.0, 5.663192408856145e-296),
        ];
        check("erfc", erfc, &erfc_cases, 4e-15);
        let erfcx_cases = [
            (-26.0, 7.657724931490568e+293),
            (-5.0, 144009798674.66104),
            (-1.0, 5.008980080762283),
            (0.0, 1.0),
            (0.3, 0.7345993345676554),
            (3.0, 0.17900115118138998),
            (12.0, 0.04685422101489376),
            (1e4, 5.641895807268084e-05),
            (1e8, 5.641895835477563e-09),
        ];
        check("erfcx", erfcx, &erfcx_cases, 4e-15);
        assert_eq!(erfcx(-27.0), f64::INFINITY);
        assert_eq!(erfc(27.0), 0.0);
        assert_eq!(erf(0.0), 0.0);
    }

    #[test]
    fn log_ndtr_and_ndtri_exp_match_scipy() {
        // scipy.special.log_ndtr / ndtri_exp (scipy 1.17.1), printed with repr().
        let log_ndtr_cases = [
            (-40.0, -804.6084420137539),
            (-10.0, -53.23128515051248),
            (-1.5, -2.7059444008238898),
            (-1.0, -1.8410216450092634),
            (0.0, -std::f64::consts::LN_2),
            (1.0, -0.1727537790234499),
            (5.0, -2.8665161296376294e-07),
            (9.0, -1.1285884059538324e-19),
        ];
        check("log_ndtr", log_ndtr, &log_ndtr_cases, 4e-15);
        let ndtri_exp_cases = [
            (-1000.0, -44.61574773196941),
            (-745.0, -38.4819489643302),
            (-100.0, -13.888476033003888),
            (-3.0, -1.6469217205277145),
            (-1.0, -0.33747496376420244),
            (-0.1, 1.309617799458493),
            (-1e-10, 6.361340902411735),
        ];
        check("ndtri_exp", ndtri_exp, &ndtri_exp_cases, 4e-15);
        for x in [-37.0, -8.0, -2.5, -0.7, 0.0, 0.4, 3.0, 7.5] {
            let back = ndtri_exp(log_ndtr(x));
            assert!((back - x).abs() <= 1e-13 * x.abs().max(1.0), "{x} → {back}");
        }
        assert_eq!(ndtri_exp(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert!(ndtri_exp(0.1).is_nan());
    }

    #[test]
    fn ndtr_and_gauss_mass() {
        assert_eq!(ndtr(0.0), 0.5);
        assert!((ndtr(1.959963984540054) - 0.975).abs() < 1e-15);
        // Mass of [−1, 1]: erf(1/√2).
        assert!((log_gauss_mass(-1.0, 1.0).exp() - erf(FRAC_1_SQRT_2)).abs() < 1e-15);
        // Symmetric tails agree.
        assert!((log_gauss_mass(2.0, 3.0) - log_gauss_mass(-3.0, -2.0)).abs() < 1e-15);
        assert!((log_sum(0.0, 0.0) - std::f64::consts::LN_2).abs() < 1e-16);
    }
}
