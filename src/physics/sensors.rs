//! The IMU: accelerometer (specific force R^T (p_ddot + g e3) in B) and gyro (omega_b in B),
//! each with its own seeded white noise, and an accelerometer bias. Deterministic for a seed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::ImuConfig;
use crate::model::Vec3;

/// One IMU reading, in B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Specific force, m/s^2 (+g on z at rest).
    pub specific_force_b: Vec3,
    /// Angular velocity, rad/s.
    pub omega_b: Vec3,
}

/// Adds bias and noise to the true specific force and rate.
#[derive(Clone, Debug)]
pub struct Imu {
    config: ImuConfig,
    accel_rng: ChaCha8Rng,
    gyro_rng: ChaCha8Rng,
}

/// `x + sigma n` for three standard normal samples n.
fn with_noise(x: Vec3, sigma: f64, rng: &mut ChaCha8Rng) -> Vec3 {
    if sigma == 0.0 {
        return x;
    }
    let mut n = || -> f64 { StandardNormal.sample(rng) };
    x + Vec3::new(n(), n(), n()) * sigma
}

impl Imu {
    pub fn new(config: ImuConfig, accel_seed: u64, gyro_seed: u64) -> Imu {
        Imu {
            config,
            accel_rng: ChaCha8Rng::seed_from_u64(accel_seed),
            gyro_rng: ChaCha8Rng::seed_from_u64(gyro_seed),
        }
    }

    /// True when readings equal the truth.
    pub fn is_ideal(&self) -> bool {
        self.config.accel_bias_m_s2 == [0.0; 3]
            && self.config.accel_noise_m_s2 == 0.0
            && self.config.gyro_noise_rad_s == 0.0
    }

    /// A reading of the true specific force and rate (draws fresh noise).
    pub fn sample(&mut self, specific_force_b: Vec3, omega_b: Vec3) -> ImuSample {
        let biased = specific_force_b + Vec3::from(self.config.accel_bias_m_s2);
        ImuSample {
            specific_force_b: with_noise(biased, self.config.accel_noise_m_s2, &mut self.accel_rng),
            omega_b: with_noise(omega_b, self.config.gyro_noise_rad_s, &mut self.gyro_rng),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_adds_and_noise_has_the_configured_spread() {
        let c = ImuConfig {
            accel_bias_m_s2: [0.1, -0.2, 0.3],
            accel_noise_m_s2: 0.0,
            gyro_noise_rad_s: 0.01,
        };
        let mut imu = Imu::new(c, 1, 2);
        let s = imu.sample(Vec3::new(0.0, 0.0, 9.81), Vec3::zeros());
        assert!((s.specific_force_b - Vec3::new(0.1, -0.2, 10.11)).norm() < 1e-12);
        let n = 100_000;
        let sum_sq: f64 = (0..n)
            .map(|_| imu.sample(Vec3::zeros(), Vec3::zeros()).omega_b.x.powi(2))
            .sum();
        let sd = (sum_sq / n as f64).sqrt();
        assert!((sd - 0.01).abs() < 2e-4, "{sd}");
        assert!(!imu.is_ideal());
        let mut again = Imu::new(c, 1, 2);
        assert_eq!(
            again.sample(Vec3::zeros(), Vec3::zeros()),
            Imu::new(c, 1, 2).sample(Vec3::zeros(), Vec3::zeros())
        );
    }
}
