//! Linearisation of the vehicle about straight running (docs/model.md §9):
//! ẋ = A x + B_z z_g + B_ż ż_g, y = C x + D_z z_g + D_ż ż_g.
//!
//! The Jacobians are central differences of `Model::evaluate`, taken at δ = 0 and u constant
//! where every force law is smooth (Dugoff reduces to F_ty = C_α tan α, the tyres are loaded,
//! the gas laws are analytic). Steps are 1e-4 of each state's scale; the truncation error is
//! then below 1e-9 relative, which the tests bound against analytic entries and against the
//! half-step difference.

use dhis_model::{Inputs, Model, ModelFailure, N_STATES, State, idx};
use faer::Mat;

/// The mirror basis of a [`LinearModel`]: the orthogonal matrix P as sparse rows (at most
/// two entries each), x_parity = P x.
#[derive(Clone, Debug)]
pub struct ParityBasis {
    /// Row r of P as (column, value) pairs.
    pub rows: Vec<Vec<(usize, f64)>>,
    /// Number of even rows; they come first.
    pub n_even: usize,
}

impl ParityBasis {
    /// P M Pᵀ for a square matrix in the original coordinates, as (P M) Pᵀ: P has at most two
    /// entries a row, so each pass is a few flops per entry (the nested per-entry sums took
    /// 2.5 µs at n = 18, this about a fifth).
    pub fn similar(&self, m: &Mat<f64>) -> Mat<f64> {
        self.right(&self.left(m))
    }

    /// P M for a matrix with one row per original state.
    pub fn left(&self, m: &Mat<f64>) -> Mat<f64> {
        // Plain loops into zeros: faer's `from_fn` costs more than these few flops per entry.
        let mut out = Mat::zeros(self.rows.len(), m.ncols());
        for c in 0..m.ncols() {
            let (src, dst) = (m.col(c).try_as_col_major().unwrap().as_slice(), out.col_mut(c));
            let dst = dst.try_as_col_major_mut().unwrap().as_slice_mut();
            for (x, row) in dst.iter_mut().zip(&self.rows) {
                *x = row.iter().map(|&(i, a)| a * src[i]).sum();
            }
        }
        out
    }

    /// M Pᵀ for a matrix with one column per original state.
    pub fn right(&self, m: &Mat<f64>) -> Mat<f64> {
        let mut out = Mat::zeros(m.nrows(), self.rows.len());
        for (c, row) in self.rows.iter().enumerate() {
            let dst = out.col_mut(c).try_as_col_major_mut().unwrap().as_slice_mut();
            for &(j, b) in row {
                let src = m.col(j).try_as_col_major().unwrap().as_slice();
                for (x, y) in dst.iter_mut().zip(src) {
                    *x += b * y;
                }
            }
        }
        out
    }
}

/// A linear output of the ride model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Output {
    /// Longitudinal acceleration at the sprung CG a_x = h_os θ̈, m/s².
    AccX,
    /// Lateral acceleration at the sprung CG a_y = v̇ + u r − h_os φ̈, m/s².
    AccY,
    /// Vertical acceleration at the sprung CG a_z = z̈_s, m/s².
    AccZ,
    /// Roll acceleration φ̈, rad/s².
    RollAcc,
    /// Pitch acceleration θ̈, rad/s².
    PitchAcc,
    /// Dynamic vertical tyre force F_tzi − F_z0i of wheel i (0-based), N.
    TyreForce(usize),
    /// Suspension travel (strut extension) d_i of wheel i (0-based), m.
    Travel(usize),
}

impl Output {
    /// Every output, in the row order of [`LinearModel::c`].
    pub const ALL: [Output; 13] = [
        Output::AccX,
        Output::AccY,
        Output::AccZ,
        Output::RollAcc,
        Output::PitchAcc,
        Output::TyreForce(0),
        Output::TyreForce(1),
        Output::TyreForce(2),
        Output::TyreForce(3),
        Output::Travel(0),
        Output::Travel(1),
        Output::Travel(2),
        Output::Travel(3),
    ];

    /// Column-friendly name with its unit, e.g. `acc_z_m_s2`, `tyre_force_1_n`.
    pub fn name(self) -> String {
        match self {
            Output::AccX => "acc_x_m_s2".into(),
            Output::AccY => "acc_y_m_s2".into(),
            Output::AccZ => "acc_z_m_s2".into(),
            Output::RollAcc => "roll_acc_rad_s2".into(),
            Output::PitchAcc => "pitch_acc_rad_s2".into(),
            Output::TyreForce(i) => format!("tyre_force_{}_n", i + 1),
            Output::Travel(i) => format!("travel_{}_m", i + 1),
        }
    }

