//! RBD-FAST first-order indices from given data, replicating `SALib.analyze.rbd_fast.analyze`.

use std::f64::consts::PI;

use crate::bootstrap::{BootstrapSettings, IndexEstimate};
use crate::error::{GsaError, invalid};
use crate::matrix::Matrix;
use crate::rng::Xoshiro256StarStar;

/// RBD-FAST first-order indices of one model output.
#[derive(Debug, Clone, PartialEq)]
pub struct RbdFastIndices {
    /// Number of rows N the point estimates use.
    pub rows: usize,
    /// The interference parameter M: harmonics summed per factor.
    pub m: usize,
    /// Bias-corrected first-order indices S1, one per factor (column of `x`).
    pub s1: Vec<IndexEstimate>,
}

/// First-order sensitivity indices S1 of output `y` to each column of `x` by RBD-FAST
/// (Tarantola, Gatelli & Mara 2006; Plischke 2010; Tissot & Prieur 2012), from any sample:
/// an [`crate::lhs`] design, a Sobol or random sample, or measured data, in physical or
/// unit-cube units (only the order of each column matters).
///
/// Replicates the point estimates of `SALib.analyze.rbd_fast.analyze(problem, X, Y, M=m)`
/// (SALib 1.6.0). For each factor i:
/// 1. the rows are sorted by `x[:, i]` and reordered as SALib's `permute_outputs` does (Plischke's
///    EASI ordering): the sorted rows at even positions ascending, then those at odd positions
///    descending, so y becomes a periodic signal in the factor;
/// 2. its periodogram P (`scipy.signal.periodogram`: mean removed, one-sided) gives
///    S1 = Σ_{k=1..M} P_k / Σ_{k≥1} P_k; here `P_k ∝ |Σ_n y_n e^{−2πikn/N}|²` is evaluated
///    directly for k ≤ M and the denominator by Parseval's identity, equal to scipy's FFT sums
///    up to rounding;
/// 3. bias correction (Tissot & Prieur 2012): S1 ← S1 − λ/(1 − λ) · (1 − S1), λ = 2M/N.
///
/// Ties in a column are ordered by row (a stable sort); numpy's default `argsort` is not
/// stable, so with tied inputs (discrete factors) the estimates may differ from SALib's.
///
/// Intervals follow SALib's scheme, each resample drawing ⌊N/2⌋ rows with replacement and
/// recomputing steps 1–3 with that N, from a [`Xoshiro256StarStar`] seeded with
/// `bootstrap.seed` (one draw of rows per resample, shared by all factors); SALib draws from
/// numpy, so its `S1_conf` differs by sampling noise. A resample whose output is constant
/// counts as S1 = 0 before the correction.
///
/// # Errors
/// * [`GsaError::LengthMismatch`] if `y.len() != x.rows()`; [`GsaError::NonFinite`] for NaN
///   or infinite values;
/// * [`GsaError::InvalidArgument`] for `m = 0`, and [`GsaError::TooManyHarmonics`] unless
///   2M < ⌊N/2⌋ (the bias correction needs 2M < N, and the bootstrap uses N/2 rows);
/// * [`GsaError::ConstantOutput`] for a constant `y`, [`GsaError::ConstantInput`] for a
///   constant column of `x`.
pub fn rbd_fast_analyze(
    x: &Matrix,
    y: &[f64],
    m: usize,
    bootstrap: &BootstrapSettings,
) -> Result<RbdFastIndices, GsaError> {
    let n = x.rows();
    if y.len() != n {
        return Err(GsaError::LengthMismatch { what: "y", expected: n, actual: y.len() });
    }
    if m == 0 {
        return Err(invalid("m", m, "at least 1 harmonic"));
    }
    let half = n / 2;
    if 2 * m >= half {
        return Err(GsaError::TooManyHarmonics { m, rows: n, max: half.saturating_sub(1) / 2 });
    }
    if let Some(index) = x.as_slice().iter().position(|v| !v.is_finite()) {
        return Err(GsaError::NonFinite { what: "x", index });
    }
    if let Some(index) = y.iter().position(|v| !v.is_finite()) {
        return Err(GsaError::NonFinite { what: "y", index });
    }
    if y.iter().all(|&v| v == y[0]) {
        return Err(GsaError::ConstantOutput);
    }
    let d = x.cols();
    let columns: Vec<Vec<f64>> = (0..d).map(|j| x.iter_rows().map(|r| r[j]).collect()).collect();
    if let Some(factor) = columns.iter().position(|c| c.iter().all(|&v| v == c[0])) {
        return Err(GsaError::ConstantInput { factor });
    }
    let z = bootstrap.z()?;

    let full = Spectrum::new(n);
    let point: Vec<f64> = columns.iter().map(|c| first_order(c, y, m, &full)).collect();

    let reps = bootstrap.resamples;
    let part = Spectrum::new(half);
    let mut rng = Xoshiro256StarStar::seed_from_u64(bootstrap.seed);
    let mut samples = vec![0.0; d * reps];
    let (mut xs, mut ys) = (vec![0.0; half], vec![0.0; half]);
    let mut picks = vec![0usize; half];
    for r in 0..reps {
        for p in &mut picks {
            *p = rng.index(n);
        }
        for (o, &p) in ys.iter_mut().zip(&picks) {
            *o = y[p];
        }
        for (j, c) in columns.iter().enumerate() {
            for (o, &p) in xs.iter_mut().zip(&picks) {
                *o = c[p];
            }
            samples[j * reps + r] = first_order(&xs, &ys, m, &part);
        }
    }
    let s1 = point
        .iter()
        .zip(samples.chunks_exact_mut(reps))
        .map(|(&v, s)| IndexEstimate::from_bootstrap(v, s, z, bootstrap.level))
        .collect();
    Ok(RbdFastIndices { rows: n, m, s1 })
}

