//! Running a study: design points in fixed-size chunks, each chunk's runs fanned out over
//! rayon, each finished chunk written as its own Parquet part file (atomically), and the parts
//! assembled in order into `runs.parquet` once all exist.
//!
//! Chunks have a fixed size and rows are ordered by run index, so the output is the same byte
//! for byte whatever the thread count. Only one chunk of rows is in memory at a time. A run
//! that is stopped (Ctrl-C, `kill -9`) leaves its finished parts behind; `resume` computes only
//! the missing ones, and `shard` computes a deterministic 1/N of them for `merge` to join.

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use dhis_model::{HandlingMetrics, Model, RunStatus, Sample, Suspension, run_handling};
use dhis_ride::{Mode, Ride, RideGrid, RideSigma};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::progress::Progress;
use crate::sensitivity;
use crate::study::{Analysis, PointRole, Study};
use crate::table::{Table, TableError, partial_path, write_parquet, writer_properties};
use crate::{DHIS_VERSION, MODEL_SPEC_SECTIONS, timeseries_table};

/// Design points per chunk. Fixed, so chunk boundaries and row groups never depend on threads.
pub const CHUNK_POINTS: usize = 256;

/// Why a study run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Writing or reading results failed.
    #[error(transparent)]
    Table(#[from] TableError),
    /// The output folder holds parts of another study.
    #[error("{0}")]
    Mismatch(String),
    /// Sobol or Morris indices could not be computed (failed runs under `failed = "fail"`, a
    /// damaged runs.parquet).
    #[error("{0}")]
    Analysis(String),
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

/// The study and layout a parts folder belongs to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The study as JSON.
    pub study: serde_json::Value,
    /// Design points.
    pub points: usize,
    /// Design points per chunk.
    pub chunk_points: usize,
    /// Chunks in all.
    pub chunks: usize,
    /// The study file, so `merge` can rebuild the study from the parts alone.
    pub source: crate::study::StudySource,
}

/// The handling time series of one (run, suspension).
pub type Series = (u64, Suspension, Vec<Sample>);

/// A metric column: (name, unit, description, accessor).
pub type MetricColumn<T> = (&'static str, &'static str, &'static str, fn(&T) -> f64);

/// One row of `runs.parquet`.
struct Row {
    run: u64,
    suspension: Suspension,
    analysis: Analysis,
    mode: Option<Mode>,
    axis: Option<&'static str>,
    role: PointRole,
    values: Vec<f64>,
    handling: Option<HandlingMetrics>,
    ride: Option<RideSigma>,
    rhs_evals: Option<u64>,
    status: &'static str,
    message: String,
}

/// Parameter columns of `runs.parquet`: the varied ones, then the front areas they set.
pub fn value_columns(study: &Study) -> Vec<&'static str> {
    let mut cols = study.design.varied();
    if cols.iter().any(|c| *c == "hydraulics.delta_a_f_cm2" || *c == "hydraulics.lambda_a_f") {
        for derived in ["hydraulics.a_ft_cm2", "hydraulics.a_fb_cm2"] {
            if !cols.contains(&derived) {
                cols.push(derived);
            }
        }
    }
    cols
}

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
        study: serde_json::to_value(study).expect("a study serialises"),
        points,
        chunk_points: CHUNK_POINTS,
        chunks: points.div_ceil(CHUNK_POINTS),
        source: study.source.clone(),
    }
}

