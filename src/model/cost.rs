//! The energy cost H(Omega) of eq. 4.14-4.17 and its gradient, minimised in the null space (4.19).

use std::f64::consts::FRAC_PI_2;

/// How close to the barrier at Omega_min the tan^2 branch is evaluated (rad of its argument),
/// so that the gradient stays finite (and large) at and below Omega_min.
const BARRIER_MARGIN: f64 = 1e-3;

/// Parameters of h(Omega_i) for one rotor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostParams {
    pub k_h1: f64,
    pub k_h2: f64,
    /// Omega_min, (rad/s)^2.
    pub omega_min: f64,
    /// Omega_rest, (rad/s)^2: eq. 4.18, or eq. 5.7 near a surface.
    pub omega_rest: f64,
}

impl CostParams {
    /// (4.16) gamma_1 = pi / (2 (Omega_rest - Omega_min)), (4.17) gamma_2 = -gamma_1 Omega_rest.
    fn gammas(&self) -> (f64, f64) {
        let g1 = FRAC_PI_2 / (self.omega_rest - self.omega_min).max(1e-9);
        (g1, -g1 * self.omega_rest)
    }

    /// Argument of tan in (4.15), kept inside (-pi/2, 0].
    fn tan_argument(&self, omega: f64) -> f64 {
        let (g1, g2) = self.gammas();
        (g1 * omega + g2).max(-FRAC_PI_2 + BARRIER_MARGIN)
    }

    /// (4.15) h(Omega_i).
    pub fn h(&self, omega: f64) -> f64 {
        if omega > self.omega_rest {
            self.k_h2 * (omega - self.omega_rest).powi(2)
        } else {
            self.k_h1 * self.tan_argument(omega).tan().powi(2)
        }
    }

    /// dh/dOmega_i: 2 k_h1 gamma_1 tan(u) sec^2(u) below rest, 2 k_h2 (Omega - Omega_rest) above.
    pub fn dh(&self, omega: f64) -> f64 {
        if omega > self.omega_rest {
            2.0 * self.k_h2 * (omega - self.omega_rest)
        } else {
            let (g1, _) = self.gammas();
            let u = self.tan_argument(omega);
            let c = u.cos();
            2.0 * self.k_h1 * g1 * u.tan() / (c * c)
        }
    }
}

/// (4.14) H(Omega) = sum_i h(Omega_i).
pub fn total_cost(params: &[CostParams], omega_sq: &[f64]) -> f64 {
    params.iter().zip(omega_sq).map(|(p, w)| p.h(*w)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> CostParams {
        CostParams {
            k_h1: 1.0,
            k_h2: 1.0,
            omega_min: 9.0,
            omega_rest: 3270.0,
        }
    }

    #[test]
    fn minimum_is_zero_at_rest_and_cost_grows_both_ways() {
        let p = p();
        assert_eq!(p.h(3270.0), 0.0);
        assert_eq!(p.dh(3270.0), 0.0);
        assert!(p.h(3000.0) > 0.0 && p.dh(3000.0) < 0.0);
        assert!((p.h(3370.0) - 100.0 * 100.0).abs() < 1e-9);
        assert!((p.dh(3370.0) - 200.0).abs() < 1e-9);
    }

    #[test]
    fn barrier_rises_steeply_toward_omega_min() {
        let p = p();
        assert!(p.h(10.0) > 1e5);
        assert!(p.dh(10.0) < -1e3);
        assert!(p.dh(0.0).is_finite() && p.dh(0.0) < p.dh(10.0) + 1e-9);
    }

    #[test]
    fn gradient_matches_finite_difference() {
        let p = p();
        for w in [500.0, 2000.0, 3200.0, 3300.0, 5000.0] {
            let e = 1e-3;
            let fd = (p.h(w + e) - p.h(w - e)) / (2.0 * e);
            assert!(
                (fd - p.dh(w)).abs() < 1e-6 * (1.0 + fd.abs()),
                "{w}: {fd} vs {}",
                p.dh(w)
            );
        }
    }

    #[test]
    fn tan_branch_matches_eq_4_15_by_hand() {
        // Omega = 2000: u = pi/2 (2000 - 3270)/(3270 - 9)
        let p = p();
        let u = FRAC_PI_2 * (2000.0 - 3270.0) / (3270.0 - 9.0);
        assert!((p.h(2000.0) - u.tan().powi(2)).abs() < 1e-12);
    }
}
