//! Wind in W: a constant mean plus turbulence. The turbulence of each axis is the Dryden
//! longitudinal form of MIL-F-8785C, H(s) = sigma sqrt(2L / (pi V)) / (1 + (L/V) s), i.e. a
//! first-order Gauss-Markov process with standard deviation sigma and correlation time L / V.
//! (The second-order lateral and vertical Dryden shapes are not reproduced; every axis uses the
//! first-order form.) V is the air speed, floored at 1 m/s so that hover still decorrelates.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::GustConfig;
use crate::model::Vec3;

/// Air speeds below this are taken as this for the correlation time, m/s.
const MIN_AIRSPEED_M_S: f64 = 1.0;

/// One step of a first-order Gauss-Markov process with stationary standard deviation `sigma`
/// and correlation time `tau` (s), driven by a standard normal sample `white`:
/// x' = a x + sigma sqrt(1 - a^2) n, a = exp(-dt / tau). Exact for any dt.
pub fn gauss_markov_step(x: f64, white: f64, sigma: f64, tau: f64, dt: f64) -> f64 {
    let a = (-dt / tau).exp();
    a * x + sigma * (1.0 - a * a).sqrt() * white
}

/// The wind the plant flies in.
#[derive(Clone, Debug)]
pub struct WindField {
    mean_w: Vec3,
    gusts: GustConfig,
    gust_w: Vec3,
    rng: ChaCha8Rng,
}

impl WindField {
    pub fn new(mean_w_m_s: [f64; 3], gusts: GustConfig, seed: u64) -> WindField {
        WindField {
            mean_w: Vec3::from(mean_w_m_s),
            gusts,
            gust_w: Vec3::zeros(),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// True when there is no wind at all.
    pub fn is_calm(&self) -> bool {
        self.mean_w == Vec3::zeros() && self.gusts.sigma_m_s == 0.0
    }

    /// The wind in W now, m/s.
    pub fn wind_w(&self) -> Vec3 {
        self.mean_w + self.gust_w
    }

    /// Advances the turbulence by dt for a vehicle moving at `airspeed` m/s.
    pub fn step(&mut self, dt: f64, airspeed: f64) {
        if self.gusts.sigma_m_s == 0.0 {
            return;
        }
        let tau = self.gusts.length_m / airspeed.max(MIN_AIRSPEED_M_S);
        for k in 0..3 {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            self.gust_w[k] = gauss_markov_step(self.gust_w[k], n, self.gusts.sigma_m_s, tau, dt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_markov_step_by_hand() {
        // a = e^-0.5; x' = a * 1 + 2 sqrt(1 - e^-1) * 0.5
        let a = (-0.5f64).exp();
        let want = a + 2.0 * (1.0 - a * a).sqrt() * 0.5;
        assert!((gauss_markov_step(1.0, 0.5, 2.0, 2.0, 1.0) - want).abs() < 1e-15);
    }

    #[test]
    fn turbulence_has_the_configured_intensity_and_is_reproducible() {
        let gusts = GustConfig {
            sigma_m_s: 1.5,
            length_m: 5.0,
        };
        let mut w = WindField::new([2.0, 0.0, 0.0], gusts, 7);
        let mut w2 = WindField::new([2.0, 0.0, 0.0], gusts, 7);
        let (mut sum, mut sum_sq, n) = (0.0, 0.0, 400_000);
        for _ in 0..n {
            w.step(0.01, 0.0);
            w2.step(0.01, 0.0);
            let g = w.wind_w().y;
            sum += g;
            sum_sq += g * g;
        }
        assert_eq!(w.wind_w(), w2.wind_w());
        let mean = sum / n as f64;
        let sd = (sum_sq / n as f64 - mean * mean).sqrt();
        // 4000 s of a 5 s correlation time: ~800 independent samples, sd within ~5 %
        assert!((sd - 1.5).abs() < 0.1, "sd {sd}");
        assert!((w.wind_w().x - 2.0).abs() < 10.0);
    }
}
