//! Rotor power and energy (eq. 5.11-5.13).

/// (5.12) P_i = tau_mi w_i = c_tau w_i^3 with w_i = sqrt(Omega_i), W.
pub fn rotor_power(c_tau: f64, omega_sq: f64) -> f64 {
    let w = omega_sq.max(0.0).sqrt();
    c_tau * w * w * w
}

/// (5.12) P_tot = sum_i c_tau w_i^3, W.
pub fn total_power(c_tau: f64, omega_sq: &[f64]) -> f64 {
    omega_sq.iter().map(|w| rotor_power(c_tau, *w)).sum()
}

/// (5.13) E = integral of P dt, per rotor and in total, by the trapezoidal rule over each step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EnergyMeter {
    /// Energy of each rotor, J.
    pub per_rotor_j: Vec<f64>,
    /// Sum over the rotors, J.
    pub total_j: f64,
}

impl EnergyMeter {
    pub fn new(n: usize) -> EnergyMeter {
        EnergyMeter {
            per_rotor_j: vec![0.0; n],
            total_j: 0.0,
        }
    }

    /// Adds one step of length `dt` s between squared speeds `before` and `after`.
    pub fn add_step(&mut self, c_tau: f64, before: &[f64], after: &[f64], dt: f64) {
        for ((e, b), a) in self.per_rotor_j.iter_mut().zip(before).zip(after) {
            let de = 0.5 * (rotor_power(c_tau, *b) + rotor_power(c_tau, *a)) * dt;
            *e += de;
            self.total_j += de;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_power_by_hand() {
        // w = sqrt(3270) = 57.18 rad/s, P = 6 c_tau w^3 = 6e-6 * 3270^1.5 = 1.1220 W
        let p = total_power(1e-6, &[3270.0; 6]);
        assert!((p - 6e-6 * 3270f64.powf(1.5)).abs() < 1e-12);
        assert!((p - 1.12196).abs() < 1e-4);
    }

    #[test]
    fn energy_of_constant_power_is_power_times_time() {
        let mut m = EnergyMeter::new(6);
        for _ in 0..1000 {
            m.add_step(1e-6, &[3270.0; 6], &[3270.0; 6], 1e-3);
        }
        assert!((m.total_j - total_power(1e-6, &[3270.0; 6])).abs() < 1e-9);
        assert!((m.per_rotor_j[0] * 6.0 - m.total_j).abs() < 1e-12);
    }
}
