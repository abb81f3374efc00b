//! Handling runs (docs/model.md §8): integrate a manoeuvre, sample the signals a user plots and
//! reduce them to the paper's metrics.

use serde::{Deserialize, Serialize};

use crate::integrate::{IntegrateError, IntegrationStats, Integrator, OdeSystem, Span, integrate};
use crate::manoeuvre::{Manoeuvre, Steering};
use crate::model::{Inputs, Model, ModelFailure, N_STATES, State, idx};

/// Time-varying inputs to the vehicle.
pub trait Excitation {
    /// Inputs at time `t`, s.
    fn at(&self, t: f64) -> Inputs;
}

impl Excitation for Steering<'_> {
    #[inline]
    fn at(&self, t: f64) -> Inputs {
        Inputs { steer_rad: self.angle_rad(t), ..Inputs::default() }
    }
}

/// The vehicle driven by an excitation, as an ODE system.
pub struct VehicleOde<'a, E> {
    /// The compiled vehicle.
    pub model: &'a Model,
    /// Its inputs.
    pub excitation: E,
}

impl<E: Excitation> OdeSystem<N_STATES> for VehicleOde<'_, E> {
    type Failure = ModelFailure;

    #[inline]
    fn rhs(&mut self, t: f64, y: &State, dy: &mut State) -> Result<(), ModelFailure> {
        let inputs = self.excitation.at(t);
        self.model.evaluate(t, y, &inputs, dy).map(|_| ())
    }
}

/// The signals of one sample, SI units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t_s: f64,
    /// Front road-wheel steer angle δ, rad.
    pub steer_rad: f64,
    /// Roll angle φ, rad.
    pub roll_rad: f64,
    /// Pitch angle θ, rad.
    pub pitch_rad: f64,
    /// Heave z_s, m.
    pub heave_m: f64,
    /// Vertical tyre forces F_tz1..4, N.
    pub tyre_vertical_n: [f64; 4],
    /// Lateral acceleration at the sprung CG a_y, m/s².
    pub lateral_acc_m_s2: f64,
    /// Yaw rate r, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Body-frame lateral velocity v, m/s.
    pub lateral_velocity_m_s: f64,
    /// Ideal drive force holding the forward speed, N.
    pub drive_force_n: f64,
    /// Ground-frame position (X, Y), m.
    pub position_m: [f64; 2],
    /// Circuit node pressures (A, B), Pa; NaN for S-I.
    pub circuit_pressure_pa: [f64; 2],
    /// Lowest chamber pressure, Pa; NaN for S-I.
    pub min_chamber_pressure_pa: f64,
    /// Load transfer ratio (F_z,left − F_z,right) / (F_z,left + F_z,right).
    pub ltr: f64,
    /// Whether any wheel has lifted.
    pub wheel_lift: bool,
}

/// The handling metrics of docs/model.md §8, over the whole run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandlingMetrics {
    /// Roll amplitude φ_a = (max φ − min φ)/2, degrees.
    pub roll_amplitude_deg: f64,
    /// Peak |φ|, degrees.
    pub roll_peak_deg: f64,
    /// Tyre force amplitude F_tz1a = (max F_tz1 − min F_tz1)/2, N.
    pub ftz1_amplitude_n: f64,
    /// Peak |F_tz1 − F_z0,1|, N.
    pub ftz1_peak_deviation_n: f64,
    /// Peak |a_y| at the sprung CG, m/s².
    pub lateral_acc_peak_m_s2: f64,
    /// Peak |r|, deg/s.
    pub yaw_rate_peak_deg_s: f64,
    /// Peak |LTR|.
    pub ltr_peak: f64,
    /// Lowest chamber pressure, MPa; `None` for S-I.
    pub min_chamber_pressure_mpa: Option<f64>,
    /// Whether any wheel lifted at any sample.
    pub wheel_lift: bool,
}

