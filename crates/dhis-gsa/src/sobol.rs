//! Sobol sensitivity indices from a Saltelli design, replicating `SALib.analyze.sobol.analyze`.

use crate::bootstrap::{BootstrapSettings, IndexEstimate};
use crate::error::{GsaError, invalid};
use crate::rng::Xoshiro256StarStar;
use crate::saltelli::rows_per_base;

/// Second-order index of the factor pair `(j, k)`, `j < k` (0-based).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairIndex {
    /// First factor (0-based).
    pub j: usize,
    /// Second factor (0-based), `k > j`.
    pub k: usize,
    /// The estimate of S2_jk.
    pub estimate: IndexEstimate,
}

/// First-order, total and (optionally) second-order Sobol indices of one model output.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    /// Number of base samples the estimates use.
    pub n_base: usize,
    /// First-order indices S1, one per factor.
    pub s1: Vec<IndexEstimate>,
    /// Total-effect indices ST, one per factor.
    pub st: Vec<IndexEstimate>,
    /// Second-order indices for every pair `j < k`, ordered by `j` then `k`; empty unless
    /// second order was requested.
    pub s2: Vec<PairIndex>,
}

impl SobolIndices {
    /// S2 of factors `j` and `k` (either order); `None` for `j == k`, out-of-range factors, or a
    /// first-order-only analysis.
    pub fn s2(&self, j: usize, k: usize) -> Option<&IndexEstimate> {
        let (j, k) = if j < k { (j, k) } else { (k, j) };
        self.s2.iter().find(|p| p.j == j && p.k == k).map(|p| &p.estimate)
    }
}

/// Sobol indices of one output `y` of a Saltelli design (see [`crate::saltelli`]).
///
/// `y` is in SALib row order: blocks of `d + 2` rows (`2d + 2` with `second_order`) per base
/// sample, `A, AB_1 … AB_d, [BA_1 … BA_d], B`. Blocks of failed base samples may be removed
/// beforehand ([`crate::sobol_retain`]); any number `n ≥ 2` of whole blocks is accepted.
///
/// For a grouped design ([`crate::saltelli_groups`]) pass `d` = the number of groups
/// ([`crate::SaltelliDesign::effects`]): S1, ST and S2 are then per group (S2 per pair of
/// groups), in group order, exactly as `SALib.analyze.sobol.analyze` with `problem["groups"]`.
///
/// Replicates SALib 1.6 `sobol.analyze` point estimates:
/// * `y` is first standardised over all its rows, `y ← (y − mean) / std` (ddof = 0);
/// * V = population variance (ddof = 0) of the concatenation `[f(A); f(B)]`;
/// * S1_j = mean(f(B) · (f(AB_j) − f(A))) / V (Saltelli et al. 2010, table 2 (b));
/// * ST_j = mean((f(A) − f(AB_j))²) / 2 / V (Jansen 1999);
/// * S2_jk = mean(f(BA_j) · f(AB_k) − f(A) · f(B)) / V − S1_j − S1_k (Saltelli 2002);
/// * if V ≤ machine epsilon (possible inside a resample) the estimates are 0, as in SALib.
///
/// Intervals: `bootstrap.resamples` resamples of the base samples with replacement, one index
/// draw per resample shared by all indices, without re-standardising; see [`IndexEstimate`].
pub fn sobol_analyze(
    y: &[f64],
    d: usize,
    second_order: bool,
    bootstrap: &BootstrapSettings,
) -> Result<SobolIndices, GsaError> {
    let mut one = Prepared::new(y, d, second_order, bootstrap)?;
    resample(&mut [&mut one], bootstrap);
    Ok(one.finish())
}

/// [`sobol_analyze`] of several outputs of one design at once, each result exactly what
/// `sobol_analyze` gives for that output alone. Outputs with the same number of base samples
/// draw the same resamples (the seed is the same), so those draws are made once for all of
/// them: the random draws were a third of the bootstrap's time per output.
pub fn sobol_analyze_many(
    ys: &[&[f64]],
    d: usize,
    second_order: bool,
    bootstrap: &BootstrapSettings,
) -> Vec<Result<SobolIndices, GsaError>> {
    let mut prepared: Vec<Result<Prepared, GsaError>> =
        ys.iter().map(|y| Prepared::new(y, d, second_order, bootstrap)).collect();
    let mut sizes: Vec<usize> = prepared.iter().flatten().map(|p| p.n).collect();
    sizes.sort_unstable();
    sizes.dedup();
    for n in sizes {
        let mut same: Vec<&mut Prepared> = prepared.iter_mut().flatten().filter(|p| p.n == n).collect();
        resample(&mut same, bootstrap);
    }
    prepared.into_iter().map(|p| p.map(Prepared::finish)).collect()
}

