//! One-at-a-time sensitivity g(x) = |x_max − x_min| (the paper's Figures 10 and 13), computed
//! by streaming `runs.parquet` so it works the same after a merge as after a run.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::path::Path;

use arrow::array::{Array, Float64Array, StringArray};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::runner::{HANDLING_METRICS, RIDE_METRICS, RunError};
use crate::study::{Design, Study};
use crate::table::{Table, TableError, write_parquet};
use crate::{DHIS_VERSION, MODEL_SPEC_SECTIONS};

/// (suspension, analysis, mode, metric, parameter).
type Key = (String, String, String, &'static str, String);

/// Keys grouped by (analysis, mode, metric, suspension), each with its g.
type Groups<'a> = BTreeMap<(&'a str, &'a str, &'a str, &'a str), Vec<(&'a Key, f64)>>;

/// Range of one metric over one swept axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Smallest value over the sweep.
    pub min: f64,
    /// Largest value over the sweep.
    pub max: f64,
    /// Runs (ok or warning) it was taken over.
    pub points: u64,
}

impl Spread {
    /// g(x) = |x_max − x_min|.
    pub fn g(&self) -> f64 {
        (self.max - self.min).abs()
    }
}

/// g(x) of every metric over every axis of a one-at-a-time `runs.parquet`, skipping failed
/// runs and null metrics.
pub fn spreads(runs: &Path) -> Result<BTreeMap<Key, Spread>, TableError> {
    let pq = |source| TableError::Parquet { path: runs.to_path_buf(), source };
    let file = File::open(runs).map_err(|source| TableError::Io { path: runs.to_path_buf(), source })?;
    let mut out: BTreeMap<Key, Spread> = BTreeMap::new();
    let metrics: Vec<&'static str> =
        HANDLING_METRICS.iter().map(|m| m.0).chain(RIDE_METRICS.iter().map(|m| m.0)).collect();
    for batch in ParquetRecordBatchReaderBuilder::try_new(file).map_err(pq)?.build().map_err(pq)? {
        let batch = batch.map_err(|e| pq(e.into()))?;
        let text =
            |name: &str| batch.column_by_name(name).and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned());
        let (Some(susp), Some(analysis), Some(mode), Some(axis), Some(status)) =
            (text("suspension"), text("analysis"), text("mode"), text("axis"), text("status"))
        else {
            continue;
        };
        for &metric in &metrics {
            let Some(values) =
                batch.column_by_name(metric).and_then(|c| c.as_any().downcast_ref::<Float64Array>().cloned())
            else {
                continue;
            };
            for i in 0..batch.num_rows() {
                if status.value(i) == "failed" || axis.is_null(i) || values.is_null(i) {
                    continue;
                }
                let key = (
                    susp.value(i).to_string(),
                    analysis.value(i).to_string(),
                    if mode.is_null(i) { String::new() } else { mode.value(i).to_string() },
                    metric,
                    axis.value(i).to_string(),
                );
                let v = values.value(i);
                let s = out.entry(key).or_insert(Spread { min: v, max: v, points: 0 });
                s.min = s.min.min(v);
                s.max = s.max.max(v);
                s.points += 1;
            }
        }
    }
    Ok(out)
}

/// What a one-at-a-time summary is titled with and which axes it has, in order.
#[derive(Clone, Debug)]
pub struct OatSpec {
    /// Study name.
    pub name: String,
    /// Study description.
    pub description: String,
    /// Swept parameters, in design order.
    pub axes: Vec<String>,
}

impl OatSpec {
    /// The summary a study's design calls for, if it is one-at-a-time.
    pub fn of(study: &Study) -> Option<Self> {
        let Design::Oat { axes } = &study.design else { return None };
        Some(Self {
            name: study.name.clone(),
            description: study.description.clone(),
            axes: axes.iter().map(|a| a.name.to_string()).collect(),
        })
    }

    /// The same from the `dhis.study` JSON in the metadata of runs.parquet.
    pub fn from_json(study: &serde_json::Value) -> Option<Self> {
        let design = study.get("design")?;
        if design.get("kind")?.as_str()? != "oat" {
            return None;
        }
        let axes =
            design.get("axes")?.as_array()?.iter().filter_map(|a| Some(a.get("name")?.as_str()?.to_string())).collect();
        Some(Self {
            name: study.get("name")?.as_str()?.to_string(),
            description: study.get("description").and_then(|d| d.as_str()).unwrap_or_default().to_string(),
            axes,
        })
    }
}

