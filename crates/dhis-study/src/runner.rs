//! Running a study: design points in fixed-size chunks, each chunk's runs fanned out over
//! rayon, each finished chunk written as its own Parquet part file (atomically), and the parts
//! assembled in order into `runs.parquet` once all exist.
//!
//! Chunks have a fixed size and rows are ordered by run index, so the output is the same byte
//! for byte whatever the thread count. The runner holds one chunk of rows at a time; assembly
//! streams the parts. A run that is stopped (Ctrl-C, `kill -9`) leaves its finished parts
//! behind; `resume` computes only the missing ones, and `shard` computes a deterministic 1/N
//! of them for `merge` to join.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use dhis_model::registry::Parameter;
use dhis_model::{Model, RunStatus, Sample, Suspension, run_handling};
use dhis_ride::{Mode, Ride, RideGrid};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::analysis::{self, AnalysisError};
use crate::io::{self, FileError, Frame, ParquetSink};
use crate::progress::Progress;
use crate::records::{RunRow, Status, runs_batch, timeseries_batch};
use crate::schema::{self, col, key};
use crate::study::{Analysis, Study};

/// Design points per chunk. Fixed, so chunk boundaries never depend on threads.
pub const CHUNK_POINTS: usize = 256;

/// Why a study run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Writing or reading results failed.
    #[error(transparent)]
    File(#[from] FileError),
    /// The sensitivity summaries could not be computed.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The output folder holds parts of another study.
    #[error(
        "{}: holds parts of another study ({found}, this one is {expected}); remove the folder or choose another --out",
        .dir.display()
    )]
    OtherStudy {
        /// The parts folder.
        dir: PathBuf,
        /// Hash of the study in the folder.
        found: String,
        /// Hash of the study being run.
        expected: String,
    },
    /// A manifest that cannot be read.
    #[error("{}: unreadable manifest: {source}", .path.display())]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// The parse error.
        source: serde_json::Error,
    },
    /// Chunks missing when assembling.
    #[error(
        "{missing} of {total} chunks are missing (first: {first}); run the remaining shards or rerun with --resume"
    )]
    MissingChunks {
        /// Chunks missing.
        missing: usize,
        /// Chunks in all.
        total: usize,
        /// The first missing chunk.
        first: usize,
    },
    /// Stopped on request (Ctrl-C or the test hook) with `done` of `total` chunks on disk.
    #[error("interrupted after {done} of {total} chunks; rerun with --resume to finish")]
    Interrupted {
        /// Chunks finished.
        done: usize,
        /// Chunks in all.
        total: usize,
    },
}

/// How to run a study.
pub struct RunOptions<'a> {
    /// Output folder.
    pub out: PathBuf,
    /// Keep finished parts and compute only the missing ones.
    pub resume: bool,
    /// `(k, n)`: compute only chunks with index ≡ k−1 (mod n), leave them as parts.
    pub shard: Option<(usize, usize)>,
    /// Set from outside (Ctrl-C) to stop after the chunk in flight.
    pub stop: &'a AtomicBool,
    /// Test hook: stop as if interrupted after this many chunks.
    pub stop_after_chunks: Option<usize>,
}

/// Counts of a finished run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Rows with status ok.
    pub ok: u64,
    /// Rows with status warning.
    pub warning: u64,
    /// Rows with status failed.
    pub failed: u64,
    /// Chunks computed now (not taken from earlier parts).
    pub computed_chunks: usize,
    /// Chunks in the study (or in this shard).
    pub chunks: usize,
}

impl Summary {
    fn count(&mut self, status: Status) {
        match status {
            Status::Ok => self.ok += 1,
            Status::Warning => self.warning += 1,
            Status::Failed => self.failed += 1,
        }
    }
}

/// The study and layout a parts folder belongs to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The study's identity ([`Study::hash`]).
    pub study_hash: String,
    /// The dhis version that wrote the parts.
    pub version: String,
    /// Design points.
    pub points: usize,
    /// Design points per chunk.
    pub chunk_points: usize,
    /// Chunks in all.
    pub chunks: usize,
    /// The study file, so `merge` can rebuild the study from the parts alone.
    pub source: crate::study::StudySource,
}

impl Manifest {
    /// Whether parts under this manifest can be combined with parts of `other`.
    pub fn compatible(&self, other: &Manifest) -> bool {
        self.study_hash == other.study_hash
            && self.version == other.version
            && self.points == other.points
            && self.chunk_points == other.chunk_points
    }
}

/// The handling time series of one (run, suspension).
pub type Series = (u64, Suspension, Vec<Sample>);

