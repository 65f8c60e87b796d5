//! Simulation time: an integer count of nanoseconds, so that steps add up exactly and runs are
//! bit-for-bit reproducible. The simulation never reads the wall clock.

use std::fmt;

/// Time since the start of the simulation, in nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SimTime(pub u64);

impl SimTime {
    pub const ZERO: SimTime = SimTime(0);

    pub fn from_secs_f64(s: f64) -> SimTime {
        SimTime((s.max(0.0) * 1e9).round() as u64)
    }
    pub fn from_millis(ms: u64) -> SimTime {
        SimTime(ms * 1_000_000)
    }
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }
    pub fn as_micros(self) -> u64 {
        self.0 / 1_000
    }
    pub fn as_millis(self) -> u64 {
        self.0 / 1_000_000
    }
    pub fn saturating_sub(self, other: SimTime) -> SimTime {
        SimTime(self.0.saturating_sub(other.0))
    }
}

impl std::ops::Add<u64> for SimTime {
    type Output = SimTime;
    /// Adds a number of nanoseconds.
    fn add(self, dt_ns: u64) -> SimTime {
        SimTime(self.0 + dt_ns)
    }
}

impl fmt::Display for SimTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.3} s", self.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thousand_millisecond_steps_make_exactly_one_second() {
        let mut t = SimTime::ZERO;
        for _ in 0..1000 {
            t = t + 1_000_000;
        }
        assert_eq!(t, SimTime(1_000_000_000));
        assert_eq!(t.as_secs_f64(), 1.0);
    }
}
