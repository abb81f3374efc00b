//! Borgonovo's moment-independent δ and a first-order Sobol estimate from given data,
//! replicating `SALib.analyze.delta.analyze` (SALib 1.6.0) including its random resampling.

use std::f64::consts::PI;

use crate::bootstrap::{BootstrapSettings, IndexEstimate};
use crate::error::{GsaError, invalid};
use crate::matrix::Matrix;
use crate::rng::Mt19937;

/// Points of the output grid on which densities are compared (SALib's `Ygrid`).
const GRID_POINTS: usize = 100;
/// Equal-width bins of the balanced resampling (SALib's default `bins_specs`).
const BALANCED_BINS: usize = 10;
/// Equal-width bins of the positive inputs in the step resampling.
const STEP_BINS: usize = 5;
/// Most classes of the equal-frequency partition.
const MAX_CLASSES: usize = 48;

/// δ and first-order indices of one model output, per factor (column of `x`).
#[derive(Debug, Clone, PartialEq)]
pub struct DeltaIndices {
    /// Number of rows N of the data.
    pub rows: usize,
    /// Rows drawn per resample (SALib's `y_resamples`, N unless set).
    pub y_resamples: usize,
    /// Classes M of the equal-frequency partition of each input.
    pub classes: usize,
    /// SALib's `delta_balanced`: δ with every resample drawn equally from 10 equal-width bins
    /// of the factor's range (bins with too few rows merged forward).
    pub delta_balanced: Vec<IndexEstimate>,
    /// SALib's `delta_raw`: δ with resamples drawn uniformly with replacement (SALib ≤ 1.5's
    /// `delta`).
    pub delta_raw: Vec<IndexEstimate>,
    /// SALib's `delta_step`: δ with half of each resample from rows where the factor is ≤ 0
    /// and half from 5 bins of the positive rows; `None` (SALib: NaN) where either side has
    /// fewer than `max(⌊0.005 N⌋, 10)` rows, e.g. for inputs that are never ≤ 0.
    pub delta_step: Vec<Option<IndexEstimate>>,
    /// SALib's `S1`: the first-order Sobol index as the variance of the class means of y over
    /// the equal-frequency partition, divided by Var(y).
    pub s1: Vec<IndexEstimate>,
}

