//! Sobol and Morris indices of a sampled study, computed by reading `runs.parquet` back, so
//! they come out the same after a run, after `dhis merge` and from `dhis analyze`. Estimators
//! are dhis-gsa's (SALib's point estimates); this module only groups rows, applies the
//! failed-run policy and writes `sensitivity.parquet` and `sensitivity.md`.

use std::fmt::Write as _;
use std::path::Path;

use dhis_gsa::{
    BootstrapSettings, FailurePolicy, GsaError, Matrix, morris_analyze, morris_retain, rows_per_base, sobol_analyze,
    sobol_retain,
};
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
struct Rows {
    group: Group,
    status: Vec<Status>,
    x: Vec<f64>,
    metrics: Vec<(&'static str, Vec<Option<f64>>)>,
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
    let method = if spec.method == Method::Sobol { "sobol" } else { "morris" };
    let block = match spec.method {
        Method::Sobol => rows_per_base(d, spec.second_order),
        Method::Morris => d + 1,
    };
    let mut rows: Vec<SensitivityRow> = Vec::new();
    let mut summary = GsaSummary::default();
    let mut notes: Vec<String> = Vec::new();
    for data in &groups {
        let group = &data.group;
        // The design matrix is the same for every metric of a group.
        let x = match spec.method {
            Method::Morris => Some(Matrix::from_row_major(data.status.len(), d, data.x.clone()).map_err(|e| {
                AnalysisError::Estimate {
                    study: spec.study.clone(),
                    what: format!("factor columns of {} {}", group.0, group.1),
                    source: Box::new(e),
                    hint: "",
                }
            })?),
            Method::Sobol => None,
        };
        for (metric, values) in &data.metrics {
            let metric = *metric;
            if values.iter().all(Option::is_none) {
                continue;
            }
            let failed: Vec<bool> =
                data.status.iter().zip(values).map(|(s, v)| *s == Status::Failed || v.is_none()).collect();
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
                parameter: spec.factors[parameter].name.clone(),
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
            let result = match spec.method {
                Method::Sobol => {
                    let kept = sobol_retain(&y, &failed, d, spec.second_order, policy).map_err(fail)?;
                    sobol_analyze(&kept.y, d, spec.second_order, &boot).map(|ix| {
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
                            o.parameter2 = Some(spec.factors[p.k].name.clone());
                            rows.push(o);
                        }
                        kept.dropped.len()
                    })
                }
                Method::Morris => {
                    let Some(x) = x.as_ref() else { continue };
                    let kept = morris_retain(x, &y, &failed, policy).map_err(fail)?;
                    morris_analyze(&kept.x, &kept.y, spec.levels, &boot).map(|ix| {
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

fn markdown(spec: &GsaSpec, rows: &[SensitivityRow], notes: &[String]) -> String {
    let s = &spec.settings;
    let mut md = format!(
        "# {} sensitivity of {}\n\n",
        if spec.method == Method::Sobol { "Sobol" } else { "Morris" },
        spec.study
    );
    let symbol = |name: &str| registry::find(name).map_or(name.to_string(), |p| md_symbol(p.symbol()));
    let ranges: Vec<String> = spec
        .factors
        .iter()
        .map(|f| {
            let unit = registry::find(&f.name).map_or("", |p| schema::display_unit(p.unit()));
            let unit = if unit == "–" { String::new() } else { format!(" {unit}") };
            format!("{} ∈ [{}, {}]{unit} (`{}`)", symbol(&f.name), show(f.from), show(f.to), f.name)
        })
        .collect();
    let _ = writeln!(md, "Factors, uniform over their ranges: {}.\n", ranges.join(", "));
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
            "| factor | S1 | ST |\n|---|---:|---:|".to_string()
        } else {
            format!("| factor | μ* ({munit}) | μ ({munit}) | σ ({munit}) |\n|---|---:|---:|---:|")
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
            let sobol = spec.method == Method::Sobol;
            let cell = |stat| {
                get(stat, &f.name).map_or("–".to_string(), |o| {
                    let v = |x: f64| if sobol { format!("{x:.3}") } else { sig(x, 4) };
                    match o.conf {
                        Some(c) => format!("{} ± {}", v(o.value), v(c)),
                        None => v(o.value),
                    }
                })
            };
            if sobol {
                let _ = writeln!(md, "| {} | {} | {} |", symbol(&f.name), cell(first), cell(second));
            } else {
                let _ = writeln!(md, "| {} | {} | {} | {} |", symbol(&f.name), cell(first), cell("mu"), cell(second));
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
