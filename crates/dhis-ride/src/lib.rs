//! dhis-ride: ride comfort in the frequency domain (docs/model.md §9). Pure functions.
//!
//! [`LinearModel`] linearises the vehicle about straight running, [`FrequencyResponse`]
//! evaluates it at many frequencies from one eigendecomposition, and [`Ride`] integrates the
//! ISO 2631-1 weighted responses to an ISO 8608 road into weighted rms values.

mod eigen;
pub mod filter;
pub mod linear;
pub mod modes;
pub mod response;
pub mod ride;
pub mod road;
pub mod synthetic;
pub mod weighting;

pub use filter::TimeWeighting;
pub use linear::{LinearModel, Output};
pub use modes::{Dof, ModesError, NaturalMode, Symmetry, natural_modes};
pub use response::{FrequencyResponse, ResponseError};
pub use ride::{Mode, PsdPoint, Ride, RideError, RideGrid, RideSettings, RideSigma};
pub use road::{RoadClass, RoadProfile};
pub use synthetic::CosineRoad;
pub use weighting::{AxisFactors, Band, Weighting};

/// Parameter sets the ride tests sweep.
#[cfg(test)]
mod test_sets {
    use dhis_model::{Params, TABLE3};

    /// The defaults and both ends and the middle of every Table 3 range, with a label each.
    pub(crate) fn parameter_sets() -> Vec<(String, Params)> {
        let mut sets = vec![("default".to_string(), Params::default())];
        for t in TABLE3 {
            for v in [t.from, 0.5 * (t.from + t.to), t.to] {
                let mut p = Params::default();
                p.set(t.name, v).unwrap();
                sets.push((format!("{}={v}", t.name), p));
            }
        }
        sets
    }
}
