//! Morris elementary-effects screening: trajectory design and μ, μ*, σ estimators, replicating
//! `SALib.sample.morris.sample` (without trajectory optimisation) and `SALib.analyze.morris.analyze`.

use crate::bootstrap::BootstrapSettings;
use crate::error::{GsaError, invalid};
use crate::matrix::Matrix;
use crate::rng::Xoshiro256StarStar;

/// Identity of one row of a Morris design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MorrisRow {
    /// Trajectory index (0-based), the unit that failed-run handling drops.
    pub trajectory: usize,
    /// Position in the trajectory, `0..=d`; step 0 is the trajectory's starting point.
    pub step: usize,
    /// Factor (0-based column) changed from the previous row; `None` at step 0.
    pub factor: Option<usize>,
}

/// A Morris design on the `levels`-level grid of [0, 1]^d.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisDesign {
    /// `trajectories · (d + 1)` points, trajectory by trajectory.
    pub points: Matrix,
    /// Identity of each row of `points`.
    pub rows: Vec<MorrisRow>,
    /// Number of trajectories `r`.
    pub trajectories: usize,
    /// Number of factors.
    pub d: usize,
    /// Grid levels `p`.
    pub levels: usize,
    /// Step Δ = p / (2(p − 1)) in unit-cube coordinates.
    pub delta: f64,
}

/// Morris screening measures of one model output.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisIndices {
    /// Number of trajectories used.
    pub trajectories: usize,
    /// μ: mean elementary effect per factor (Morris 1991).
    pub mu: Vec<f64>,
    /// μ*: mean absolute elementary effect per factor (Campolongo et al. 2007).
    pub mu_star: Vec<f64>,
    /// σ: standard deviation (ddof = 1) of the elementary effects per factor.
    pub sigma: Vec<f64>,
    /// Bootstrap half-width of μ*: `z · std(ddof = 1)` of μ* over resampled trajectories, like
    /// SALib's `mu_star_conf`.
    pub mu_star_conf: Vec<f64>,
    /// Elementary effects, one row per trajectory, one column per factor.
    pub elementary_effects: Matrix,
}

/// Step Δ = p / (2(p − 1)) of a `levels`-level Morris grid; `levels` must be even and ≥ 2.
pub fn morris_delta(levels: usize) -> Result<f64, GsaError> {
    if levels < 2 || !levels.is_multiple_of(2) {
        return Err(invalid("levels", levels, "an even number of grid levels, at least 2"));
    }
    Ok(levels as f64 / (2.0 * (levels - 1) as f64))
}

/// `r` random Morris trajectories of `d + 1` points each on the grid {0, 1/(p−1), …, 1} with
/// `p = levels`.
///
/// As in SALib (Morris 1991, B* = (J x* + Δ/2 ((2B − J) D* + J)) P*): each factor gets a base
/// level x* uniform on {0, …, 1 − Δ} and a random direction; a factor moving up starts at x* and
/// steps to x* + Δ, one moving down starts at x* + Δ and steps to x*; the factors move one per
/// step in a uniformly random order. Every point stays in [0, 1]. Draws per trajectory, in
/// order: d base levels, d directions, one shuffle, all from one generator seeded with `seed`.
pub fn morris(r: usize, d: usize, levels: usize, seed: u64) -> Result<MorrisDesign, GsaError> {
    if r == 0 {
        return Err(invalid("r", r, "at least 1 trajectory"));
    }
    if d == 0 {
        return Err(invalid("d", d, "at least 1"));
    }
    let delta = morris_delta(levels)?;
    let half = levels / 2;
    let grid = |level: usize| level as f64 / (levels - 1) as f64;
    let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
    let mut points = Matrix::zeros(r * (d + 1), d);
    let mut rows = Vec::with_capacity(r * (d + 1));
    let mut order: Vec<usize> = (0..d).collect();
    for t in 0..r {
        let base: Vec<usize> = (0..d).map(|_| rng.index(half)).collect();
        let up: Vec<bool> = (0..d).map(|_| rng.next_u64() >> 63 == 1).collect();
        order.sort_unstable();
        rng.shuffle(&mut order);
        let mut level: Vec<usize> = (0..d).map(|j| if up[j] { base[j] } else { base[j] + half }).collect();
        for step in 0..=d {
            let factor = step.checked_sub(1).map(|s| order[s]);
            if let Some(j) = factor {
                level[j] = if up[j] { level[j] + half } else { level[j] - half };
            }
            for (x, &l) in points.row_mut(t * (d + 1) + step).iter_mut().zip(&level) {
                *x = grid(l);
            }
            rows.push(MorrisRow { trajectory: t, step, factor });
        }
    }
    Ok(MorrisDesign { points, rows, trajectories: r, d, levels, delta })
}

