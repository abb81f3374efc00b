//! Modal analysis of the linearised vehicle (docs/model.md §13): natural frequency, damping
//! ratio and dominant degree of freedom of every mode of the state matrix of [`LinearModel`].
//!
//! A complex pair λ, λ̄ is one oscillatory mode with natural frequency |λ| / 2π and damping ratio
//! −Re λ / |λ|; a real eigenvalue is a first-order mode (damping ratio 1, time constant
//! −1/λ). The dominant degree of freedom is the one holding the largest share of the mode's
//! energy, each degree of freedom's share measured with the model's own energy function
//! ([`Model::energy`]) on that degree of freedom's components of the eigenvector alone.

use dhis_model::{Model, N_STATES, State, idx, mirror_state};
use faer::c64;

use crate::linear::{LinearModel, LinearisationError};

/// A degree of freedom of the linearised vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Dof {
    /// Heave z_s of the sprung mass.
    Bounce,
    /// Pitch θ.
    Pitch,
    /// Roll φ.
    Roll,
    /// Lateral velocity v of the vehicle.
    Lateral,
    /// Yaw rate r.
    Yaw,
    /// Vertical motion of wheel 1 (left front).
    HopFl,
    /// Wheel 2 (right front).
    HopFr,
    /// Wheel 3 (left rear).
    HopRl,
    /// Wheel 4 (right rear).
    HopRr,
    /// DHIS branch state of circuit A (oil in G3).
    BranchA,
    /// DHIS branch state of circuit B (oil in G4).
    BranchB,
}

impl Dof {
    /// Every degree of freedom, in this order in [`NaturalMode::shares`].
    pub const ALL: [Dof; 11] = [
        Dof::Bounce,
        Dof::Pitch,
        Dof::Roll,
        Dof::Lateral,
        Dof::Yaw,
        Dof::HopFl,
        Dof::HopFr,
        Dof::HopRl,
        Dof::HopRr,
        Dof::BranchA,
        Dof::BranchB,
    ];

    /// `bounce`, `pitch`, `roll`, `lateral`, `yaw`, `hop_fl` … `hop_rr`, `branch_a`, `branch_b`.
    pub fn name(self) -> &'static str {
        match self {
            Dof::Bounce => "bounce",
            Dof::Pitch => "pitch",
            Dof::Roll => "roll",
            Dof::Lateral => "lateral",
            Dof::Yaw => "yaw",
            Dof::HopFl => "hop_fl",
            Dof::HopFr => "hop_fr",
            Dof::HopRl => "hop_rl",
            Dof::HopRr => "hop_rr",
            Dof::BranchA => "branch_a",
            Dof::BranchB => "branch_b",
        }
    }

    /// The full-model states of this degree of freedom (position and rate where both exist).
    fn states(self) -> &'static [usize] {
        match self {
            Dof::Bounce => &[idx::ZS, idx::ZS_DOT],
            Dof::Pitch => &[idx::THETA, idx::THETA_DOT],
            Dof::Roll => &[idx::PHI, idx::PHI_DOT],
            Dof::Lateral => &[idx::V],
            Dof::Yaw => &[idx::R],
            Dof::HopFl => &[idx::ZU, idx::ZU_DOT],
            Dof::HopFr => &[idx::ZU + 1, idx::ZU_DOT + 1],
            Dof::HopRl => &[idx::ZU + 2, idx::ZU_DOT + 2],
            Dof::HopRr => &[idx::ZU + 3, idx::ZU_DOT + 3],
            Dof::BranchA => &[idx::XH],
            Dof::BranchB => &[idx::XH + 1],
        }
    }
}

/// How a mode's shape behaves under the left-right mirror (wheels 1↔2, 3↔4, circuits A↔B).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Symmetry {
    /// Unchanged by the mirror: bounce, pitch, wheels of an axle in phase.
    Symmetric,
    /// Reversed by the mirror: roll, lateral, yaw, wheels of an axle in anti-phase.
    Antisymmetric,
    /// Neither (a vehicle that is not mirror-symmetric).
    Mixed,
}

impl Symmetry {
    /// `symmetric`, `antisymmetric` or `mixed`.
    pub fn name(self) -> &'static str {
        match self {
            Symmetry::Symmetric => "symmetric",
            Symmetry::Antisymmetric => "antisymmetric",
            Symmetry::Mixed => "mixed",
        }
    }
}

/// One mode of the linearised vehicle.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NaturalMode {
    /// Natural frequency |λ| / 2π, Hz.
    pub frequency_hz: f64,
    /// Damping ratio −Re λ / |λ|, 1 (1 for a first-order mode).
    pub damping_ratio: f64,
    /// Eigenvalue real part, 1/s.
    pub re_per_s: f64,
    /// Eigenvalue imaginary part (≥ 0; the damped angular frequency), rad/s.
    pub im_rad_s: f64,
    /// Whether the mode is a complex pair (oscillatory) rather than a real eigenvalue.
    pub oscillatory: bool,
    /// The degree of freedom with the largest energy share.
    pub dominant: Dof,
    /// Energy share of each degree of freedom, in [`Dof::ALL`] order, summing to 1.
    pub shares: [f64; 11],
    /// Behaviour of the shape under the left-right mirror.
    pub symmetry: Symmetry,
}