/// One output made ready for the bootstrap: its terms, point estimates and the replicates.
struct Prepared {
    n: usize,
    d: usize,
    pairs: Vec<(usize, usize)>,
    terms: Terms,
    point: Estimates,
    z: f64,
    level: f64,
    /// Replicates per index, `resamples` each: S1 by factor, ST by factor, S2 by pair.
    s1_reps: Vec<f64>,
    st_reps: Vec<f64>,
    s2_reps: Vec<f64>,
}

impl Prepared {
    fn new(y: &[f64], d: usize, second_order: bool, bootstrap: &BootstrapSettings) -> Result<Self, GsaError> {
        if d == 0 {
            return Err(invalid("d", d, "at least 1"));
        }
        let block = rows_per_base(d, second_order);
        if !y.len().is_multiple_of(block) {
            return Err(GsaError::NotAMultiple { what: "y", len: y.len(), block });
        }
        let n = y.len() / block;
        if n < 2 {
            return Err(GsaError::TooFewSamples { what: "base samples", available: n, required: 2 });
        }
        if let Some(index) = y.iter().position(|v| !v.is_finite()) {
            return Err(GsaError::NonFinite { what: "y", index });
        }
        let z = bootstrap.z()?;

        let len = y.len() as f64;
        let mean = y.iter().sum::<f64>() / len;
        let std = (y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / len).sqrt();
        if std == 0.0 {
            return Err(GsaError::ConstantOutput);
        }
        let pairs: Vec<(usize, usize)> =
            if second_order { (0..d).flat_map(|j| (j + 1..d).map(move |k| (j, k))).collect() } else { Vec::new() };
        let terms = Terms::new(y, d, second_order, &pairs, |v| (v - mean) / std);
        let mut sums = vec![0.0; terms.width];
        let mut point = Estimates::new(d, pairs.len());
        terms.sums(0..n, &mut sums);
        terms.estimate(&sums, &pairs, &mut point);
        let reps = bootstrap.resamples;
        Ok(Self {
            n,
            d,
            s2_reps: vec![0.0; pairs.len() * reps],
            pairs,
            terms,
            point,
            z,
            level: bootstrap.level,
            s1_reps: vec![0.0; d * reps],
            st_reps: vec![0.0; d * reps],
        })
    }

    fn finish(mut self) -> SobolIndices {
        let reps = self.s1_reps.len() / self.d;
        let (z, level) = (self.z, self.level);
        let summarise = |values: &[f64], reps_all: &mut [f64]| -> Vec<IndexEstimate> {
            values
                .iter()
                .zip(reps_all.chunks_exact_mut(reps.max(1)))
                .map(|(&v, samples)| IndexEstimate::from_bootstrap(v, samples, z, level))
                .collect()
        };
        let s1 = summarise(&self.point.s1, &mut self.s1_reps);
        let st = summarise(&self.point.st, &mut self.st_reps);
        let s2 = summarise(&self.point.s2, &mut self.s2_reps)
            .into_iter()
            .zip(&self.pairs)
            .map(|(estimate, &(j, k))| PairIndex { j, k, estimate })
            .collect();
        SobolIndices { n_base: self.n, s1, st, s2 }
    }
}

/// The bootstrap of outputs of one design that all have n base samples: each resample draws n
/// base samples with replacement, once for all of them, and each output sums its rows of terms
/// for the draws (one contiguous row per draw, where gathering each output column and
/// estimating from the gathered columns took a dozen passes).
fn resample(outputs: &mut [&mut Prepared], bootstrap: &BootstrapSettings) {
    // The outputs share the design, so one set of sums and estimates serves every output.
    let Some(first) = outputs.first() else { return };
    let (n, d, pairs) = (first.n, first.d, first.pairs.len());
    let mut sums = vec![0.0; first.terms.width];
    let mut rep = Estimates::new(d, pairs);
    let reps = bootstrap.resamples;
    let mut rng = Xoshiro256StarStar::seed_from_u64(bootstrap.seed);
    let mut picks = vec![0usize; n];
    for r in 0..reps {
        for p in &mut picks {
            *p = rng.index(n);
        }
        for out in outputs.iter_mut() {
            out.terms.sums(picks.iter().copied(), &mut sums);
            out.terms.estimate(&sums, &out.pairs, &mut rep);
            for j in 0..d {
                out.s1_reps[j * reps + r] = rep.s1[j];
                out.st_reps[j * reps + r] = rep.st[j];
            }
            for (p, &v) in rep.s2.iter().enumerate() {
                out.s2_reps[p * reps + r] = v;
            }
        }
    }
}

