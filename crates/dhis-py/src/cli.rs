//! `simulate` and `ride`: what `dhis simulate` and `dhis ride` compute, validated as the CLI
//! validates them (`crates/dhis-cli/src/args.rs`), with the CLI's messages after the Python
//! argument in place of the option (`set NAME=VALUE: …` for `--set NAME=VALUE: …`).

use std::path::PathBuf;

use dhis_model::registry::{self, Setup};
use dhis_model::{
    HandlingRun, Integrator, Manoeuvre, ManoeuvreRun, Model, Sample, StandardMetrics, Steer, SteerTable, Suspension,
    run_manoeuvre,
};
use dhis_ride::{AxisFactors, Band, Mode, PsdPoint, Ride, RideGrid, RideSettings, RideSigma, RoadClass, RoadProfile};
use dhis_study::schema::{self, HANDLING_METRICS, RIDE_METRICS, STANDARD_METRICS, col, key};
use dhis_study::{io, psd_batch, timeseries_batch};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rayon::prelude::*;

use crate::convert::{self, type_name};
use crate::model::parse_integrator;
use crate::tables::{Col, runs_columns, to_pyarrow};
use crate::{type_error, value_error, worker};

/// `suspensions`: parsed, sorted and deduplicated; all three when none are given.
fn parse_suspensions(names: Option<Vec<String>>) -> PyResult<Vec<Suspension>> {
    Suspension::parse_list(&names.unwrap_or_default()).map_err(|e| value_error(format!("suspensions: {e}")))
}

/// A value of the `set` dict: a number, or a name for a choice (`hydraulics.dhis_valves`).
enum Assigned {
    Number(f64),
    Name(String),
}

/// The `set` dict as (name, value, how it reads in messages), in its order.
fn assignments(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, Assigned, String)>> {
    let Some(set) = set else { return Ok(Vec::new()) };
    let mut out = Vec::with_capacity(set.len());
    for (k, v) in set.iter() {
        let Ok(name) = k.cast::<PyString>() else {
            return Err(type_error(format!("set: names must be strings, not {}", type_name(&k))));
        };
        let name = name.to_str()?.to_string();
        let shown = v.str().map_or_else(|_| "?".to_string(), |s| s.to_string());
        let value = if let Ok(text) = v.cast::<PyString>() {
            Assigned::Name(text.to_str()?.to_string())
        } else if v.is_instance_of::<pyo3::types::PyBool>() {
            return Err(type_error(format!("set {name}={shown}: `{shown}` is not a number (bool)")));
        } else {
            Assigned::Number(v.extract::<f64>().map_err(|_| {
                type_error(format!("set {name}={shown}: `{shown}` is not a number ({})", type_name(&v)))
            })?)
        };
        out.push((name, value, shown));
    }
    Ok(out)
}

/// Applies one assignment as `--set NAME=VALUE` does: a choice takes a name, every other
/// parameter a number; `handling` says whether manoeuvre parameters apply.
fn apply(setup: &mut Setup, name: &str, value: Assigned, shown: &str, handling: bool) -> PyResult<()> {
    let item = format!("{name}={shown}");
    if registry::is_choice(name) {
        let Assigned::Name(v) = value else {
            let valid = registry::find_choice(name).map(|c| c.values.join(", ")).unwrap_or_default();
            return Err(type_error(format!("set {item}: `{shown}` is not a name; valid: {valid}")));
        };
        return setup.set_choice(name, &v).map_err(|e| value_error(format!("set {item}: {e}")));
    }
    let p = registry::find(name).map_err(|e| value_error(format!("set {item}: {e}")))?;
    if p.is_manoeuvre() && !handling {
        return Err(value_error(format!(
            "set {item}: {name} is a handling manoeuvre parameter; it does not apply to a ride evaluation"
        )));
    }
    let Assigned::Number(x) = value else {
        return Err(type_error(format!("set {item}: `{shown}` is not a number (str)")));
    };
    p.set(setup, x).map_err(|e| value_error(format!("set {item}: {e}")))
}