impl HandlingMetrics {
    /// Whether every metric is a finite number.
    pub fn is_finite(&self) -> bool {
        [
            self.roll_amplitude_deg,
            self.roll_peak_deg,
            self.ftz1_amplitude_n,
            self.ftz1_peak_deviation_n,
            self.lateral_acc_peak_m_s2,
            self.yaw_rate_peak_deg_s,
            self.ltr_peak,
            self.min_chamber_pressure_mpa.unwrap_or(0.0),
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", content = "message", rename_all = "lowercase")]
pub enum RunStatus {
    /// Completed inside the model's physical range.
    Ok,
    /// Completed, but left the physical range somewhere (cavitation, wheel lift).
    Warning(String),
    /// Stopped early; no metrics.
    Failed(String),
}

impl RunStatus {
    /// `ok`, `warning` or `failed`.
    pub fn label(&self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::Warning(_) => "warning",
            RunStatus::Failed(_) => "failed",
        }
    }

    /// The reason, empty for `ok`.
    pub fn message(&self) -> &str {
        match self {
            RunStatus::Ok => "",
            RunStatus::Warning(m) | RunStatus::Failed(m) => m,
        }
    }
}

/// The outcome of one handling run.
#[derive(Clone, Debug, PartialEq)]
pub struct HandlingRun {
    /// Metrics, `None` when the run failed.
    pub metrics: Option<HandlingMetrics>,
    /// How the run ended.
    pub status: RunStatus,
    /// The integrator used.
    pub integrator: Integrator,
    /// Its work.
    pub stats: IntegrationStats,
}

impl Model {
    /// The signals at time `t` from a state and its derivative.
    pub fn sample(&self, t: f64, y: &State, dy: &State, inputs: &Inputs) -> Result<Sample, ModelFailure> {
        let (_, hyd) = self.strut_forces(y).map_err(|gas| ModelFailure::GasExhausted { t_s: t, gas })?;
        let mut fz = [0.0; 4];
        let mut lift = false;
        for (i, f) in fz.iter_mut().enumerate() {
            let defl = y[idx::ZU + i] - inputs.road_m[i];
            let rate = y[idx::ZU_DOT + i] - inputs.road_rate_m_s[i];
            let (k_t, c_t) = self.tyre_rates(i);
            let (value, lifted) = crate::tyre::vertical(self.fz0[i], k_t, c_t, defl, rate);
            *f = value;
            lift |= lifted;
        }
        let total = fz.iter().sum::<f64>();
        let hydraulic = self.hydraulic().is_some();
        Ok(Sample {
            t_s: t,
            steer_rad: inputs.steer_rad,
            roll_rad: y[idx::PHI],
            pitch_rad: y[idx::THETA],
            heave_m: y[idx::ZS],
            tyre_vertical_n: fz,
            lateral_acc_m_s2: self.cg_acceleration(y, dy)[1],
            yaw_rate_rad_s: y[idx::R],
            lateral_velocity_m_s: y[idx::V],
            drive_force_n: self.drive_force(y, dy, inputs.steer_rad, [fz[0], fz[1]]),
            position_m: [y[idx::X], y[idx::Y]],
            circuit_pressure_pa: if hydraulic { hyd.p_node } else { [f64::NAN; 2] },
            min_chamber_pressure_pa: if hydraulic { hyd.min_chamber_pressure() } else { f64::NAN },
            ltr: if total > 0.0 { (fz[0] + fz[2] - fz[1] - fz[3]) / total } else { 0.0 },
            wheel_lift: lift,
        })
    }
}

/// Running maximum and minimum of one uniformly sampled signal, each refined by the vertex of
/// the parabola through a local extremum and its two neighbours. Peaks then carry an error of
/// order (ω Δt)⁴ instead of (ω Δt)², so coarse sample grids still give accurate metrics.
#[derive(Clone, Copy)]
struct Envelope {
    prev: [f64; 2],
    seen: u8,
    max: f64,
    min: f64,
}

impl Envelope {
    fn new() -> Self {
        Self { prev: [0.0; 2], seen: 0, max: f64::NEG_INFINITY, min: f64::INFINITY }
    }

    fn add(&mut self, c: f64) {
        self.max = self.max.max(c);
        self.min = self.min.min(c);
        if self.seen >= 2 {
            let [a, b] = self.prev;
            let curvature = a - 2.0 * b + c;
            let is_max = b >= a && b >= c && curvature < 0.0;
            let is_min = b <= a && b <= c && curvature > 0.0;
            if is_max || is_min {
                let vertex = b - (a - c) * (a - c) / (8.0 * curvature);
                if is_max {
                    self.max = self.max.max(vertex);
                } else {
                    self.min = self.min.min(vertex);
                }
            }
        }
        self.prev = [self.prev[1], c];
        self.seen = self.seen.saturating_add(1);
    }

    fn half_span(&self) -> f64 {
        0.5 * (self.max - self.min)
    }

    fn peak_abs(&self) -> f64 {
        self.max.abs().max(self.min.abs())
    }
}

struct Extremes {
    roll: Envelope,
    ftz1: Envelope,
    ay: Envelope,
    r: Envelope,
    ltr: Envelope,
    p_min: Envelope,
    lift_at: Option<f64>,
}

impl Extremes {
    fn new() -> Self {
        let e = Envelope::new();
        Self { roll: e, ftz1: e, ay: e, r: e, ltr: e, p_min: e, lift_at: None }
    }

    fn add(&mut self, s: &Sample) {
        self.roll.add(s.roll_rad);
        self.ftz1.add(s.tyre_vertical_n[0]);
        self.ay.add(s.lateral_acc_m_s2);
        self.r.add(s.yaw_rate_rad_s);
        self.ltr.add(s.ltr);
        self.p_min.add(s.min_chamber_pressure_pa);
        if s.wheel_lift && self.lift_at.is_none() {
            self.lift_at = Some(s.t_s);
        }
    }

    fn metrics(&self, hydraulic: bool, fz0: f64) -> HandlingMetrics {
        HandlingMetrics {
            roll_amplitude_deg: self.roll.half_span().to_degrees(),
            roll_peak_deg: self.roll.peak_abs().to_degrees(),
            ftz1_amplitude_n: self.ftz1.half_span(),
            ftz1_peak_deviation_n: (self.ftz1.max - fz0).abs().max((self.ftz1.min - fz0).abs()),
            lateral_acc_peak_m_s2: self.ay.peak_abs(),
            yaw_rate_peak_deg_s: self.r.peak_abs().to_degrees(),
            ltr_peak: self.ltr.peak_abs(),
            min_chamber_pressure_mpa: hydraulic.then_some(self.p_min.min * 1e-6),
            wheel_lift: self.lift_at.is_some(),
        }
    }
}

/// Runs `manoeuvre` from static equilibrium (or from `y0`), calling `on_sample` for every
/// sample. A failure inside the run is reported in the status, never as a panic or NaN.
pub fn run_handling(
    model: &Model,
    manoeuvre: &Manoeuvre,
    integrator: Integrator,
    y0: Option<&State>,
    mut on_sample: impl FnMut(&Sample),
) -> HandlingRun {
    let steering = manoeuvre.steering(model.i_sw);
    let breakpoints = manoeuvre.breakpoints();
    let span = Span {
        t0: 0.0,
        t_end: manoeuvre.duration_s,
        sample_interval: manoeuvre.sample_interval_s,
        breakpoints: &breakpoints,
    };
    let mut ode = VehicleOde { model, excitation: steering };
    let mut ext = Extremes::new();
    let mut sample_failure = None;
    let y_start = y0.copied().unwrap_or([0.0; N_STATES]);
    let result = integrate(integrator, &mut ode, &y_start, &span, &model.state_scales(), |t, y, dy| {
        if sample_failure.is_some() {
            return;
        }
        match model.sample(t, y, dy, &steering.at(t)) {
            Ok(s) => {
                ext.add(&s);
                on_sample(&s);
            }
            Err(e) => sample_failure = Some(e),
        }
    });
    let failure = match (result, sample_failure) {
        (Err(e), _) => Err(match e {
            IntegrateError::System(f) => f.to_string(),
            IntegrateError::NonFinite { t } => ModelFailure::NonFinite { t_s: t }.to_string(),
            IntegrateError::StepUnderflow { t, h } => ModelFailure::StepUnderflow { t_s: t, h_s: h }.to_string(),
            e @ IntegrateError::TooManySteps { .. } => e.to_string(),
            IntegrateError::Setup(e) => e.to_string(),
        }),
        (Ok(_), Some(f)) => Err(f.to_string()),
        (Ok(stats), None) => Ok(stats),
    };
    match failure {
        Err(message) => HandlingRun {
            metrics: None,
            status: RunStatus::Failed(message),
            integrator,
            stats: IntegrationStats::default(),
        },
        Ok(stats) => {
            let metrics = ext.metrics(model.hydraulic().is_some(), model.fz0[0]);
            if !metrics.is_finite() {
                return HandlingRun {
                    metrics: None,
                    status: RunStatus::Failed(
                        "a metric is not finite (the run left the model's numerical range)".to_string(),
                    ),
                    integrator,
                    stats,
                };
            }
            let mut warnings = Vec::new();
            if let Some(p) = metrics.min_chamber_pressure_mpa.filter(|&p| p < 0.0) {
                warnings.push(format!(
                    "chamber pressure fell to {p:.3} MPa (cavitation: outside the model's physical range)"
                ));
            }
            if let Some(t) = ext.lift_at {
                warnings.push(format!("wheel lift from t = {t:.3} s"));
            }
            let status = if warnings.is_empty() { RunStatus::Ok } else { RunStatus::Warning(warnings.join("; ")) };
            HandlingRun { metrics: Some(metrics), status, integrator, stats }
        }
    }
}
