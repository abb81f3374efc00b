//! Sobol and Morris indices of a sampled study, computed by reading `runs.parquet` back, so
//! they come out the same after a run, after `dhis merge` and from `dhis analyze`. Estimators
//! are dhis-gsa's (SALib's point estimates); this module only groups rows, applies the
//! failed-run policy and writes `sensitivity.parquet` and `sensitivity.md`.

use std::fmt::Write as _;
use std::path::Path;

use dhis_gsa::{
    BootstrapSettings, FailurePolicy, GsaError, Matrix, MorrisIndices, MorrisRetained, SobolIndices, SobolRetained,
    morris_analyze, morris_retain, rows_per_base, sobol_analyze_many, sobol_retain,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::analysis::{AnalysisError, md_symbol, rank_rows, sig, write_sensitivity};
use crate::io::Frame;
use crate::records::{SensitivityRow, Status};
use crate::schema::{self, col};
use crate::study::{Design, FailedRuns, SensitivitySettings, Study};
use dhis_model::params::show;
use dhis_model::registry;

/// Which estimator a sampled design feeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Saltelli design: S1, ST (and S2).
    Sobol,
    /// Morris trajectories: μ, μ*, σ.
    Morris,
    /// Indices from given data (an lhs or points design): RBD-FAST and the delta measure.
    Given,
}

/// An estimator that works on any sample (`[sensitivity] methods`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GivenMethod {
    /// RBD-FAST first-order indices (SALib's `rbd_fast.analyze`, M = 10).
    RbdFast,
    /// The delta moment-independent measure and its first-order Sobol estimate (SALib's
    /// `delta.analyze`).
    Delta,
}

impl GivenMethod {
    /// The name in study files and sensitivity.parquet's `method`.
    pub fn name(self) -> &'static str {
        match self {
            GivenMethod::RbdFast => "rbd_fast",
            GivenMethod::Delta => "delta",
        }
    }
}

/// RBD-FAST's interference parameter M (SALib's default).
pub const RBD_FAST_M: usize = 10;

fn unif() -> String {
    "unif".to_string()
}

/// A factor as recorded in the metadata of runs.parquet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorSpec {
    /// Dotted parameter name, also its runs.parquet column.
    pub name: String,
    /// Lower end of the values the design takes.
    pub from: f64,
    /// Upper end.
    pub to: f64,
    /// SALib's distribution name.
    #[serde(default = "unif")]
    pub dist: String,
    /// SALib's bounds of the distribution.
    #[serde(default)]
    pub bounds: Vec<f64>,
    /// Its group (Sobol designs with groups).
    #[serde(default)]
    pub group: Option<String>,
}

/// A factor of given data (`dist = "data"`): its name and the range its values span.
fn data_factor(name: &str, values: impl Iterator<Item = f64>) -> FactorSpec {
    let (from, to) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    FactorSpec { name: name.to_string(), from, to, dist: "data".into(), bounds: vec![], group: None }
}

/// Everything the analysis needs besides the rows; stored as JSON under `dhis.gsa` in the
/// metadata of runs.parquet, so `dhis analyze` needs nothing else.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GsaSpec {
    /// Study name (titles).
    pub study: String,
    /// Estimator.
    pub method: Method,
    /// Factors in design order.
    pub factors: Vec<FactorSpec>,
    /// Sobol: whether the BA rows are present.
    pub second_order: bool,
    /// Morris: grid levels.
    pub levels: usize,
    /// Bootstrap and failed-run settings.
    pub settings: SensitivitySettings,
    /// Given-data designs: the estimators to apply.
    #[serde(default)]
    pub methods: Vec<GivenMethod>,
}

