//! ISO 8608 road roughness as a displacement power spectral density (docs/model.md §9).
//!
//! The one-sided spatial PSD is G_d(n) = G_d(n0)·(n/n0)^−w with n0 = 0.1 cycle/m. Driven over at
//! constant speed u, n = f/u and the one-sided temporal PSD is G_q(f) = G_d(f/u)/u, which for
//! w = 2 is the G_d(n0) n0² u / f² of docs/model.md §9.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Reference spatial frequency n0 of ISO 8608, cycle/m.
pub const N0_CYCLES_PER_M: f64 = 0.1;

/// ISO 8608's fitted waviness exponent w, used when none is given.
pub const DEFAULT_WAVINESS: f64 = 2.0;

/// Largest accepted waviness; measured roads lie well inside (0, 4].
const MAX_WAVINESS: f64 = 4.0;

/// ISO 8608 road class, A (smoothest) to H.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum RoadClass {
    /// G_d(n0) = 16·10⁻⁶ m³.
    A,
    /// G_d(n0) = 64·10⁻⁶ m³.
    B,
    /// G_d(n0) = 256·10⁻⁶ m³; the docs/model.md §9 road.
    C,
    /// G_d(n0) = 1024·10⁻⁶ m³.
    D,
    /// G_d(n0) = 4096·10⁻⁶ m³.
    E,
    /// G_d(n0) = 16384·10⁻⁶ m³.
    F,
    /// G_d(n0) = 65536·10⁻⁶ m³.
    G,
    /// G_d(n0) = 262144·10⁻⁶ m³.
    H,
}

impl RoadClass {
    /// All classes, smoothest first.
    pub const ALL: [RoadClass; 8] = [
        RoadClass::A,
        RoadClass::B,
        RoadClass::C,
        RoadClass::D,
        RoadClass::E,
        RoadClass::F,
        RoadClass::G,
        RoadClass::H,
    ];

    /// The class letter.
    pub fn name(self) -> &'static str {
        match self {
            RoadClass::A => "A",
            RoadClass::B => "B",
            RoadClass::C => "C",
            RoadClass::D => "D",
            RoadClass::E => "E",
            RoadClass::F => "F",
            RoadClass::G => "G",
            RoadClass::H => "H",
        }
    }

    /// Geometric-mean G_d(n0) of the class, m³ (ISO 8608 Table 1).
    pub fn gd_n0_m3(self) -> f64 {
        match self {
            RoadClass::A => 16e-6,
            RoadClass::B => 64e-6,
            RoadClass::C => 256e-6,
            RoadClass::D => 1024e-6,
            RoadClass::E => 4096e-6,
            RoadClass::F => 16384e-6,
            RoadClass::G => 65536e-6,
            RoadClass::H => 262144e-6,
        }
    }
}

impl fmt::Display for RoadClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A road class name that is not one of [`RoadClass::ALL`].
#[derive(Clone, Debug, Error, PartialEq)]
#[error("unknown ISO 8608 road class `{0}`; valid: A, B, C, D, E, F, G, H (any case)")]
pub struct UnknownRoadClass(pub String);

impl FromStr for RoadClass {
    type Err = UnknownRoadClass;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RoadClass::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| UnknownRoadClass(s.to_string()))
    }
}

/// An input outside the domain of the road PSD.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum RoadError {
    /// G_d(n0) is not finite and positive.
    #[error("road gd_n0_m3 = {value} m³ is invalid; valid range: finite and > 0 m³")]
    GdN0 {
        /// The offending value, m³.
        value: f64,
    },
    /// The waviness exponent is outside (0, 4].
    #[error("road waviness = {value} is invalid; valid range: (0, 4]")]
    Waviness {
        /// The offending value.
        value: f64,
    },
    /// The speed is not finite and positive.
    #[error("speed_m_s = {value} m/s is invalid; valid range: finite and > 0 m/s")]
    Speed {
        /// The offending value, m/s.
        value: f64,
    },
    /// A spatial frequency is not finite and positive (the PSD diverges at n = 0).
    #[error("spatial frequency = {value} cycle/m is invalid; valid range: finite and > 0 cycle/m")]
    SpatialFrequency {
        /// The offending value, cycle/m.
        value: f64,
    },
    /// A temporal frequency is not finite and positive (the PSD diverges at f = 0).
    #[error("frequency f_hz = {value} Hz is invalid; valid range: finite and > 0 Hz")]
    Frequency {
        /// The offending value, Hz.
        value: f64,
    },
    /// A spatial band whose upper edge is not above its lower edge.
    #[error("spatial band {low} to {high} cycle/m is invalid; valid range: high > low")]
    EmptyBand {
        /// Lower edge, cycle/m.
        low: f64,
        /// Upper edge, cycle/m.
        high: f64,
    },
}

