//! Sobol and Morris indices of a sampled study, computed by reading `runs.parquet` back, so
//! they come out the same after a run, after `dhis merge` and from `dhis analyze`. Estimators
//! are dhis-gsa's (SALib's point estimates); this module only groups rows, applies the
//! failed-run policy and writes `sensitivity.parquet` and `sensitivity.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::path::Path;

use arrow::array::{Array, Float64Array, StringArray, UInt64Array};
use dhis_gsa::{
    BootstrapSettings, FailurePolicy, GsaError, Matrix, morris_analyze, morris_retain, sobol_analyze, sobol_retain,
};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde::{Deserialize, Serialize};

use crate::runner::{HANDLING_METRICS, RIDE_METRICS, RunError};
use crate::study::{Design, FailedRuns, SensitivitySettings, Study};
use crate::table::{Table, TableError, write_parquet};
use crate::{DHIS_VERSION, MODEL_SPEC_SECTIONS};

/// Which estimator a sampled design feeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Saltelli design: S1, ST (and S2).
    Sobol,
    /// Morris trajectories: μ, μ*, σ.
    Morris,
}

/// A factor as recorded in the metadata of runs.parquet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorSpec {
    /// Dotted parameter name, also its runs.parquet column.
    pub name: String,
    /// Lower end of its range.
    pub from: f64,
    /// Upper end of its range.
    pub to: f64,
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
}

impl GsaSpec {
    /// The analysis a study's design calls for, if any.
    pub fn of(study: &Study) -> Option<Self> {
        let (method, factors, second_order, levels) = match &study.design {
            Design::Sobol { factors, second_order, .. } => (Method::Sobol, factors, *second_order, 0),
            Design::Morris { factors, levels, .. } => (Method::Morris, factors, false, *levels),
            _ => return None,
        };
        Some(Self {
            study: study.name.clone(),
            method,
            factors: factors.iter().map(|f| FactorSpec { name: f.name.to_string(), from: f.from, to: f.to }).collect(),
            second_order,
            levels,
            settings: study.sensitivity.clone(),
        })
    }
}

/// (suspension, analysis, mode).
type Group = (String, String, Option<String>);

/// The rows of one group, in run order.
#[derive(Default)]
struct Rows {
    failed: Vec<bool>,
    x: Vec<f64>,
    metrics: BTreeMap<&'static str, Vec<Option<f64>>>,
}