fn parts_dir(out: &Path) -> PathBuf {
    out.join("parts")
}

fn chunk_path(out: &Path, kind: &str, chunk: usize) -> PathBuf {
    parts_dir(out).join(format!("{kind}-{chunk:06}.parquet"))
}

/// The manifest of `study` as it would be written.
pub fn manifest(study: &Study) -> Manifest {
    let points = study.design.len();
    Manifest {
        study_hash: study.hash(),
        version: crate::DHIS_VERSION.to_string(),
        points,
        chunk_points: CHUNK_POINTS,
        chunks: points.div_ceil(CHUNK_POINTS),
        source: study.source.clone(),
    }
}

/// Rows runs.parquet of `study` holds when complete.
pub fn expected_rows(study: &Study) -> u64 {
    let per_point: usize = study
        .analyses
        .iter()
        .map(|a| match a {
            Analysis::Handling => 1,
            Analysis::Ride => study.modes.len(),
        })
        .sum::<usize>()
        * study.suspensions.len();
    (study.design.len() as u64).saturating_mul(per_point as u64)
}

/// The metadata of a final file of `study` with `layout`.
pub fn study_metadata(study: &Study, layout: &schema::Layout, rows: Option<u64>) -> Vec<(String, String)> {
    let mut extra = vec![(key::STUDY, study.canonical_json()), (key::STUDY_HASH, study.hash())];
    if let Some(rows) = rows {
        extra.push((key::ROWS, rows.to_string()));
    }
    if let Some(spec) = crate::gsa::GsaSpec::of(study) {
        extra.push((key::GSA, serde_json::to_string(&spec).unwrap_or_default()));
    }
    io::metadata(layout, &extra)
}

fn part_metadata(study: &Study, layout: &schema::Layout, chunk: usize) -> Vec<(String, String)> {
    io::metadata(layout, &[(key::STUDY_HASH, study.hash()), (key::CHUNK, chunk.to_string())])
}

/// Runs `study` as `opts` say; returns the row counts once every chunk is done.
pub fn run_study(study: &Study, opts: &RunOptions<'_>, progress: &dyn Progress) -> Result<Summary, RunError> {
    let io_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| FileError::Io { path, source }
    };
    let parts = parts_dir(&opts.out);
    let m = manifest(study);
    let manifest_path = parts.join("manifest.json");
    let text = serde_json::to_string_pretty(&m).unwrap_or_default();
    if parts.exists() {
        let existing = match fs::read_to_string(&manifest_path) {
            Ok(t) => Some(
                serde_json::from_str::<Manifest>(&t)
                    .map_err(|source| RunError::Manifest { path: manifest_path.clone(), source })?,
            ),
            Err(_) => None,
        };
        let reuse = (opts.resume || opts.shard.is_some()) && existing.as_ref().is_some_and(|e| e.compatible(&m));
        if let Some(e) = existing.as_ref().filter(|e| !e.compatible(&m))
            && opts.resume
        {
            return Err(RunError::OtherStudy {
                dir: parts.clone(),
                found: e.study_hash.clone(),
                expected: m.study_hash,
            });
        }
        if !reuse {
            fs::remove_dir_all(&parts).map_err(io_err(&parts))?;
        }
    }
    fs::create_dir_all(&parts).map_err(io_err(&parts))?;
    io::write_atomic(&manifest_path, text.as_bytes())?;

    let mine: Vec<usize> = (0..m.chunks).filter(|c| opts.shard.is_none_or(|(k, n)| c % n == k - 1)).collect();
    let todo: Vec<usize> = mine.iter().copied().filter(|&c| !chunk_path(&opts.out, "runs", c).exists()).collect();
    let chunk_len = |c: usize| ((c + 1) * CHUNK_POINTS).min(m.points) - c * CHUNK_POINTS;
    progress.start(todo.iter().map(|&c| chunk_len(c) as u64).sum());
    let grid = RideGrid::new(&study.ride, study.params.speed_m_s()).ok();
    let params: Vec<Parameter> = schema::parameter_columns().collect();
    let mut computed = 0;
    for &c in &todo {
        if opts.stop.load(Ordering::Relaxed) || opts.stop_after_chunks.is_some_and(|k| computed >= k) {
            progress.finish();
            return Err(RunError::Interrupted { done: mine.len() - todo.len() + computed, total: mine.len() });
        }
        let range = c * CHUNK_POINTS..((c + 1) * CHUNK_POINTS).min(m.points);
        let n_points = range.len() as u64;
        let results: Vec<(Vec<RunRow>, Vec<Series>)> =
            range.into_par_iter().map(|i| run_point(study, &params, i, grid.as_ref())).collect();
        let (rows, series): (Vec<Vec<RunRow>>, Vec<Vec<Series>>) = results.into_iter().unzip();
        let rows: Vec<RunRow> = rows.into_iter().flatten().collect();
        if study.timeseries {
            let series: Vec<Series> = series.into_iter().flatten().collect();
            let meta = part_metadata(study, schema::timeseries(), c);
            io::write_parquet(
                &chunk_path(&opts.out, "timeseries", c),
                &timeseries_batch(&study.name, &series, &meta)?,
            )?;
        }
        // The runs part is written last: its presence marks the chunk complete.
        let meta = part_metadata(study, schema::runs(), c);
        io::write_parquet(&chunk_path(&opts.out, "runs", c), &runs_batch(&study.name, &rows, &meta)?)?;
        computed += 1;
        progress.advance(n_points);
    }
    progress.finish();
    let mut summary = Summary { computed_chunks: computed, chunks: mine.len(), ..Summary::default() };
    if opts.shard.is_none() {
        summary = Summary { computed_chunks: computed, ..assemble(study, std::slice::from_ref(&opts.out), &opts.out)? };
        fs::remove_dir_all(&parts).map_err(io_err(&parts))?;
    } else {
        for c in &mine {
            count_statuses(&chunk_path(&opts.out, "runs", *c), &mut summary)?;
        }
    }
    Ok(summary)
}

