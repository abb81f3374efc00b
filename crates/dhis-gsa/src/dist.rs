//! Input distributions: SALib's `dists` (`unif`, `logunif`, `triang`, `norm`, `truncnorm`,
//! `lognorm`, `weibull`), mapped from the unit hypercube by their inverse CDFs exactly as
//! `SALib.util.scale_samples` (SALib 1.6.0, scipy 1.17.1) maps them.

use crate::error::GsaError;
use crate::matrix::Matrix;
use crate::normal::norm_ppf;
use crate::special::{log_gauss_mass, truncnorm_ppf_standard};

/// The distribution of one input factor, with SALib's names and parameter conventions.
///
/// Each variant is one value of SALib's `problem["dists"]`; its fields are that entry's
/// `problem["bounds"]`, in SALib's order (see [`Distribution::from_salib`] and
/// [`Distribution::salib_bounds`]). Parameters are in the factor's physical units, except where
/// noted (`triang`'s `peak` is a fraction of the width; `lognorm`'s are in ln-space; `weibull`'s
/// `shape` is dimensionless).
///
/// [`Distribution::scale`] maps a unit-cube coordinate `u` to the factor's value by the inverse
/// CDF; [`scale_samples`] maps a whole design. Build values with [`Distribution::from_salib`] or
/// check hand-built ones with [`Distribution::validate`]: `scale` returns NaN for invalid
/// parameters, like scipy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// `unif`, bounds `[lower, upper]`: uniform on [lower, upper], `lower < upper`. Mapped as
    /// SALib does, `u · (upper − lower) + lower`, for every `u` (no clipping).
    Unif {
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// `logunif`, bounds `[lower, upper]`: ln X uniform on [ln lower, ln upper],
    /// `0 < lower < upper` (`scipy.stats.loguniform(a=lower, b=upper)`).
    Logunif {
        /// Lower bound, > 0.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// `triang`, bounds `[lower, upper, peak]`: triangular on [lower, upper] with its mode at
    /// `lower + peak · (upper − lower)`, `peak ∈ [0, 1]` a fraction of the width
    /// (`scipy.stats.triang(c=peak, loc=lower, scale=upper − lower)`): `[1, 3, 0.5]` peaks at 2.
    Triang {
        /// Lower end of the support.
        lower: f64,
        /// Upper end of the support.
        upper: f64,
        /// Position of the mode as a fraction of the width, in [0, 1].
        peak: f64,
    },
    /// `norm`, bounds `[mean, std]`: normal, `std > 0`.
    Norm {
        /// Mean.
        mean: f64,
        /// Standard deviation, > 0.
        std: f64,
    },
    /// `truncnorm`, bounds `[lower, upper, mean, std]`: the normal(mean, std) restricted to
    /// [lower, upper] (physical bounds, not standard scores), `lower < upper`, `std > 0`
    /// (`scipy.stats.truncnorm((lower − mean)/std, (upper − mean)/std, loc=mean, scale=std)`).
    Truncnorm {
        /// Lower truncation bound.
        lower: f64,
        /// Upper truncation bound.
        upper: f64,
        /// Mean of the untruncated normal.
        mean: f64,
        /// Standard deviation of the untruncated normal, > 0.
        std: f64,
    },
    /// `lognorm`, bounds `[mean, std]` of ln X (ln-space, not base 10): X = exp(N(mean, std)),
    /// `std > 0`.
    Lognorm {
        /// Mean of ln X.
        mean: f64,
        /// Standard deviation of ln X, > 0.
        std: f64,
    },
    /// `weibull`, bounds `[shape, scale]` or `[shape, scale, loc]`: `scipy.stats.weibull_min(c=shape,
    /// scale=scale, loc=loc)`, CDF `1 − exp(−((x − loc)/scale)^shape)`, `shape, scale > 0`.
    Weibull {
        /// Shape k, > 0.
        shape: f64,
        /// Scale λ, > 0.
        scale: f64,
        /// Location (lower end of the support); 0 in SALib's two-value form.
        loc: f64,
    },
}

/// SALib's distribution names, in the order of its error message.
pub const SALIB_DISTRIBUTIONS: [&str; 7] = ["unif", "triang", "norm", "truncnorm", "lognorm", "logunif", "weibull"];

fn bad(dist: &'static str, parameter: &'static str, value: f64, expected: &'static str) -> GsaError {
    GsaError::InvalidDistribution { dist, parameter, value, expected }
}

impl Distribution {
    /// Builds and validates the distribution SALib names `dist`, from that factor's
    /// `problem["bounds"]` entry `bounds` (the layouts of the variants' docs).
    ///
    /// # Errors
    /// [`GsaError::UnknownDistribution`] for a name outside [`SALIB_DISTRIBUTIONS`],
    /// [`GsaError::DistributionArity`] for the wrong number of bounds (including SALib's
    /// deprecated two-value `triang` form `[upper, peak]`, which is refused as ambiguous), and
    /// [`GsaError::InvalidDistribution`] naming the first bad parameter and its valid range.
    pub fn from_salib(dist: &str, bounds: &[f64]) -> Result<Self, GsaError> {
        let arity = |name: &'static str, layout: &'static str| GsaError::DistributionArity {
            dist: name,
            layout,
            actual: bounds.len(),
        };
        let d = match (dist, bounds) {
            ("unif", &[lower, upper]) => Self::Unif { lower, upper },
            ("unif", _) => return Err(arity("unif", "[lower, upper]")),
            ("logunif", &[lower, upper]) => Self::Logunif { lower, upper },
            ("logunif", _) => return Err(arity("logunif", "[lower, upper]")),
            ("triang", &[lower, upper, peak]) => Self::Triang { lower, upper, peak },
            ("triang", _) => return Err(arity("triang", "[lower, upper, peak]")),
            ("norm", &[mean, std]) => Self::Norm { mean, std },
            ("norm", _) => return Err(arity("norm", "[mean, std]")),
            ("truncnorm", &[lower, upper, mean, std]) => Self::Truncnorm { lower, upper, mean, std },
            ("truncnorm", _) => return Err(arity("truncnorm", "[lower, upper, mean, std]")),
            ("lognorm", &[mean, std]) => Self::Lognorm { mean, std },
            ("lognorm", _) => return Err(arity("lognorm", "[ln-space mean, ln-space std]")),
            ("weibull", &[shape, scale]) => Self::Weibull { shape, scale, loc: 0.0 },
            ("weibull", &[shape, scale, loc]) => Self::Weibull { shape, scale, loc },
            ("weibull", _) => return Err(arity("weibull", "[shape, scale] or [shape, scale, loc]")),
            _ => return Err(GsaError::UnknownDistribution { name: dist.to_owned() }),
        };
        d.validate()?;
        Ok(d)
    }

    /// SALib's name of the distribution (its `problem["dists"]` entry).
    pub fn salib_name(&self) -> &'static str {
        match self {
            Self::Unif { .. } => "unif",
            Self::Logunif { .. } => "logunif",
            Self::Triang { .. } => "triang",
            Self::Norm { .. } => "norm",
            Self::Truncnorm { .. } => "truncnorm",
            Self::Lognorm { .. } => "lognorm",
            Self::Weibull { .. } => "weibull",
        }
    }

    /// SALib's `problem["bounds"]` entry: the parameters in the order [`Self::from_salib`]
    /// takes them (weibull always in the three-value form).
    pub fn salib_bounds(&self) -> Vec<f64> {
        match *self {
            Self::Unif { lower, upper } | Self::Logunif { lower, upper } => vec![lower, upper],
            Self::Triang { lower, upper, peak } => vec![lower, upper, peak],
            Self::Norm { mean, std } | Self::Lognorm { mean, std } => vec![mean, std],
            Self::Truncnorm { lower, upper, mean, std } => vec![lower, upper, mean, std],
            Self::Weibull { shape, scale, loc } => vec![shape, scale, loc],
        }
    }

    /// Checks the parameters; see each variant for its valid range.
    ///
    /// The checks are SALib 1.6.0's, except that SALib additionally refuses a `triang` whose
    /// upper end is negative or whose `peak` is 1 (a leftover of its older two-value form); both
    /// are valid scipy distributions and accepted here. Every parameter must be finite, and a
    /// `truncnorm` interval must keep a probability mass whose logarithm is representable
    /// (only bounds some 1e150 standard deviations out fail this).
    ///
    /// # Errors
    /// [`GsaError::InvalidDistribution`] naming the parameter and its valid range.
    pub fn validate(&self) -> Result<(), GsaError> {
        let name = self.salib_name();
        let finite = |parameter: &'static str, v: f64| {
            if v.is_finite() { Ok(()) } else { Err(bad(name, parameter, v, "a finite number")) }
        };
        match *self {
            Self::Unif { lower, upper } => {
                finite("lower", lower)?;
                finite("upper", upper)?;
                if upper <= lower {
                    return Err(bad(name, "upper", upper, "greater than lower"));
                }
            }
            Self::Logunif { lower, upper } => {
                finite("lower", lower)?;
                finite("upper", upper)?;
                if lower <= 0.0 {
                    return Err(bad(name, "lower", lower, "greater than 0"));
                }
                if upper <= lower {
                    return Err(bad(name, "upper", upper, "greater than lower"));
                }
            }
            Self::Triang { lower, upper, peak } => {
                finite("lower", lower)?;
                finite("upper", upper)?;
                finite("peak", peak)?;
                if upper <= lower {
                    return Err(bad(name, "upper", upper, "greater than lower"));
                }
                if !(0.0..=1.0).contains(&peak) {
                    return Err(bad(name, "peak", peak, "the mode's position as a fraction of the width, in [0, 1]"));
                }
            }
            Self::Norm { mean, std } | Self::Lognorm { mean, std } => {
                finite("mean", mean)?;
                finite("std", std)?;
                if std <= 0.0 {
                    return Err(bad(name, "std", std, "greater than 0"));
                }
            }
            Self::Truncnorm { lower, upper, mean, std } => {
                finite("lower", lower)?;
                finite("upper", upper)?;
                finite("mean", mean)?;
                finite("std", std)?;
                if std <= 0.0 {
                    return Err(bad(name, "std", std, "greater than 0"));
                }
                if upper <= lower {
                    return Err(bad(name, "upper", upper, "greater than lower"));
                }
                let (a, b) = ((lower - mean) / std, (upper - mean) / std);
                if !(b > a && log_gauss_mass(a, b).is_finite()) {
                    return Err(bad(
                        name,
                        if a > 0.0 { "lower" } else { "upper" },
                        if a > 0.0 { lower } else { upper },
                        "bounds whose probability mass under norm(mean, std) has a representable logarithm",
                    ));
                }
            }
            Self::Weibull { shape, scale, loc } => {
                finite("shape", shape)?;
                finite("scale", scale)?;
                finite("loc", loc)?;
                if shape <= 0.0 {
                    return Err(bad(name, "shape", shape, "greater than 0"));
                }
                if scale <= 0.0 {
                    return Err(bad(name, "scale", scale, "greater than 0"));
                }
            }
        }
        Ok(())
    }

    /// The factor value at unit-cube coordinate `u`: the inverse CDF at `u`, computed as
    /// `SALib.util.scale_samples` does.
    ///
    /// * `unif`: `u · (upper − lower) + lower` for any `u` (SALib's own formula, no clipping).
    /// * The others follow `scipy.stats.<dist>.ppf(u, …)`: `ppf_standard(u) · scale + loc`;
    ///   at `u = 0` and `u = 1` the ends of the support (−∞ and +∞ for `norm`, +∞ for `lognorm`
    ///   and `weibull` at 1, 0 for `lognorm` at 0); NaN for `u` outside [0, 1] or NaN, and NaN
    ///   for invalid parameters. SALib neither clips nor rejects these, so a design containing
    ///   u = 0 or 1 (a Morris grid, the Sobol origin) gets infinite values there;
    ///   [`scale_samples`] refuses them.
    /// * `norm`: `Φ⁻¹(u) · std + mean`, Φ⁻¹ by AS 241 ([`crate::norm_ppf`]); scipy uses Cephes
    ///   `ndtri`; both are accurate to about 1e-16.
    /// * `lognorm`: `exp(Φ⁻¹(u) · std + mean)`.
    /// * `logunif`: `exp(ln lower + u · (ln upper − ln lower))`.
    /// * `triang` (c = peak): `√(c u)` if `u < c`, else `1 − √((1 − c)(1 − u))`, times the
    ///   width, plus `lower`.
    /// * `truncnorm`: scipy's log-space algorithm (`Φ(x) = Φ(α) + u (Φ(β) − Φ(α))` evaluated
    ///   through `log_ndtr`, `logsumexp` and `ndtri_exp`, from the nearer tail), with
    ///   `α = (lower − mean)/std`, `β = (upper − mean)/std`, then `x · std + mean`; at u = 0 and
    ///   1 it returns `α · std + mean` and `β · std + mean` (which may differ from `lower` and
    ///   `upper` in the last bit, as in scipy).
    /// * `weibull`: `(−ln(1 − u))^(1/shape) · scale + loc`.
    pub fn scale(&self, u: f64) -> f64 {
        if self.validate().is_err() {
            return f64::NAN;
        }
        if let Self::Unif { lower, upper } = *self {
            return u * (upper - lower) + lower;
        }
        if !(0.0..=1.0).contains(&u) {
            return f64::NAN;
        }
        match *self {
            Self::Unif { .. } => unreachable!("handled above"),
            Self::Logunif { lower, upper } => {
                if u == 0.0 {
                    lower
                } else if u == 1.0 {
                    upper
                } else {
                    (lower.ln() + u * (upper.ln() - lower.ln())).exp()
                }
            }
            Self::Triang { lower, upper, peak: c } => {
                let x = if u < c { (c * u).sqrt() } else { 1.0 - ((1.0 - c) * (1.0 - u)).sqrt() };
                x * (upper - lower) + lower
            }
            Self::Norm { mean, std } => norm_ppf(u) * std + mean,
            Self::Lognorm { mean, std } => (norm_ppf(u) * std + mean).exp(),
            Self::Truncnorm { lower, upper, mean, std } => {
                let (a, b) = ((lower - mean) / std, (upper - mean) / std);
                let x = if u == 0.0 {
                    a
                } else if u == 1.0 {
                    b
                } else {
                    truncnorm_ppf_standard(u, a, b)
                };
                x * std + mean
            }
            Self::Weibull { shape, scale, loc } => {
                if u == 1.0 {
                    f64::INFINITY
                } else {
                    (-(-u).ln_1p()).powf(1.0 / shape) * scale + loc
                }
            }
        }
    }

    /// The closed support [low, high] of the distribution (infinite ends for `norm`, and above
    /// for `lognorm` and `weibull`): the values of [`Self::scale`] at u = 0 and u = 1.
    pub fn support(&self) -> (f64, f64) {
        (self.scale(0.0), self.scale(1.0))
    }
}

