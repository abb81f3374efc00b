//! dhis-gsa: global sensitivity analysis on the unit hypercube. Pure computation: no I/O, no
//! threads, every random draw from a seeded generator, so results depend only on the inputs.
//!
//! All designs live on [0, 1]^d (the caller maps each column to its physical range); factors
//! are 0-based column indices throughout, except in the display names of [`Role`].
//!
//! # Designs
//! * [`lhs`]: stratified Latin hypercube (McKay, Beckman & Conover 1979).
//! * [`SobolSequence`]: unscrambled Sobol sequence, Gray-code order, with the Joe & Kuo (2008)
//!   direction numbers `new-joe-kuo-6.21201` for up to [`SOBOL_MAX_DIMS`] dimensions; equal to
//!   `scipy.stats.qmc.Sobol(d, scramble=False)`. Point 0 (the origin) is part of the sequence.
//! * [`saltelli`]: Saltelli (2002, 2010) cross-sampling design from a `2d`-dimensional Sobol
//!   sequence, skipping the first [`saltelli_skip`] points, in SALib's row order.
//! * [`morris`]: Morris (1991) trajectories on a `p`-level grid with Δ = p / (2(p − 1)).
//!
//! # Estimators
//! * [`sobol_analyze`]: first-order S1 (Saltelli et al. 2010), total ST (Jansen 1999) and
//!   second-order S2 (Saltelli 2002) with bootstrap intervals; replicates the point estimates of
//!   `SALib.analyze.sobol.analyze`, including its standardisation of the output.
//! * [`morris_analyze`]: μ and σ of the elementary effects (Morris 1991) and μ* (Campolongo,
//!   Cariboni & Saltelli 2007), replicating `SALib.analyze.morris.analyze`.
//! * Failed runs: [`sobol_retain`] and [`morris_retain`] drop the base samples or trajectories
//!   a failed run belongs to, or refuse ([`FailurePolicy`]).
//!
//! # References
//! * Saltelli, A. et al. (2010). Variance based sensitivity analysis of model output. Design and
//!   estimator for the total sensitivity index. Comput. Phys. Commun. 181(2), 259–270.
//! * Saltelli, A. (2002). Making best use of model evaluations to compute sensitivity indices.
//!   Comput. Phys. Commun. 145(2), 280–297.
//! * Jansen, M. J. W. (1999). Analysis of variance designs for model output. Comput. Phys.
//!   Commun. 117(1–2), 35–43.
//! * Morris, M. D. (1991). Factorial sampling plans for preliminary computational experiments.
//!   Technometrics 33(2), 161–174.
//! * Campolongo, F., Cariboni, J. & Saltelli, A. (2007). An effective screening design for
//!   sensitivity analysis of large models. Environ. Model. Softw. 22(10), 1509–1518.
//! * Joe, S. & Kuo, F. Y. (2008). Constructing Sobol sequences with better two-dimensional
//!   projections. SIAM J. Sci. Comput. 30(5), 2635–2654.
//! * Wichura, M. J. (1988). Algorithm AS 241: The percentage points of the normal distribution.
//!   Appl. Stat. 37(3), 477–484.
//! * Blackman, D. & Vigna, S. (2021). Scrambled linear pseudorandom number generators. ACM
//!   Trans. Math. Softw. 47(4), 36 (xoshiro256**).

mod bootstrap;
mod error;
mod failures;
mod lhs;
mod matrix;
mod morris;
mod normal;
pub mod rng;
mod saltelli;
mod sequence;
mod sobol;
pub mod testfn;

pub use bootstrap::{BootstrapSettings, IndexEstimate};
pub use error::{ArgValue, GsaError};
pub use failures::{
    FailurePolicy, MorrisRetained, SobolRetained, morris_failed_trajectories, morris_retain, sobol_failed_bases,
    sobol_retain,
};
pub use lhs::lhs;
pub use matrix::Matrix;
pub use morris::{MorrisDesign, MorrisIndices, MorrisRow, morris, morris_analyze, morris_delta};
pub use normal::norm_ppf;
pub use saltelli::{Role, SALTELLI_MAX_FACTORS, SaltelliDesign, SaltelliRow, rows_per_base, saltelli, saltelli_skip};
pub use sequence::{SOBOL_MAX_DIMS, SobolSequence};
pub use sobol::{PairIndex, SobolIndices, sobol_analyze};