/// Borgonovo's (2007) moment-independent importance measure δ and a first-order Sobol index for
/// each column of `x`, from any sample (`x`, `y`): SALib's `delta.analyze(problem, X, Y,
/// num_resamples=bootstrap.resamples, conf_level=bootstrap.level, seed=bootstrap.seed,
/// y_resamples=y_resamples)`.
///
/// δ_i = ½ E[∫ |f_Y(y) − f_{Y|X_i}(y)| dy] lies in [0, 1] and is 0 iff Y is independent of X_i.
/// It is estimated as Plischke, Borgonovo & Smith (2013, eq. 26): the ranks of X_i split the
/// rows into M equal-frequency classes (M = min(⌈N'^(2/(7 + tanh((1500 − N')/500)))⌉, 48),
/// N' = `y_resamples`); f_Y and each class's density are Gaussian KDEs
/// (`scipy.stats.gaussian_kde` with **Silverman's** bandwidth factor (3N/4)^(−1/5), as SALib
/// passes `bw_method="silverman"`) evaluated on 100 points spanning [min y, max y], and the
/// class terms n_m/(2N) ∫|f_Y − f_m| are integrated by the trapezoidal rule; classes with a
/// constant output are skipped. δ̂ on a resample is bias-reduced with R further resamples
/// (eq. 30): the reported value is mean_r(2 δ̂ − δ̂_r), `conf` = z · std of those. S1 is the
/// same partition's Σ (n_m/N)(ȳ_m − ȳ)² / Var(y) on one resample, its interval from R more.
///
/// **Random resampling is part of SALib's point estimates** (δ̂ itself, and S1, are computed on
/// a resample with replacement, not on the data). To reproduce them this function draws every
/// resample exactly as SALib does, from numpy's legacy generator seeded with
/// `numpy.random.seed(bootstrap.seed)` ([`Mt19937`]), in SALib's order: per factor, the
/// balanced, raw and step δ (1 + R resamples each), then S1 (1 + R). Given the same data and
/// seed, values and `conf` agree with SALib to rounding (about 1e-12; KDE sums in another
/// order). SALib skips seeding for seed 0 (`if seed:`), so compare with seed ≥ 1, or call
/// `numpy.random.seed(0)` before an unseeded `analyze`. `low`/`high` are percentiles of the
/// same replicates, which SALib does not report.
///
/// Units: δ and S1 are dimensionless; `x` may be in any units, but `delta_step` splits at
/// x ≤ 0, so pass the physical inputs SALib would see.
///
/// # Errors
/// * [`GsaError::LengthMismatch`], [`GsaError::NonFinite`] for malformed inputs;
/// * [`GsaError::InvalidArgument`] for `y_resamples` outside 1..=N, a seed above 2^32 − 1 (numpy's
///   legacy seeding is 32-bit), or more than 2^32 − 1 rows;
/// * [`GsaError::ConstantOutput`] for a constant `y` (or a resample of it: SALib's KDE fails),
///   [`GsaError::ConstantInput`] for a constant column;
/// * [`GsaError::TooFewSamples`] when a balanced or step bin would get fewer than
///   `max(⌊0.005 N⌋, 10)` (step: half that) resampled rows, and
///   [`GsaError::InsufficientSpread`] when only one bin remains after merging sparse ones,
///   where SALib reports NaN for the factor and a note.
pub fn delta_analyze(
    x: &Matrix,
    y: &[f64],
    y_resamples: Option<usize>,
    bootstrap: &BootstrapSettings,
) -> Result<DeltaIndices, GsaError> {
    let n = x.rows();
    if y.len() != n {
        return Err(GsaError::LengthMismatch { what: "y", expected: n, actual: y.len() });
    }
    if n > u32::MAX as usize {
        return Err(invalid("x", n, "at most 2^32 − 1 rows"));
    }
    let seed = u32::try_from(bootstrap.seed)
        .map_err(|_| invalid("seed", bootstrap.seed, "0..=4294967295 (numpy's legacy 32-bit seeding)"))?;
    let y_res = y_resamples.unwrap_or(n);
    if y_res == 0 || y_res > n {
        return Err(invalid("y_resamples", y_res, "1..=N, the number of rows"));
    }
    if let Some(index) = x.as_slice().iter().position(|v| !v.is_finite()) {
        return Err(GsaError::NonFinite { what: "x", index });
    }
    if let Some(index) = y.iter().position(|v| !v.is_finite()) {
        return Err(GsaError::NonFinite { what: "y", index });
    }
    let (y_min, y_max) = min_max(y);
    if y_min == y_max {
        return Err(GsaError::ConstantOutput);
    }
    let d = x.cols();
    let columns: Vec<Vec<f64>> = (0..d).map(|j| x.iter_rows().map(|r| r[j]).collect()).collect();
    if let Some(factor) = columns.iter().position(|c| c.iter().all(|&v| v == c[0])) {
        return Err(GsaError::ConstantInput { factor });
    }
    let z = bootstrap.z()?;

    let exponent = 2.0 / (7.0 + ((1500.0 - y_res as f64) / 500.0).tanh());
    let classes = ((y_res as f64).powf(exponent).ceil() as usize).min(MAX_CLASSES);
    let ctx = Context {
        y,
        grid: linspace(y_min, y_max, GRID_POINTS),
        edges: linspace(0.0, y_res as f64, classes + 1),
        y_res,
        resamples: bootstrap.resamples,
        z,
        level: bootstrap.level,
    };
    let min_class = ((n as f64 * 0.005) as usize).max(10);

    let mut rng = Mt19937::new(seed);
    let mut out = DeltaIndices {
        rows: n,
        y_resamples: y_res,
        classes,
        delta_balanced: Vec::with_capacity(d),
        delta_raw: Vec::with_capacity(d),
        delta_step: Vec::with_capacity(d),
        s1: Vec::with_capacity(d),
    };
    let mut work = Work::default();
    for (factor, xi) in columns.iter().enumerate() {
        let sampler = Sampler::new(factor, xi, min_class);
        out.delta_balanced
            .push(ctx.bias_reduced_delta(xi, &mut rng, &mut work, |r, idx| sampler.balanced(r, idx, y_res))?);
        out.delta_raw.push(ctx.bias_reduced_delta(xi, &mut rng, &mut work, |r, idx| {
            raw(r, idx, n, y_res);
            Ok(())
        })?);
        let (zeroes, positive) = (xi.iter().filter(|&&v| v <= 0.0).count(), xi.iter().filter(|&&v| v > 0.0).count());
        out.delta_step.push(if zeroes < min_class || positive < min_class {
            None
        } else {
            Some(ctx.bias_reduced_delta(xi, &mut rng, &mut work, |r, idx| sampler.step(r, idx, y_res))?)
        });
        out.s1.push(ctx.first_order(xi, &mut rng, &mut work));
    }
    Ok(out)
}