impl NaturalMode {
    /// Energy share of `dof`, 1.
    pub fn share(&self, dof: Dof) -> f64 {
        self.shares[Dof::ALL.iter().position(|d| *d == dof).unwrap_or(0)]
    }
}

/// Why the modes could not be computed.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum ModesError {
    /// The linearisation failed.
    #[error(transparent)]
    Linearisation(#[from] LinearisationError),
    /// The eigenvalue solver did not converge.
    #[error("modes: the eigenvalue solver did not converge on the state matrix")]
    Eigen,
}

/// A mirror image is the same shape to this relative tolerance (the linearisation is symmetric
/// to rounding, `docs/ride.md`).
const SYMMETRY_TOLERANCE: f64 = 1e-6;

/// Eigenvalues with |Im λ| below this fraction of |λ| are real (first-order modes).
const REAL_TOLERANCE: f64 = 1e-9;

/// Every mode of `model` linearised about straight running (docs/model.md §9, §13), ordered by
/// natural frequency.
pub fn natural_modes(model: &Model) -> Result<Vec<NaturalMode>, ModesError> {
    let lin = LinearModel::new(model)?;
    modes_of(model, &lin)
}

/// The modes of an existing linearisation of `model`.
pub fn modes_of(model: &Model, lin: &LinearModel) -> Result<Vec<NaturalMode>, ModesError> {
    let eig = lin.a.eigen().map_err(|_| ModesError::Eigen)?;
    let lambda: Vec<c64> = eig.S().column_vector().iter().copied().collect();
    let u = eig.U();
    let scales = model.state_scales();
    let mut out = Vec::new();
    for (k, l) in lambda.iter().enumerate() {
        let mag = l.norm();
        let real = l.im.abs() <= REAL_TOLERANCE * mag.max(f64::MIN_POSITIVE);
        if !real && l.im < 0.0 {
            continue; // the conjugate of a pair already listed
        }
        let v: Vec<c64> = (0..lin.n()).map(|i| u[(i, k)]).collect();
        out.push(describe(model, lin, &scales, *l, &v, !real));
    }
    out.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(out)
}

fn describe(model: &Model, lin: &LinearModel, scales: &State, l: c64, v: &[c64], oscillatory: bool) -> NaturalMode {
    // Scale the shape to a small motion (at most 1e-3 of each state's scale) so the energy
    // function is in its quadratic range.
    let biggest = lin.states.iter().zip(v).map(|(&s, c)| c.norm() / scales[s]).fold(0.0, f64::max);
    let a = if biggest > 0.0 { 1e-3 / biggest } else { 0.0 };
    let full = |part: fn(&c64) -> f64, only: &[usize]| -> State {
        let mut y = [0.0; N_STATES];
        for (&s, c) in lin.states.iter().zip(v) {
            if only.contains(&s) {
                y[s] = a * part(c);
            }
        }
        y
    };
    let mut shares = [0.0; 11];
    for (j, dof) in Dof::ALL.iter().enumerate() {
        let (re, im) = (full(|c| c.re, dof.states()), full(|c| c.im, dof.states()));
        shares[j] = (model.energy(&re, &[0.0; 4]) + model.energy(&im, &[0.0; 4])).abs();
    }
    let total: f64 = shares.iter().sum();
    if total > 0.0 {
        shares.iter_mut().for_each(|s| *s /= total);
    }
    let dominant =
        (0..shares.len()).max_by(|&i, &j| shares[i].total_cmp(&shares[j])).map_or(Dof::Bounce, |i| Dof::ALL[i]);
    let mag = l.norm();
    NaturalMode {
        frequency_hz: mag / (2.0 * std::f64::consts::PI),
        damping_ratio: if oscillatory && mag > 0.0 { -l.re / mag } else { 1.0 },
        re_per_s: l.re,
        im_rad_s: if oscillatory { l.im } else { 0.0 },
        oscillatory,
        dominant,
        shares,
        symmetry: symmetry(lin, v),
    }
}

/// Compares the shape with its mirror image (up to the sign the mirror gives each state).
fn symmetry(lin: &LinearModel, v: &[c64]) -> Symmetry {
    let norm: f64 = v.iter().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
    let mut even = 0.0;
    let mut odd = 0.0;
    for (p, &s) in lin.states.iter().enumerate() {
        let (image, sign) = mirror_state(s);
        let Some(q) = lin.position(image) else { return Symmetry::Mixed };
        let w = v[q] * sign;
        even += (w - v[p]).norm_sqr();
        odd += (w + v[p]).norm_sqr();
    }
    if even.sqrt() <= SYMMETRY_TOLERANCE * norm {
        Symmetry::Symmetric
    } else if odd.sqrt() <= SYMMETRY_TOLERANCE * norm {
        Symmetry::Antisymmetric
    } else {
        Symmetry::Mixed
    }
}