/// One line of sensitivity.parquet.
struct Out {
    group: Group,
    metric: &'static str,
    statistic: &'static str,
    parameter: String,
    parameter2: Option<String>,
    value: f64,
    conf: f64,
    low: Option<f64>,
    high: Option<f64>,
    samples: u64,
    dropped: u64,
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

fn read_groups(spec: &GsaSpec, runs: &Path) -> Result<BTreeMap<Group, Rows>, RunError> {
    let pq = |source| TableError::Parquet { path: runs.to_path_buf(), source };
    let file = File::open(runs).map_err(|source| TableError::Io { path: runs.to_path_buf(), source })?;
    let metrics: Vec<&'static str> =
        HANDLING_METRICS.iter().map(|m| m.0).chain(RIDE_METRICS.iter().map(|m| m.0)).collect();
    let mut groups: BTreeMap<Group, Rows> = BTreeMap::new();
    let mut last_run: BTreeMap<Group, u64> = BTreeMap::new();
    for batch in ParquetRecordBatchReaderBuilder::try_new(file).map_err(pq)?.build().map_err(pq)? {
        let batch = batch.map_err(|e| pq(e.into()))?;
        let text =
            |name: &str| batch.column_by_name(name).and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned());
        let float =
            |name: &str| batch.column_by_name(name).and_then(|c| c.as_any().downcast_ref::<Float64Array>().cloned());
        let run = batch.column_by_name("run").and_then(|c| c.as_any().downcast_ref::<UInt64Array>().cloned());
        let (Some(run), Some(susp), Some(analysis), Some(mode), Some(status)) =
            (run, text("suspension"), text("analysis"), text("mode"), text("status"))
        else {
            continue;
        };
        let factor_cols: Vec<Float64Array> = spec
            .factors
            .iter()
            .map(|f| {
                float(&f.name).ok_or_else(|| {
                    RunError::Analysis(format!("{}: factor column `{}` is missing", runs.display(), f.name))
                })
            })
            .collect::<Result<_, _>>()?;
        let metric_cols: Vec<(&'static str, Float64Array)> =
            metrics.iter().filter_map(|&m| float(m).map(|c| (m, c))).collect();
        for i in 0..batch.num_rows() {
            let g: Group = (
                susp.value(i).to_string(),
                analysis.value(i).to_string(),
                (!mode.is_null(i)).then(|| mode.value(i).to_string()),
            );
            // Runs are stored in design order; a gap or repeat would silently misalign the
            // Saltelli blocks, so it is checked.
            let r = run.value(i);
            if let Some(prev) = last_run.insert(g.clone(), r)
                && r != prev + 1
            {
                return Err(RunError::Analysis(format!(
                    "{}: rows of {} {} are not in design order (run {prev} then {r})",
                    runs.display(),
                    g.0,
                    g.1
                )));
            }
            let rows = groups.entry(g).or_default();
            rows.failed.push(status.value(i) == "failed");
            rows.x.extend(factor_cols.iter().map(|c| c.value(i)));
            for (m, c) in &metric_cols {
                rows.metrics.entry(m).or_default().push((!c.is_null(i)).then(|| c.value(i)));
            }
        }
    }
    Ok(groups)
}

/// Computes the indices of every metric, suspension, analysis and mode of a Sobol or Morris
/// `runs.parquet` and writes `sensitivity.parquet` and `sensitivity.md` into `out`.
pub fn write(spec: &GsaSpec, runs: &Path, out: &Path) -> Result<GsaSummary, RunError> {
    let groups = read_groups(spec, runs)?;
    let d = spec.factors.len();
    let policy = match spec.settings.failed {
        FailedRuns::Fail => FailurePolicy::Fail,
        FailedRuns::Drop => FailurePolicy::Drop,
    };
    let boot = BootstrapSettings {
        resamples: spec.settings.bootstrap,
        level: spec.settings.confidence,
        seed: spec.settings.seed,
    };
    let mut rows: Vec<Out> = Vec::new();
    let mut summary = GsaSummary::default();
    let mut notes: Vec<String> = Vec::new();
    for (group, data) in &groups {
        // The design matrix is the same for every metric of a group.
        let x = match spec.method {
            Method::Morris => Some(Matrix::from_row_major(data.failed.len(), d, data.x.clone()).map_err(|e| {
                RunError::Analysis(format!("{}: factor columns of {} {}: {e}", spec.study, group.0, group.1))
            })?),
            Method::Sobol => None,
        };
        for (&metric, values) in &data.metrics {
            if values.iter().all(Option::is_none) {
                continue;
            }
            let failed: Vec<bool> = data.failed.iter().zip(values).map(|(f, v)| *f || v.is_none()).collect();
            let y: Vec<f64> = values.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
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
                RunError::Analysis(format!("{}: {what}: {e}{hint}", spec.study))
            };
            let base = |statistic, parameter: usize, value, conf, low, high, samples, dropped| Out {
                group: group.clone(),
                metric,
                statistic,
                parameter: spec.factors[parameter].name.clone(),
                parameter2: None,
                value,
                conf,
                low,
                high,
                samples,
                dropped,
            };
            let result = match spec.method {
                Method::Sobol => {
                    let kept = sobol_retain(&y, &failed, d, spec.second_order, policy).map_err(fail)?;
                    sobol_analyze(&kept.y, d, spec.second_order, &boot).map(|ix| {
                        let (n, dropped) = (ix.n_base as u64, kept.dropped.len() as u64);
                        for (j, e) in ix.s1.iter().enumerate() {
                            rows.push(base("S1", j, e.value, e.conf, Some(e.low), Some(e.high), n, dropped));
                        }
                        for (j, e) in ix.st.iter().enumerate() {
                            rows.push(base("ST", j, e.value, e.conf, Some(e.low), Some(e.high), n, dropped));
                        }
                        for p in &ix.s2 {
                            let e = p.estimate;
                            let mut o = base("S2", p.j, e.value, e.conf, Some(e.low), Some(e.high), n, dropped);
                            o.parameter2 = Some(spec.factors[p.k].name.clone());
                            rows.push(o);
                        }
                        kept.dropped.len()
                    })
                }
                Method::Morris => {
                    let x = x.as_ref().expect("built for morris designs");
                    let kept = morris_retain(x, &y, &failed, policy).map_err(fail)?;
                    morris_analyze(&kept.x, &kept.y, spec.levels, &boot).map(|ix| {
                        let (n, dropped) = (ix.trajectories as u64, kept.dropped.len() as u64);
                        for j in 0..d {
                            rows.push(base("mu", j, ix.mu[j], f64::NAN, None, None, n, dropped));
                            let (mu_star, conf) = (ix.mu_star[j], ix.mu_star_conf[j]);
                            rows.push(base("mu_star", j, mu_star, conf, None, None, n, dropped));
                            rows.push(base("sigma", j, ix.sigma[j], f64::NAN, None, None, n, dropped));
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
    write_table(spec, &rows, out)?;
    write_markdown(spec, &rows, &notes, out)?;
    Ok(summary)
}

/// 1 = most influential: by value, by |value| for μ (its sign only says the direction).
fn ranks(rows: &[Out]) -> Vec<u64> {
    let same = |a: &Out, b: &Out| a.group == b.group && a.metric == b.metric && a.statistic == b.statistic;
    let score = |o: &Out| if o.statistic == "mu" { o.value.abs() } else { o.value };
    rows.iter().map(|o| 1 + rows.iter().filter(|p| same(p, o) && score(p) > score(o)).count() as u64).collect()
}

fn write_table(spec: &GsaSpec, rows: &[Out], out: &Path) -> Result<(), TableError> {
    let rank = ranks(rows);
    let mut t = Table::new();
    t.str("suspension", "S-I, S-II or S-III", rows.iter().map(|r| r.group.0.as_str()))
        .str("analysis", "handling or ride", rows.iter().map(|r| r.group.1.as_str()))
        .opt_str("mode", "ride mode (null for handling)", rows.iter().map(|r| r.group.2.as_deref()))
        .str("metric", "metric column of runs.parquet", rows.iter().map(|r| r.metric))
        .str(
            "method",
            "sobol or morris",
            rows.iter().map(|_| if spec.method == Method::Sobol { "sobol" } else { "morris" }),
        )
        .str("statistic", "S1, ST, S2 (sobol); mu, mu_star, sigma (morris)", rows.iter().map(|r| r.statistic))
        .str("parameter", "factor (the first of the pair for S2)", rows.iter().map(|r| r.parameter.as_str()))
        .opt_str(
            "parameter2",
            "second factor of an S2 pair (null otherwise)",
            rows.iter().map(|r| r.parameter2.as_deref()),
        )
        .f64(
            "value",
            "1 for Sobol indices, unit of the metric for Morris",
            "point estimate",
            rows.iter().map(|r| r.value),
        )
        .f64(
            "conf",
            "as value",
            "bootstrap half-width z*std (SALib's _conf); null for mu and sigma",
            rows.iter().map(|r| r.conf),
        )
        .f64(
            "low",
            "as value",
            "lower percentile bootstrap bound (Sobol only)",
            rows.iter().map(|r| r.low.unwrap_or(f64::NAN)),
        )
        .f64(
            "high",
            "as value",
            "upper percentile bootstrap bound (Sobol only)",
            rows.iter().map(|r| r.high.unwrap_or(f64::NAN)),
        )
        .u64("samples", "base samples (sobol) or trajectories (morris) used", rows.iter().map(|r| r.samples))
        .u64("dropped", "base samples or trajectories dropped for failed runs", rows.iter().map(|r| r.dropped))
        .u64("rank", "1 = largest value (|value| for mu) within metric, group and statistic", rank);
    let meta = [
        ("dhis.version", DHIS_VERSION.to_string()),
        ("dhis.model_spec_sections", MODEL_SPEC_SECTIONS.to_string()),
        ("dhis.study_name", spec.study.clone()),
        ("dhis.gsa", serde_json::to_string(spec).expect("a spec serialises")),
        (
            "dhis.layout",
            "one row per suspension, analysis, mode, metric, statistic and factor; see docs/results-schema.md".into(),
        ),
    ];
    write_parquet(&out.join("sensitivity.parquet"), &t.into_batch()?, &meta)
}

fn write_markdown(spec: &GsaSpec, rows: &[Out], notes: &[String], out: &Path) -> Result<(), TableError> {
    let s = &spec.settings;
    let mut md = format!(
        "# {} sensitivity of {}\n\n",
        if spec.method == Method::Sobol { "Sobol" } else { "Morris" },
        spec.study
    );
    let ranges: Vec<String> = spec.factors.iter().map(|f| format!("{} ∈ [{}, {}]", f.name, f.from, f.to)).collect();
    let _ = writeln!(md, "Factors: {}.\n", ranges.join(", "));
    let _ = writeln!(
        md,
        "Intervals: ± the {} % bootstrap half-width (z·std, as SALib), {} resamples, seed {}; failed runs: {}.\n",
        100.0 * s.confidence,
        s.bootstrap,
        s.seed,
        if s.failed == FailedRuns::Drop { "drop" } else { "fail" }
    );
    let (first, second) = if spec.method == Method::Sobol { ("S1", "ST") } else { ("mu_star", "sigma") };
    let mut by_case: BTreeMap<(&Group, &str), Vec<&Out>> = BTreeMap::new();
    for r in rows {
        by_case.entry((&r.group, r.metric)).or_default().push(r);
    }
    for ((g, metric), members) in &by_case {
        let mode = g.2.as_ref().map(|m| format!(", {m}")).unwrap_or_default();
        let _ = writeln!(md, "## {metric}: {} {}{mode}\n", g.0, g.1);
        let header = if spec.method == Method::Sobol {
            "| factor | S1 | ST |\n|---|---:|---:|"
        } else {
            "| factor | μ* | μ | σ |\n|---|---:|---:|---:|"
        };
        let _ = writeln!(md, "{header}");
        let get = |stat: &str, f: &str| {
            members.iter().find(|o| o.statistic == stat && o.parameter == f && o.parameter2.is_none())
        };
        let mut order: Vec<&FactorSpec> = spec.factors.iter().collect();
        let lead = if spec.method == Method::Sobol { second } else { first };
        order.sort_by(|a, b| {
            let v = |f: &FactorSpec| get(lead, &f.name).map_or(f64::NEG_INFINITY, |o| o.value);
            v(b).total_cmp(&v(a))
        });
        for f in &order {
            let cell = |stat| {
                get(stat, &f.name).map_or("–".to_string(), |o| {
                    if o.conf.is_nan() { format!("{:.4}", o.value) } else { format!("{:.4} ± {:.4}", o.value, o.conf) }
                })
            };
            if spec.method == Method::Sobol {
                let _ = writeln!(md, "| {} | {} | {} |", f.name, cell(first), cell(second));
            } else {
                let _ = writeln!(md, "| {} | {} | {} | {} |", f.name, cell(first), cell("mu"), cell(second));
            }
        }
        let s2: Vec<String> = members
            .iter()
            .filter(|o| o.statistic == "S2")
            .map(|o| {
                format!("{} × {}: {:.4} ± {:.4}", o.parameter, o.parameter2.as_deref().unwrap_or(""), o.value, o.conf)
            })
            .collect();
        if !s2.is_empty() {
            let _ = writeln!(md, "\nS2: {}", s2.join("; "));
        }
        let samples = members[0].samples;
        let dropped = members[0].dropped;
        let unit = if spec.method == Method::Sobol { "base samples" } else { "trajectories" };
        let _ = writeln!(
            md,
            "\n{samples} {unit}{}; ranked by {lead}.\n",
            if dropped > 0 { format!(" ({dropped} dropped)") } else { String::new() }
        );
    }
    if !notes.is_empty() {
        md += "## Notes\n\n";
        for n in notes {
            let _ = writeln!(md, "- {n}");
        }
    }
    let path = out.join("sensitivity.md");
    let tmp = crate::table::partial_path(&path);
    std::fs::write(&tmp, md)
        .and_then(|_| std::fs::rename(&tmp, &path))
        .map_err(|source| TableError::Io { path, source })
}