/// Everything shared by the estimates of one output.
struct Context<'a> {
    y: &'a [f64],
    grid: Vec<f64>,
    /// Class edges of the equal-frequency partition, in ranks (SALib's `m`).
    edges: Vec<f64>,
    y_res: usize,
    resamples: usize,
    z: f64,
    level: f64,
}

/// Reusable buffers.
#[derive(Default)]
struct Work {
    idx: Vec<usize>,
    ys: Vec<f64>,
    xs: Vec<f64>,
    order: Vec<usize>,
    class_of: Vec<usize>,
    members: Vec<Vec<f64>>,
    fy: Vec<f64>,
    fc: Vec<f64>,
}

impl Context<'_> {
    /// SALib's `bias_reduced_delta`: δ̂ on one resample, bias-reduced with `resamples` more.
    fn bias_reduced_delta(
        &self,
        xi: &[f64],
        rng: &mut Mt19937,
        work: &mut Work,
        mut subset: impl FnMut(&mut Mt19937, &mut Vec<usize>) -> Result<(), GsaError>,
    ) -> Result<IndexEstimate, GsaError> {
        let mut idx = std::mem::take(&mut work.idx);
        subset(rng, &mut idx)?;
        let d_hat = self.delta_hat(xi, &idx, work)?;
        let mut reps = Vec::with_capacity(self.resamples);
        for _ in 0..self.resamples {
            subset(rng, &mut idx)?;
            reps.push(2.0 * d_hat - self.delta_hat(xi, &idx, work)?);
        }
        work.idx = idx;
        let value = reps.iter().sum::<f64>() / reps.len() as f64;
        Ok(IndexEstimate::from_bootstrap(value, &mut reps, self.z, self.level))
    }

    /// SALib's `calc_delta` on the rows `idx` (with repeats): Plischke et al. (2013) eq. 26.
    fn delta_hat(&self, xi: &[f64], idx: &[usize], work: &mut Work) -> Result<f64, GsaError> {
        self.gather(xi, idx, work);
        let n = idx.len();
        let mut fy = std::mem::take(&mut work.fy);
        let mut fc = std::mem::take(&mut work.fc);
        if !kde(&work.ys, &self.grid, &mut fy) {
            return Err(GsaError::ConstantOutput);
        }
        let mut d_hat = 0.0;
        for class in &work.members {
            let nm = class.len();
            if nm == 0 {
                continue;
            }
            let (lo, hi) = min_max(class);
            if hi - lo == 0.0 {
                continue;
            }
            kde(class, &self.grid, &mut fc);
            for (c, f) in fc.iter_mut().zip(&fy) {
                *c = (f - *c).abs();
            }
            d_hat += (nm as f64 / (2 * n) as f64) * trapezoid(&fc, &self.grid);
        }
        work.fy = fy;
        work.fc = fc;
        Ok(d_hat)
    }

    /// SALib's S1 and `S1_conf`: `sobol_first` on one raw resample, then on `resamples` more.
    fn first_order(&self, xi: &[f64], rng: &mut Mt19937, work: &mut Work) -> IndexEstimate {
        let n = self.y.len();
        let mut idx = std::mem::take(&mut work.idx);
        raw(rng, &mut idx, n, self.y_res);
        let value = self.sobol_first(xi, &idx, work);
        let mut reps = Vec::with_capacity(self.resamples);
        for _ in 0..self.resamples {
            raw(rng, &mut idx, n, self.y_res);
            reps.push(self.sobol_first(xi, &idx, work));
        }
        work.idx = idx;
        IndexEstimate::from_bootstrap(value, &mut reps, self.z, self.level)
    }

    /// SALib's `sobol_first` on the rows `idx`: Var of the class means over Var(y), 0 for a
    /// constant resample.
    fn sobol_first(&self, xi: &[f64], idx: &[usize], work: &mut Work) -> f64 {
        self.gather(xi, idx, work);
        let ys = &work.ys;
        let (lo, hi) = min_max(ys);
        if hi - lo == 0.0 {
            return 0.0;
        }
        let n = ys.len() as f64;
        let mean = ys.iter().sum::<f64>() / n;
        let var = ys.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        let mut vi = 0.0;
        for class in &work.members {
            let nm = class.len() as f64;
            let cm = class.iter().sum::<f64>() / nm;
            vi += (nm / n) * ((cm - mean) * (cm - mean));
        }
        vi / var
    }

    /// Fills `work.ys`/`work.xs` with the rows `idx`, and `work.members` with the outputs of
    /// each equal-frequency class of their ordinal ranks (ties by position, as
    /// `scipy.stats.rankdata(method="ordinal")`), each in row order like `numpy.where`.
    fn gather(&self, xi: &[f64], idx: &[usize], work: &mut Work) {
        work.ys.clear();
        work.ys.extend(idx.iter().map(|&i| self.y[i]));
        work.xs.clear();
        work.xs.extend(idx.iter().map(|&i| xi[i]));
        let n = idx.len();
        let xs = &work.xs;
        work.order.clear();
        work.order.extend(0..n);
        work.order.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]));
        let classes = self.edges.len() - 1;
        work.class_of.resize(n, usize::MAX);
        let mut class = 0;
        for (pos, &row) in work.order.iter().enumerate() {
            let rank = (pos + 1) as f64;
            while class < classes && rank > self.edges[class + 1] {
                class += 1;
            }
            // Ranks lie in (edges[0], edges[M]] = (0, N'], so every rank finds its class.
            work.class_of[row] = class;
        }
        work.members.resize_with(classes, Vec::new);
        for m in &mut work.members {
            m.clear();
        }
        for (row, &c) in work.class_of.iter().enumerate().take(n) {
            work.members[c].push(work.ys[row]);
        }
    }
}

