//! Tyre forces (docs/model.md §6).

/// Vertical tyre force, N: F_z0 − k_t (z_u − z_g) − c_t (ż_u − ż_g), clamped at zero.
/// Returns the force and whether the wheel has lifted (the unclamped force was negative).
#[inline]
pub fn vertical(fz0: f64, k_t: f64, c_t: f64, deflection: f64, deflection_rate: f64) -> (f64, bool) {
    let f = fz0 - k_t * deflection - c_t * deflection_rate;
    if f < 0.0 { (0.0, true) } else { (f, false) }
}

/// Dugoff tyre: inputs and result.
#[derive(Clone, Copy, Debug)]
pub struct Dugoff {
    /// Cornering stiffness C_α, N/rad.
    pub c_alpha: f64,
    /// Longitudinal stiffness C_x, N.
    pub c_x: f64,
    /// Friction coefficient μ0.
    pub mu0: f64,
    /// Speed reduction of friction ε_r, s/m.
    pub eps_r: f64,
}

impl Dugoff {
    /// Lateral and longitudinal tyre-frame forces (F_ty, F_tx), N, for vertical load `fz` (N),
    /// slip angle `alpha` (rad), slip ratio `s` and wheel-centre speed `speed` (m/s).
    ///
    /// μ = μ0 (1 − ε_r V √(s² + tan²α)), floored at zero;
    /// λ = μ F_z (1 − s) / (2 √(C_x² s² + C_α² tan²α)); f(λ) = λ(2 − λ) for λ < 1, else 1;
    /// F_ty = C_α tan α f / (1 − s), F_tx = C_x s f / (1 − s).
    #[inline]
    pub fn forces(&self, fz: f64, alpha: f64, s: f64, speed: f64) -> (f64, f64) {
        let tan_a = alpha.tan();
        let slip = (s * s + tan_a * tan_a).sqrt();
        let mu = (self.mu0 * (1.0 - self.eps_r * speed * slip)).max(0.0);
        let demand = (self.c_x * self.c_x * s * s + self.c_alpha * self.c_alpha * tan_a * tan_a).sqrt();
        let f = if demand == 0.0 {
            1.0
        } else {
            let lambda = mu * fz * (1.0 - s) / (2.0 * demand);
            if lambda < 1.0 { lambda * (2.0 - lambda) } else { 1.0 }
        };
        let scale = f / (1.0 - s);
        (self.c_alpha * tan_a * scale, self.c_x * s * scale)
    }
}

impl Dugoff {
    /// Lateral force F_ty, N, for free rolling (s = 0) from the tangent of the slip angle:
    /// the hot-path form of [`Dugoff::forces`], without trigonometric calls.
    #[inline]
    pub fn lateral_free_rolling(&self, fz: f64, tan_alpha: f64, speed: f64) -> f64 {
        let slip = tan_alpha.abs();
        let mu = (self.mu0 * (1.0 - self.eps_r * speed * slip)).max(0.0);
        let demand = self.c_alpha * slip;
        let f = if demand == 0.0 {
            1.0
        } else {
            let lambda = mu * fz / (2.0 * demand);
            if lambda < 1.0 { lambda * (2.0 - lambda) } else { 1.0 }
        };
        self.c_alpha * tan_alpha * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TYRE: Dugoff = Dugoff { c_alpha: 60_000.0, c_x: 80_000.0, mu0: 0.9, eps_r: 0.01 };

    #[test]
    fn linear_below_saturation() {
        // λ = 0.9 (1 − 0.01·13.9·tan 0.005)·4282 / (2·60000·tan 0.005) ≫ 1, so F = C_α tan α.
        let (fy, fx) = TYRE.forces(4282.0, 0.005, 0.0, 13.9);
        assert!((fy - 60_000.0 * 0.005_f64.tan()).abs() < 1e-9);
        assert_eq!(fx, 0.0);
    }

    #[test]
    fn saturated_force_matches_the_closed_form() {
        // α = 0.2 rad at 20 m/s: μ = 0.9 (1 − 0.01·20·tan 0.2), λ = μ F_z / (2 C_α tan α) < 1.
        let (fz, alpha, v) = (3000.0, 0.2_f64, 20.0);
        let t = alpha.tan();
        let mu = 0.9 * (1.0 - 0.01 * v * t);
        let lambda = mu * fz / (2.0 * 60_000.0 * t);
        assert!(lambda < 1.0);
        let expected = 60_000.0 * t * lambda * (2.0 - lambda);
        let (fy, _) = TYRE.forces(fz, alpha, 0.0, v);
        assert!((fy - expected).abs() < 1e-9 * expected);
        // Heavily saturated: the force approaches μ F_z.
        let (fy, _) = TYRE.forces(fz, 1.2, 0.0, 0.0);
        assert!((fy - 0.9 * fz).abs() / (0.9 * fz) < 0.05, "{fy}");
    }

    #[test]
    fn odd_in_slip_angle_and_zero_on_lift() {
        let (a, _) = TYRE.forces(4000.0, 0.07, 0.0, 14.0);
        let (b, _) = TYRE.forces(4000.0, -0.07, 0.0, 14.0);
        assert_eq!(a, -b);
        assert_eq!(TYRE.forces(0.0, 0.07, 0.0, 14.0).0, 0.0);
    }

    #[test]
    fn free_rolling_form_equals_the_general_form() {
        for (fz, alpha, v) in [(4282.0, 0.01, 13.9), (3000.0, -0.2, 20.0), (500.0, 0.6, 5.0), (4000.0, 0.0, 14.0)] {
            let (general, _) = TYRE.forces(fz, alpha, 0.0, v);
            let fast = TYRE.lateral_free_rolling(fz, f64::tan(alpha), v);
            assert!((general - fast).abs() <= 1e-12 * general.abs().max(1.0), "{general} {fast}");
        }
    }

    #[test]
    fn vertical_clamps_and_flags_lift() {
        assert_eq!(vertical(4282.0, 240_000.0, 100.0, 0.01, 0.0), (1882.0, false));
        assert_eq!(vertical(4282.0, 240_000.0, 100.0, 0.02, 0.0), (0.0, true));
    }
}
