//! A random road profile in time, for time-domain ride simulations: a sum of cosines whose
//! amplitudes follow an ISO 8608 spectrum and whose phases are random with a fixed seed.
//!
//! Lines sit at f_k = k Δf inside the band, each with amplitude √(2 G_q(f_k) Δf) (half the
//! power for the two end lines: the trapezoid rule), so the one-sided PSD of q is G_q in the
//! band and zero outside. Over any window of 1/Δf seconds the
//! lines are orthogonal, so a linear system's rms over such a window equals the
//! frequency-domain integral sampled at the lines.

use std::f64::consts::PI;

use crate::road::{RoadError, RoadProfile};
use crate::weighting::Band;

/// SplitMix64: a small, well-mixed generator, so the road is identical on every platform.
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    /// Uniform on [0, 1), with 53 random bits.
    pub(crate) fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A sum-of-cosines road signal q(t) (m) as seen by a wheel at constant speed.
#[derive(Clone, Debug)]
pub struct CosineRoad {
    /// Line frequencies, Hz.
    pub f_hz: Vec<f64>,
    /// Line amplitudes, m.
    pub amplitude_m: Vec<f64>,
    /// Line phases, rad.
    pub phase_rad: Vec<f64>,
}

impl CosineRoad {
    /// Lines every `df_hz` inside `band` for `road` at `speed_m_s`, phases from `seed`.
    pub fn new(road: &RoadProfile, speed_m_s: f64, band: &Band, df_hz: f64, seed: u64) -> Result<Self, RoadError> {
        let mut rng = SplitMix64(seed);
        let first = (band.low_hz / df_hz).ceil() as u64;
        let last = (band.high_hz / df_hz).floor() as u64;
        let mut out = CosineRoad { f_hz: Vec::new(), amplitude_m: Vec::new(), phase_rad: Vec::new() };
        for k in first..=last {
            let f = k as f64 * df_hz;
            let share = if k == first || k == last { 0.5 } else { 1.0 };
            out.amplitude_m.push((2.0 * road.temporal_psd(f, speed_m_s)? * df_hz * share).sqrt());
            out.f_hz.push(f);
            out.phase_rad.push(2.0 * PI * rng.next_f64());
        }
        Ok(out)
    }

    /// Heights q (m) and rates q̇ (m/s) at t = k dt for k = 0..n, by rotating each line's phasor
    /// one step at a time (one complex multiply per line and sample instead of a cosine).
    pub fn tabulate(&self, dt_s: f64, n: usize) -> Vec<(f64, f64)> {
        let mut table = vec![(0.0, 0.0); n];
        for ((&f, &a), &ph) in self.f_hz.iter().zip(&self.amplitude_m).zip(&self.phase_rad) {
            let w = 2.0 * PI * f;
            let (sin_step, cos_step) = (w * dt_s).sin_cos();
            let (mut s, mut c) = ph.sin_cos();
            for (k, row) in table.iter_mut().enumerate() {
                // Re-anchor now and then so rounding in the rotation cannot accumulate.
                if k % 4096 == 0 {
                    (s, c) = (w * k as f64 * dt_s + ph).sin_cos();
                }
                row.0 += a * c;
                row.1 -= a * w * s;
                (s, c) = (s * cos_step + c * sin_step, c * cos_step - s * sin_step);
            }
        }
        table
    }

    /// The variance of q, m²: Σ a_k²/2.
    pub fn variance_m2(&self) -> f64 {
        self.amplitude_m.iter().map(|a| a * a / 2.0).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_carry_the_band_variance_and_the_table_matches_direct_evaluation() {
        let road = RoadProfile::default();
        let band = Band::default();
        let u = 50.0 / 3.6;
        let r = CosineRoad::new(&road, u, &band, 0.05, 7).unwrap();
        // w = 2: ∫ G_d(n0) n0² u / f² df = G_d(n0) n0² u (1/f_lo − 1/f_hi).
        let exact = road.gd_n0_m3 * 0.01 * u * (1.0 / 0.5 - 1.0 / 80.0);
        assert!((r.variance_m2() - exact).abs() < 3e-3 * exact, "{} vs {exact}", r.variance_m2());
        let table = r.tabulate(1e-3, 10_000);
        let k = 9_999;
        let t = k as f64 * 1e-3;
        let direct: f64 =
            (0..r.f_hz.len()).map(|i| r.amplitude_m[i] * (2.0 * PI * r.f_hz[i] * t + r.phase_rad[i]).cos()).sum();
        assert!((table[k].0 - direct).abs() < 1e-12, "{} vs {direct}", table[k].0);
        // Same seed, same road; another seed, another road.
        assert_eq!(CosineRoad::new(&road, u, &band, 0.05, 7).unwrap().phase_rad, r.phase_rad);
        assert_ne!(CosineRoad::new(&road, u, &band, 0.05, 8).unwrap().phase_rad, r.phase_rad);
    }
}
