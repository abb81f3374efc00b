//! Failed-run policy: which base samples or trajectories a failed model run invalidates.
//!
//! A Saltelli estimate needs every row of a base sample and a Morris elementary effect needs
//! every point of its trajectory, so a failed run removes its whole base sample (all its
//! `A, AB, BA, B` rows) or its whole trajectory. The estimators accept the reduced set.

use crate::error::GsaError;
use crate::matrix::Matrix;
use crate::saltelli::rows_per_base;

/// What to do when some runs failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FailurePolicy {
    /// Remove the affected base samples or trajectories and estimate from the rest.
    Drop,
    /// Return [`GsaError::FailedRuns`] if any run failed.
    Fail,
}

/// Saltelli outputs with the failed base samples removed.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolRetained {
    /// Outputs of the kept base samples, still in SALib row order; input to [`crate::sobol_analyze`].
    pub y: Vec<f64>,
    /// Base samples removed (0-based, ascending).
    pub dropped: Vec<usize>,
}

/// Morris design and outputs with the failed trajectories removed.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisRetained {
    /// Points of the kept trajectories; input to [`crate::morris_analyze`].
    pub x: Matrix,
    /// Outputs of the kept trajectories.
    pub y: Vec<f64>,
    /// Trajectories removed (0-based, ascending).
    pub dropped: Vec<usize>,
}

/// Base samples (ascending) with at least one failed row, from a per-row `failed` mask over a
/// Saltelli design of `d` factors.
pub fn sobol_failed_bases(failed: &[bool], d: usize, second_order: bool) -> Result<Vec<usize>, GsaError> {
    failed_blocks(failed, rows_per_base(d, second_order))
}

/// Trajectories (ascending) with at least one failed run, from a per-row `failed` mask over a
/// Morris design of `d` factors.
pub fn morris_failed_trajectories(failed: &[bool], d: usize) -> Result<Vec<usize>, GsaError> {
    failed_blocks(failed, d + 1)
}

/// Applies `policy` to Saltelli outputs `y` (SALib row order) and their per-row `failed` mask.
/// Values of failed rows are never read, so they may be NaN.
pub fn sobol_retain(
    y: &[f64],
    failed: &[bool],
    d: usize,
    second_order: bool,
    policy: FailurePolicy,
) -> Result<SobolRetained, GsaError> {
    check_mask(failed, y.len(), policy)?;
    let block = rows_per_base(d, second_order);
    let dropped = failed_blocks(failed, block)?;
    let y = keep_blocks(y, block, &dropped);
    Ok(SobolRetained { y, dropped })
}

/// Applies `policy` to a Morris design `x`, its outputs `y` and their per-row `failed` mask.
/// Values of failed rows are never read, so they may be NaN.
pub fn morris_retain(
    x: &Matrix,
    y: &[f64],
    failed: &[bool],
    policy: FailurePolicy,
) -> Result<MorrisRetained, GsaError> {
    if y.len() != x.rows() {
        return Err(GsaError::LengthMismatch { what: "y", expected: x.rows(), actual: y.len() });
    }
    check_mask(failed, y.len(), policy)?;
    let d = x.cols();
    let dropped = failed_blocks(failed, d + 1)?;
    let y = keep_blocks(y, d + 1, &dropped);
    let kept = keep_blocks(x.as_slice(), (d + 1) * d, &dropped);
    let x = Matrix::from_row_major(y.len(), d, kept)?;
    Ok(MorrisRetained { x, y, dropped })
}

fn check_mask(failed: &[bool], rows: usize, policy: FailurePolicy) -> Result<(), GsaError> {
    if failed.len() != rows {
        return Err(GsaError::LengthMismatch { what: "failed", expected: rows, actual: failed.len() });
    }
    if policy == FailurePolicy::Fail
        && let Some(first_row) = failed.iter().position(|&f| f)
    {
        return Err(GsaError::FailedRuns { count: failed.iter().filter(|&&f| f).count(), first_row });
    }
    Ok(())
}

fn failed_blocks(failed: &[bool], block: usize) -> Result<Vec<usize>, GsaError> {
    if !failed.len().is_multiple_of(block) {
        return Err(GsaError::NotAMultiple { what: "failed", len: failed.len(), block });
    }
    Ok(failed.chunks_exact(block).enumerate().filter(|(_, rows)| rows.contains(&true)).map(|(i, _)| i).collect())
}

