//! Typed errors of the crate.

use std::fmt;

/// The value of a rejected argument, kept typed so a caller can inspect it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArgValue {
    /// A count, size or index.
    Int(u64),
    /// A real-valued setting such as a confidence level.
    Float(f64),
}

impl fmt::Display for ArgValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Int(v) => write!(f, "{v}"),
            Self::Float(v) => write!(f, "{v}"),
        }
    }
}

impl From<usize> for ArgValue {
    fn from(v: usize) -> Self {
        Self::Int(v as u64)
    }
}

impl From<u64> for ArgValue {
    fn from(v: u64) -> Self {
        Self::Int(v)
    }
}

impl From<f64> for ArgValue {
    fn from(v: f64) -> Self {
        Self::Float(v)
    }
}

/// Everything that can go wrong when building a design or estimating indices.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GsaError {
    /// An argument lies outside its valid range.
    #[error("argument `{name}` = {value} is invalid: expected {expected}")]
    InvalidArgument {
        /// The argument's name as it appears in the function signature.
        name: &'static str,
        /// The rejected value.
        value: ArgValue,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// More Sobol dimensions were asked for than the embedded direction numbers cover.
    #[error(
        "a Sobol sequence of dimension {requested} was requested; the embedded direction numbers cover {available}"
    )]
    TooManyDimensions {
        /// Requested dimension.
        requested: usize,
        /// Dimensions available (see [`crate::SOBOL_MAX_DIMS`]).
        available: usize,
    },
    /// A Sobol point index beyond the 2^32 points of the 32-bit generator.
    #[error("Sobol point index {index} is beyond the 2^32 points of the 32-bit generator")]
    SequenceExhausted {
        /// The first index that does not exist.
        index: u64,
    },
    /// Two inputs that must have equal lengths do not.
    #[error("{what} has length {actual}, expected {expected}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Length implied by the other inputs.
        expected: usize,
        /// Length given.
        actual: usize,
    },
    /// An input whose length must be a whole number of blocks (base samples, trajectories) is not.
    #[error("{what} has length {len}, which is not a multiple of the block size {block}")]
    NotAMultiple {
        /// Which input.
        what: &'static str,
        /// Length given.
        len: usize,
        /// Rows per base sample (Saltelli) or per trajectory (Morris).
        block: usize,
    },
    /// A model output or input is NaN or infinite; mask such runs as failed instead.
    #[error("{what}[{index}] is not finite")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Position of the first non-finite value (row, or row-major element for a matrix).
        index: usize,
    },
    /// Every retained model output is identical, so variance-based indices are undefined.
    #[error("the model output is constant over all retained rows; Sobol indices are undefined")]
    ConstantOutput,
    /// Too few base samples or trajectories are left to estimate anything.
    #[error("{available} {what} available, at least {required} required")]
    TooFewSamples {
        /// What is being counted.
        what: &'static str,
        /// How many there are.
        available: usize,
        /// How many the estimator needs.
        required: usize,
    },
    /// Runs failed and the caller asked for [`crate::FailurePolicy::Fail`].
    #[error("{count} run(s) failed, the first at row {first_row}")]
    FailedRuns {
        /// Number of failed rows.
        count: usize,
        /// Index of the first failed row.
        first_row: usize,
    },
    /// A Morris step changes a number of factors other than one.
    #[error(
        "step {step} of Morris trajectory {trajectory} changes {changed} factors; each step must change exactly one"
    )]
    NotATrajectory {
        /// Trajectory index (0-based).
        trajectory: usize,
        /// Step index within the trajectory (1..=d).
        step: usize,
        /// Number of factors that changed at that step.
        changed: usize,
    },
    /// A Morris trajectory changes the same factor at two steps.
    #[error(
        "Morris trajectory {trajectory} changes factor {factor} again at step {step}; each factor must change once"
    )]
    RepeatedFactor {
        /// Trajectory index (0-based).
        trajectory: usize,
        /// Step index within the trajectory (1..=d) of the second change.
        step: usize,
        /// Factor index (0-based column).
        factor: usize,
    },
    /// A distribution parameter lies outside its valid range (see [`crate::Distribution`]).
    #[error("{dist} parameter `{parameter}` = {value} is invalid: expected {expected}")]
    InvalidDistribution {
        /// SALib's name of the distribution (`norm`, `truncnorm`, …).
        dist: &'static str,
        /// The parameter's name, as in the [`crate::Distribution`] variant.
        parameter: &'static str,
        /// The rejected value.
        value: f64,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// A distribution name that SALib 1.6.0 does not know.
    #[error("unknown distribution `{name}`: expected one of unif, triang, norm, truncnorm, lognorm, logunif, weibull")]
    UnknownDistribution {
        /// The name given.
        name: String,
    },
    /// A distribution was given the wrong number of parameters (SALib's `bounds` entry).
    #[error("{dist} takes its bounds as {layout}; {actual} value(s) given")]
    DistributionArity {
        /// SALib's name of the distribution.
        dist: &'static str,
        /// The expected layout, e.g. `[lower, upper, mean, std]`.
        layout: &'static str,
        /// Number of values given.
        actual: usize,
    },
    /// A unit-cube coordinate outside [0, 1], or one that an unbounded distribution maps to ±∞
    /// (u = 0 or 1 under `norm`, u = 1 under `lognorm` or `weibull`).
    #[error(
        "row {row}, factor {factor}: u = {u} has no finite value under {dist}; coordinates must lie in [0, 1], \
         and strictly inside it for an unbounded distribution"
    )]
    UnboundedSample {
        /// Row of the design.
        row: usize,
        /// Factor (0-based column).
        factor: usize,
        /// The unit-cube coordinate.
        u: f64,
        /// SALib's name of the factor's distribution.
        dist: &'static str,
    },
    /// RBD-FAST was asked for more harmonics than the sample supports.
    #[error(
        "RBD-FAST with M = {m} harmonics needs 2M < N/2 (the bootstrap resamples N/2 rows); N = {rows} allows M ≤ {max}"
    )]
    TooManyHarmonics {
        /// The interference parameter M requested.
        m: usize,
        /// Number of rows N.
        rows: usize,
        /// Largest M the sample allows.
        max: usize,
    },
    /// An input column is constant, so no sensitivity to it can be estimated from given data.
    #[error("input factor {factor} is constant over all rows")]
    ConstantInput {
        /// Factor (0-based column).
        factor: usize,
    },
    /// The delta method's balanced (or step) resampling found only one populated bin.
    #[error(
        "factor {factor}: only one bin of the {mode} resampling remains after merging sparse bins; \
         the input is too concentrated for the delta method"
    )]
    InsufficientSpread {
        /// Factor (0-based column).
        factor: usize,
        /// The resampling mode, `balanced` or `step`.
        mode: &'static str,
    },
}

/// Builds [`GsaError::InvalidArgument`].
pub(crate) fn invalid(name: &'static str, value: impl Into<ArgValue>, expected: &'static str) -> GsaError {
    GsaError::InvalidArgument { name, value: value.into(), expected }
}
