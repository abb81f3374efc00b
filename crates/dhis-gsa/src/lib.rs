//! dhis-gsa: global sensitivity analysis on the unit hypercube. Pure computation: no I/O, no
//! threads, every random draw from a seeded generator, so results depend only on the inputs.
//!
//! All designs live on [0, 1]^d (the caller maps each column to its physical range, uniformly or
//! through a [`Distribution`] with [`scale_samples`]); factors are 0-based column indices
//! throughout, except in the display names of [`Role`].
//!
//! # Designs
//! * [`lhs`]: stratified Latin hypercube (McKay, Beckman & Conover 1979).
//! * [`SobolSequence`]: unscrambled Sobol sequence, Gray-code order, with the Joe & Kuo (2008)
//!   direction numbers `new-joe-kuo-6.21201` for up to [`SOBOL_MAX_DIMS`] dimensions; equal to
//!   `scipy.stats.qmc.Sobol(d, scramble=False)`. Point 0 (the origin) is part of the sequence.
//! * [`saltelli`]: Saltelli (2002, 2010) cross-sampling design from a `2d`-dimensional Sobol
//!   sequence, skipping the first [`saltelli_skip`] points, in SALib's row order.
//! * [`morris`]: Morris (1991) trajectories on a `p`-level grid with Δ = p / (2(p − 1)).
//! * [`saltelli_groups`]: the Saltelli design for groups of factors ([`Groups`], SALib's
//!   `problem["groups"]`), one `AB`/`BA` row per group.
//!
//! # Input distributions
//! * [`Distribution`]: SALib's `dists` (`unif`, `logunif`, `triang`, `norm`, `truncnorm`,
//!   `lognorm`, `weibull`) with its `bounds` conventions; [`scale_samples`] maps a unit-cube
//!   design through their inverse CDFs exactly as `SALib.util.scale_samples`.
//!
//! # Estimators
//! * [`sobol_analyze`]: first-order S1 (Saltelli et al. 2010), total ST (Jansen 1999) and
//!   second-order S2 (Saltelli 2002) with bootstrap intervals; replicates the point estimates of
//!   `SALib.analyze.sobol.analyze`, including its standardisation of the output.
//!   With `d` = the number of groups it gives grouped indices, as SALib does with `groups`.
//!   [`sobol_analyze_many`] does several outputs of one design, drawing the resamples once.
//! * [`morris_analyze`]: μ and σ of the elementary effects (Morris 1991) and μ* (Campolongo,
//!   Cariboni & Saltelli 2007), replicating `SALib.analyze.morris.analyze`.
//! * From given data (any sample, e.g. [`lhs`]): [`rbd_fast_analyze`], RBD-FAST first-order
//!   indices (`SALib.analyze.rbd_fast.analyze`), and [`delta_analyze`], Borgonovo's δ and a
//!   first-order index (`SALib.analyze.delta.analyze`, including its seeded resampling).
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
//! * Cody, W. J. (1969). Rational Chebyshev approximations for the error function. Math. Comp.
//!   23(107), 631–638.
//! * Tarantola, S., Gatelli, D. & Mara, T. A. (2006). Random balance designs for the estimation
//!   of first order global sensitivity indices. Reliab. Eng. Syst. Saf. 91(6), 717–727.
//! * Plischke, E. (2010). An effective algorithm for computing global sensitivity indices
//!   (EASI). Reliab. Eng. Syst. Saf. 95(4), 354–360.
//! * Tissot, J.-Y. & Prieur, C. (2012). Bias correction for the estimation of sensitivity
//!   indices based on random balance designs. Reliab. Eng. Syst. Saf. 107, 205–213.
//! * Borgonovo, E. (2007). A new uncertainty importance measure. Reliab. Eng. Syst. Saf. 92(6),
//!   771–784.
//! * Plischke, E., Borgonovo, E. & Smith, C. L. (2013). Global sensitivity measures from given
//!   data. Eur. J. Oper. Res. 226(3), 536–550.
//! * Matsumoto, M. & Nishimura, T. (1998). Mersenne twister. ACM Trans. Model. Comput. Simul.
//!   8(1), 3–30.
//! * Blackman, D. & Vigna, S. (2021). Scrambled linear pseudorandom number generators. ACM
//!   Trans. Math. Softw. 47(4), 36 (xoshiro256**).

mod bootstrap;
mod delta;
mod dist;
mod error;
mod failures;
mod lhs;
mod matrix;
mod morris;
mod normal;
mod rbd_fast;
pub mod rng;
mod saltelli;
mod sequence;
mod sobol;
mod special;
pub mod testfn;

pub use bootstrap::{BootstrapSettings, IndexEstimate};
pub use delta::{DeltaIndices, delta_analyze};
pub use dist::{Distribution, SALIB_DISTRIBUTIONS, scale_samples};
pub use error::{ArgValue, GsaError};
pub use failures::{
    FailurePolicy, MorrisRetained, SobolRetained, morris_failed_trajectories, morris_retain, sobol_failed_bases,
    sobol_retain,
};
pub use lhs::lhs;
pub use matrix::Matrix;
pub use morris::{MorrisDesign, MorrisIndices, MorrisRow, morris, morris_analyze, morris_delta};
pub use normal::norm_ppf;
pub use rbd_fast::{RbdFastIndices, rbd_fast_analyze};
pub use saltelli::{
    Groups, Role, SALTELLI_MAX_FACTORS, SaltelliDesign, SaltelliRow, rows_per_base, saltelli, saltelli_groups,
    saltelli_skip,
};
pub use sequence::{SOBOL_MAX_DIMS, SobolSequence};
pub use sobol::{PairIndex, SobolIndices, sobol_analyze, sobol_analyze_many};