/// Estimates of one (re)sample.
struct Estimates {
    s1: Vec<f64>,
    st: Vec<f64>,
    s2: Vec<f64>,
}

impl Estimates {
    fn new(d: usize, pairs: usize) -> Self {
        Self { s1: vec![0.0; d], st: vec![0.0; d], s2: vec![0.0; pairs] }
    }
}

/// Per base sample i, the terms whose means over a (re)sample make every estimate, one row of
/// `width` values: a + b and a² + b² (for the mean and variance of f(A), f(B)), then per factor
/// b (x_j − a) and (a − x_j)² with x_j = f(AB_j), then per pair f(BA_j) f(AB_k) − a b.
struct Terms {
    d: usize,
    width: usize,
    rows: Vec<f64>,
}

impl Terms {
    fn new(y: &[f64], d: usize, second_order: bool, pairs: &[(usize, usize)], f: impl Fn(f64) -> f64) -> Self {
        let block = rows_per_base(d, second_order);
        let width = 2 + 2 * d + pairs.len();
        let mut rows = Vec::with_capacity(y.len() / block * width);
        for out in y.chunks_exact(block) {
            let (a, b) = (f(out[0]), f(out[block - 1]));
            rows.push(a + b);
            rows.push(a * a + b * b);
            for j in 0..d {
                let x = f(out[1 + j]);
                rows.push(b * (x - a));
                rows.push((a - x) * (a - x));
            }
            for &(j, k) in pairs {
                rows.push(f(out[1 + d + j]) * f(out[1 + k]) - a * b);
            }
        }
        Self { d, width, rows }
    }

    /// Sums the rows of `samples` into `out`: two interleaved partial sums (the draws alternate
    /// between them), added at the end, so that the additions are not one dependent chain.
    /// The common widths (up to five factors with first order, up to four with second) have a
    /// fixed-size copy whose sums stay in registers; the arithmetic is the same.
    fn sums(&self, samples: impl Iterator<Item = usize>, out: &mut [f64]) {
        macro_rules! fixed {
            ($($w:literal)*) => {
                match self.width {
                    $($w => self.sums_fixed::<$w>(samples, out),)*
                    _ => self.sums_any(samples, out),
                }
            };
        }
        fixed!(4 6 8 10 11 12 16)
    }

    fn sums_fixed<const W: usize>(&self, samples: impl Iterator<Item = usize>, out: &mut [f64]) {
        let (rows, _) = self.rows.as_chunks::<W>();
        sum_rows(|i| &rows[i], [0.0; W], [0.0; W], samples, out);
    }

    fn sums_any(&self, samples: impl Iterator<Item = usize>, out: &mut [f64]) {
        let w = self.width;
        sum_rows(|i| &self.rows[i * w..(i + 1) * w], vec![0.0; w], vec![0.0; w], samples, out);
    }

    /// The estimates from the sums of `n = rows summed` rows. The variance is the mean square
    /// less the squared mean: the outputs are standardised over the whole sample, so the mean
    /// of a resample is near 0 and the mean square near 1, and nothing cancels.
    fn estimate(&self, sums: &[f64], pairs: &[(usize, usize)], out: &mut Estimates) {
        let n = (self.rows.len() / self.width) as f64;
        let mean = sums[0] / (2.0 * n);
        let var = sums[1] / (2.0 * n) - mean * mean;
        // SALib returns 0 where the variance is at most machine epsilon.
        if var <= f64::EPSILON {
            out.s1.fill(0.0);
            out.st.fill(0.0);
            out.s2.fill(0.0);
            return;
        }
        for j in 0..self.d {
            out.s1[j] = sums[2 + 2 * j] / n / var;
            out.st[j] = 0.5 * (sums[3 + 2 * j] / n) / var;
        }
        for (p, &(j, k)) in pairs.iter().enumerate() {
            out.s2[p] = sums[2 + 2 * self.d + p] / n / var - out.s1[j] - out.s1[k];
        }
    }
}