/// An ISO 8608 road: the displacement PSD level at n0 and the waviness exponent.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoadProfile {
    /// G_d(n0), one-sided displacement PSD at n0 = 0.1 cycle/m, m³. Default: class C.
    pub gd_n0_m3: f64,
    /// Waviness w, the PSD's slope on log–log axes. Default 2.
    pub waviness: f64,
}

impl Default for RoadProfile {
    fn default() -> Self {
        RoadProfile::from_class(RoadClass::C)
    }
}

impl RoadProfile {
    /// The class's geometric-mean road with the default waviness w = 2.
    pub fn from_class(class: RoadClass) -> Self {
        RoadProfile { gd_n0_m3: class.gd_n0_m3(), waviness: DEFAULT_WAVINESS }
    }

    /// Checks G_d(n0) > 0 and w ∈ (0, 4]; the PSD methods call it, so deserialised or edited
    /// profiles cannot produce a silently wrong spectrum.
    pub fn validate(&self) -> Result<(), RoadError> {
        if !(self.gd_n0_m3.is_finite() && self.gd_n0_m3 > 0.0) {
            return Err(RoadError::GdN0 { value: self.gd_n0_m3 });
        }
        if !(self.waviness > 0.0 && self.waviness <= MAX_WAVINESS) {
            return Err(RoadError::Waviness { value: self.waviness });
        }
        Ok(())
    }

    /// One-sided spatial displacement PSD G_d(n) = G_d(n0)(n/n0)^−w, m³, at spatial frequency
    /// `n_cycles_per_m` > 0.
    pub fn spatial_psd(&self, n_cycles_per_m: f64) -> Result<f64, RoadError> {
        self.validate()?;
        positive_spatial(n_cycles_per_m)?;
        Ok(self.gd_n0_m3 * (n_cycles_per_m / N0_CYCLES_PER_M).powf(-self.waviness))
    }

    /// One-sided temporal displacement PSD G_q(f) = G_d(f/u)/u, m²/Hz, seen by a wheel at
    /// `speed_m_s` > 0 and frequency `f_hz` > 0. For w = 2 it is G_d(n0) n0² u / f².
    pub fn temporal_psd(&self, f_hz: f64, speed_m_s: f64) -> Result<f64, RoadError> {
        if !(f_hz.is_finite() && f_hz > 0.0) {
            return Err(RoadError::Frequency { value: f_hz });
        }
        if !(speed_m_s.is_finite() && speed_m_s > 0.0) {
            return Err(RoadError::Speed { value: speed_m_s });
        }
        Ok(self.spatial_psd(f_hz / speed_m_s)? / speed_m_s)
    }

    /// Profile displacement variance ∫ G_d(n) dn over spatial frequencies `n_low`..`n_high`
    /// (cycle/m), m², in closed form; its square root is the rms height of the band.
    pub fn band_variance_m2(&self, n_low: f64, n_high: f64) -> Result<f64, RoadError> {
        self.validate()?;
        positive_spatial(n_low)?;
        positive_spatial(n_high)?;
        if n_high <= n_low {
            return Err(RoadError::EmptyBand { low: n_low, high: n_high });
        }
        let scale = self.gd_n0_m3 * N0_CYCLES_PER_M;
        let (x_low, x_high) = (n_low / N0_CYCLES_PER_M, n_high / N0_CYCLES_PER_M);
        let exponent = 1.0 - self.waviness;
        Ok(if exponent.abs() < 1e-12 {
            scale * (x_high / x_low).ln()
        } else {
            scale * (x_high.powf(exponent) - x_low.powf(exponent)) / exponent
        })
    }
}