/// Concatenates the blocks of `values` whose index is not in the ascending list `dropped`.
fn keep_blocks<T: Copy>(values: &[T], block: usize, dropped: &[usize]) -> Vec<T> {
    let mut skip = dropped.iter().peekable();
    let mut out = Vec::with_capacity(values.len());
    for (i, chunk) in values.chunks_exact(block).enumerate() {
        if skip.next_if_eq(&&i).is_none() {
            out.extend_from_slice(chunk);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bootstrap::BootstrapSettings;
    use crate::morris::{morris, morris_analyze};
    use crate::saltelli::saltelli;
    use crate::sobol::sobol_analyze;

    #[test]
    fn sobol_failed_rows_map_to_their_base_samples() {
        // d = 2 without second order: 4 rows per base sample.
        let mut failed = vec![false; 20];
        failed[5] = true; // base 1, AB_1
        failed[7] = true; // base 1, B
        failed[16] = true; // base 4, A
        assert_eq!(sobol_failed_bases(&failed, 2, false).unwrap(), [1, 4]);
        assert_eq!(
            sobol_failed_bases(&failed[..19], 2, false),
            Err(GsaError::NotAMultiple { what: "failed", len: 19, block: 4 })
        );
        let y: Vec<f64> = (0..20).map(f64::from).collect();
        let kept = sobol_retain(&y, &failed, 2, false, FailurePolicy::Drop).unwrap();
        assert_eq!(kept.dropped, [1, 4]);
        assert_eq!(kept.y, [0.0, 1.0, 2.0, 3.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0]);
        assert_eq!(
            sobol_retain(&y, &failed, 2, false, FailurePolicy::Fail),
            Err(GsaError::FailedRuns { count: 3, first_row: 5 })
        );
        assert_eq!(sobol_retain(&y, &[false; 20], 2, false, FailurePolicy::Fail).unwrap().y, y);
    }

    #[test]
    fn dropping_a_base_sample_equals_analysing_the_rest() {
        let d = 3;
        let design = saltelli(64, d, true).unwrap();
        let mut y: Vec<f64> = design.points.iter_rows().map(|x| x[0] + 2.0 * x[1] * x[2]).collect();
        let block = rows_per_base(d, true);
        let mut failed = vec![false; y.len()];
        failed[10 * block + 3] = true;
        y[10 * block + 3] = f64::NAN;
        let kept = sobol_retain(&y, &failed, d, true, FailurePolicy::Drop).unwrap();
        let mut manual = y[..10 * block].to_vec();
        manual.extend_from_slice(&y[11 * block..]);
        assert_eq!(kept.y, manual);
        let bs = BootstrapSettings { resamples: 50, ..Default::default() };
        assert_eq!(sobol_analyze(&kept.y, d, true, &bs).unwrap().n_base, 63);
    }

    #[test]
    fn morris_drops_whole_trajectories() {
        let m = morris(5, 2, 4, 3).unwrap();
        let mut y: Vec<f64> = m.points.iter_rows().map(|x| x[0] - x[1]).collect();
        let mut failed = vec![false; y.len()];
        failed[4] = true; // trajectory 1, step 1
        y[4] = f64::NAN;
        assert_eq!(morris_failed_trajectories(&failed, 2).unwrap(), [1]);
        let kept = morris_retain(&m.points, &y, &failed, FailurePolicy::Drop).unwrap();
        assert_eq!(kept.dropped, [1]);
        assert_eq!(kept.x.rows(), 12);
        assert_eq!(kept.x.row(3), m.points.row(6));
        assert_eq!(kept.y[3], y[6]);
        let s = morris_analyze(&kept.x, &kept.y, 4, &BootstrapSettings::default()).unwrap();
        assert_eq!(s.trajectories, 4);
        assert!((s.mu[0] - 1.0).abs() < 1e-12 && (s.mu[1] + 1.0).abs() < 1e-12);
        assert_eq!(
            morris_retain(&m.points, &y, &failed, FailurePolicy::Fail),
            Err(GsaError::FailedRuns { count: 1, first_row: 4 })
        );
        assert!(matches!(
            morris_retain(&m.points, &y, &failed[..5], FailurePolicy::Drop),
            Err(GsaError::LengthMismatch { what: "failed", .. })
        ));
    }
}