/// Runs `study` as `opts` say; returns the row counts once every chunk is done.
pub fn run_study(study: &Study, opts: &RunOptions<'_>, progress: &dyn Progress) -> Result<Summary, RunError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| TableError::Io { path, source }
    };
    let parts = parts_dir(&opts.out);
    let m = manifest(study);
    let manifest_path = parts.join("manifest.json");
    // Compared as text: the JSON is written deterministically, and text equality cannot be
    // fooled by float or null round trips.
    let text = serde_json::to_string_pretty(&m).expect("a manifest serialises");
    if parts.exists() {
        let existing = fs::read_to_string(&manifest_path).ok();
        let reuse = (opts.resume || opts.shard.is_some()) && existing.as_deref() == Some(text.as_str());
        if opts.resume && existing.is_some() && !reuse {
            return Err(RunError::Mismatch(format!(
                "{} holds parts of a different study or version; remove it or run without --resume",
                parts.display()
            )));
        }
        if !reuse {
            fs::remove_dir_all(&parts).map_err(io(&parts))?;
        }
    }
    fs::create_dir_all(&parts).map_err(io(&parts))?;
    fs::write(&manifest_path, &text).map_err(io(&manifest_path))?;

    let mine: Vec<usize> = (0..m.chunks).filter(|c| opts.shard.is_none_or(|(k, n)| c % n == k - 1)).collect();
    let todo: Vec<usize> = mine.iter().copied().filter(|&c| !chunk_path(&opts.out, "runs", c).exists()).collect();
    let chunk_len = |c: usize| ((c + 1) * CHUNK_POINTS).min(m.points) - c * CHUNK_POINTS;
    progress.start(todo.iter().map(|&c| chunk_len(c) as u64).sum());
    let grid = RideGrid::new(&study.ride, study.params.speed_m_s()).ok();
    // Derived once: every point and every chunk table use the same parameter columns.
    let columns = value_columns(study);
    let mut computed = 0;
    for &c in &todo {
        if opts.stop.load(Ordering::Relaxed) || opts.stop_after_chunks.is_some_and(|k| computed >= k) {
            progress.finish();
            return Err(RunError::Interrupted { done: mine.len() - todo.len() + computed, total: mine.len() });
        }
        let range = c * CHUNK_POINTS..((c + 1) * CHUNK_POINTS).min(m.points);
        let n_points = range.len() as u64;
        let results: Vec<(Vec<Row>, Vec<Series>)> =
            range.into_par_iter().map(|i| run_point(study, &columns, i, grid.as_ref())).collect();
        let (rows, series): (Vec<Vec<Row>>, Vec<Vec<_>>) = results.into_iter().unzip();
        let rows: Vec<Row> = rows.into_iter().flatten().collect();
        let meta = [("dhis.version", DHIS_VERSION.to_string()), ("dhis.chunk", c.to_string())];
        if study.timeseries {
            let series: Vec<_> = series.into_iter().flatten().collect();
            write_parquet(&chunk_path(&opts.out, "timeseries", c), &timeseries_table(&series).into_batch()?, &meta)?;
        }
        // The runs part is written last: its presence marks the chunk complete.
        write_parquet(&chunk_path(&opts.out, "runs", c), &runs_table(&columns, &rows).into_batch()?, &meta)?;
        computed += 1;
        progress.advance(n_points);
    }
    progress.finish();
    let mut summary = Summary { computed_chunks: computed, chunks: mine.len(), ..Summary::default() };
    if opts.shard.is_none() {
        summary = Summary { computed_chunks: computed, ..assemble(study, std::slice::from_ref(&opts.out), &opts.out)? };
        fs::remove_dir_all(&parts).map_err(io(&parts))?;
    } else {
        for c in &mine {
            count_statuses(&chunk_path(&opts.out, "runs", *c), &mut summary)?;
        }
    }
    Ok(summary)
}

fn count_statuses(path: &Path, summary: &mut Summary) -> Result<(), TableError> {
    let pq = |source| TableError::Parquet { path: path.to_path_buf(), source };
    let file = File::open(path).map_err(|source| TableError::Io { path: path.to_path_buf(), source })?;
    for batch in ParquetRecordBatchReaderBuilder::try_new(file).map_err(pq)?.build().map_err(pq)? {
        let batch = batch.map_err(|e| pq(e.into()))?;
        let status = batch
            .column_by_name("status")
            .and_then(|c| c.as_any().downcast_ref::<arrow::array::StringArray>().cloned())
            .expect("runs parts have a status column");
        for s in status.iter().flatten() {
            match s {
                "ok" => summary.ok += 1,
                "warning" => summary.warning += 1,
                _ => summary.failed += 1,
            }
        }
    }
    Ok(())
}

/// What `dhis analyze` recomputed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Analyzed {
    /// g(x) of a one-at-a-time study.
    Oat,
    /// Sobol or Morris indices.
    Gsa(crate::gsa::GsaSummary),
}

/// Recomputes `sensitivity.parquet` and `sensitivity.md` in `dir` from its `runs.parquet`
/// alone (after a merge, or with other estimation settings), without running the model.
pub fn analyze(dir: &Path) -> Result<Analyzed, RunError> {
    let runs = dir.join("runs.parquet");
    let meta = crate::table::read_metadata(&runs)?;
    let bad = |what: &str| RunError::Analysis(format!("{}: {what}", runs.display()));
    if let Some(text) = meta.get("dhis.gsa") {
        let spec: crate::gsa::GsaSpec =
            serde_json::from_str(text).map_err(|e| bad(&format!("dhis.gsa metadata: {e}")))?;
        return Ok(Analyzed::Gsa(crate::gsa::write(&spec, &runs, dir)?));
    }
    let study: serde_json::Value = meta
        .get("dhis.study")
        .ok_or_else(|| bad("no dhis.study metadata; not written by dhis run"))
        .and_then(|t| serde_json::from_str(t).map_err(|e| bad(&format!("dhis.study metadata: {e}"))))?;
    match sensitivity::OatSpec::from_json(&study) {
        Some(spec) => {
            sensitivity::write(&spec, &runs, dir)?;
            Ok(Analyzed::Oat)
        }
        None => Err(bad(
            "its design (baseline, grid, points or lhs) has no sensitivity analysis; oat, sobol and morris designs do",
        )),
    }
}