/// Rejects spatial frequencies at which the PSD is undefined.
fn positive_spatial(n_cycles_per_m: f64) -> Result<(), RoadError> {
    if n_cycles_per_m.is_finite() && n_cycles_per_m > 0.0 {
        Ok(())
    } else {
        Err(RoadError::SpatialFrequency { value: n_cycles_per_m })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn class_values_quadruple_from_16e_6() {
        let expected = [16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6, 16384e-6, 65536e-6, 262144e-6];
        for (class, gd) in RoadClass::ALL.into_iter().zip(expected) {
            assert_eq!(class.gd_n0_m3(), gd);
            assert_eq!(RoadProfile::from_class(class).gd_n0_m3, gd);
        }
        let default = RoadProfile::default();
        assert_eq!(default, RoadProfile { gd_n0_m3: 256e-6, waviness: 2.0 });
        assert!(close(default.spatial_psd(N0_CYCLES_PER_M).unwrap(), 256e-6, 1e-15));
    }

    #[test]
    fn temporal_psd_matches_model_spec_closed_form() {
        let road = RoadProfile::default();
        for u in [5.0, 13.9, 30.0] {
            for f in [0.5, 1.0, 4.0, 12.5, 80.0] {
                let closed = 256e-6 * N0_CYCLES_PER_M.powi(2) * u / (f * f);
                assert!(close(road.temporal_psd(f, u).unwrap(), closed, 1e-12), "u {u} f {f}");
            }
        }
    }

    #[test]
    fn temporal_psd_follows_waviness() {
        let road = RoadProfile { waviness: 2.5, ..RoadProfile::from_class(RoadClass::B) };
        let (f, u) = (3.0_f64, 20.0_f64);
        let expected = 64e-6 * N0_CYCLES_PER_M.powf(2.5) * u.powf(1.5) / f.powf(2.5);
        assert!(close(road.temporal_psd(f, u).unwrap(), expected, 1e-12));
    }

    /// Composite Simpson on a log grid, ∫ G_d(n) dn = ∫ G_d(n) n d(ln n).
    fn integrate_spatial(road: &RoadProfile, n_low: f64, n_high: f64) -> f64 {
        let intervals = 2000;
        let (a, b) = (n_low.ln(), n_high.ln());
        let h = (b - a) / f64::from(intervals);
        let g = |x: f64| road.spatial_psd(x.exp()).unwrap() * x.exp();
        let inner: f64 = (1..intervals)
            .map(|i| {
                let weight = if i % 2 == 1 { 4.0 } else { 2.0 };
                weight * g(a + f64::from(i) * h)
            })
            .sum();
        (g(a) + inner + g(b)) * h / 3.0
    }

    #[test]
    fn integrated_spatial_psd_gives_closed_form_variance() {
        let (n_low, n_high) = (0.011, 2.83);
        for waviness in [1.0, 1.5, 2.0, 3.0] {
            let road = RoadProfile { waviness, ..RoadProfile::default() };
            let closed = road.band_variance_m2(n_low, n_high).unwrap();
            let numeric = integrate_spatial(&road, n_low, n_high);
            assert!(close(numeric, closed, 1e-9), "w {waviness}: {numeric} vs {closed}");
        }
        let w2 = RoadProfile::default().band_variance_m2(n_low, n_high).unwrap();
        let w2_closed = 256e-6 * N0_CYCLES_PER_M.powi(2) * (1.0 / n_low - 1.0 / n_high);
        assert!(close(w2, w2_closed, 1e-12));
    }

    #[test]
    fn temporal_band_carries_the_spatial_variance() {
        let road = RoadProfile::default();
        let (u, f_low, f_high) = (13.9, 0.5, 80.0);
        let closed_temporal = 256e-6 * N0_CYCLES_PER_M.powi(2) * u * (1.0 / f_low - 1.0 / f_high);
        let spatial = road.band_variance_m2(f_low / u, f_high / u).unwrap();
        assert!(close(spatial, closed_temporal, 1e-12));
    }

    #[test]
    fn invalid_inputs_are_typed_errors() {
        let road = RoadProfile::default();
        let bad_gd = RoadProfile { gd_n0_m3: -1e-6, ..road };
        assert_eq!(bad_gd.spatial_psd(0.1), Err(RoadError::GdN0 { value: -1e-6 }));
        for waviness in [0.0, 4.5, f64::NAN] {
            let bad = RoadProfile { waviness, ..road };
            assert!(matches!(bad.validate(), Err(RoadError::Waviness { .. })), "w {waviness}");
        }
        assert!(RoadProfile { waviness: 4.0, ..road }.validate().is_ok());
        assert_eq!(road.temporal_psd(1.0, 0.0), Err(RoadError::Speed { value: 0.0 }));
        assert_eq!(road.temporal_psd(0.0, 10.0), Err(RoadError::Frequency { value: 0.0 }));
        assert_eq!(road.spatial_psd(-0.1), Err(RoadError::SpatialFrequency { value: -0.1 }));
        assert_eq!(road.band_variance_m2(0.2, 0.1), Err(RoadError::EmptyBand { low: 0.2, high: 0.1 }));
        let msg = RoadError::Speed { value: -3.0 }.to_string();
        assert!(msg.contains("speed_m_s = -3") && msg.contains("> 0 m/s"), "{msg}");
    }

    #[test]
    fn parse_is_case_insensitive_and_lists_valid_classes() {
        for class in RoadClass::ALL {
            assert_eq!(class.name().to_lowercase().parse::<RoadClass>(), Ok(class));
            assert_eq!(class.to_string().parse::<RoadClass>(), Ok(class));
        }
        let err = "I".parse::<RoadClass>().unwrap_err().to_string();
        assert!(err.contains("`I`") && err.contains("A, B, C, D, E, F, G, H"), "{err}");
    }
}