    /// Parity under the left-right mirror: +1 for quantities that keep their sign (a_x, a_z,
    /// pitch), −1 for those that flip (a_y, roll), `None` for per-wheel quantities.
    pub fn parity(self) -> Option<f64> {
        match self {
            Output::AccX | Output::AccZ | Output::PitchAcc => Some(1.0),
            Output::AccY | Output::RollAcc => Some(-1.0),
            Output::TyreForce(_) | Output::Travel(_) => None,
        }
    }

    /// Row of this output in [`LinearModel::c`].
    pub fn row(self) -> usize {
        match self {
            Output::AccX => 0,
            Output::AccY => 1,
            Output::AccZ => 2,
            Output::RollAcc => 3,
            Output::PitchAcc => 4,
            Output::TyreForce(i) => 5 + i,
            Output::Travel(i) => 9 + i,
        }
    }
}

const N_OUT: usize = Output::ALL.len();

/// The linearised ride model of one vehicle and suspension.
#[derive(Clone, Debug)]
pub struct LinearModel {
    /// Indices into the full model state of the states kept: all but X, Y, ψ (which feed
    /// nothing back) and, unless the DHIS branch is dynamic with p0 > 0, the branch states.
    pub states: Vec<usize>,
    /// State matrix, n × n.
    pub a: Mat<f64>,
    /// Road-height input matrix, n × 4 (one column per wheel).
    pub b_z: Mat<f64>,
    /// Road-rate input matrix, n × 4.
    pub b_zdot: Mat<f64>,
    /// Output matrix, 13 × n, rows in the order of [`Output::ALL`].
    pub c: Mat<f64>,
    /// Direct road-height feedthrough, 13 × 4.
    pub d_z: Mat<f64>,
    /// Direct road-rate feedthrough, 13 × 4.
    pub d_zdot: Mat<f64>,
}

/// Relative step of the central differences, times each state's scale.
pub const FD_STEP: f64 = 1e-4;

/// Road-input scales for the difference steps: height, m, and rate, m/s.
const ROAD_SCALE: (f64, f64) = (1e-3, 0.1);

/// Why a vehicle could not be linearised.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum LinearisationError {
    /// The model failed at a difference step (a gas volume too small for the step, say).
    #[error("linearisation: the model failed at a difference step: {0}")]
    Model(#[from] ModelFailure),
    /// An entry of the linear model is NaN or infinite.
    #[error("linearisation: a non-finite entry in the state matrix (the parameters leave the model's numerical range)")]
    NonFinite,
}

/// Derivative and outputs at state `y` with road input `inputs`.
fn response(model: &Model, y: &State, inputs: &Inputs) -> Result<([f64; N_STATES], [f64; N_OUT]), ModelFailure> {
    let mut dy = [0.0; N_STATES];
    let ev = model.evaluate(0.0, y, inputs, &mut dy)?;
    let acc = model.cg_acceleration(y, &dy);
    let (travel, _) = model.strut_extensions(y);
    let mut out = [0.0; N_OUT];
    out[0] = acc[0];
    out[1] = acc[1];
    out[2] = acc[2];
    out[3] = dy[idx::PHI_DOT];
    out[4] = dy[idx::THETA_DOT];
    for i in 0..4 {
        out[5 + i] = ev.tyre_vertical_n[i] - model.fz0[i];
        out[9 + i] = travel[i];
    }
    Ok((dy, out))
}

impl LinearModel {
    /// Linearises `model` about static equilibrium in straight running at its speed.
    pub fn new(model: &Model) -> Result<Self, LinearisationError> {
        Self::with_step(model, FD_STEP)
    }

