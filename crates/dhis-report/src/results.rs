//! The paper studies of one results folder, and the queries figures and claims make of them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dhis_study::io::Frame;
use dhis_study::schema::col;

use crate::ReportError;

/// The study folders `dhis reproduce` writes and the files of each that a report reads.
pub const PAPER_FOLDERS: [(&str, &[&str]); 9] = [
    ("fig05", &["runs.parquet", "timeseries.parquet"]),
    ("fig06", &["runs.parquet"]),
    ("fig07", &["runs.parquet"]),
    ("fig08", &["runs.parquet"]),
    ("fig09", &["runs.parquet"]),
    ("fig10", &["sensitivity.parquet"]),
    ("fig11", &["runs.parquet"]),
    ("fig12", &["runs.parquet"]),
    ("fig13", &["sensitivity.parquet"]),
];

/// A curve: (parameter value, metric value), ordered by the parameter.
pub type Curve = Vec<(f64, f64)>;

/// The loaded result files of the paper studies.
#[derive(Debug)]
pub struct Results {
    /// The folder they were read from.
    pub dir: PathBuf,
    frames: BTreeMap<(String, String), Frame>,
}

impl Results {
    /// Reads every file of [`PAPER_FOLDERS`] under `dir`; a missing one is an error that says
    /// how to produce it.
    pub fn load(dir: &Path) -> Result<Self, ReportError> {
        let mut frames = BTreeMap::new();
        for (study, files) in PAPER_FOLDERS {
            for file in files {
                let path = dir.join(study).join(file);
                if !path.is_file() {
                    return Err(ReportError::MissingStudy { path, dir: dir.to_path_buf() });
                }
                if *file == "runs.parquet" {
                    dhis_study::analysis::check_complete(&path)?;
                }
                frames.insert((study.to_string(), file.to_string()), Frame::read(&path, None)?);
            }
        }
        Ok(Self { dir: dir.to_path_buf(), frames })
    }

    fn frame(&self, study: &str, file: &str) -> &Frame {
        self.frames
            .get(&(study.to_string(), file.to_string()))
            .unwrap_or_else(|| panic!("{study}/{file} is not a paper file"))
    }

    /// `metric` against the swept parameter `axis` of a one-at-a-time study, for one suspension
    /// (and ride mode), over the runs that did not fail.
    pub fn curve(
        &self,
        study: &str,
        axis: &str,
        suspension: &str,
        mode: Option<&str>,
        metric: &str,
    ) -> Result<Curve, ReportError> {
        let f = self.frame(study, "runs.parquet");
        let (axes, susp, modes, status) =
            (f.text(col::AXIS)?, f.text(col::SUSPENSION)?, f.text(col::MODE)?, f.text(col::STATUS)?);
        let (x, y) = (f.float(axis)?, f.float(metric)?);
        let mut out: Curve = (0..f.len())
            .filter(|&i| {
                axes[i].as_deref() == Some(axis)
                    && susp[i].as_deref() == Some(suspension)
                    && modes[i].as_deref() == mode
                    && status[i].as_deref() != Some("failed")
            })
            .filter_map(|i| Some((x[i]?, y[i]?)))
            .collect();
        if out.is_empty() {
            let what =
                format!("{metric} over {axis}, {suspension}{}", mode.map(|m| format!(", {m}")).unwrap_or_default());
            return Err(ReportError::NoData { path: f.path.clone(), what });
        }
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(out)
    }

    /// `metric` of the single baseline run of a suspension in `study` (Figure 5's study).
    pub fn baseline(&self, study: &str, suspension: &str, metric: &str) -> Result<f64, ReportError> {
        let f = self.frame(study, "runs.parquet");
        let (susp, status, y) = (f.text(col::SUSPENSION)?, f.text(col::STATUS)?, f.float(metric)?);
        (0..f.len())
            .find(|&i| susp[i].as_deref() == Some(suspension) && status[i].as_deref() != Some("failed"))
            .and_then(|i| y[i])
            .ok_or_else(|| ReportError::NoData { path: f.path.clone(), what: format!("{metric} of {suspension}") })
    }

    /// A time series column of Figure 5's study for one suspension: (t_s, value).
    pub fn timeseries(&self, suspension: &str, column: &str) -> Result<Curve, ReportError> {
        let f = self.frame("fig05", "timeseries.parquet");
        let (susp, t, y) = (f.text(col::SUSPENSION)?, f.float(col::T)?, f.float(column)?);
        let out: Curve = (0..f.len())
            .filter(|&i| susp[i].as_deref() == Some(suspension))
            .filter_map(|i| Some((t[i]?, y[i]?)))
            .collect();
        if out.is_empty() {
            return Err(ReportError::NoData { path: f.path.clone(), what: format!("{column} of {suspension}") });
        }
        Ok(out)
    }

    /// g(x) of `metric` over `parameter` from a study's `sensitivity.parquet`.
    pub fn g(
        &self,
        study: &str,
        suspension: &str,
        mode: Option<&str>,
        metric: &str,
        parameter: &str,
    ) -> Result<f64, ReportError> {
        let f = self.frame(study, "sensitivity.parquet");
        let (susp, modes, metrics, params, stat, g) = (
            f.text(col::SUSPENSION)?,
            f.text(col::MODE)?,
            f.text(col::METRIC)?,
            f.text(col::PARAMETER)?,
            f.text(col::STATISTIC)?,
            f.float(col::VALUE)?,
        );
        (0..f.len())
            .find(|&i| {
                stat[i].as_deref() == Some("g")
                    && susp[i].as_deref() == Some(suspension)
                    && modes[i].as_deref() == mode
                    && metrics[i].as_deref() == Some(metric)
                    && params[i].as_deref() == Some(parameter)
            })
            .and_then(|i| g[i])
            .ok_or_else(|| ReportError::NoData {
                path: f.path.clone(),
                what: format!(
                    "g({metric}) over {parameter}, {suspension}{}",
                    mode.map(|m| format!(", {m}")).unwrap_or_default()
                ),
            })
    }
}