/// An integrator as the CLI writes it (`rk4[:STEP_S]`, `dopri5[:RTOL]`) or a study-file dict.
fn integrator_of(v: &Bound<'_, PyAny>) -> PyResult<(Integrator, String)> {
    if let Ok(s) = v.extract::<String>() {
        return Ok((parse_integrator(&s)?, s));
    }
    if v.is_instance_of::<PyDict>() {
        let shown = v.repr()?.to_string();
        let t = convert::to_toml(v, "integrator")?;
        let i: Integrator = t.try_into().map_err(|e: toml::de::Error| value_error(format!("integrator: {e}")))?;
        i.validate().map_err(|e| value_error(format!("integrator {shown}: {e}")))?;
        return Ok((i, shown));
    }
    Err(type_error(format!("integrator: expected \"rk4[:STEP_S]\", \"dopri5[:RTOL]\" or a dict, not {}", type_name(v))))
}

/// Most rows a steer table may hold (as the CLI).
const MAX_STEER_ROWS: usize = 1_000_000;

/// A steer table from a CSV with the header `time_s,road_wheel_deg`, with the CLI's messages.
fn read_steer_table(path: &std::path::Path) -> PyResult<SteerTable> {
    let p = path.display();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .comment(Some(b'#'))
        .from_path(path)
        .map_err(|e| value_error(format!("steer_table {p}: {e}")))?;
    let header: Vec<String> =
        reader.headers().map_err(|e| value_error(format!("{p}:1: {e}")))?.iter().map(str::to_string).collect();
    if header != ["time_s", "road_wheel_deg"] {
        return Err(value_error(format!(
            "{p}:1: expected the header `time_s,road_wheel_deg`, found `{}`",
            header.join(",")
        )));
    }
    let mut table = SteerTable { time_s: Vec::new(), road_wheel_deg: Vec::new() };
    for record in reader.records() {
        let record = record.map_err(|e| value_error(format!("{p}: {e}")))?;
        let line = record.position().map_or(0, |x| x.line());
        if record.len() != 2 {
            return Err(value_error(format!(
                "{p}:{line}: {} values, expected 2 (time_s,road_wheel_deg)",
                record.len()
            )));
        }
        if table.time_s.len() >= MAX_STEER_ROWS {
            return Err(value_error(format!("{p}:{line}: more than {MAX_STEER_ROWS} rows")));
        }
        let cell = |k: usize, what: &str| -> PyResult<f64> {
            let c = &record[k];
            c.parse().map_err(|_| value_error(format!("{p}:{line}: {what} `{c}` is not a number")))
        };
        table.time_s.push(cell(0, "time_s")?);
        table.road_wheel_deg.push(cell(1, "road_wheel_deg")?);
    }
    check_table(&table, &p.to_string())?;
    Ok(table)
}

fn check_table(table: &SteerTable, what: &str) -> PyResult<()> {
    Manoeuvre { steer: Steer::Table(table.clone()), ..Manoeuvre::default() }
        .validate()
        .map_err(|e| value_error(format!("{what}: {e}")))
}

/// A steer table from a path or from a mapping with `time_s` and `road_wheel_deg` sequences.
fn steer_table_of(v: &Bound<'_, PyAny>) -> PyResult<SteerTable> {
    if let Ok(m) = v.cast::<PyDict>() {
        let get = |k: &str| -> PyResult<Vec<f64>> {
            let Some(x) = m.get_item(k)? else {
                return Err(value_error(format!(
                    "steer_table: a mapping needs `time_s` and `road_wheel_deg`; `{k}` is missing"
                )));
            };
            x.extract::<Vec<f64>>().map_err(|_| type_error(format!("steer_table: `{k}` must be a sequence of numbers")))
        };
        let table = SteerTable { time_s: get("time_s")?, road_wheel_deg: get("road_wheel_deg")? };
        check_table(&table, "steer_table")?;
        return Ok(table);
    }
    let path: PathBuf = v.extract().map_err(|_| {
        type_error(format!(
            "steer_table: expected a CSV path or a mapping of time_s and road_wheel_deg, not {}",
            type_name(v)
        ))
    })?;
    read_steer_table(&path)
}

/// The inputs of a command recorded as canonical JSON with their hash, as the CLI records them.
fn recorded(inputs: serde_json::Value) -> (String, String) {
    let text = inputs.to_string();
    let hash = dhis_study::content_hash(&text);
    (text, hash)
}