    /// As [`LinearModel::new`] with difference steps of `step` times each state's scale (the
    /// tests bound the truncation error by halving it).
    pub fn with_step(model: &Model, step: f64) -> Result<Self, LinearisationError> {
        // Without precharge the branch state is neutral (no gas force depends on it): a zero
        // eigenvalue that feeds nothing back, dropped like X, Y and ψ.
        let dynamic_branch = model.hydraulic().is_some_and(|h| h.has_dynamic_branch() && h.p0 > 0.0);
        let states: Vec<usize> = (0..N_STATES)
            .filter(|&i| ![idx::X, idx::Y, idx::PSI].contains(&i))
            .filter(|&i| dynamic_branch || (i != idx::XH && i != idx::XH + 1))
            .collect();
        let n = states.len();
        let scales = model.state_scales();
        let mut lin = LinearModel {
            a: Mat::zeros(n, n),
            b_z: Mat::zeros(n, 4),
            b_zdot: Mat::zeros(n, 4),
            c: Mat::zeros(N_OUT, n),
            d_z: Mat::zeros(N_OUT, 4),
            d_zdot: Mat::zeros(N_OUT, 4),
            states,
        };
        let rest = Inputs::default();
        let central = |plus: ([f64; N_STATES], [f64; N_OUT]), minus: ([f64; N_STATES], [f64; N_OUT]), h: f64| {
            let dy: Vec<f64> = (0..N_STATES).map(|i| (plus.0[i] - minus.0[i]) / (2.0 * h)).collect();
            let out: Vec<f64> = (0..N_OUT).map(|i| (plus.1[i] - minus.1[i]) / (2.0 * h)).collect();
            (dy, out)
        };
        for (col, &j) in lin.states.clone().iter().enumerate() {
            let h = step * scales[j];
            let mut yp = [0.0; N_STATES];
            let mut ym = [0.0; N_STATES];
            yp[j] = h;
            ym[j] = -h;
            let (dy, out) = central(response(model, &yp, &rest)?, response(model, &ym, &rest)?, h);
            for (row, &i) in lin.states.iter().enumerate() {
                lin.a[(row, col)] = dy[i];
            }
            for (o, v) in out.iter().enumerate() {
                lin.c[(o, col)] = *v;
            }
        }
        let zero = [0.0; N_STATES];
        for w in 0..4 {
            for (rate, scale) in [(false, ROAD_SCALE.0), (true, ROAD_SCALE.1)] {
                let h = step * scale;
                let (mut ip, mut im) = (rest, rest);
                if rate {
                    ip.road_rate_m_s[w] = h;
                    im.road_rate_m_s[w] = -h;
                } else {
                    ip.road_m[w] = h;
                    im.road_m[w] = -h;
                }
                let (dy, out) = central(response(model, &zero, &ip)?, response(model, &zero, &im)?, h);
                let (b, d) = if rate { (&mut lin.b_zdot, &mut lin.d_zdot) } else { (&mut lin.b_z, &mut lin.d_z) };
                for (row, &i) in lin.states.iter().enumerate() {
                    b[(row, w)] = dy[i];
                }
                for (o, v) in out.iter().enumerate() {
                    d[(o, w)] = *v;
                }
            }
        }
        let finite = |m: &Mat<f64>| (0..m.nrows()).all(|i| (0..m.ncols()).all(|j| m[(i, j)].is_finite()));
        if ![&lin.a, &lin.b_z, &lin.b_zdot, &lin.c, &lin.d_z, &lin.d_zdot].into_iter().all(finite) {
            return Err(LinearisationError::NonFinite);
        }
        Ok(lin)
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.states.len()
    }

    /// Orthonormal basis of even and odd states under the left-right mirror: the first
    /// `n_even` rows span the symmetric motions (heave, pitch, wheel sums, circuit sum), the
    /// rest the antisymmetric ones (lateral, yaw, roll, wheel differences, circuit difference).
    /// `None` if the kept states are not closed under the mirror.
    pub fn parity_basis(&self) -> Option<ParityBasis> {
        let mut even: Vec<Vec<(usize, f64)>> = Vec::new();
        let mut odd: Vec<Vec<(usize, f64)>> = Vec::new();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for (p, &full) in self.states.iter().enumerate() {
            let (image, sign) = dhis_model::mirror_state(full);
            let q = self.position(image)?;
            match q.cmp(&p) {
                std::cmp::Ordering::Equal if sign > 0.0 => even.push(vec![(p, 1.0)]),
                std::cmp::Ordering::Equal => odd.push(vec![(p, 1.0)]),
                std::cmp::Ordering::Greater => {
                    even.push(vec![(p, h), (q, sign * h)]);
                    odd.push(vec![(p, h), (q, -sign * h)]);
                }
                std::cmp::Ordering::Less => {}
            }
        }
        let n_even = even.len();
        even.extend(odd);
        Some(ParityBasis { rows: even, n_even })
    }

    /// Row of model state `full_index` in this linear model, if kept.
    pub fn position(&self, full_index: usize) -> Option<usize> {
        self.states.iter().position(|&s| s == full_index)
    }
}