/// Twiddle factors cos, sin of 2πj/N for j < N.
struct Spectrum {
    cos: Vec<f64>,
    sin: Vec<f64>,
}

impl Spectrum {
    fn new(n: usize) -> Self {
        let angle = |j: usize| 2.0 * PI * j as f64 / n as f64;
        Self { cos: (0..n).map(|j| angle(j).cos()).collect(), sin: (0..n).map(|j| angle(j).sin()).collect() }
    }
}

/// Bias-corrected RBD-FAST S1 of `y` to one input column `x` (equal lengths N, 2M < N).
fn first_order(x: &[f64], y: &[f64], m: usize, tw: &Spectrum) -> f64 {
    let n = x.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    // SALib's permute_outputs: even positions ascending, then odd positions descending.
    let perm = order.iter().step_by(2).chain(order.iter().skip(1).step_by(2).rev());
    let mean = y.iter().sum::<f64>() / n as f64;
    let signal: Vec<f64> = perm.map(|&i| y[i] - mean).collect();

    let f0: f64 = signal.iter().sum();
    let energy: f64 = signal.iter().map(|v| v * v).sum();
    // One-sided periodogram without its common 1/N factor: Σ_{k≥1} P_k = Σ_{k=1..N−1} |F_k|²
    // = N Σ z² − F_0² (Parseval), and P_k = 2 |F_k|² for 1 ≤ k ≤ M < N/2.
    let total = n as f64 * energy - f0 * f0;
    if total <= 0.0 {
        return unskew(0.0, m, n);
    }
    let mut harmonics = 0.0;
    for k in 1..=m {
        let (mut re, mut im) = (0.0, 0.0);
        for (t, &v) in signal.iter().enumerate() {
            let j = (k * t) % n;
            re += v * tw.cos[j];
            im -= v * tw.sin[j];
        }
        harmonics += 2.0 * (re * re + im * im);
    }
    unskew(harmonics / total, m, n)
}

