//! The true actuator states behind the commanded ones: first-order motor lag on every rotor and
//! the faults of one tilt servo (lag, rate limit, backlash, bias). The plant's own rotor speeds
//! and tilts stay what the flight controller commands and believes (and what the log records);
//! these are the values that produce thrust.

use crate::config::TiltServoConfig;
use crate::model::terms::actuator::{backlash, first_order_lag_linear, rate_limited};
use crate::model::{N, Rotors};

/// State of the true actuators.
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorTruth {
    motor_time_constant_s: f64,
    servo: TiltServoConfig,
    /// True squared rotor speeds Omega_i at the end of the last step, (rad/s)^2 (before sag).
    omega_sq_end: Rotors,
    /// Their mean over the last step: what acts during it (second-order accurate hold).
    pub omega_sq: Rotors,
    /// The faulty servo's lagged tilt, its rate-limited tilt and its output after backlash
    /// (before bias), rad.
    servo_lagged: f64,
    servo_driven: f64,
    servo_out: f64,
    /// The output's mean over the last step.
    servo_mean: f64,
}

impl ActuatorTruth {
    pub fn new(
        motor_time_constant_s: f64,
        servo: TiltServoConfig,
        omega_sq: &Rotors,
        alpha: &Rotors,
    ) -> ActuatorTruth {
        let a = servo.rotor.map_or(0.0, |k| alpha[k]);
        ActuatorTruth {
            motor_time_constant_s,
            servo,
            omega_sq_end: *omega_sq,
            omega_sq: *omega_sq,
            servo_lagged: a,
            servo_driven: a,
            servo_out: a,
            servo_mean: a,
        }
    }

    /// Whether the motors lag.
    pub fn motors_lag(&self) -> bool {
        self.motor_time_constant_s > 0.0
    }

    /// The faulty arm, if any servo has a fault that changes its tilt.
    pub fn faulty_arm(&self) -> Option<usize> {
        let s = &self.servo;
        let faulty = s.time_constant_s > 0.0
            || s.rate_limit_rad_s > 0.0
            || s.backlash_rad > 0.0
            || s.bias_rad != 0.0;
        s.rotor.filter(|_| faulty)
    }

    /// The faulty arm's true tilt, rad.
    pub fn servo_tilt(&self) -> f64 {
        self.servo_mean + self.servo.bias_rad
    }

    /// Moves the true states over a step dt in which the commands move linearly from `start` to
    /// `end` (squared speeds, tilts); the acting values are the means over the step.
    pub fn step(&mut self, start: (&Rotors, &Rotors), end: (&Rotors, &Rotors), dt: f64) {
        let tau = self.motor_time_constant_s;
        for i in 0..N {
            let y0 = self.omega_sq_end[i];
            let y1 = first_order_lag_linear(y0, start.0[i], end.0[i], tau, dt);
            self.omega_sq_end[i] = y1;
            self.omega_sq[i] = 0.5 * (y0 + y1);
        }
        if let Some(k) = self.servo.rotor {
            let s = self.servo;
            let before = self.servo_out;
            self.servo_lagged = first_order_lag_linear(
                self.servo_lagged,
                start.1[k],
                end.1[k],
                s.time_constant_s,
                dt,
            );
            self.servo_driven =
                rate_limited(self.servo_driven, self.servo_lagged, s.rate_limit_rad_s, dt);
            self.servo_out = backlash(self.servo_out, self.servo_driven, s.backlash_rad);
            self.servo_mean = 0.5 * (before + self.servo_out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn servo_faults_chain_lag_rate_backlash_bias() {
        let servo = TiltServoConfig {
            rotor: Some(2),
            time_constant_s: 0.0,
            rate_limit_rad_s: 1.0,
            backlash_rad: 0.02,
            bias_rad: 0.05,
        };
        let mut a = ActuatorTruth::new(0.0, servo, &[0.0; N], &[0.0; N]);
        let mut cmd = [0.0; N];
        cmd[2] = 0.5;
        // 0.1 s at 1 rad/s: driven 0.1, backlash leaves 0.09 (mean over the last step 0.0895),
        // bias adds 0.05
        for _ in 0..100 {
            a.step((&[1.0; N], &cmd), (&[1.0; N], &cmd), 1e-3);
        }
        assert!((a.servo_tilt() - (0.0895 + 0.05)).abs() < 1e-12);
        assert_eq!(a.faulty_arm(), Some(2));
        assert_eq!(a.omega_sq, [1.0; N]);
    }
}