fn count_statuses(path: &Path, summary: &mut Summary) -> Result<(), FileError> {
    let f = Frame::read(path, Some(&[col::STATUS]))?;
    for s in f.text(col::STATUS)? {
        summary.count(s.as_deref().and_then(Status::parse).unwrap_or(Status::Failed));
    }
    Ok(())
}

/// Reads the manifest of the parts under `dir`.
pub fn read_manifest(dir: &Path) -> Result<Manifest, RunError> {
    let path = parts_dir(dir).join("manifest.json");
    let text = fs::read_to_string(&path).map_err(|source| FileError::Io { path: path.clone(), source })?;
    serde_json::from_str(&text).map_err(|source| RunError::Manifest { path, source })
}

/// Joins the parts found under `dirs` (one run, or the shards of one) into `out`: runs.parquet
/// (in chunk order), timeseries.parquet when the study keeps them, and the sensitivity
/// summaries. Fails if any chunk is missing.
pub fn assemble(study: &Study, dirs: &[PathBuf], out: &Path) -> Result<Summary, RunError> {
    let m = manifest(study);
    let find = |kind: &str, c: usize| dirs.iter().map(|d| chunk_path(d, kind, c)).find(|p| p.exists());
    let runs: Vec<Option<PathBuf>> = (0..m.chunks).map(|c| find("runs", c)).collect();
    let missing: Vec<usize> = (0..m.chunks).filter(|&c| runs[c].is_none()).collect();
    if let Some(&first) = missing.first() {
        return Err(RunError::MissingChunks { missing: missing.len(), total: m.chunks, first });
    }
    let runs: Vec<PathBuf> = runs.into_iter().flatten().collect();
    let rows = expected_rows(study);
    concat_parquet(
        &runs,
        &out.join("runs.parquet"),
        schema::runs(),
        study_metadata(study, schema::runs(), Some(rows)),
    )?;
    if study.timeseries {
        let ts: Vec<PathBuf> = (0..m.chunks).filter_map(|c| find("timeseries", c)).collect();
        concat_parquet(
            &ts,
            &out.join("timeseries.parquet"),
            schema::timeseries(),
            study_metadata(study, schema::timeseries(), None),
        )?;
    }
    let mut summary = Summary { chunks: m.chunks, ..Summary::default() };
    count_statuses(&out.join("runs.parquet"), &mut summary)?;
    analysis::write_summaries(study, out)?;
    Ok(summary)
}

/// Copies the batches of `parts`, in order, into one Parquet file at `path` with the final
/// schema metadata; row groups follow [`io::ROW_GROUP_ROWS`], whatever the parts' sizes.
fn concat_parquet(
    parts: &[PathBuf],
    path: &Path,
    layout: &'static schema::Layout,
    metadata: Vec<(String, String)>,
) -> Result<(), FileError> {
    let schema = layout.arrow_schema(&metadata);
    let mut sink = ParquetSink::create(path, schema.clone())?;
    for part in parts {
        let (_, batches) = io::batches(part)?;
        for batch in batches {
            let batch = batch?;
            let batch = arrow::record_batch::RecordBatch::try_new(schema.clone(), batch.columns().to_vec())
                .map_err(|source| FileError::Arrow { layout: layout.name, source })?;
            sink.write(&batch)?;
        }
    }
    sink.finish()
}