/// Tissot & Prieur's (2012) bias correction, SALib's `unskew_S1`.
fn unskew(s1: f64, m: usize, n: usize) -> f64 {
    let lambda = (2 * m) as f64 / n as f64;
    s1 - lambda / (1.0 - lambda) * (1.0 - s1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lhs::lhs;

    #[test]
    fn linear_model_matches_closed_form() {
        // Y = Σ a_i X_i with independent U(0, 1) inputs: S1_i = a_i² / Σ a². At N = 4000 the
        // estimator error is a few 1e-3 (the harmonic leakage of the triangle-shaped permuted
        // signal beyond M = 10 is ~1e-4).
        let a = [1.0, -2.0, 0.5, 0.0];
        let total: f64 = a.iter().map(|v| v * v).sum();
        let x = lhs(4000, a.len(), 17).unwrap();
        let y: Vec<f64> = x.iter_rows().map(|r| r.iter().zip(&a).map(|(x, a)| x * a).sum()).collect();
        let s = rbd_fast_analyze(&x, &y, 10, &BootstrapSettings { resamples: 200, ..Default::default() }).unwrap();
        for (i, ai) in a.iter().enumerate() {
            let exact = ai * ai / total;
            assert!((s.s1[i].value - exact).abs() < 0.01, "S1_{i} = {:?}, exact {exact}", s.s1[i]);
            assert!(s.s1[i].conf > 0.0 && s.s1[i].conf < 0.1, "{:?}", s.s1[i]);
        }
        assert_eq!((s.rows, s.m), (4000, 10));
    }

    #[test]
    fn depends_only_on_the_order_of_each_column() {
        let x = lhs(500, 2, 3).unwrap();
        let y: Vec<f64> = x.iter_rows().map(|r| (6.0 * r[0]).sin() + r[1] * r[1]).collect();
        let stretched =
            Matrix::from_row_major(500, 2, x.iter_rows().flat_map(|r| [r[0].exp(), 10.0 * r[1] - 3.0]).collect())
                .unwrap();
        let bs = BootstrapSettings { resamples: 50, ..Default::default() };
        let a = rbd_fast_analyze(&x, &y, 6, &bs).unwrap();
        let b = rbd_fast_analyze(&stretched, &y, 6, &bs).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn refuses_what_does_not_fit() {
        let bs = BootstrapSettings::default();
        let x = lhs(40, 2, 1).unwrap();
        let y: Vec<f64> = x.iter_rows().map(|r| r[0] + r[1]).collect();
        assert!(matches!(rbd_fast_analyze(&x, &y, 0, &bs), Err(GsaError::InvalidArgument { name: "m", .. })));
        // N = 40: ⌊N/2⌋ = 20, so M ≤ 9.
        assert!(rbd_fast_analyze(&x, &y, 9, &bs).is_ok());
        assert_eq!(rbd_fast_analyze(&x, &y, 10, &bs), Err(GsaError::TooManyHarmonics { m: 10, rows: 40, max: 9 }));
        assert_eq!(rbd_fast_analyze(&x, &[1.0; 40], 2, &bs), Err(GsaError::ConstantOutput));
        assert!(matches!(rbd_fast_analyze(&x, &y[..39], 2, &bs), Err(GsaError::LengthMismatch { what: "y", .. })));
        let flat = Matrix::from_row_major(40, 2, x.iter_rows().flat_map(|r| [r[0], 0.5]).collect()).unwrap();
        assert_eq!(rbd_fast_analyze(&flat, &y, 2, &bs), Err(GsaError::ConstantInput { factor: 1 }));
        let mut bad = y.clone();
        bad[3] = f64::INFINITY;
        assert_eq!(rbd_fast_analyze(&x, &bad, 2, &bs), Err(GsaError::NonFinite { what: "y", index: 3 }));
    }
}