/// SALib's raw resampling: `numpy.random.randint(n, size=y_res)`.
fn raw(rng: &mut Mt19937, idx: &mut Vec<usize>, n: usize, y_res: usize) {
    idx.clear();
    idx.extend((0..y_res).map(|_| rng.randint(n as u64) as usize));
}

/// The bins of one factor for the balanced and step resamplings.
struct Sampler {
    factor: usize,
    min_class: usize,
    /// Balanced: the rows of each final bin.
    balanced: Vec<Vec<usize>>,
    /// Step: rows with x ≤ 0, and the final bins of the rows with x > 0 (as row numbers).
    zeroes: Vec<usize>,
    positive: Vec<Vec<usize>>,
}

impl Sampler {
    fn new(factor: usize, xi: &[f64], min_class: usize) -> Self {
        let (lo, hi) = min_max(xi);
        let rows: Vec<usize> = (0..xi.len()).collect();
        let balanced = bins(&linspace(lo, hi, BALANCED_BINS + 1), xi, &rows, min_class);
        let zeroes: Vec<usize> = rows.iter().copied().filter(|&i| xi[i] <= 0.0).collect();
        let nonzero: Vec<usize> = rows.iter().copied().filter(|&i| xi[i] > 0.0).collect();
        let positive = if nonzero.is_empty() {
            Vec::new()
        } else {
            let selected: Vec<f64> = nonzero.iter().map(|&i| xi[i]).collect();
            let (plo, phi) = min_max(&selected);
            bins(&linspace(plo, phi, STEP_BINS + 1), &selected, &nonzero, min_class / 2)
        };
        Self { factor, min_class, balanced, zeroes, positive }
    }