impl GsaSpec {
    /// The analysis a study's design calls for, if any.
    pub fn of(study: &Study) -> Option<Self> {
        let spec = |f: &crate::study::Factor| FactorSpec {
            name: f.name.to_string(),
            from: f.from,
            to: f.to,
            dist: f.dist.to_string(),
            bounds: f.bounds.clone(),
            group: f.group.clone(),
        };
        let (method, factors, second_order, levels): (Method, Vec<FactorSpec>, bool, usize) = match &study.design {
            Design::Sobol { factors, second_order, .. } => {
                (Method::Sobol, factors.iter().map(spec).collect(), *second_order, 0)
            }
            Design::Morris { factors, levels, .. } => {
                (Method::Morris, factors.iter().map(spec).collect(), false, *levels)
            }
            Design::Lhs { factors, .. } => (Method::Given, factors.iter().map(spec).collect(), false, 0),
            // A points design's columns are its factors; their range is what the rows span.
            Design::Points { columns, rows } => {
                let factors =
                    columns.iter().enumerate().map(|(j, c)| data_factor(c, rows.iter().map(|r| r[j]))).collect();
                (Method::Given, factors, false, 0)
            }
            Design::Grid { axes } => {
                let factors = axes.iter().map(|a| data_factor(a.name, a.values.iter().copied())).collect();
                (Method::Given, factors, false, 0)
            }
            _ => return None,
        };
        if method == Method::Given && study.sensitivity.methods.is_empty() {
            return None;
        }
        Some(Self {
            study: study.name.clone(),
            method,
            factors,
            second_order,
            levels,
            settings: study.sensitivity.clone(),
            methods: study.sensitivity.methods.clone(),
        })
    }

    /// The effects the indices are of: the groups in order of first appearance when the
    /// factors have groups, else the factors.
    pub fn effects(&self) -> Vec<String> {
        if self.factors.iter().all(|f| f.group.is_none()) {
            return self.factors.iter().map(|f| f.name.clone()).collect();
        }
        let mut out: Vec<String> = Vec::new();
        for f in &self.factors {
            let g = f.group.clone().unwrap_or_else(|| f.name.clone());
            if !out.contains(&g) {
                out.push(g);
            }
        }
        out
    }
}

/// (suspension, analysis, mode).
type Group = (String, String, Option<String>);

/// The rows of one group, in run order.
struct Rows {
    group: Group,
    status: Vec<Status>,
    x: Vec<f64>,
    metrics: Vec<(&'static str, Vec<Option<f64>>)>,
}

/// The retained rows and the indices of one metric, computed before its rows are built.
enum Estimate {
    Sobol(Result<(SobolRetained, Result<SobolIndices, GsaError>), GsaError>),
    Morris(Result<(MorrisRetained, Result<MorrisIndices, GsaError>), GsaError>),
}

/// What the analysis did, for the command line.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GsaSummary {
    /// (suspension, analysis, mode, metric) combinations with indices.
    pub analysed: usize,
    /// Combinations skipped because the output does not vary (S-I under hydraulic factors).
    pub constant: usize,
    /// Base samples or trajectories dropped, summed over combinations.
    pub dropped: usize,
}

/// The rows of runs.parquet grouped by (suspension, analysis, mode) in the order they first
/// appear, which is the study's order.
/// The columns the analysis reads.
fn columns(spec: &GsaSpec) -> Vec<&str> {
    let mut names: Vec<&str> = vec![col::RUN, col::SUSPENSION, col::ANALYSIS, col::MODE, col::STATUS];
    names.extend(spec.factors.iter().map(|f| f.name.as_str()));
    names.extend(schema::metrics().map(|m| m.name));
    names
}