/// `dhis simulate`: the handling run of each suspension, its metrics and time series.
#[pyfunction]
#[pyo3(signature = (suspensions=None, set=None, integrator=None, steer_table=None, threads=None, manoeuvre=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    suspensions: Option<Vec<String>>,
    set: Option<&Bound<'py, PyDict>>,
    integrator: Option<&Bound<'py, PyAny>>,
    steer_table: Option<&Bound<'py, PyAny>>,
    threads: Option<usize>,
    manoeuvre: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let suspensions = parse_suspensions(suspensions)?;
    let mut setup = Setup::default();
    if let Some(kind) = manoeuvre.as_deref() {
        // The study-file names (`j_turn`) and the command line's (`j-turn`) alike.
        let name = kind.replace('-', "_");
        setup.manoeuvre.steer = Steer::of_kind(&name).ok_or_else(|| {
            value_error(format!("manoeuvre={kind}: unknown manoeuvre; valid: sine, step, j_turn, fishhook, sine_dwell"))
        })?;
        if steer_table.is_some_and(|t| !t.is_none()) {
            return Err(value_error("steer_table: a steer table is a manoeuvre of its own; leave manoeuvre= out"));
        }
    }
    if let Some(t) = steer_table.filter(|t| !t.is_none()) {
        setup.manoeuvre.steer = Steer::Table(steer_table_of(t)?);
    }
    // Names and ranges are checked per assignment; the cross-field rules once all are made.
    for (name, value, shown) in assignments(set)? {
        apply(&mut setup, &name, value, &shown, true)?;
    }
    setup.validate().map_err(|e| value_error(format!("set: {e}")))?;
    let (integrator, shown) = match integrator.filter(|i| !i.is_none()) {
        Some(i) => integrator_of(i)?,
        None => (Integrator::DEFAULT, "dopri5".to_string()),
    };
    integrator
        .check_grid(setup.manoeuvre.sample_interval_s, setup.manoeuvre.duration_s)
        .map_err(|e| value_error(format!("integrator {shown}: {e}")))?;
    let models = suspensions
        .iter()
        .map(|&s| Model::new(&setup.params, s).map_err(|e| value_error(e.to_string())))
        .collect::<PyResult<Vec<_>>>()?;
    let manoeuvre = setup.manoeuvre.clone();
    let ran: Vec<(ManoeuvreRun, Vec<Sample>)> = worker::run(py, threads, None, move |_job| {
        models
            .par_iter()
            .map(|model| {
                let mut samples = Vec::new();
                let run = run_manoeuvre(model, &manoeuvre, integrator, None, |x| samples.push(*x));
                (run, samples)
            })
            .collect()
    })?;
    let standard: Vec<Option<StandardMetrics>> = ran.iter().map(|(r, _)| r.standard).collect();
    let runs: Vec<(HandlingRun, Vec<Sample>)> = ran.into_iter().map(|(r, samples)| (r.run, samples)).collect();
    let (inputs, hash) = recorded(serde_json::json!({
        "name": "simulate",
        "suspensions": suspensions.iter().map(|s| s.label()).collect::<Vec<_>>(),
        "params": setup.params,
        "manoeuvre": setup.manoeuvre,
        "integrator": integrator,
    }));
    // The time series of the runs that did not fail, as `dhis simulate` writes them.
    let series: Vec<(u64, Suspension, Vec<Sample>)> = suspensions
        .iter()
        .zip(&runs)
        .filter(|(_, (r, _))| r.metrics.is_some())
        .map(|(&s, (_, samples))| (0, s, samples.clone()))
        .collect();
    let rows: usize = series.iter().map(|(_, _, v)| v.len()).sum();
    let meta = io::metadata(
        schema::timeseries(),
        &[(key::STUDY, inputs.clone()), (key::STUDY_HASH, hash.clone()), (key::ROWS, rows.to_string())],
    );
    let batch = timeseries_batch("simulate", &series, &meta).map_err(|e| value_error(e.to_string()))?;
    let timeseries = to_pyarrow(py, vec![batch.clone()], batch.schema())?;
    // The metrics `dhis simulate` prints, one row per suspension, in runs.parquet's columns.
    let mut columns: Vec<(&'static str, Col)> =
        vec![(col::SUSPENSION, Col::Category(suspensions.iter().map(|s| Some(s.label())).collect()))];
    for (m, read) in HANDLING_METRICS.iter() {
        columns.push((m.name, Col::Float(runs.iter().map(|(r, _)| r.metrics.as_ref().and_then(read)).collect())));
    }
    columns.push((col::WHEEL_LIFT, Col::Bool(runs.iter().map(|(r, _)| r.metrics.map(|m| m.wheel_lift)).collect())));
    // The standard manoeuvres' metrics, where the manoeuvre has them (docs/model.md §14).
    if setup.manoeuvre.is_standard() {
        for (m, read) in STANDARD_METRICS.iter() {
            columns.push((m.name, Col::Float(standard.iter().map(|s| s.as_ref().and_then(read)).collect())));
        }
    }
    columns.push((col::RHS_EVALS, Col::Int(runs.iter().map(|(r, _)| i64::try_from(r.stats.rhs_evals).ok()).collect())));
    columns.push((col::STATUS, Col::Category(runs.iter().map(|(r, _)| Some(r.status.label())).collect())));
    columns.push((
        col::MESSAGE,
        Col::Text(runs.iter().map(|(r, _)| Some(r.status.message().to_string()).filter(|m| !m.is_empty())).collect()),
    ));
    let meta = vec![
        (key::VERSION.to_string(), dhis_study::DHIS_VERSION.to_string()),
        (key::STUDY.to_string(), inputs),
        (key::STUDY_HASH.to_string(), hash),
    ];
    let d = PyDict::new(py);
    d.set_item("metrics", runs_columns(py, columns, &meta)?)?;
    d.set_item("timeseries", timeseries)?;
    d.set_item("integrator", integrator.to_string())?;
    d.set_item("sample_interval_s", setup.manoeuvre.sample_interval_s)?;
    d.set_item("duration_s", setup.manoeuvre.duration_s)?;
    Ok(d)
}