/// Every row of design point `i`, plus its handling time series when the study keeps them.
fn run_point(study: &Study, params: &[Parameter], i: usize, grid: Option<&RideGrid>) -> (Vec<RunRow>, Vec<Series>) {
    let (axis, assignments) = study.design.point(i);
    let role = study.design.role(i);
    let setup = study.point_setup(i);
    let fallback = study.setup();
    let used = setup.as_ref().unwrap_or(&fallback);
    // Assigned parameters are recorded as designed, not read back: ΔA_f and λ_Af are derived
    // from the two areas, and the round trip would perturb them in the last bit (enough for a
    // Morris step to seem to move two factors).
    let values: Arc<[Option<f64>]> = params
        .iter()
        .map(|p| assignments.iter().find(|(n, _)| *n == p.name()).map(|a| a.1).or_else(|| p.get(used)))
        .collect();
    let run = i as u64;
    let mut rows = Vec::new();
    let mut series = Vec::new();
    let row = |suspension, analysis, mode| RunRow {
        run,
        suspension,
        analysis,
        mode,
        axis,
        role: role.clone(),
        values: values.clone(),
        manoeuvre_kind: used.manoeuvre.kind(),
        integrator: study.integrator,
        ride_settings: study.ride,
        handling: None,
        ride: None,
        rhs_evals: None,
        status: Status::Ok,
        message: None,
    };
    let failed = |r: RunRow, message: String| RunRow { status: Status::Failed, message: Some(message), ..r };
    let modes_of = |analysis| -> Vec<Option<Mode>> {
        if analysis == Analysis::Ride { study.modes.iter().copied().map(Some).collect() } else { vec![None] }
    };
    for &s in &study.suspensions {
        let model =
            setup.as_ref().map_err(|e| e.to_string()).and_then(|p| Model::new(&p.params, s).map_err(|e| e.to_string()));
        for &analysis in &study.analyses {
            match (analysis, &model) {
                (_, Err(e)) => {
                    for mode in modes_of(analysis) {
                        rows.push(failed(row(s, analysis, mode), e.clone()));
                    }
                }
                (Analysis::Handling, Ok(model)) => {
                    let mut samples = Vec::new();
                    let r = run_handling(model, &used.manoeuvre, study.integrator, None, |x| {
                        if study.timeseries {
                            samples.push(*x);
                        }
                    });
                    let base = RunRow { rhs_evals: Some(r.stats.rhs_evals), ..row(s, analysis, None) };
                    let out = match (&r.status, r.metrics) {
                        (RunStatus::Failed(m), _) => failed(base, m.clone()),
                        (_, None) => failed(base, "the run produced no metrics".to_string()),
                        (_, Some(metrics)) if study.forbid_wheel_lift && metrics.wheel_lift => {
                            failed(base, format!("wheel lift, which the study forbids ({})", r.status.message()))
                        }
                        (status, Some(metrics)) => RunRow {
                            handling: Some(metrics),
                            status: if matches!(status, RunStatus::Warning(_)) { Status::Warning } else { Status::Ok },
                            message: (!status.message().is_empty()).then(|| status.message().to_string()),
                            ..base
                        },
                    };
                    rows.push(out);
                    if study.timeseries {
                        series.push((run, s, samples));
                    }
                }
                (Analysis::Ride, Ok(model)) => {
                    let own_grid;
                    let grid = match grid.filter(|g| g.speed_m_s == used.params.speed_m_s()) {
                        Some(g) => Ok(g),
                        None => {
                            own_grid = RideGrid::new(&study.ride, used.params.speed_m_s());
                            own_grid.as_ref().map_err(|e| e.to_string())
                        }
                    };
                    match grid
                        .and_then(|g| Ride::new(model).map(|r| r.sigma(g, &study.modes)).map_err(|e| e.to_string()))
                    {
                        Ok(sigmas) => rows.extend(
                            sigmas.into_iter().map(|sg| RunRow { ride: Some(sg), ..row(s, analysis, Some(sg.mode)) }),
                        ),
                        Err(msg) => {
                            rows.extend(study.modes.iter().map(|&m| failed(row(s, analysis, Some(m)), msg.clone())))
                        }
                    }
                }
            }
        }
    }
    (rows, series)
}
