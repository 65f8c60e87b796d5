//! Actuator dynamics of one channel (rotor speed or tilt), one sample at a time: pure functions
//! of the previous true value, the commanded value and the step.

/// First-order lag y' = (u - y) / tau, discretised exactly for a command held over dt:
/// y + (u - y)(1 - exp(-dt / tau)). tau = 0 follows the command.
pub fn first_order_lag(y: f64, u: f64, tau: f64, dt: f64) -> f64 {
    if tau <= 0.0 {
        return u;
    }
    y + (u - y) * (1.0 - (-dt / tau).exp())
}

/// First-order lag over a step in which the command moves linearly from u0 to u1 (first-order
/// hold), exact: y(dt) = a y + (1 - a) u0 + (u1 - u0)(1 - tau (1 - a) / dt), a = exp(-dt / tau).
/// Sampled logs need this form: holding each sample (zero-order hold) would add a delay of half
/// a sample to the lag.
pub fn first_order_lag_linear(y: f64, u0: f64, u1: f64, tau: f64, dt: f64) -> f64 {
    if tau <= 0.0 {
        return u1;
    }
    let a = (-dt / tau).exp();
    a * y + (1.0 - a) * u0 + (u1 - u0) * (1.0 - tau * (1.0 - a) / dt)
}

/// Moves y towards u by at most rate_max dt; rate_max = 0 means no limit.
pub fn rate_limited(y: f64, u: f64, rate_max: f64, dt: f64) -> f64 {
    if rate_max <= 0.0 {
        return u;
    }
    let step = rate_max * dt;
    y + (u - y).clamp(-step, step)
}

/// Backlash (play) of total width w: the output stays until the input has moved w/2 past it,
/// then is dragged along at u -+ w/2.
pub fn backlash(y: f64, u: f64, width: f64) -> f64 {
    let half = 0.5 * width;
    if u - y > half {
        u - half
    } else if y - u > half {
        u + half
    } else {
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_reaches_one_minus_one_over_e_after_one_time_constant() {
        // 100 steps of 1 ms with tau = 0.1 s: 1 - e^-1 of a unit step, exactly (exact discretisation)
        let mut y = 0.0;
        for _ in 0..100 {
            y = first_order_lag(y, 1.0, 0.1, 1e-3);
        }
        assert!((y - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        assert_eq!(first_order_lag(0.3, 1.0, 0.0, 1e-3), 1.0);
    }

    #[test]
    fn linear_hold_lag_matches_the_ramp_response_by_hand() {
        // ramp u = t from y = 0: y(t) = t - tau (1 - e^(-t/tau)); tau = 0.05, over 0.2 s in 20 steps
        let (tau, dt) = (0.05, 0.01);
        let mut y = 0.0;
        for k in 0..20 {
            y = first_order_lag_linear(y, k as f64 * dt, (k + 1) as f64 * dt, tau, dt);
        }
        let hand = 0.2 - tau * (1.0 - (-0.2f64 / tau).exp());
        assert!((y - hand).abs() < 1e-12, "{y} vs {hand}");
        // a constant command reduces to the exact zero-order-hold form
        assert!(
            (first_order_lag_linear(0.0, 1.0, 1.0, 0.1, 0.01)
                - first_order_lag(0.0, 1.0, 0.1, 0.01))
            .abs()
                < 1e-15
        );
    }

    #[test]
    fn rate_limit_moves_at_most_rate_times_dt() {
        assert!((rate_limited(0.0, 1.0, 2.0, 0.01) - 0.02).abs() < 1e-15);
        assert!((rate_limited(0.0, -1.0, 2.0, 0.01) + 0.02).abs() < 1e-15);
        assert_eq!(rate_limited(0.0, 0.01, 2.0, 0.01), 0.01);
        assert_eq!(rate_limited(0.0, 5.0, 0.0, 0.01), 5.0);
    }

    #[test]
    fn backlash_holds_inside_the_play_and_drags_outside() {
        // width 0.1: input 0 -> 0.04 keeps the output at 0; 0.08 drags it to 0.03
        assert_eq!(backlash(0.0, 0.04, 0.1), 0.0);
        assert!((backlash(0.0, 0.08, 0.1) - 0.03).abs() < 1e-15);
        // reversing: from output 0.03 the input must fall below -0.02 before it moves
        assert!((backlash(0.03, -0.01, 0.1) - 0.03).abs() < 1e-15);
        assert!((backlash(0.03, -0.05, 0.1) + 0.0).abs() < 1e-15);
    }
}