/// The result of one suspension's ride evaluation.
type RideOut = Result<(Vec<RideSigma>, Vec<(Mode, Vec<PsdPoint>)>), String>;

/// `dhis ride`: weighted rms accelerations per suspension and mode, and the weighted PSDs.
#[pyfunction]
#[pyo3(signature = (suspensions=None, modes=None, set=None, road_class="C", waviness=2.0, band=(0.5, 80.0), frequencies=400, factors="comfort", psd=false, threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn ride<'py>(
    py: Python<'py>,
    suspensions: Option<Vec<String>>,
    modes: Option<Vec<String>>,
    set: Option<&Bound<'py, PyDict>>,
    road_class: &str,
    waviness: f64,
    band: (f64, f64),
    frequencies: usize,
    factors: &str,
    psd: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let suspensions = parse_suspensions(suspensions)?;
    let mut modes = modes
        .unwrap_or_default()
        .iter()
        .map(|m| m.parse::<Mode>().map_err(|e| value_error(format!("modes: {e}"))))
        .collect::<PyResult<Vec<_>>>()?;
    if modes.is_empty() {
        modes = Mode::PAPER.to_vec();
    }
    modes.dedup();
    let class: RoadClass = road_class.parse().map_err(|e| value_error(format!("road_class: {e}")))?;
    let mut setup = Setup::default();
    for (name, value, shown) in assignments(set)? {
        apply(&mut setup, &name, value, &shown, false)?;
    }
    setup.params.validate().map_err(|e| value_error(format!("set: {e}")))?;
    let params = setup.params;
    let band_shown = format!("({}, {})", band.0, band.1);
    let band = Band { low_hz: band.0, high_hz: band.1 };
    band.validate().map_err(|e| value_error(format!("band={band_shown}: {e}")))?;
    let road = RoadProfile { waviness, ..RoadProfile::from_class(class) };
    road.validate().map_err(|e| value_error(format!("waviness={waviness}: {e}")))?;
    let factors = match factors {
        "comfort" => AxisFactors::COMFORT,
        "health" => AxisFactors::HEALTH,
        other => {
            return Err(value_error(format!(
                "factors={other}: valid: comfort (k = 1, 1, 1), health (k = 1.4, 1.4, 1)"
            )));
        }
    };
    if !(16..=1_000_000).contains(&frequencies) {
        return Err(value_error(format!("frequencies={frequencies}: outside its valid range [16, 1000000]")));
    }
    let settings = RideSettings { road, band, factors, frequencies };
    let grid = RideGrid::new(&settings, params.speed_m_s()).map_err(|e| value_error(e.to_string()))?;
    let models = suspensions
        .iter()
        .map(|&s| Model::new(&params, s).map_err(|e| value_error(e.to_string())))
        .collect::<PyResult<Vec<_>>>()?;
    let job_modes = modes.clone();
    let results: Vec<RideOut> = worker::run(py, threads, None, move |_job| {
        models
            .par_iter()
            .map(|model| {
                let ride = Ride::new(model).map_err(|e| e.to_string())?;
                let sigma = ride.sigma(&grid, &job_modes);
                let curves = if psd {
                    job_modes.iter().map(|&m| (m, ride.weighted_psd(&grid, m))).collect()
                } else {
                    Vec::new()
                };
                Ok((sigma, curves))
            })
            .collect()
    })?;
    let (inputs, hash) = recorded(serde_json::json!({
        "name": "ride",
        "suspensions": suspensions.iter().map(|s| s.label()).collect::<Vec<_>>(),
        "modes": modes,
        "params": params,
        "ride": settings,
    }));
    // σ of each suspension and mode, as `dhis ride` prints them; a suspension whose model could
    // not be linearised has failed rows with the reason.
    let (mut susp, mut mode, mut status, mut message) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut values: Vec<Vec<Option<f64>>> = vec![Vec::new(); RIDE_METRICS.len()];
    let mut curves: Vec<(Suspension, Mode, PsdPoint)> = Vec::new();
    for (&s, r) in suspensions.iter().zip(&results) {
        for (k, &m) in modes.iter().enumerate() {
            susp.push(Some(s.label()));
            mode.push(Some(m.name()));
            match r {
                Ok((sigma, _)) => {
                    for (v, (_, read)) in values.iter_mut().zip(RIDE_METRICS.iter()) {
                        v.push(Some(read(&sigma[k])));
                    }
                    status.push(Some("ok"));
                    message.push(None);
                }
                Err(e) => {
                    values.iter_mut().for_each(|v| v.push(None));
                    status.push(Some("failed"));
                    message.push(Some(e.clone()));
                }
            }
        }
        if let Ok((_, c)) = r {
            for (m, points) in c {
                curves.extend(points.iter().map(|p| (s, *m, *p)));
            }
        }
    }
    let mut columns: Vec<(&'static str, Col)> =
        vec![(col::SUSPENSION, Col::Category(susp)), (col::MODE, Col::Category(mode))];
    for ((m, _), v) in RIDE_METRICS.iter().zip(values) {
        columns.push((m.name, Col::Float(v)));
    }
    columns.push((col::STATUS, Col::Category(status)));
    columns.push((col::MESSAGE, Col::Text(message)));
    let meta = vec![
        (key::VERSION.to_string(), dhis_study::DHIS_VERSION.to_string()),
        (key::STUDY.to_string(), inputs.clone()),
        (key::STUDY_HASH.to_string(), hash.clone()),
    ];
    let d = PyDict::new(py);
    d.set_item("sigma", runs_columns(py, columns, &meta)?)?;
    let psd_table = if psd {
        let meta = io::metadata(
            schema::psd(),
            &[(key::STUDY, inputs), (key::STUDY_HASH, hash), (key::ROWS, curves.len().to_string())],
        );
        let batch = psd_batch(&curves, &meta).map_err(|e| value_error(e.to_string()))?;
        Some(to_pyarrow(py, vec![batch.clone()], batch.schema())?)
    } else {
        None
    };
    d.set_item("psd", psd_table)?;
    d.set_item("speed_kmh", params.speed_kmh)?;
    d.set_item("gd_n0_m3", settings.road.gd_n0_m3)?;
    Ok(d)
}
