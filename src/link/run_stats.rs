//! What a SITL run measured: per vehicle ([`RunStats`]) and for a swarm ([`SwarmStats`]).

use super::vehicle::BadInput;

/// What a finished run measured, per vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct RunStats {
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Fraction of wall time this vehicle's sim thread spent computing (the rest it slept for
    /// pacing); shared by the vehicles of one thread.
    pub busy_fraction: f64,
    /// Largest lag of the sim behind `speed` x wall time seen by this vehicle's sim thread after
    /// the first 0.5 s, s of sim time (pacing sleeps make ~0.5-1 ms normal; real time is lost
    /// when it grows).
    pub max_lag_s: f64,
    pub bad_input: BadInput,
    pub datagrams_in: u64,
    pub datagrams_out: u64,
    /// Datagrams the sim had no room for.
    pub dropped_in: u64,
    /// Datagrams refused by the transport: over their sender's budget or oversized.
    pub rate_limited: u64,
    pub dropped_out: u64,
}

impl RunStats {
    /// Achieved speed (sim time / wall time).
    pub fn speed(&self) -> f64 {
        self.sim_time_s / self.wall_time_s.max(1e-9)
    }
    /// How much faster than needed the sim could run: speed / busy fraction.
    pub fn headroom(&self) -> f64 {
        self.speed() / self.busy_fraction.max(1e-9)
    }
}

/// The swarm's figures from its vehicles' [`RunStats`] (what `tiltsim swarm` prints and the
/// swarm bench judges).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwarmStats {
    pub vehicles: usize,
    /// Speed of the slowest vehicle.
    pub slowest_speed: f64,
    /// Largest lag of any sim thread, s.
    pub max_lag_s: f64,
    /// Mean busy fraction of the sim threads, weighted by vehicles.
    pub busy_fraction: f64,
    /// Frames sent per vehicle and wall second, mean.
    pub frames_out_per_s: f64,
    /// Datagrams dropped between threads (queues full), in and out, all vehicles.
    pub dropped: u64,
}

impl SwarmStats {
    pub fn of(stats: &[RunStats]) -> SwarmStats {
        let n = stats.len().max(1) as f64;
        SwarmStats {
            vehicles: stats.len(),
            slowest_speed: stats
                .iter()
                .map(RunStats::speed)
                .fold(f64::INFINITY, f64::min),
            max_lag_s: stats.iter().map(|s| s.max_lag_s).fold(0.0, f64::max),
            busy_fraction: stats.iter().map(|s| s.busy_fraction).sum::<f64>() / n,
            frames_out_per_s: stats
                .iter()
                .map(|s| s.datagrams_out as f64 / s.wall_time_s.max(1e-9))
                .sum::<f64>()
                / n,
            dropped: stats.iter().map(|s| s.dropped_in + s.dropped_out).sum(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(sim_s: f64, lag_s: f64, out: u64, dropped: (u64, u64)) -> RunStats {
        RunStats {
            sim_time_s: sim_s,
            wall_time_s: 10.0,
            busy_fraction: 0.1,
            max_lag_s: lag_s,
            bad_input: BadInput::default(),
            datagrams_in: 0,
            datagrams_out: out,
            dropped_in: dropped.0,
            rate_limited: 0,
            dropped_out: dropped.1,
        }
    }

    #[test]
    fn a_swarm_is_as_slow_as_its_slowest_vehicle() {
        let s = SwarmStats::of(&[run(10.0, 0.002, 4000, (1, 0)), run(9.9, 0.03, 5000, (0, 2))]);
        assert_eq!(s.vehicles, 2);
        assert!((s.slowest_speed - 0.99).abs() < 1e-12);
        assert_eq!((s.max_lag_s, s.dropped), (0.03, 3));
        assert!((s.frames_out_per_s - 450.0).abs() < 1e-9);
    }
}