    /// SALib's balanced `obtain_resampled_subset`.
    fn balanced(&self, rng: &mut Mt19937, idx: &mut Vec<usize>, y_res: usize) -> Result<(), GsaError> {
        idx.clear();
        self.draw_bins(rng, idx, &self.balanced, y_res, self.min_class, "balanced")
    }

    /// SALib's step `obtain_resampled_subset`: ⌊y_res/2⌋ rows with x ≤ 0, the rest balanced
    /// over the positive rows.
    fn step(&self, rng: &mut Mt19937, idx: &mut Vec<usize>, y_res: usize) -> Result<(), GsaError> {
        idx.clear();
        let half = (0.5 * y_res as f64) as usize;
        let zn = self.zeroes.len() as u64;
        idx.extend((0..half).map(|_| self.zeroes[rng.randint(zn) as usize]));
        self.draw_bins(rng, idx, &self.positive, y_res - half, self.min_class / 2, "step")
    }

    fn draw_bins(
        &self,
        rng: &mut Mt19937,
        idx: &mut Vec<usize>,
        bins: &[Vec<usize>],
        size: usize,
        min_class: usize,
        mode: &'static str,
    ) -> Result<(), GsaError> {
        let per_bin = size / bins.len().max(1);
        let remaining = size - per_bin * bins.len();
        if bins.len() < 2 {
            return Err(GsaError::InsufficientSpread { factor: self.factor, mode });
        }
        if per_bin < min_class {
            let what = if mode == "step" {
                "resampled rows per bin of the step resampling"
            } else {
                "resampled rows per bin of the balanced resampling"
            };
            return Err(GsaError::TooFewSamples { what, available: per_bin, required: min_class });
        }
        for (i, bin) in bins.iter().enumerate() {
            if bin.is_empty() {
                continue;
            }
            let take = per_bin + usize::from(i < remaining);
            idx.extend((0..take).map(|_| bin[rng.randint(bin.len() as u64) as usize]));
        }
        Ok(())
    }
}