/// Writes `sensitivity.parquet` and `sensitivity.md` into `out` from a one-at-a-time `runs`.
pub fn write(spec: &OatSpec, runs: &Path, out: &Path) -> Result<(), RunError> {
    let spreads = spreads(runs)?;
    // Rank parameters per (suspension, analysis, mode, metric), largest g first.
    let mut rank: BTreeMap<&Key, u64> = BTreeMap::new();
    // Grouped by (analysis, mode, metric, suspension) so the summary reads section by section.
    let mut groups: Groups<'_> = BTreeMap::new();
    for (k, s) in &spreads {
        groups.entry((k.1.as_str(), k.2.as_str(), k.3, k.0.as_str())).or_default().push((k, s.g()));
    }
    for members in groups.values_mut() {
        members.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.0.4.cmp(&b.0.4)));
        // Equal spreads share a rank (S-I, which no hydraulic parameter touches, ranks all 1).
        for (k, g) in members.iter() {
            rank.insert(k, 1 + members.iter().filter(|(_, other)| other > g).count() as u64);
        }
    }
    let rows: Vec<(&Key, &Spread)> = spreads.iter().collect();
    let mut t = Table::new();
    t.str("suspension", "S-I, S-II or S-III", rows.iter().map(|r| r.0.0.as_str()))
        .str("analysis", "handling or ride", rows.iter().map(|r| r.0.1.as_str()))
        .opt_str(
            "mode",
            "ride mode (null for handling)",
            rows.iter().map(|r| (!r.0.2.is_empty()).then_some(r.0.2.as_str())),
        )
        .str("metric", "metric column of runs.parquet", rows.iter().map(|r| r.0.3))
        .str("parameter", "swept parameter", rows.iter().map(|r| r.0.4.as_str()))
        .f64("g", "unit of the metric", "g(x) = |x_max - x_min| over the sweep", rows.iter().map(|r| r.1.g()))
        .f64("min", "unit of the metric", "smallest value over the sweep", rows.iter().map(|r| r.1.min))
        .f64("max", "unit of the metric", "largest value over the sweep", rows.iter().map(|r| r.1.max))
        .u64("points", "runs the spread is taken over (failed runs excluded)", rows.iter().map(|r| r.1.points))
        .u64(
            "rank",
            "1 = largest g for this suspension, analysis, mode and metric; equal g share a rank",
            rows.iter().map(|r| rank[r.0]),
        );
    let meta = [
        ("dhis.version", DHIS_VERSION.to_string()),
        ("dhis.model_spec_sections", MODEL_SPEC_SECTIONS.to_string()),
        ("dhis.study_name", spec.name.clone()),
    ];
    write_parquet(&out.join("sensitivity.parquet"), &t.into_batch()?, &meta)?;
    let md = markdown(spec, &spreads, &groups);
    let path = out.join("sensitivity.md");
    let tmp = crate::table::partial_path(&path);
    std::fs::write(&tmp, md)
        .and_then(|_| std::fs::rename(&tmp, &path))
        .map_err(|source| TableError::Io { path, source })?;
    Ok(())
}

fn markdown(spec: &OatSpec, spreads: &BTreeMap<Key, Spread>, groups: &Groups<'_>) -> String {
    let params: Vec<&str> = spec.axes.iter().map(String::as_str).collect();
    let mut md = format!("# Sensitivity of {}: g(x) = |x_max − x_min|\n\n{}\n\n", spec.name, spec.description);
    let mut section = (String::new(), String::new());
    for ((analysis, mode, metric, susp), members) in groups {
        if section != (analysis.to_string(), mode.to_string()) {
            section = (analysis.to_string(), mode.to_string());
            let title = if mode.is_empty() { analysis.to_string() } else { format!("{analysis}, {mode}") };
            let _ = writeln!(md, "\n## {title}\n");
            let _ = writeln!(md, "| metric | suspension | {} | ranking |", params.join(" | "));
            let _ = writeln!(md, "|---|---|{}---|", "---:|".repeat(params.len()));
        }
        let cells: Vec<String> = params
            .iter()
            .map(|p| {
                let key = (susp.to_string(), analysis.to_string(), mode.to_string(), *metric, p.to_string());
                spreads.get(&key).map_or("–".into(), |s| format!("{:.4e}", s.g()))
            })
            .collect();
        let mut ranking = String::new();
        for (i, (k, g)) in members.iter().enumerate() {
            if i > 0 {
                ranking.push_str(if *g == members[i - 1].1 { " = " } else { " > " });
            }
            ranking.push_str(&k.4);
        }
        let _ = writeln!(md, "| {metric} | {susp} | {} | {ranking} |", cells.join(" | "));
    }
    md
}
