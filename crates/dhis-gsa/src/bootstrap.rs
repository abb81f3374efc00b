//! Bootstrap settings and interval summaries shared by the estimators.

use crate::error::{GsaError, invalid};
use crate::normal::norm_ppf;

/// How bootstrap confidence intervals are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapSettings {
    /// Number of bootstrap resamples (at least 2).
    pub resamples: usize,
    /// Confidence level in (0, 1), e.g. 0.95.
    pub level: f64,
    /// Seed of the resampling generator; the same seed gives the same intervals.
    pub seed: u64,
}

impl Default for BootstrapSettings {
    /// 1000 resamples at 95 % with seed 0.
    fn default() -> Self {
        Self { resamples: 1000, level: 0.95, seed: 0 }
    }
}

impl BootstrapSettings {
    /// Checks the settings and returns the two-sided z-quantile `Φ⁻¹(0.5 + level / 2)`.
    pub(crate) fn z(&self) -> Result<f64, GsaError> {
        if self.resamples < 2 {
            return Err(invalid("resamples", self.resamples, "at least 2"));
        }
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(invalid("level", self.level, "a confidence level strictly between 0 and 1"));
        }
        Ok(norm_ppf(0.5 + self.level / 2.0))
    }
}

/// A point estimate with its bootstrap uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexEstimate {
    /// Point estimate from all retained base samples.
    pub value: f64,
    /// SALib's `*_conf`: half-width `z · s`, with `z = Φ⁻¹(0.5 + level/2)` and `s` the standard
    /// deviation (ddof = 1) of the bootstrap estimates. The symmetric interval is `value ± conf`.
    pub conf: f64,
    /// Lower percentile bound: the `(1 − level)/2` quantile of the bootstrap estimates
    /// (linear interpolation between order statistics, numpy's default).
    pub low: f64,
    /// Upper percentile bound: the `(1 + level)/2` quantile of the bootstrap estimates.
    pub high: f64,
}

impl IndexEstimate {
    /// Summarises bootstrap replicates `samples` (sorted in place) around `value`.
    pub(crate) fn from_bootstrap(value: f64, samples: &mut [f64], z: f64, level: f64) -> Self {
        let n = samples.len() as f64;
        let mean = samples.iter().sum::<f64>() / n;
        let var = samples.iter().map(|s| (s - mean) * (s - mean)).sum::<f64>() / (n - 1.0);
        samples.sort_by(f64::total_cmp);
        Self {
            value,
            conf: z * var.sqrt(),
            low: quantile_sorted(samples, (1.0 - level) / 2.0),
            high: quantile_sorted(samples, (1.0 + level) / 2.0),
        }
    }
}

/// Quantile `q` of non-empty sorted data, interpolating linearly between order statistics.
pub(crate) fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_matches_numpy_linear() {
        // numpy.quantile([1, 2, 3, 4, 10], [0.025, 0.5, 0.975]) = [1.1, 3.0, 9.4]
        let x = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert!((quantile_sorted(&x, 0.025) - 1.1).abs() < 1e-12);
        assert_eq!(quantile_sorted(&x, 0.5), 3.0);
        assert!((quantile_sorted(&x, 0.975) - 9.4).abs() < 1e-12);
        assert_eq!(quantile_sorted(&x, 1.0), 10.0);
    }

    #[test]
    fn summary_uses_sample_std() {
        let mut s = [1.0, 2.0, 3.0, 4.0];
        let e = IndexEstimate::from_bootstrap(2.5, &mut s, 2.0, 0.5);
        assert!((e.conf - 2.0 * (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((e.low, e.high), (1.75, 3.25));
    }

    #[test]
    fn settings_are_validated() {
        let bad = BootstrapSettings { resamples: 1, ..Default::default() };
        assert!(matches!(bad.z(), Err(GsaError::InvalidArgument { name: "resamples", .. })));
        for level in [0.0, 1.0, f64::NAN] {
            let bad = BootstrapSettings { level, ..Default::default() };
            assert!(matches!(bad.z(), Err(GsaError::InvalidArgument { name: "level", .. })));
        }
        assert!((BootstrapSettings::default().z().unwrap() - 1.959963984540054).abs() < 1e-15);
    }
}