/// SALib's `obtain_bins_indices`: the rows of `xs` (named by `rows`) in each bin of `edges`
/// (the first closed, the others half-open on the left), then bins with fewer than `min_class`
/// rows merged with the following ones.
fn bins(edges: &[f64], xs: &[f64], rows: &[usize], min_class: usize) -> Vec<Vec<usize>> {
    let init: Vec<Vec<usize>> = edges
        .windows(2)
        .enumerate()
        .map(|(i, e)| {
            xs.iter()
                .zip(rows)
                .filter(|&(&v, _)| (if i == 0 { v >= e[0] } else { v > e[0] }) && v <= e[1])
                .map(|(_, &r)| r)
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < init.len() {
        let mut current = init[i].clone();
        while current.len() < min_class && i + 1 < init.len() {
            current.extend_from_slice(&init[i + 1]);
            i += 1;
        }
        out.push(current);
        i += 1;
    }
    out
}

/// `scipy.stats.gaussian_kde(data, bw_method="silverman")(grid)` into `out`, evaluated as scipy
/// does for one dimension: weights 1/n, bandwidth σ = s · (3 n_eff / 4)^(−1/5) with s the
/// weighted (unbiased) standard deviation, data and points divided by σ, and
/// Σ_i w exp(−(p_i − x_j)²/2) / (√(2π) σ) accumulated over the data in order. Returns false
/// (scipy: a singular covariance) for constant data.
fn kde(data: &[f64], grid: &[f64], out: &mut Vec<f64>) -> bool {
    let n = data.len();
    let w = 1.0 / n as f64;
    let w_sum = w * n as f64;
    let sum_w2 = w * w * n as f64;
    let neff = 1.0 / sum_w2;
    let factor = (neff * 3.0 / 4.0).powf(-1.0 / 5.0);
    let avg = data.iter().map(|v| v * w).sum::<f64>() / w_sum;
    let fact = w_sum - sum_w2 / w_sum;
    let cov = data.iter().map(|v| (v - avg) * ((v - avg) * w)).sum::<f64>() * (1.0 / fact);
    if cov <= 0.0 || !cov.is_finite() {
        return false;
    }
    let sigma = cov.sqrt() * factor;
    let norm = (2.0 * PI).powf(-0.5) / sigma;
    let points: Vec<f64> = grid.iter().map(|g| g / sigma).collect();
    out.clear();
    out.resize(grid.len(), 0.0);
    for &v in data {
        let p = v / sigma;
        for (o, &x) in out.iter_mut().zip(&points) {
            let r = p - x;
            *o += w * ((-(r * r) / 2.0).exp() * norm);
        }
    }
    true
}

/// `numpy.trapezoid(f, x)`.
fn trapezoid(f: &[f64], x: &[f64]) -> f64 {
    f.windows(2).zip(x.windows(2)).map(|(f, x)| (x[1] - x[0]) * (f[1] + f[0]) / 2.0).sum()
}

/// `numpy.linspace(start, stop, num)`: `i · step + start`, the last point exactly `stop`.
fn linspace(start: f64, stop: f64, num: usize) -> Vec<f64> {
    let step = (stop - start) / (num - 1) as f64;
    let mut v: Vec<f64> = (0..num).map(|i| i as f64 * step + start).collect();
    if let Some(last) = v.last_mut() {
        *last = stop;
    }
    v
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lhs::lhs;

    #[test]
    fn first_order_index_of_a_linear_model() {
        // Y = X1 + 2 X2 + 0 X3 with X ~ U(0, 1): S1 = a_i² / Σ a² = 0.2, 0.8, 0. The class-mean
        // estimator loses a fraction ~1/M² of V_i and gains ~M/N of noise: a few 1e-3 here.
        let x = lhs(2000, 3, 5).unwrap();
        let y: Vec<f64> = x.iter_rows().map(|r| r[0] + 2.0 * r[1]).collect();
        let s = delta_analyze(&x, &y, None, &BootstrapSettings { resamples: 10, level: 0.95, seed: 3 }).unwrap();
        for (i, exact) in [0.2, 0.8, 0.0].into_iter().enumerate() {
            assert!((s.s1[i].value - exact).abs() < 0.03, "S1_{i} = {:?}, exact {exact}", s.s1[i]);
        }
        // Inputs in [0, 1) are never ≤ 0, so there is no step resampling.
        assert!(s.delta_step.iter().all(Option::is_none));
        assert_eq!((s.rows, s.y_resamples, s.classes), (2000, 2000, 12));
    }

    #[test]
    fn delta_of_a_sum_of_two_uniforms() {
        // Y = X1 + X2 (+ 0 · X3), X ~ U(0, 1): Y is triangular on [0, 2] and Y | X1 = x is
        // uniform on [x, x + 1], so ∫|f_Y − f_{Y|x}| dy = x² + (1 − x)² and
        // δ_1 = δ_2 = ½ · E[x² + (1 − x)²] = 1/3; δ_3 = 0. The estimator is biased low here:
        // the KDEs (Silverman bandwidth ≈ 0.11 for a class of ~170 rows) round off the
        // uniforms' edges and each class mixes x over 1/M of the range; SALib's own δ̂ on
        // 2000 uniform rows is 0.27–0.28, and ≈ 0.05 for the null factor (KDE noise never
        // cancels in |f_Y − f_m|). Hence the loose tolerances; the symmetry must hold tightly.
        let x = lhs(2000, 3, 8).unwrap();
        let y: Vec<f64> = x.iter_rows().map(|r| r[0] + r[1]).collect();
        let s = delta_analyze(&x, &y, None, &BootstrapSettings { resamples: 10, level: 0.95, seed: 11 }).unwrap();
        for est in [&s.delta_raw, &s.delta_balanced] {
            for e in &est[..2] {
                assert!((e.value - 1.0 / 3.0).abs() < 0.1, "{e:?}");
            }
            assert!((est[0].value - est[1].value).abs() < 0.03, "{est:?}");
            assert!(est[2].value < 0.08, "{est:?}");
        }
        assert!((s.s1[0].value - 0.5).abs() < 0.03 && (s.s1[1].value - 0.5).abs() < 0.03, "{:?}", s.s1);
    }

    #[test]
    fn refuses_what_does_not_fit() {
        let bs = BootstrapSettings { resamples: 5, ..Default::default() };
        let x = lhs(300, 2, 1).unwrap();
        let y: Vec<f64> = x.iter_rows().map(|r| r[0] + r[1]).collect();
        assert_eq!(delta_analyze(&x, &[2.0; 300], None, &bs), Err(GsaError::ConstantOutput));
        let flat = Matrix::from_row_major(300, 2, x.iter_rows().flat_map(|r| [r[0], 1.0]).collect()).unwrap();
        assert_eq!(delta_analyze(&flat, &y, None, &bs), Err(GsaError::ConstantInput { factor: 1 }));
        assert!(matches!(
            delta_analyze(&x, &y, Some(301), &bs),
            Err(GsaError::InvalidArgument { name: "y_resamples", .. })
        ));
        let big_seed = BootstrapSettings { seed: 1 << 32, ..bs };
        assert!(matches!(delta_analyze(&x, &y, None, &big_seed), Err(GsaError::InvalidArgument { name: "seed", .. })));
        // 15 rows: sparse bins merge into two, of 7 resampled rows each, fewer than the 10
        // required.
        let small = lhs(15, 2, 1).unwrap();
        let ys: Vec<f64> = small.iter_rows().map(|r| r[0] + r[1]).collect();
        assert_eq!(
            delta_analyze(&small, &ys, None, &bs),
            Err(GsaError::TooFewSamples {
                what: "resampled rows per bin of the balanced resampling",
                available: 7,
                required: 10
            })
        );
        // All but a handful of rows at one value: one bin remains after merging.
        let mut lumped: Vec<f64> = vec![0.5; 300];
        lumped[..5].copy_from_slice(&[0.1, 0.2, 0.3, 0.4, 0.45]);
        let xl = Matrix::from_row_major(300, 1, lumped).unwrap();
        let yl: Vec<f64> = (0..300).map(|i| i as f64).collect();
        assert_eq!(
            delta_analyze(&xl, &yl, None, &bs),
            Err(GsaError::InsufficientSpread { factor: 0, mode: "balanced" })
        );
    }

    #[test]
    fn numpy_helpers() {
        assert_eq!(linspace(0.0, 1.0, 5), [0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(trapezoid(&[1.0, 3.0, 5.0], &[0.0, 1.0, 3.0]), 2.0 + 8.0);
        // The KDE integrates to about 1 over a wide grid.
        let data = [0.0, 0.3, 1.0, 1.2, 2.5];
        let grid = linspace(-10.0, 12.0, 2001);
        let mut f = Vec::new();
        assert!(kde(&data, &grid, &mut f));
        assert!((trapezoid(&f, &grid) - 1.0).abs() < 1e-9);
        assert!(!kde(&[1.0, 1.0], &grid, &mut f));
    }
}