/// Morris measures of one output `y` of the design `x` (one row per run, trajectories of
/// `d + 1` consecutive rows, `d = x.cols()`).
///
/// Elementary effect of the factor changed at a step: `(f(higher) − f(lower)) / Δ`, with Δ the
/// unit-cube step of the `levels` grid. Like SALib, only the sign of each change in `x` is used,
/// so `x` may be the unit-cube design or its physical image under any increasing map per factor
/// (SALib's `problem["bounds"]` scaling): the effects are in output units per Δ of the unit
/// cube either way. Each step must change exactly one factor and each factor must change once
/// per trajectory. Trajectories with failed runs may be removed beforehand
/// ([`crate::morris_retain`]); at least 2 must remain.
pub fn morris_analyze(
    x: &Matrix,
    y: &[f64],
    levels: usize,
    bootstrap: &BootstrapSettings,
) -> Result<MorrisIndices, GsaError> {
    let d = x.cols();
    let delta = morris_delta(levels)?;
    if y.len() != x.rows() {
        return Err(GsaError::LengthMismatch { what: "y", expected: x.rows(), actual: y.len() });
    }
    if !x.rows().is_multiple_of(d + 1) {
        return Err(GsaError::NotAMultiple { what: "x", len: x.rows(), block: d + 1 });
    }
    let r = x.rows() / (d + 1);
    if r < 2 {
        return Err(GsaError::TooFewSamples { what: "Morris trajectories", available: r, required: 2 });
    }
    if let Some(index) = x.as_slice().iter().position(|v| !v.is_finite()) {
        return Err(GsaError::NonFinite { what: "x", index });
    }
    if let Some(index) = y.iter().position(|v| !v.is_finite()) {
        return Err(GsaError::NonFinite { what: "y", index });
    }
    let z = bootstrap.z()?;

    let mut ee = Matrix::zeros(r, d);
    let mut seen = vec![false; d];
    for t in 0..r {
        seen.fill(false);
        for step in 1..=d {
            let (prev, cur) = (t * (d + 1) + step - 1, t * (d + 1) + step);
            let mut changed = x.row(cur).iter().zip(x.row(prev)).enumerate().filter(|(_, (c, p))| c != p);
            let (factor, (c, p)) = match (changed.next(), changed.count()) {
                (Some(first), 0) => first,
                (first, rest) => {
                    return Err(GsaError::NotATrajectory {
                        trajectory: t,
                        step,
                        changed: first.map_or(0, |_| 1) + rest,
                    });
                }
            };
            if std::mem::replace(&mut seen[factor], true) {
                return Err(GsaError::RepeatedFactor { trajectory: t, step, factor });
            }
            let rise = if c > p { y[cur] - y[prev] } else { y[prev] - y[cur] };
            ee.row_mut(t)[factor] = rise / delta;
        }
    }

    let rf = r as f64;
    let ee_ref = &ee;
    let column = |j: usize| (0..r).map(move |t| ee_ref.get(t, j));
    let mu: Vec<f64> = (0..d).map(|j| column(j).sum::<f64>() / rf).collect();
    let mu_star: Vec<f64> = (0..d).map(|j| column(j).map(f64::abs).sum::<f64>() / rf).collect();
    let sigma: Vec<f64> =
        (0..d).map(|j| (column(j).map(|e| (e - mu[j]) * (e - mu[j])).sum::<f64>() / (rf - 1.0)).sqrt()).collect();

    let reps = bootstrap.resamples;
    let mut rng = Xoshiro256StarStar::seed_from_u64(bootstrap.seed);
    let mut sums = vec![0.0; d];
    let mut star_reps = vec![0.0; d * reps];
    for k in 0..reps {
        sums.fill(0.0);
        for _ in 0..r {
            for (s, e) in sums.iter_mut().zip(ee.row(rng.index(r))) {
                *s += e.abs();
            }
        }
        for (j, s) in sums.iter().enumerate() {
            star_reps[j * reps + k] = s / rf;
        }
    }
    let mu_star_conf = star_reps
        .chunks_exact(reps)
        .map(|m| {
            let mean = m.iter().sum::<f64>() / reps as f64;
            z * (m.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (reps as f64 - 1.0)).sqrt()
        })
        .collect();
    Ok(MorrisIndices { trajectories: r, mu, mu_star, sigma, mu_star_conf, elementary_effects: ee })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_step_one_factor_by_delta_on_the_grid() {
        for levels in [2, 4, 6, 10] {
            let (r, d) = (30, 5);
            let m = morris(r, d, levels, 123).unwrap();
            assert_eq!(m.points.rows(), r * (d + 1));
            let delta = morris_delta(levels).unwrap();
            for (i, row) in m.rows.iter().enumerate() {
                assert_eq!((row.trajectory, row.step), (i / (d + 1), i % (d + 1)));
                for &x in m.points.row(i) {
                    let scaled = x * (levels - 1) as f64;
                    assert!((0.0..=1.0).contains(&x) && (scaled - scaled.round()).abs() < 1e-12, "{x}");
                }
                match row.factor {
                    None => assert_eq!(row.step, 0),
                    Some(j) => {
                        let (cur, prev) = (m.points.row(i), m.points.row(i - 1));
                        assert!(((cur[j] - prev[j]).abs() - delta).abs() < 1e-12);
                        assert!((0..d).all(|k| k == j || cur[k] == prev[k]));
                    }
                }
            }
            for t in 0..r {
                let mut factors: Vec<usize> =
                    m.rows[t * (d + 1) + 1..(t + 1) * (d + 1)].iter().map(|row| row.factor.unwrap()).collect();
                factors.sort_unstable();
                assert_eq!(factors, (0..d).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn design_is_reproducible() {
        // Regression pin of the draw order, as grid levels (x · (p − 1)).
        let m = morris(2, 3, 4, 42).unwrap();
        let levels: Vec<u32> = m.points.as_slice().iter().map(|x| (x * 3.0).round() as u32).collect();
        assert_eq!(levels, [0, 0, 1, 2, 0, 1, 2, 2, 1, 2, 2, 3, 3, 1, 3, 1, 1, 3, 1, 3, 3, 1, 3, 1]);
        assert_eq!(morris(4, 3, 4, 9).unwrap(), morris(4, 3, 4, 9).unwrap());
        assert_ne!(morris(4, 3, 4, 9).unwrap().points, morris(4, 3, 4, 10).unwrap().points);
    }

    #[test]
    fn linear_model_mu_star_is_abs_coefficient() {
        let c = [2.0, -1.5, 0.25, 0.0];
        let m = morris(20, c.len(), 4, 1).unwrap();
        let y: Vec<f64> = m.points.iter_rows().map(|x| c.iter().zip(x).map(|(c, x)| c * x).sum()).collect();
        let s = morris_analyze(&m.points, &y, 4, &BootstrapSettings::default()).unwrap();
        for (j, cj) in c.iter().enumerate() {
            assert!((s.mu_star[j] - cj.abs()).abs() < 1e-12, "{:?}", s.mu_star);
            assert!((s.mu[j] - cj).abs() < 1e-12);
            assert!(s.sigma[j] < 1e-12 && s.mu_star_conf[j] < 1e-12);
        }
        // Any increasing map of the inputs gives the same effects (SALib uses only the signs).
        let physical = Matrix::from_row_major(
            m.points.rows(),
            c.len(),
            m.points.as_slice().iter().map(|u| 10.0 + 5.0 * u).collect(),
        )
        .unwrap();
        assert_eq!(morris_analyze(&physical, &y, 4, &BootstrapSettings::default()).unwrap(), s);
    }

    #[test]
    fn rejects_invalid_arguments_and_designs() {
        assert_eq!(
            morris(3, 2, 5, 0).unwrap_err(),
            GsaError::InvalidArgument {
                name: "levels",
                value: 5usize.into(),
                expected: "an even number of grid levels, at least 2"
            }
        );
        assert!(matches!(morris(0, 2, 4, 0), Err(GsaError::InvalidArgument { name: "r", .. })));
        assert!(matches!(morris(1, 0, 4, 0), Err(GsaError::InvalidArgument { name: "d", .. })));
        let bs = BootstrapSettings::default();
        let m = morris(3, 2, 4, 0).unwrap();
        let y = vec![0.0; 9];
        assert!(matches!(morris_analyze(&m.points, &y[..8], 4, &bs), Err(GsaError::LengthMismatch { .. })));
        assert!(matches!(morris_analyze(&m.points, &y, 3, &bs), Err(GsaError::InvalidArgument { name: "levels", .. })));
        let t = 2.0 / 3.0;
        let two_at_once = Matrix::from_row_major(6, 2, vec![0.0, 0.0, t, t, t, 0.0, 0.0, 0.0, t, 0.0, t, t]).unwrap();
        assert_eq!(
            morris_analyze(&two_at_once, &y[..6], 4, &bs),
            Err(GsaError::NotATrajectory { trajectory: 0, step: 1, changed: 2 })
        );
        let standing = Matrix::from_row_major(6, 2, vec![0.0, 0.0, t, 0.0, t, t, 0.0, 0.0, 0.0, 0.0, t, 0.0]).unwrap();
        assert_eq!(
            morris_analyze(&standing, &y[..6], 4, &bs),
            Err(GsaError::NotATrajectory { trajectory: 1, step: 1, changed: 0 })
        );
        let twice = Matrix::from_row_major(6, 2, vec![0.0, 0.0, t, 0.0, t, t, 0.0, 0.0, t, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(
            morris_analyze(&twice, &y[..6], 4, &bs),
            Err(GsaError::RepeatedFactor { trajectory: 1, step: 2, factor: 0 })
        );
        let one = Matrix::from_row_major(3, 2, m.points.as_slice()[..6].to_vec()).unwrap();
        assert!(matches!(morris_analyze(&one, &y[..3], 4, &bs), Err(GsaError::TooFewSamples { .. })));
    }
}