/// Reads the manifest of the parts under `dir`.
pub fn read_manifest(dir: &Path) -> Result<Manifest, RunError> {
    let path = parts_dir(dir).join("manifest.json");
    let text = fs::read_to_string(&path).map_err(|source| TableError::Io { path: path.clone(), source })?;
    serde_json::from_str(&text).map_err(|e| RunError::Mismatch(format!("{}: {e}", path.display())))
}

/// Joins the parts found under `dirs` (one run, or the shards of one) into `out`: runs.parquet
/// (one row group per chunk, in chunk order), timeseries.parquet when the study keeps them,
/// and the sensitivity summaries. Fails if any chunk is missing.
pub fn assemble(study: &Study, dirs: &[PathBuf], out: &Path) -> Result<Summary, RunError> {
    let m = manifest(study);
    let find = |kind: &str, c: usize| dirs.iter().map(|d| chunk_path(d, kind, c)).find(|p| p.exists());
    let missing: Vec<usize> = (0..m.chunks).filter(|&c| find("runs", c).is_none()).collect();
    if !missing.is_empty() {
        return Err(RunError::Mismatch(format!(
            "{} of {} chunks are missing (first: {}); run the remaining shards or rerun with --resume",
            missing.len(),
            m.chunks,
            missing[0]
        )));
    }
    let study_json = serde_json::to_string(study).expect("a study serialises");
    let gsa_spec = crate::gsa::GsaSpec::of(study);
    let mut metadata = vec![
        ("dhis.version", DHIS_VERSION.to_string()),
        ("dhis.model_spec_sections", MODEL_SPEC_SECTIONS.to_string()),
        ("dhis.study", study_json),
        (
            "dhis.layout",
            "one row per design point, suspension, analysis and ride mode; see docs/results-schema.md".into(),
        ),
    ];
    if let Some(spec) = &gsa_spec {
        metadata.push(("dhis.gsa", serde_json::to_string(spec).expect("a spec serialises")));
    }
    let runs: Vec<PathBuf> = (0..m.chunks).map(|c| find("runs", c).expect("checked above")).collect();
    concat_parquet(&runs, &out.join("runs.parquet"), &metadata)?;
    if study.timeseries {
        let ts: Vec<PathBuf> = (0..m.chunks).filter_map(|c| find("timeseries", c)).collect();
        concat_parquet(&ts, &out.join("timeseries.parquet"), &metadata)?;
    }
    let mut summary = Summary { chunks: m.chunks, ..Summary::default() };
    count_statuses(&out.join("runs.parquet"), &mut summary)?;
    if let Some(spec) = sensitivity::OatSpec::of(study) {
        sensitivity::write(&spec, &out.join("runs.parquet"), out)?;
    }
    if let Some(spec) = &gsa_spec {
        crate::gsa::write(spec, &out.join("runs.parquet"), out)?;
    }
    Ok(summary)
}

/// Copies the batches of `parts`, in order, into one Parquet file at `path`, one row group per
/// part, written beside the final path and renamed into place.
fn concat_parquet(parts: &[PathBuf], path: &Path, metadata: &[(&str, String)]) -> Result<(), TableError> {
    let pq = |p: &Path| {
        let p = p.to_path_buf();
        move |source| TableError::Parquet { path: p, source }
    };
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| TableError::Io { path: p, source }
    };
    let tmp = partial_path(path);
    let props = writer_properties(metadata);
    let mut writer: Option<ArrowWriter<File>> = None;
    for part in parts {
        let reader = ParquetRecordBatchReaderBuilder::try_new(File::open(part).map_err(io(part))?).map_err(pq(part))?;
        let schema = reader.schema().clone();
        if writer.is_none() {
            let file = File::create(&tmp).map_err(io(&tmp))?;
            writer = Some(ArrowWriter::try_new(file, schema, Some(props.clone())).map_err(pq(path))?);
        }
        let w = writer.as_mut().expect("created above");
        for batch in reader.build().map_err(pq(part))? {
            w.write(&batch.map_err(|e| pq(part)(e.into()))?).map_err(pq(path))?;
        }
        w.flush().map_err(pq(path))?;
    }
    if let Some(w) = writer {
        w.close().map_err(pq(path))?;
        fs::rename(&tmp, path).map_err(io(path))?;
    }
    Ok(())
}

