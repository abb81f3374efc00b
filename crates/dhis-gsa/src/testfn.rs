//! Test functions with known sensitivity indices, for validating designs and estimators.

use std::f64::consts::PI;

/// Ishigami parameter `a` (the common choice, Ishigami & Homma 1990).
pub const ISHIGAMI_A: f64 = 7.0;
/// Ishigami parameter `b`.
pub const ISHIGAMI_B: f64 = 0.1;

/// Ishigami function `sin x₁ + a sin² x₂ + b x₃⁴ sin x₁` with `a = 7`, `b = 0.1`, where each
/// `x_i = −π + 2π u_i` maps the unit-cube point `u` onto [−π, π]³.
pub fn ishigami(u: &[f64; 3]) -> f64 {
    let [x1, x2, x3] = u.map(|ui| -PI + 2.0 * PI * ui);
    x1.sin() + ISHIGAMI_A * x2.sin().powi(2) + ISHIGAMI_B * x3.powi(4) * x1.sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ishigami_at_known_points() {
        assert!(ishigami(&[0.5, 0.5, 0.5]).abs() < 1e-12);
        // x = (π/2, π/2, π): 1 + a + b π⁴.
        let want = 1.0 + ISHIGAMI_A + ISHIGAMI_B * PI.powi(4);
        assert!((ishigami(&[0.75, 0.75, 1.0]) - want).abs() < 1e-12);
    }
}
