//! The inner attitude loop's response, per angle (the laws of `bbmpc.attitude`).
//!
//! First order: `θ̇ = clamp((θ_cmd − θ)/τ, −r, r)` (τ = 0: no lag, r = 0: no rate limit),
//! advanced by the exact lag and then the rate limit. Second order (RotorPy- and
//! Crazyflie-like PD loops): `θ̈ = ωn²·(θ_cmd − θ) − 2ζωn·θ̇` with |θ̇| ≤ r, by
//! semi-implicit Euler (accurate for ωn·h ≪ 1).

/// One first-order step of `h` [s] from `angle` toward `cmd` [rad].
pub fn track(angle: f64, cmd: f64, tau: f64, rate: f64, h: f64) -> f64 {
    FirstOrder::new(tau, rate, h).track(angle, cmd)
}

/// The first-order law over a fixed step, its constants computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrder {
    /// 1 − e^{−h/τ}, the fraction of the error closed in a step (None: no lag).
    lag: Option<f64>,
    /// r·h, the largest step (None: no rate limit).
    limit: Option<f64>,
}

impl FirstOrder {
    /// The law with time constant `tau` [s], rate limit `rate` [rad/s], step `h` [s].
    pub fn new(tau: f64, rate: f64, h: f64) -> Self {
        FirstOrder {
            lag: (tau > 0.0).then(|| -(-h / tau).exp_m1()),
            limit: (rate > 0.0).then_some(rate * h),
        }
    }

    /// One step from `angle` toward `cmd` [rad]: the lag exactly, then the rate limit.
    pub fn track(&self, angle: f64, cmd: f64) -> f64 {
        let err = cmd - angle;
        let mut step = match self.lag {
            Some(f) => err * f,
            None => err,
        };
        if let Some(lim) = self.limit {
            step = (-lim).max(lim.min(step));
        }
        angle + step
    }
}

/// One second-order step of `h` [s]: the new (angle, rate).
pub fn track_second_order(
    angle: f64,
    rate: f64,
    cmd: f64,
    natural_frequency: f64,
    damping: f64,
    max_rate: f64,
    h: f64,
) -> (f64, f64) {
    let acc = natural_frequency * natural_frequency * (cmd - angle)
        - 2.0 * damping * natural_frequency * rate;
    let mut rate = rate + h * acc;
    if max_rate > 0.0 {
        rate = (-max_rate).max(max_rate.min(rate));
    }
    (angle + h * rate, rate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_converges_and_rate_limits() {
        let mut a = 0.0;
        for _ in 0..2048 {
            a = track(a, 0.5, 0.04, 6.0, 1.0 / 2048.0);
        }
        assert!((a - 0.5).abs() < 1e-9);
        // Rate-limited: one step moves at most r·h.
        assert!((track(0.0, 1.0, 0.0, 6.0, 0.01) - 0.06).abs() < 1e-15);
        // No lag, no limit: the command.
        assert_eq!(track(0.1, 0.3, 0.0, 0.0, 0.01), 0.3);
    }

    #[test]
    fn second_order_settles_at_the_command() {
        let (mut a, mut r) = (0.0, 0.0);
        for _ in 0..20_000 {
            (a, r) = track_second_order(a, r, 0.4, 12.5, 0.65, 0.0, 1e-4);
        }
        assert!((a - 0.4).abs() < 1e-6 && r.abs() < 1e-6);
    }
}