/// Every row of design point `i`, plus its handling time series when the study keeps them.
fn run_point(study: &Study, columns: &[&'static str], i: usize, grid: Option<&RideGrid>) -> (Vec<Row>, Vec<Series>) {
    let (axis, assignments) = study.design.point(i);
    let role = study.design.role(i);
    let mut params = study.params.clone();
    for (name, value) in &assignments {
        params.set(name, *value).expect("design values were validated");
    }
    // Assigned parameters are recorded as designed, not read back: ΔA_f and λ_Af are derived
    // from the two areas, and the round trip would perturb them in the last bit (enough for a
    // Morris step to seem to move two factors).
    let values: Vec<f64> = columns
        .iter()
        .map(|c| {
            assignments.iter().find(|(n, _)| n == c).map_or_else(|| params.get(c).expect("registry names"), |a| a.1)
        })
        .collect();
    let run = i as u64;
    let mut rows = Vec::new();
    let mut series = Vec::new();
    let row = |suspension, analysis, mode| Row {
        run,
        suspension,
        analysis,
        mode,
        axis,
        role: role.clone(),
        values: values.clone(),
        handling: None,
        ride: None,
        rhs_evals: None,
        status: "ok",
        message: String::new(),
    };
    for &s in &study.suspensions {
        let model = Model::new(&params, s);
        for &analysis in &study.analyses {
            match (analysis, &model) {
                (_, Err(e)) => {
                    let modes: Vec<Option<Mode>> = if analysis == Analysis::Ride {
                        study.modes.iter().copied().map(Some).collect()
                    } else {
                        vec![None]
                    };
                    for mode in modes {
                        rows.push(Row { status: "failed", message: e.to_string(), ..row(s, analysis, mode) });
                    }
                }
                (Analysis::Handling, Ok(model)) => {
                    let mut samples = Vec::new();
                    let r = run_handling(model, &study.manoeuvre, study.integrator, None, |x| {
                        if study.timeseries {
                            samples.push(*x);
                        }
                    });
                    let mut out =
                        Row { handling: r.metrics, rhs_evals: Some(r.stats.rhs_evals), ..row(s, analysis, None) };
                    (out.status, out.message) = match &r.status {
                        RunStatus::Ok => ("ok", String::new()),
                        RunStatus::Warning(m) => ("warning", m.clone()),
                        RunStatus::Failed(m) => ("failed", m.clone()),
                    };
                    if study.forbid_wheel_lift && r.metrics.is_some_and(|m| m.wheel_lift) {
                        out.status = "failed";
                        out.message = format!("wheel lift, which the study forbids ({})", out.message);
                    }
                    rows.push(out);
                    if study.timeseries {
                        series.push((run, s, samples));
                    }
                }
                (Analysis::Ride, Ok(model)) => {
                    let own_grid;
                    let grid = match grid.filter(|g| g.speed_m_s == params.speed_m_s()) {
                        Some(g) => Ok(g),
                        None => {
                            own_grid = RideGrid::new(&study.ride, params.speed_m_s());
                            own_grid.as_ref().map_err(|e| e.to_string())
                        }
                    };
                    match grid
                        .and_then(|g| Ride::new(model).map(|r| r.sigma(g, &study.modes)).map_err(|e| e.to_string()))
                    {
                        Ok(sigmas) => rows.extend(
                            sigmas.into_iter().map(|sg| Row { ride: Some(sg), ..row(s, analysis, Some(sg.mode)) }),
                        ),
                        Err(msg) => rows.extend(study.modes.iter().map(|&m| Row {
                            status: "failed",
                            message: msg.clone(),
                            ..row(s, analysis, Some(m))
                        })),
                    }
                }
            }
        }
    }
    (rows, series)
}

/// Handling metric columns: (name, unit, description, accessor).
pub const HANDLING_METRICS: [MetricColumn<HandlingMetrics>; 8] = [
    ("roll_amplitude_deg", "deg", "roll amplitude (max - min)/2", |m| m.roll_amplitude_deg),
    ("roll_peak_deg", "deg", "peak |roll|", |m| m.roll_peak_deg),
    ("ftz1_amplitude_n", "N", "left-front tyre force amplitude (max - min)/2", |m| m.ftz1_amplitude_n),
    ("ftz1_peak_deviation_n", "N", "peak |F_tz1 - F_z0|", |m| m.ftz1_peak_deviation_n),
    ("lateral_acc_peak_m_s2", "m/s^2", "peak |a_y| at the sprung CG", |m| m.lateral_acc_peak_m_s2),
    ("yaw_rate_peak_deg_s", "deg/s", "peak |yaw rate|", |m| m.yaw_rate_peak_deg_s),
    ("ltr_peak", "1", "peak |load transfer ratio|", |m| m.ltr_peak),
    ("min_chamber_pressure_mpa", "MPa", "lowest chamber pressure (null for S-I)", |m| {
        m.min_chamber_pressure_mpa.unwrap_or(f64::NAN)
    }),
];

/// Ride metric columns.
pub const RIDE_METRICS: [MetricColumn<RideSigma>; 6] = [
    ("sigma_x_m_s2", "m/s^2", "Wd-weighted rms a_x", |r| r.x_m_s2),
    ("sigma_y_m_s2", "m/s^2", "Wd-weighted rms a_y", |r| r.y_m_s2),
    ("sigma_z_m_s2", "m/s^2", "Wk-weighted rms a_z", |r| r.z_m_s2),
    ("sigma_roll_rad_s2", "rad/s^2", "We-weighted rms roll acceleration", |r| r.roll_rad_s2),
    ("sigma_pitch_rad_s2", "rad/s^2", "We-weighted rms pitch acceleration", |r| r.pitch_rad_s2),
    ("sigma_aw_m_s2", "m/s^2", "total sqrt(sum k^2 sigma^2) over x, y, z", |r| r.total_m_s2),
];

fn runs_table(columns: &[&'static str], rows: &[Row]) -> Table {
    let mut t = Table::new();
    t.u64("run", "design-point index", rows.iter().map(|r| r.run))
        .str("suspension", "S-I, S-II or S-III", rows.iter().map(|r| r.suspension.label()))
        .str("analysis", "handling or ride", rows.iter().map(|r| r.analysis.name()))
        .opt_str("mode", "ride excitation mode (null for handling)", rows.iter().map(|r| r.mode.map(Mode::name)))
        .opt_str("axis", "the parameter this one-at-a-time point sweeps", rows.iter().map(|r| r.axis))
        .opt_u64(
            "base",
            "Sobol designs: base sample of this row (null otherwise)",
            rows.iter().map(|r| match r.role {
                PointRole::Sobol { base, .. } => Some(base),
                _ => None,
            }),
        )
        .opt_str(
            "role",
            "Sobol designs: A, B, AB_j or BA_j, j the 1-based factor (null otherwise)",
            rows.iter().map(|r| match &r.role {
                PointRole::Sobol { role, .. } => Some(role.as_str()),
                _ => None,
            }),
        )
        .opt_u64(
            "trajectory",
            "Morris designs: trajectory of this row (null otherwise)",
            rows.iter().map(|r| match r.role {
                PointRole::Morris { trajectory, .. } => Some(trajectory),
                _ => None,
            }),
        )
        .opt_u64(
            "step",
            "Morris designs: step within the trajectory, 0 = its start (null otherwise)",
            rows.iter().map(|r| match r.role {
                PointRole::Morris { step, .. } => Some(step),
                _ => None,
            }),
        );
    for (k, name) in columns.iter().enumerate() {
        let spec = dhis_model::params::find_param(name).expect("registry names");
        t.f64(name, spec.unit, spec.description, rows.iter().map(|r| r.values[k]));
    }
    for (name, unit, desc, get) in HANDLING_METRICS {
        t.f64(name, unit, desc, rows.iter().map(|r| r.handling.as_ref().map_or(f64::NAN, get)));
    }
    t.opt_bool(
        "wheel_lift",
        "a wheel left the ground (null for ride)",
        rows.iter().map(|r| r.handling.map(|m| m.wheel_lift)),
    );
    for (name, unit, desc, get) in RIDE_METRICS {
        t.f64(name, unit, desc, rows.iter().map(|r| r.ride.as_ref().map_or(f64::NAN, get)));
    }
    t.f64(
        "rhs_evals",
        "1",
        "right-hand-side evaluations of the handling run",
        rows.iter().map(|r| r.rhs_evals.map_or(f64::NAN, |n| n as f64)),
    )
    .str("status", "ok, warning or failed", rows.iter().map(|r| r.status))
    .str("message", "why a run warned or failed (empty when ok)", rows.iter().map(|r| r.message.as_str()));
    t
}