fn read_groups(spec: &GsaSpec, f: &Frame) -> Result<Vec<Rows>, AnalysisError> {
    let runs = f.path.as_path();
    let metrics: Vec<&'static str> = schema::metrics().map(|m| m.name).collect();
    let (run, susp, analysis, mode, status) =
        (f.int(col::RUN)?, f.text(col::SUSPENSION)?, f.text(col::ANALYSIS)?, f.text(col::MODE)?, f.text(col::STATUS)?);
    let factors: Vec<&[Option<f64>]> = spec.factors.iter().map(|x| f.float(&x.name)).collect::<Result<_, _>>()?;
    let metric_cols: Vec<(&'static str, &[Option<f64>])> =
        metrics.iter().map(|&m| f.float(m).map(|c| (m, c))).collect::<Result<_, _>>()?;
    let mut groups: Vec<Rows> = Vec::new();
    let mut last_run: Vec<i64> = Vec::new();
    let text = |v: &Option<std::sync::Arc<str>>| v.as_deref().unwrap_or_default().to_string();
    for i in 0..f.len() {
        let g: Group = (text(&susp[i]), text(&analysis[i]), mode[i].as_deref().map(str::to_string));
        let k = match groups.iter().position(|r| r.group == g) {
            Some(k) => k,
            None => {
                groups.push(Rows {
                    group: g.clone(),
                    status: Vec::new(),
                    x: Vec::new(),
                    metrics: metrics.iter().map(|&m| (m, Vec::new())).collect(),
                });
                last_run.push(-1);
                groups.len() - 1
            }
        };
        // Runs are stored in design order; a gap or repeat would silently misalign the Saltelli
        // blocks, so it is checked.
        let r = run[i].unwrap_or(-1);
        if r != last_run[k] + 1 {
            return Err(AnalysisError::OutOfOrder {
                path: runs.to_path_buf(),
                group: format!("{} {}{}", g.0, g.1, g.2.as_ref().map(|m| format!(" {m}")).unwrap_or_default()),
                previous: last_run[k],
                run: r,
            });
        }
        last_run[k] = r;
        let rows = &mut groups[k];
        rows.status.push(status[i].as_deref().and_then(Status::parse).unwrap_or(Status::Failed));
        rows.x.extend(factors.iter().map(|c| c[i].unwrap_or(f64::NAN)));
        for (m, (_, c)) in rows.metrics.iter_mut().zip(&metric_cols) {
            m.1.push(c[i]);
        }
    }
    Ok(groups)
}

/// Computes the indices of every metric, suspension, analysis and mode of a Sobol or Morris
/// `runs.parquet` and writes `sensitivity.parquet` and `sensitivity.md` into `out`.
pub fn write(spec: &GsaSpec, runs: &Path, out: &Path, study_json: &str) -> Result<GsaSummary, AnalysisError> {
    let f = Frame::read(runs, Some(&columns(spec)))?;
    let (rows, md, summary) = summarize(spec, &f)?;
    write_sensitivity(&spec.study, study_json, &rows, &md, out)?;
    Ok(summary)
}

/// The index rows, their Markdown and what was done, from rows read or held in memory.
pub fn summarize(spec: &GsaSpec, f: &Frame) -> Result<(Vec<SensitivityRow>, String, GsaSummary), AnalysisError> {
    let groups = read_groups(spec, f)?;
    if spec.method == Method::Given {
        return given(spec, &groups);
    }
    let effects = spec.effects();
    // Sobol indices are per effect (factor or group); the Morris design is per factor.
    let d = if spec.method == Method::Sobol { effects.len() } else { spec.factors.len() };
    let policy = match spec.settings.failed {
        FailedRuns::Fail => FailurePolicy::Fail,
        FailedRuns::Drop => FailurePolicy::Drop,
    };
    let boot = BootstrapSettings {
        resamples: spec.settings.bootstrap,
        level: spec.settings.confidence,
        seed: spec.settings.seed,
    };
    let method = if spec.method == Method::Sobol { "sobol" } else { "morris" };
    let block = match spec.method {
        Method::Sobol => rows_per_base(d, spec.second_order),
        _ => d + 1,
    };
    let mut rows: Vec<SensitivityRow> = Vec::new();
    let mut summary = GsaSummary::default();
    let mut notes: Vec<String> = Vec::new();
    for data in &groups {
        let group = &data.group;
        // The design matrix is the same for every metric of a group.
        let x = match spec.method {
            Method::Morris => {
                Some(Matrix::from_row_major(data.status.len(), spec.factors.len(), data.x.clone()).map_err(|e| {
                    AnalysisError::Estimate {
                        study: spec.study.clone(),
                        what: format!("factor columns of {} {}", group.0, group.1),
                        source: Box::new(e),
                        hint: "",
                    }
                })?)
            }
            _ => None,
        };
        // Each metric's retained rows: failed runs dropped or refused, per the policy.
        let inputs: Vec<Option<(Vec<f64>, Vec<bool>)>> = data
            .metrics
            .iter()
            .map(|(_, values)| {
                if values.iter().all(Option::is_none) {
                    return None;
                }
                let failed: Vec<bool> =
                    data.status.iter().zip(values).map(|(s, v)| *s == Status::Failed || v.is_none()).collect();
                Some((values.iter().map(|v| v.unwrap_or(f64::NAN)).collect(), failed))
            })
            .collect();
        // The estimates of every metric at once (the bootstrap is most of the serial time of a
        // study). Each metric resamples from the same seed, so its numbers are its own whatever
        // the thread count or batching; the rows are then built in metric order.
        let estimates: Vec<Option<Estimate>> = match (spec.method, x.as_ref()) {
            (Method::Sobol, _) => {
                let kept: Vec<Option<Result<SobolRetained, GsaError>>> = inputs
                    .iter()
                    .map(|i| i.as_ref().map(|(y, failed)| sobol_retain(y, failed, d, spec.second_order, policy)))
                    .collect();
                // One batch of metrics per thread: a batch draws its resamples once for all
                // its metrics (sobol_analyze_many).
                let ready: Vec<&[f64]> = kept.iter().flatten().flatten().map(|k| &k.y[..]).collect();
                let batch = ready.len().div_ceil(rayon::current_num_threads().max(1)).max(1);
                let batches: Vec<Vec<Result<SobolIndices, GsaError>>> =
                    ready.par_chunks(batch).map(|ys| sobol_analyze_many(ys, d, spec.second_order, &boot)).collect();
                // The batches hold the indices of the retained metrics in metric order.
                let mut indices = batches.into_iter().flatten();
                kept.into_iter()
                    .map(|kept| match kept? {
                        Ok(kept) => indices.next().map(|ix| Estimate::Sobol(Ok((kept, ix)))),
                        Err(e) => Some(Estimate::Sobol(Err(e))),
                    })
                    .collect()
            }
            (_, Some(x)) => inputs
                .par_iter()
                .map(|i| {
                    i.as_ref().map(|(y, failed)| {
                        Estimate::Morris(morris_retain(x, y, failed, policy).map(|kept| {
                            let ix = morris_analyze(&kept.x, &kept.y, spec.levels, &boot);
                            (kept, ix)
                        }))
                    })
                })
                .collect(),
            (_, None) => inputs.iter().map(|_| None).collect(),
        };
        for ((metric, _), estimate) in data.metrics.iter().zip(estimates) {
            let metric = *metric;
            let Some(estimate) = estimate else { continue };
            let what = format!(
                "{metric} of {} {}{}",
                group.0,
                group.1,
                group.2.as_ref().map(|m| format!(" {m}")).unwrap_or_default()
            );
            let fail = |e: GsaError| {
                let hint = if matches!(e, GsaError::FailedRuns { .. }) {
                    "; the study says failed = \"fail\" (failed = \"drop\" drops their base samples or trajectories)"
                } else {
                    ""
                };
                AnalysisError::Estimate { study: spec.study.clone(), what: what.clone(), source: Box::new(e), hint }
            };
            let warned_in = |dropped: &[usize]| {
                data.status
                    .iter()
                    .enumerate()
                    .filter(|(j, s)| **s == Status::Warning && !dropped.contains(&(j / block)))
                    .count() as u64
            };
            let base = |statistic, parameter: usize, value, samples, dropped, warned| SensitivityRow {
                suspension: group.0.clone(),
                analysis: group.1.clone(),
                mode: group.2.clone(),
                metric,
                method,
                statistic,
                parameter: effects[parameter].clone(),
                parameter2: None,
                value,
                conf: None,
                low: None,
                high: None,
                min: None,
                max: None,
                samples,
                dropped,
                warned,
                rank: 0,
            };
            let result = match estimate {
                Estimate::Sobol(estimate) => {
                    let (kept, ix) = estimate.map_err(fail)?;
                    ix.map(|ix| {
                        let (n, dropped) = (ix.n_base as u64, kept.dropped.len() as u64);
                        let warned = warned_in(&kept.dropped);
                        let with = |r: SensitivityRow, e: &dhis_gsa::IndexEstimate| SensitivityRow {
                            conf: Some(e.conf),
                            low: Some(e.low),
                            high: Some(e.high),
                            ..r
                        };
                        for (j, e) in ix.s1.iter().enumerate() {
                            rows.push(with(base("S1", j, e.value, n, dropped, warned), e));
                        }
                        for (j, e) in ix.st.iter().enumerate() {
                            rows.push(with(base("ST", j, e.value, n, dropped, warned), e));
                        }
                        for p in &ix.s2 {
                            let e = p.estimate;
                            let mut o = with(base("S2", p.j, e.value, n, dropped, warned), &e);
                            o.parameter2 = Some(effects[p.k].clone());
                            rows.push(o);
                        }
                        kept.dropped.len()
                    })
                }
                Estimate::Morris(estimate) => {
                    let (kept, ix) = estimate.map_err(fail)?;
                    ix.map(|ix| {
                        let (n, dropped) = (ix.trajectories as u64, kept.dropped.len() as u64);
                        let warned = warned_in(&kept.dropped);
                        for j in 0..d {
                            rows.push(base("mu", j, ix.mu[j], n, dropped, warned));
                            let (mu_star, conf) = (ix.mu_star[j], ix.mu_star_conf[j]);
                            rows.push(SensitivityRow {
                                conf: Some(conf),
                                ..base("mu_star", j, mu_star, n, dropped, warned)
                            });
                            rows.push(base("sigma", j, ix.sigma[j], n, dropped, warned));
                        }
                        kept.dropped.len()
                    })
                }
            };
            match result {
                Ok(dropped) => {
                    summary.analysed += 1;
                    summary.dropped += dropped;
                    if dropped > 0 {
                        let unit = if spec.method == Method::Sobol { "base samples" } else { "trajectories" };
                        notes.push(format!("{what}: {dropped} {unit} dropped for failed runs"));
                    }
                }
                Err(GsaError::ConstantOutput) => {
                    summary.constant += 1;
                    notes.push(format!("{what}: does not vary over the design; no indices"));
                }
                Err(e) => return Err(fail(e)),
            }
        }
    }
    // 1 = most influential: by value, by |value| for μ (its sign only says the direction).
    rank_rows(&mut rows, |r| if r.statistic == "mu" { r.value.abs() } else { r.value });
    let md = markdown(spec, &rows, &notes);
    Ok((rows, md, summary))
}

/// RBD-FAST and delta indices of every metric, suspension, analysis and mode from given data:
/// the factor columns and the metric of the runs that did not fail.
fn given(spec: &GsaSpec, groups: &[Rows]) -> Result<(Vec<SensitivityRow>, String, GsaSummary), AnalysisError> {
    let d = spec.factors.len();
    let boot = BootstrapSettings {
        resamples: spec.settings.bootstrap,
        level: spec.settings.confidence,
        seed: spec.settings.seed,
    };
    let mut rows: Vec<SensitivityRow> = Vec::new();
    let mut summary = GsaSummary::default();
    let mut notes: Vec<String> = Vec::new();
    for data in groups {
        let group = &data.group;
        for (metric, values) in &data.metrics {
            let metric = *metric;
            if values.iter().all(Option::is_none) {
                continue;
            }
            let what = format!(
                "{metric} of {} {}{}",
                group.0,
                group.1,
                group.2.as_ref().map(|m| format!(" {m}")).unwrap_or_default()
            );
            // Failed runs (and null metrics) leave the sample; the rest is the given data.
            let keep: Vec<usize> =
                (0..values.len()).filter(|&i| data.status[i] != Status::Failed && values[i].is_some()).collect();
            let dropped = (values.len() - keep.len()) as u64;
            let warned = keep.iter().filter(|&&i| data.status[i] == Status::Warning).count() as u64;
            let y: Vec<f64> = keep.iter().filter_map(|&i| values[i]).collect();
            let xs: Vec<f64> = keep.iter().flat_map(|&i| data.x[i * d..(i + 1) * d].iter().copied()).collect();
            let x = match Matrix::from_row_major(keep.len(), d, xs) {
                Ok(x) => x,
                Err(e) => {
                    notes.push(format!("{what}: {e}"));
                    continue;
                }
            };
            let base = |method, statistic, j: usize, e: &dhis_gsa::IndexEstimate| SensitivityRow {
                suspension: group.0.clone(),
                analysis: group.1.clone(),
                mode: group.2.clone(),
                metric,
                method,
                statistic,
                parameter: spec.factors[j].name.clone(),
                parameter2: None,
                value: e.value,
                conf: Some(e.conf),
                low: Some(e.low),
                high: Some(e.high),
                min: None,
                max: None,
                samples: keep.len() as u64,
                dropped,
                warned,
                rank: 0,
            };
            let mut any = false;
            for m in &spec.methods {
                let result = match m {
                    GivenMethod::RbdFast => dhis_gsa::rbd_fast_analyze(&x, &y, RBD_FAST_M, &boot).map(|ix| {
                        for (j, e) in ix.s1.iter().enumerate() {
                            rows.push(base("rbd_fast", "S1", j, e));
                        }
                    }),
                    GivenMethod::Delta => {
                        // SALib seeds numpy's legacy generator only for seed ≥ 1.
                        let boot = BootstrapSettings { seed: boot.seed.max(1), ..boot };
                        dhis_gsa::delta_analyze(&x, &y, None, &boot).map(|ix| {
                            for (j, e) in ix.delta_raw.iter().enumerate() {
                                rows.push(base("delta", "delta", j, e));
                            }
                            for (j, e) in ix.delta_balanced.iter().enumerate() {
                                rows.push(base("delta", "delta_balanced", j, e));
                            }
                            for (j, e) in ix.s1.iter().enumerate() {
                                rows.push(base("delta", "S1", j, e));
                            }
                        })
                    }
                };
                match result {
                    Ok(()) => any = true,
                    Err(GsaError::ConstantOutput) => {
                        notes.push(format!("{what}: does not vary over the design; no indices"));
                        break;
                    }
                    // A method that does not fit this sample (too few rows for M harmonics, a
                    // constant column) is a note, not the end of the study.
                    Err(e) => notes.push(format!("{what}: {} does not fit: {e}", m.name())),
                }
            }
            if any {
                summary.analysed += 1;
                if dropped > 0 {
                    notes.push(format!("{what}: {dropped} failed run(s) left out of the sample"));
                }
            } else {
                summary.constant += 1;
            }
        }
    }
    rank_rows(&mut rows, |r| r.value);
    let md = given_markdown(spec, &rows, &notes);
    Ok((rows, md, summary))
}

fn given_markdown(spec: &GsaSpec, rows: &[SensitivityRow], notes: &[String]) -> String {
    let symbol = |name: &str| registry::find(name).map_or(name.to_string(), |p| md_symbol(p.symbol()));
    let names: Vec<&str> = spec.methods.iter().map(|m| m.name()).collect();
    let mut md = format!("# Sensitivity of {} from given data: {}\n\n", spec.study, names.join(", "));
    let ranges: Vec<String> = spec.factors.iter().map(describe_factor).collect();
    let _ = writeln!(md, "Factors: {}.\n", ranges.join(", "));
    let _ = writeln!(
        md,
        "RBD-FAST with M = {RBD_FAST_M} harmonics (SALib's rbd_fast); delta = Borgonovo's moment-independent δ with \
         resampling (SALib's delta: `delta` is its delta_raw, `delta_balanced` its balanced variant, S1 its first-order \
         estimate). Intervals: ± the {} % bootstrap half-width, {} resamples, seed {}.\n",
        100.0 * spec.settings.confidence,
        spec.settings.bootstrap,
        spec.settings.seed
    );
    let mut cases: Vec<(&str, &str, Option<&str>, &str)> = Vec::new();
    for r in rows {
        let k = (r.suspension.as_str(), r.analysis.as_str(), r.mode.as_deref(), r.metric);
        if !cases.contains(&k) {
            cases.push(k);
        }
    }
    let cols: Vec<(&str, &str)> = spec
        .methods
        .iter()
        .flat_map(|m| match m {
            GivenMethod::RbdFast => vec![("rbd_fast", "S1")],
            GivenMethod::Delta => vec![("delta", "delta"), ("delta", "S1")],
        })
        .collect();
    for (susp, analysis, mode, metric) in cases {
        let (msym, _) = schema::find_metric(metric).map_or((metric, ""), |m| (m.symbol, m.unit));
        let mode_s = mode.map(|m| format!(", {m}")).unwrap_or_default();
        let _ = writeln!(md, "## {} (`{metric}`): {susp} {analysis}{mode_s}\n", md_symbol(msym));
        let header: Vec<String> = cols
            .iter()
            .map(|(m, st)| match (*m, *st) {
                ("rbd_fast", _) => "S1 (RBD-FAST)".to_string(),
                (_, "delta") => "δ".to_string(),
                (_, st) => format!("{st} (delta)"),
            })
            .collect();
        let _ = writeln!(md, "| factor | {} |", header.join(" | "));
        let _ = writeln!(md, "|---|{}", "---:|".repeat(cols.len()));
        let of: Vec<&SensitivityRow> = rows
            .iter()
            .filter(|r| {
                r.suspension == susp && r.analysis == analysis && r.mode.as_deref() == mode && r.metric == metric
            })
            .collect();
        for f in &spec.factors {
            let cells: Vec<String> = cols
                .iter()
                .map(|(m, st)| {
                    of.iter()
                        .find(|r| r.method == *m && r.statistic == *st && r.parameter == f.name)
                        .map_or("–".into(), |r| format!("{:.3} ± {:.3}", r.value, r.conf.unwrap_or(f64::NAN)))
                })
                .collect();
            let _ = writeln!(md, "| {} | {} |", symbol(&f.name), cells.join(" | "));
        }
        let first = of.first();
        let _ = writeln!(
            md,
            "\n{} runs{}; {} warned run(s) entered the estimate.\n",
            first.map_or(0, |r| r.samples),
            first.filter(|r| r.dropped > 0).map(|r| format!(" ({} failed left out)", r.dropped)).unwrap_or_default(),
            first.map_or(0, |r| r.warned)
        );
    }
    if !notes.is_empty() {
        md += "## Notes\n\n";
        for n in notes {
            let _ = writeln!(md, "- {n}");
        }
    }
    md
}

/// One factor as a person reads it: `p<sub>0</sub> ∈ [0, 4] MPa` for a uniform factor,
/// `p<sub>0</sub> ~ truncnorm [1.8, 2.2, 2, 0.1] (MPa)` otherwise; the column name after it.
fn describe_factor(f: &FactorSpec) -> String {
    let symbol = registry::find(&f.name).map_or(f.name.clone(), |p| md_symbol(p.symbol()));
    let unit = registry::find(&f.name).map_or("", |p| schema::display_unit(p.unit()));
    let unit = if unit == "–" { String::new() } else { format!(" {unit}") };
    let group = f.group.as_ref().map(|g| format!(", group {g}")).unwrap_or_default();
    match f.dist.as_str() {
        "unif" | "data" => format!("{symbol} ∈ [{}, {}]{unit} (`{}`{group})", show(f.from), show(f.to), f.name),
        d => {
            let b: Vec<String> = f.bounds.iter().map(|v| show(*v)).collect();
            format!(
                "{symbol} ~ {d} [{}]{} (`{}`{group})",
                b.join(", "),
                if unit.is_empty() { String::new() } else { format!(" ({})", unit.trim()) },
                f.name
            )
        }
    }
}

fn markdown(spec: &GsaSpec, rows: &[SensitivityRow], notes: &[String]) -> String {
    let s = &spec.settings;
    let mut md = format!(
        "# {} sensitivity of {}\n\n",
        if spec.method == Method::Sobol { "Sobol" } else { "Morris" },
        spec.study
    );
    let symbol = |name: &str| registry::find(name).map_or(name.to_string(), |p| md_symbol(p.symbol()));
    let ranges: Vec<String> = spec.factors.iter().map(describe_factor).collect();
    let uniform = spec.factors.iter().all(|f| f.dist == "unif");
    let _ =
        writeln!(md, "Factors{}: {}.\n", if uniform { ", uniform over their ranges" } else { "" }, ranges.join(", "));
    let effects = spec.effects();
    let grouped = effects.len() != spec.factors.len() || spec.factors.iter().any(|f| f.group.is_some());
    if grouped && spec.method == Method::Sobol {
        let members: Vec<String> = effects
            .iter()
            .map(|g| {
                let of: Vec<String> = spec
                    .factors
                    .iter()
                    .filter(|f| f.group.as_deref().unwrap_or(&f.name) == g)
                    .map(|f| symbol(&f.name))
                    .collect();
                format!("**{g}** ({})", of.join(", "))
            })
            .collect();
        let _ = writeln!(md, "Indices of groups (SALib's groups): {}.\n", members.join("; "));
    }
    let _ = writeln!(
        md,
        "Intervals: ± the {} % bootstrap half-width (z·std, as SALib), {} resamples, seed {}; failed runs: {}.\n",
        100.0 * s.confidence,
        s.bootstrap,
        s.seed,
        if s.failed == FailedRuns::Drop { "drop" } else { "fail" }
    );
    let (first, second) = if spec.method == Method::Sobol { ("S1", "ST") } else { ("mu_star", "sigma") };
    // Cases in the order they appear: the study's order of suspensions, analyses, modes, metrics.
    let mut cases: Vec<(&SensitivityRow, Vec<&SensitivityRow>)> = Vec::new();
    for r in rows {
        let same = |o: &SensitivityRow| {
            o.suspension == r.suspension && o.analysis == r.analysis && o.mode == r.mode && o.metric == r.metric
        };
        match cases.iter_mut().find(|(k, _)| same(k)) {
            Some((_, v)) => v.push(r),
            None => cases.push((r, vec![r])),
        }
    }
    for (g, members) in &cases {
        let mode = g.mode.as_ref().map(|m| format!(", {m}")).unwrap_or_default();
        let (msym, munit) =
            schema::find_metric(g.metric).map_or((g.metric, ""), |m| (m.symbol, schema::display_unit(m.unit)));
        let _ = writeln!(md, "## {} (`{}`): {} {}{mode}\n", md_symbol(msym), g.metric, g.suspension, g.analysis);
        let header = if spec.method == Method::Sobol {
            let what = if spec.factors.iter().any(|f| f.group.is_some()) { "group" } else { "factor" };
            format!("| {what} | S1 | ST |\n|---|---:|---:|")
        } else {
            format!("| factor | μ* ({munit}) | μ ({munit}) | σ ({munit}) |\n|---|---:|---:|---:|")
        };
        let _ = writeln!(md, "{header}");
        let get = |stat: &str, f: &str| {
            members.iter().find(|o| o.statistic == stat && o.parameter == f && o.parameter2.is_none())
        };
        let names: Vec<String> = if spec.method == Method::Sobol {
            effects.clone()
        } else {
            spec.factors.iter().map(|f| f.name.clone()).collect()
        };
        let mut order: Vec<&String> = names.iter().collect();
        let lead = if spec.method == Method::Sobol { second } else { first };
        order.sort_by(|a, b| {
            let v = |f: &str| get(lead, f).map_or(f64::NEG_INFINITY, |o| o.value);
            v(b).total_cmp(&v(a))
        });
        for name in &order {
            let sobol = spec.method == Method::Sobol;
            let cell = |stat| {
                get(stat, name).map_or("–".to_string(), |o| {
                    let v = |x: f64| if sobol { format!("{x:.3}") } else { sig(x, 4) };
                    match o.conf {
                        Some(c) => format!("{} ± {}", v(o.value), v(c)),
                        None => v(o.value),
                    }
                })
            };
            if sobol {
                let _ = writeln!(md, "| {} | {} | {} |", symbol(name), cell(first), cell(second));
            } else {
                let _ = writeln!(md, "| {} | {} | {} | {} |", symbol(name), cell(first), cell("mu"), cell(second));
            }
        }
        let s2: Vec<String> = members
            .iter()
            .filter(|o| o.statistic == "S2")
            .map(|o| {
                format!(
                    "{} × {}: {:.3} ± {:.3}",
                    symbol(&o.parameter),
                    symbol(o.parameter2.as_deref().unwrap_or("")),
                    o.value,
                    o.conf.unwrap_or(f64::NAN)
                )
            })
            .collect();
        if !s2.is_empty() {
            let _ = writeln!(md, "\nS2: {}", s2.join("; "));
        }
        let (samples, dropped, warned) = (members[0].samples, members[0].dropped, members[0].warned);
        let unit = if spec.method == Method::Sobol { "base samples" } else { "trajectories" };
        let _ = writeln!(
            md,
            "\n{samples} {unit}{}; {warned} warned run(s) entered the estimate; ranked by {}.\n",
            if dropped > 0 { format!(" ({dropped} dropped for failed runs)") } else { String::new() },
            if lead == "mu_star" { "μ*" } else { lead }
        );
    }
    if !notes.is_empty() {
        md += "## Notes\n\n";
        for n in notes {
            let _ = writeln!(md, "- {n}");
        }
    }
    md
}