/// Maps a unit-cube design to physical values, column `j` through `dists[j]`: the equivalent of
/// `SALib.util.scale_samples(unit, problem)` with `problem["dists"]` and `problem["bounds"]`
/// given by `dists` (see [`Distribution`]).
///
/// Apply it to the points of any design ([`crate::saltelli`], [`crate::lhs`], …): with the
/// Saltelli design of `n` base samples it reproduces `SALib.sample.sobol.sample(problem, n,
/// calc_second_order=…, scramble=False, skip_values=saltelli_skip(n))`.
///
/// # Errors
/// * [`GsaError::LengthMismatch`] if `dists.len() != unit.cols()`;
/// * the first [`Distribution::validate`] error;
/// * [`GsaError::UnboundedSample`] for a coordinate outside [0, 1] (or NaN), or one that maps
///   to ±∞ (u = 0 or 1 under an unbounded distribution): SALib would silently return the
///   infinity, which no model can run at.
pub fn scale_samples(unit: &Matrix, dists: &[Distribution]) -> Result<Matrix, GsaError> {
    if dists.len() != unit.cols() {
        return Err(GsaError::LengthMismatch { what: "dists", expected: unit.cols(), actual: dists.len() });
    }
    for d in dists {
        d.validate()?;
    }
    let mut out = Vec::with_capacity(unit.as_slice().len());
    for (row, values) in unit.iter_rows().enumerate() {
        for (factor, (&u, d)) in values.iter().zip(dists).enumerate() {
            let x = d.scale(u);
            if !(0.0..=1.0).contains(&u) || !x.is_finite() {
                return Err(GsaError::UnboundedSample { row, factor, u, dist: d.salib_name() });
            }
            out.push(x);
        }
    }
    Matrix::from_row_major(unit.rows(), unit.cols(), out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: f64, want: f64, rel: f64) -> bool {
        (got - want).abs() <= rel * want.abs().max(1e-300)
    }

    #[test]
    fn closed_forms_and_known_quantiles() {
        let u = Distribution::from_salib("unif", &[2.0, 6.0]).unwrap();
        assert_eq!(u.scale(0.25), 3.0);
        assert_eq!(u.support(), (2.0, 6.0));

        // Normal: the 97.5 % quantile is mean + 1.959963984540054 std.
        let n = Distribution::from_salib("norm", &[10.0, 2.0]).unwrap();
        assert!(close(n.scale(0.975), 10.0 + 2.0 * 1.959963984540054, 1e-15));
        assert_eq!(n.scale(0.5), 10.0);
        assert_eq!(n.support(), (f64::NEG_INFINITY, f64::INFINITY));

        // Lognormal: the median is exp(mean).
        let ln = Distribution::from_salib("lognorm", &[1.2, 0.3]).unwrap();
        assert!(close(ln.scale(0.5), 1.2f64.exp(), 1e-15));
        assert_eq!(ln.support(), (0.0, f64::INFINITY));

        // Log-uniform: the median is the geometric mean.
        let lu = Distribution::from_salib("logunif", &[1e-3, 10.0]).unwrap();
        assert!(close(lu.scale(0.5), (1e-3f64 * 10.0).sqrt(), 1e-14));
        assert_eq!(lu.support(), (1e-3, 10.0));

        // Triangular [1, 3] peaking at 2: CDF (x − 1)²/2 below the mode, so the quartile is
        // 1 + √0.5, and the mode itself is the median.
        let t = Distribution::from_salib("triang", &[1.0, 3.0, 0.5]).unwrap();
        assert!(close(t.scale(0.25), 1.0 + 0.5f64.sqrt(), 1e-15));
        assert_eq!(t.scale(0.5), 2.0);
        assert_eq!(t.support(), (1.0, 3.0));

        // Peak at either end (SALib refuses peak = 1, scipy allows it): CDF ((x − a)/w)² for
        // peak 1, 1 − (1 − (x − a)/w)² for peak 0.
        let right = Distribution::from_salib("triang", &[0.0, 2.0, 1.0]).unwrap();
        assert!(close(right.scale(0.36), 2.0 * 0.6, 1e-15));
        let left = Distribution::from_salib("triang", &[-1.0, 1.0, 0.0]).unwrap();
        assert!(close(left.scale(0.75), -1.0 + 2.0 * 0.5, 1e-15));

        // Weibull with shape 1 is exponential: quantile −scale ln(1 − u) + loc.
        let w = Distribution::from_salib("weibull", &[1.0, 2.0, 5.0]).unwrap();
        assert!(close(w.scale(0.5), 5.0 + 2.0 * std::f64::consts::LN_2, 1e-15));
        assert_eq!(w.support(), (5.0, f64::INFINITY));
        assert_eq!(Distribution::from_salib("weibull", &[1.5, 2.0]).unwrap().salib_bounds(), [1.5, 2.0, 0.0]);
    }

    #[test]
    fn truncnorm_matches_its_cdf() {
        // The truncated normal's CDF is (Φ(x) − Φ(α)) / (Φ(β) − Φ(α)); check the quantile
        // against it where that direct form is accurate, in all three of scipy's cases.
        use crate::special::ndtr;
        for (lower, upper, mean, std) in
            [(-1.0, 2.0, 0.5, 1.0), (2.0, 6.0, 0.0, 1.0), (-6.0, -1.0, 0.0, 1.0), (0.0, 10.0, -3.0, 1.5)]
        {
            let d = Distribution::from_salib("truncnorm", &[lower, upper, mean, std]).unwrap();
            let (a, b) = ((lower - mean) / std, (upper - mean) / std);
            for u in [0.001, 0.1, 0.37, 0.5, 0.8, 0.999] {
                let x = d.scale(u);
                assert!((lower..=upper).contains(&x));
                let z = (x - mean) / std;
                let cdf = (ndtr(z) - ndtr(a)) / (ndtr(b) - ndtr(a));
                assert!((cdf - u).abs() < 1e-9, "{lower} {upper} {mean} {std} u={u}: cdf {cdf}");
            }
            let (lo, hi) = d.support();
            assert!(close(lo, lower, 1e-15) && close(hi, upper, 1e-15));
        }
        // Without truncation in reach, it is the normal.
        let wide = Distribution::from_salib("truncnorm", &[-50.0, 50.0, 0.0, 1.0]).unwrap();
        for u in [0.01, 0.3, 0.5, 0.9] {
            assert!(close(wide.scale(u), norm_ppf(u), 1e-13) || norm_ppf(u) == 0.0);
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let err = |name: &str, b: &[f64]| Distribution::from_salib(name, b).unwrap_err();
        assert!(matches!(
            err("unif", &[1.0, 1.0]),
            GsaError::InvalidDistribution { dist: "unif", parameter: "upper", .. }
        ));
        assert!(matches!(
            err("logunif", &[0.0, 1.0]),
            GsaError::InvalidDistribution { dist: "logunif", parameter: "lower", .. }
        ));
        assert!(matches!(
            err("triang", &[0.0, 1.0, 1.5]),
            GsaError::InvalidDistribution { dist: "triang", parameter: "peak", .. }
        ));
        assert!(matches!(
            err("norm", &[0.0, 0.0]),
            GsaError::InvalidDistribution { dist: "norm", parameter: "std", .. }
        ));
        assert!(matches!(
            err("truncnorm", &[2.0, 1.0, 0.0, 1.0]),
            GsaError::InvalidDistribution { dist: "truncnorm", parameter: "upper", .. }
        ));
        assert!(matches!(
            err("truncnorm", &[1e200, 2e200, 0.0, 1.0]),
            GsaError::InvalidDistribution { dist: "truncnorm", parameter: "lower", .. }
        ));
        assert!(matches!(
            err("lognorm", &[0.0, -1.0]),
            GsaError::InvalidDistribution { dist: "lognorm", parameter: "std", .. }
        ));
        assert!(matches!(
            err("weibull", &[0.0, 1.0]),
            GsaError::InvalidDistribution { dist: "weibull", parameter: "shape", .. }
        ));
        assert!(matches!(
            err("norm", &[f64::NAN, 1.0]),
            GsaError::InvalidDistribution { dist: "norm", parameter: "mean", .. }
        ));
        assert_eq!(
            err("triang", &[3.0, 0.5]),
            GsaError::DistributionArity { dist: "triang", layout: "[lower, upper, peak]", actual: 2 }
        );
        assert_eq!(err("gauss", &[0.0, 1.0]), GsaError::UnknownDistribution { name: "gauss".into() });
        let msg = err("truncnorm", &[0.0, 1.0, 0.0, -2.0]).to_string();
        assert_eq!(msg, "truncnorm parameter `std` = -2 is invalid: expected greater than 0");
        // Hand-built invalid values give NaN, like scipy.
        assert!(Distribution::Norm { mean: 0.0, std: -1.0 }.scale(0.5).is_nan());
        assert!(Distribution::Unif { lower: 1.0, upper: 0.0 }.scale(0.5).is_nan());
        assert!(Distribution::Unif { lower: 0.0, upper: 1.0 }.validate().is_ok());
        for name in SALIB_DISTRIBUTIONS {
            let b: &[f64] = match name {
                "triang" => &[0.0, 1.0, 0.5],
                "truncnorm" => &[0.0, 1.0, 0.5, 1.0],
                _ => &[0.5, 1.0],
            };
            assert_eq!(Distribution::from_salib(name, b).unwrap().salib_name(), name);
        }
    }

    #[test]
    fn scale_samples_maps_columns_and_refuses_infinities() {
        let unit = Matrix::from_row_major(2, 2, vec![0.25, 0.5, 0.75, 0.975]).unwrap();
        let dists = [Distribution::Unif { lower: 0.0, upper: 4.0 }, Distribution::Norm { mean: 1.0, std: 1.0 }];
        let x = scale_samples(&unit, &dists).unwrap();
        assert_eq!(x.row(0), &[1.0, 1.0]);
        assert_eq!(x.get(1, 0), 3.0);
        assert!(close(x.get(1, 1), 1.0 + 1.959963984540054, 1e-15));
        let edge = Matrix::from_row_major(1, 2, vec![0.0, 0.0]).unwrap();
        assert_eq!(
            scale_samples(&edge, &dists),
            Err(GsaError::UnboundedSample { row: 0, factor: 1, u: 0.0, dist: "norm" })
        );
        let outside = Matrix::from_row_major(1, 2, vec![1.5, 0.5]).unwrap();
        assert!(matches!(scale_samples(&outside, &dists), Err(GsaError::UnboundedSample { factor: 0, .. })));
        assert!(matches!(scale_samples(&unit, &dists[..1]), Err(GsaError::LengthMismatch { what: "dists", .. })));
    }
}