/// Σ of `row(i)` over `samples` into `out`, the draws alternating between the partial sums
/// `even` and `odd` (arrays for a width known at compile time, so they stay in registers).
#[inline]
fn sum_rows<'a, R: AsRef<[f64]> + ?Sized + 'a, A: AsMut<[f64]>>(
    row: impl Fn(usize) -> &'a R,
    mut even: A,
    mut odd: A,
    mut samples: impl Iterator<Item = usize>,
    out: &mut [f64],
) {
    while let Some(i) = samples.next() {
        for (o, &t) in even.as_mut().iter_mut().zip(row(i).as_ref()) {
            *o += t;
        }
        if let Some(i) = samples.next() {
            for (o, &t) in odd.as_mut().iter_mut().zip(row(i).as_ref()) {
                *o += t;
            }
        }
    }
    for ((o, e), d) in out.iter_mut().zip(even.as_mut().iter()).zip(odd.as_mut().iter()) {
        *o = e + d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::saltelli::saltelli;

    fn linear(c: &[f64], x: &[f64]) -> f64 {
        c.iter().zip(x).map(|(c, x)| c * x).sum()
    }

    #[test]
    fn linear_model_matches_closed_form() {
        // f = Σ c_i x_i with independent U(0, 1) inputs: V_i = c_i² / 12, no interactions, so
        // S1_i = ST_i = c_i² / Σ c², S2 = 0.
        let c = [1.0, -2.0, 0.5, 3.0];
        let total: f64 = c.iter().map(|c| c * c).sum();
        for second_order in [false, true] {
            let design = saltelli(4096, c.len(), second_order).unwrap();
            let y: Vec<f64> = design.points.iter_rows().map(|x| linear(&c, x)).collect();
            let s = sobol_analyze(&y, c.len(), second_order, &BootstrapSettings::default()).unwrap();
            assert_eq!(s.n_base, 4096);
            for (i, ci) in c.iter().enumerate() {
                let exact = ci * ci / total;
                assert!((s.s1[i].value - exact).abs() < 5e-3, "S1_{i} = {:?}, exact {exact}", s.s1[i]);
                assert!((s.st[i].value - exact).abs() < 5e-3, "ST_{i} = {:?}, exact {exact}", s.st[i]);
                assert!(s.s1[i].low <= exact && exact <= s.s1[i].high, "{:?}", s.s1[i]);
            }
            if second_order {
                assert_eq!(s.s2.len(), 6);
                for p in &s.s2 {
                    assert!(p.estimate.value.abs() < 1e-2, "{p:?}");
                }
                assert_eq!(s.s2(3, 1), Some(&s.s2[4].estimate));
                assert_eq!((s.s2[4].j, s.s2[4].k), (1, 3));
            } else {
                assert!(s.s2.is_empty());
            }
        }
    }

    #[test]
    fn is_invariant_to_affine_output_changes_and_deterministic() {
        let design = saltelli(256, 3, true).unwrap();
        let y: Vec<f64> = design.points.iter_rows().map(|x| x[0] * x[1] + x[2].sin()).collect();
        let shifted: Vec<f64> = y.iter().map(|v| 3.0 * v + 100.0).collect();
        let settings = BootstrapSettings { resamples: 200, level: 0.9, seed: 11 };
        let a = sobol_analyze(&y, 3, true, &settings).unwrap();
        let b = sobol_analyze(&shifted, 3, true, &settings).unwrap();
        for (x, w) in a.s1.iter().chain(&a.st).zip(b.s1.iter().chain(&b.st)) {
            assert!((x.value - w.value).abs() < 1e-12 && (x.conf - w.conf).abs() < 1e-12);
        }
        assert_eq!(a, sobol_analyze(&y, 3, true, &settings).unwrap());
        let other_seed = sobol_analyze(&y, 3, true, &BootstrapSettings { seed: 12, ..settings }).unwrap();
        assert_eq!(other_seed.s1[0].value, a.s1[0].value);
        assert_ne!(other_seed.s1[0].conf, a.s1[0].conf);
    }

    /// Guards the bootstrap over precomputed per-sample terms (and the one-pass variance): it
    /// must give the intervals of resampling the way SALib does, by gathering the drawn base
    /// samples' outputs and estimating from them with two-pass variances, written out here with
    /// plain left-to-right sums (a second method; they differ by rounding only).
    #[test]
    fn bootstrap_over_terms_matches_gathered_resamples() {
        // Row widths 11 and 10 take the fixed-size sums, 7 the general one.
        for (d, second_order) in [(3, true), (4, false), (2, true)] {
            check_bootstrap_against_gathered(d, second_order);
        }
    }

    fn check_bootstrap_against_gathered(d: usize, second_order: bool) {
        let (n, reps) = (128, 300);
        let design = saltelli(n, d, second_order).unwrap();
        let y: Vec<f64> =
            design.points.iter_rows().map(|x| x[0] * x[1] + (2.0 * x[d - 1]).sin() + x[d - 1] * x[0]).collect();
        let settings = BootstrapSettings { resamples: reps, level: 0.9, seed: 5 };
        let got = sobol_analyze(&y, d, second_order, &settings).unwrap();

        let block = rows_per_base(d, second_order);
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let std = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
        let f = |i: usize, k: usize| (y[i * block + k] - mean) / std;
        let mut rng = Xoshiro256StarStar::seed_from_u64(5);
        let (mut s1, mut st, mut s2) = (vec![vec![]; d], vec![vec![]; d], vec![vec![]; d * d]);
        for _ in 0..reps {
            let picks: Vec<usize> = (0..n).map(|_| rng.index(n)).collect();
            let col = |k: usize| picks.iter().map(|&i| f(i, k)).collect::<Vec<f64>>();
            let (a, b) = (col(0), col(block - 1));
            let m = (a.iter().sum::<f64>() + b.iter().sum::<f64>()) / (2 * n) as f64;
            let var = (a.iter().chain(&b).map(|v| (v - m).powi(2)).sum::<f64>()) / (2 * n) as f64;
            let mean_of = |v: Vec<f64>| v.iter().sum::<f64>() / n as f64;
            for j in 0..d {
                let abj = col(1 + j);
                s1[j].push(mean_of((0..n).map(|i| b[i] * (abj[i] - a[i])).collect()) / var);
                st[j].push(0.5 * mean_of((0..n).map(|i| (a[i] - abj[i]).powi(2)).collect()) / var);
            }
            for j in 0..d {
                for k in (j + 1..d).filter(|_| second_order) {
                    let (baj, abk) = (col(1 + d + j), col(1 + k));
                    let v = mean_of((0..n).map(|i| baj[i] * abk[i] - a[i] * b[i]).collect()) / var;
                    s2[j * d + k].push(v - s1[j].last().unwrap() - s1[k].last().unwrap());
                }
            }
        }
        let z = settings.z().unwrap();
        let check = |got: &IndexEstimate, samples: &mut Vec<f64>, what: &str| {
            let want = IndexEstimate::from_bootstrap(got.value, samples, z, 0.9);
            for (g, w) in [(got.conf, want.conf), (got.low, want.low), (got.high, want.high)] {
                assert!((g - w).abs() < 1e-12, "{what}: {g} vs {w}");
            }
        };
        for j in 0..d {
            check(&got.s1[j], &mut s1[j], "S1");
            check(&got.st[j], &mut st[j], "ST");
        }
        for p in &got.s2 {
            check(&p.estimate, &mut s2[p.j * d + p.k], "S2");
        }
    }

    /// Guards the shared draws of `sobol_analyze_many`: every output's result is exactly (bit
    /// for bit) that of `sobol_analyze` alone, for outputs of the same and of different sizes
    /// (a block dropped) and beside an output that fails.
    #[test]
    fn many_outputs_equal_one_at_a_time() {
        let (d, block) = (3, rows_per_base(3, true));
        let design = saltelli(64, d, true).unwrap();
        let f = |x: &[f64]| x[0] * x[1] + (3.0 * x[2]).sin();
        let a: Vec<f64> = design.points.iter_rows().map(f).collect();
        let b: Vec<f64> = design.points.iter_rows().map(|x| f(x) + x[1] * x[1] * x[2]).collect();
        let shorter: Vec<f64> = b[block..].to_vec();
        let constant = vec![2.0; a.len()];
        let settings = BootstrapSettings { resamples: 50, level: 0.95, seed: 3 };
        let ys: [&[f64]; 4] = [&a, &shorter, &constant, &b];
        let many = sobol_analyze_many(&ys, d, true, &settings);
        for (y, got) in ys.iter().zip(&many) {
            assert_eq!(got, &sobol_analyze(y, d, true, &settings));
        }
        assert_eq!(many[2], Err(GsaError::ConstantOutput));
        assert_eq!(many[1].as_ref().unwrap().n_base, 63);
    }

    #[test]
    fn rejects_malformed_outputs() {
        let bs = BootstrapSettings::default();
        assert_eq!(
            sobol_analyze(&[1.0; 11], 2, false, &bs),
            Err(GsaError::NotAMultiple { what: "y", len: 11, block: 4 })
        );
        assert_eq!(
            sobol_analyze(&[1.0; 4], 2, false, &bs),
            Err(GsaError::TooFewSamples { what: "base samples", available: 1, required: 2 })
        );
        assert_eq!(sobol_analyze(&[2.5; 8], 2, false, &bs), Err(GsaError::ConstantOutput));
        let mut y = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        y[5] = f64::NAN;
        assert_eq!(sobol_analyze(&y, 2, false, &bs), Err(GsaError::NonFinite { what: "y", index: 5 }));
        assert!(matches!(sobol_analyze(&[], 0, false, &bs), Err(GsaError::InvalidArgument { name: "d", .. })));
    }
}
