//! Transition losses derived from the inner loop's attitude response: a rate limit and a
//! first-order lag (closed form in the speed, Gauss–Legendre quadrature in the tilt).

use crate::error::{in_range, Result};
use crate::prediction::phi1;
use crate::transition::LinearLoss;
use crate::{c, Real};

/// The inner loop's attitude response: `θ̇ = clamp((θ_cmd − θ)/τ, −r, r)`.
///
/// `max_rate` r [rad/s] of 0 means unlimited; `time_constant` τ [s] of 0 means no lag.
/// Both zero is the instantaneous-attitude model (no compensation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimitedTransition<T> {
    /// Attitude rate limit [rad/s]; 0 = unlimited.
    pub max_rate: T,
    /// First-order time constant of the attitude response [s]; 0 = none.
    pub time_constant: T,
}

/// 8-point Gauss–Legendre nodes and weights on [−1, 1] (positive half).
#[allow(clippy::excessive_precision)] // the published 16-digit values
const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// How many time constants of the exponential tail count as "transition".
const TAIL_TIME_CONSTANTS: f64 = 5.0;

impl<T: Real> RateLimitedTransition<T> {
    /// Checks the parameters (finite, non-negative).
    pub fn validate(&self) -> Result<()> {
        super::validate_max_rate(self.max_rate)?;
        in_range(
            "time_constant",
            self.time_constant,
            0.0,
            2.0,
            "0 <= time_constant <= 2 s",
        )?;
        Ok(())
    }

    /// The integrands of [`RateLimitedTransition::loss`] at time `s` of the flip, `left`
    /// before its end: (e^{−k·left}·a(s), φ1(k, left)·a(s)). Out of line: unrolled over the
    /// 16 quadrature nodes it cost the firmware ~2 KB (the losses are computed once, at init).
    #[inline(never)]
    fn weighted(&self, step: T, to_tilt: T, accel_scale: T, k: T, left: T, s: T) -> (T, T) {
        let acc = accel_scale * (self.error_at(step, s) - to_tilt).tan_native();
        ((-(k * left)).exp() * acc, phi1(k, left) * acc)
    }

    /// Tilt error θ − θ_cmd at time `s` after a step of size `step` (> 0) in the command.
    fn error_at(&self, step: T, s: T) -> T {
        let (r, tau) = (self.max_rate, self.time_constant);
        let (t1, e1) = self.ramp(step);
        if s <= t1 {
            step - r * s
        } else if tau > T::zero() {
            e1 * (-(s - t1) / tau).exp()
        } else {
            T::zero()
        }
    }

    /// Duration of the rate-limited ramp and the error left when it ends.
    fn ramp(&self, step: T) -> (T, T) {
        let (r, tau) = (self.max_rate, self.time_constant);
        if r <= T::zero() {
            return (T::zero(), step);
        }
        let linear_until = r * tau; // below this error the lag, not the rate limit, governs
        if step > linear_until {
            ((step - linear_until) / r, linear_until)
        } else {
            (T::zero(), step)
        }
    }

    /// See [`crate::AttitudeModel::step_moments`]: the ramp at the rate limit while the
    /// error exceeds `r·τ`, then the exponential tail (exact for this law).
    pub fn step_moments(&self, step: T) -> (T, T) {
        let tau = self.time_constant;
        if step <= T::zero() {
            return (T::zero(), T::zero());
        }
        // The error below which the lag, not the rate limit, sets the pace.
        let knee = if self.max_rate > T::zero() {
            (self.max_rate * tau).min(step)
        } else {
            step
        };
        let ramp = if self.max_rate > T::zero() {
            (step - knee) / self.max_rate
        } else {
            T::zero()
        };
        let half = c::<T>(0.5);
        let m0 = ramp * (step + knee) * half + knee * tau;
        let m1 = step * ramp * ramp * half - self.max_rate * ramp * ramp * ramp / c(3.0)
            + knee * (ramp * tau + tau * tau);
        (m0 / step, m1 / step)
    }

    /// Total modelled duration of a transition of size `step` [rad].
    pub fn duration(&self, step: T) -> T {
        let (t1, _) = self.ramp(step);
        t1 + self.time_constant * c(TAIL_TIME_CONSTANTS)
    }

    /// Losses of a flip from `+from_tilt` to `−to_tilt` [rad] (the accelerate → brake switch
    /// in the direction of motion) for acceleration `accel_scale·tan(θ)` [m/s²] and drag
    /// rate `k` [1/s].
    ///
    /// ```
    /// use bbmpc_core::RateLimitedTransition;
    /// let m = RateLimitedTransition { max_rate: 6.0_f64, time_constant: 0.0 };
    /// let loss = m.loss(0.5, 0.5, 9.81, 1e-9).at(3.0);
    /// // A symmetric ramp lasts 1/6 s; its acceleration integrates to ~zero, so speed is kept.
    /// assert!((loss.dt - 1.0 / 6.0).abs() < 1e-12);
    /// assert!(loss.dv.abs() < 1e-6);
    /// // It covers v·dt = 0.5 m plus a little: the vehicle still accelerates in the first half.
    /// assert!(loss.dx > 0.5 && loss.dx < 0.55);
    /// ```
    pub fn loss(&self, from_tilt: T, to_tilt: T, accel_scale: T, k: T) -> LinearLoss<T> {
        let step = from_tilt + to_tilt;
        if step <= T::zero() || (self.max_rate <= T::zero() && self.time_constant <= T::zero()) {
            return LinearLoss::zero();
        }
        let (t1, _) = self.ramp(step);
        let total = self.duration(step);
        // V = ∫ e^{−k(T−s)} a(s) ds, X = ∫ φ1(T−s) a(s) ds over [0, T], piecewise.
        let mut v_a = T::zero();
        let mut x_a = T::zero();
        for (a, b) in [(T::zero(), t1), (t1, total)] {
            if b <= a {
                continue;
            }
            let half = (b - a) * c(0.5);
            let mid = (a + b) * c(0.5);
            for &(node, weight) in GL8.iter() {
                for sign in [-1.0, 1.0] {
                    let s = mid + half * c(sign * node);
                    let (v, x) = self.weighted(step, to_tilt, accel_scale, k, total - s, s);
                    v_a += half * c::<T>(weight) * v;
                    x_a += half * c::<T>(weight) * x;
                }
            }
        }
        LinearLoss {
            dt: [total, T::zero()],
            dx: [x_a, phi1(k, total)],
            dv: [v_a, (-(k * total)).exp() - T::one()],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transition::TransitionLoss;

    /// Fine explicit (Euler, 10⁶ steps) integration of the tilt response and ẍ = G·tanθ − k·ẋ.
    fn simulate(
        m: &RateLimitedTransition<f64>,
        th: f64,
        g: f64,
        k: f64,
        v0: f64,
    ) -> (f64, f64, f64) {
        let total = m.duration(2.0 * th);
        let n = 1_000_000;
        let h = total / n as f64;
        let (mut theta, mut x, mut v) = (th, 0.0, v0);
        for _ in 0..n {
            let a = g * theta.tan_native() - k * v;
            x += h * v;
            v += h * a;
            let e = -th - theta;
            let mut rate = if m.time_constant > 0.0 {
                e / m.time_constant
            } else {
                e.signum() * 1e12
            };
            if m.max_rate > 0.0 {
                rate = rate.clamp(-m.max_rate, m.max_rate);
            }
            theta = (theta + h * rate).max(-th);
        }
        (total, x, v - v0)
    }

    #[test]
    fn quadrature_matches_integration() {
        for m in [
            RateLimitedTransition {
                max_rate: 6.0,
                time_constant: 0.04,
            },
            RateLimitedTransition {
                max_rate: 6.0,
                time_constant: 0.0,
            },
            RateLimitedTransition {
                max_rate: 0.0,
                time_constant: 0.05,
            },
            RateLimitedTransition {
                max_rate: 2.0,
                time_constant: 0.1,
            },
        ] {
            for &v0 in &[0.0, 2.5, 4.0] {
                let (dt, dx, dv) = simulate(&m, 0.52, 9.81, 1.3, v0);
                let got = m.loss(0.52, 0.52, 9.81, 1.3).at(v0);
                assert!((got.dt - dt).abs() < 1e-12);
                assert!(
                    (got.dx - dx).abs() < 2e-4,
                    "{m:?} v0={v0}: dx {} vs {dx}",
                    got.dx
                );
                assert!(
                    (got.dv - dv).abs() < 2e-4,
                    "{m:?} v0={v0}: dv {} vs {dv}",
                    got.dv
                );
            }
        }
    }

    #[test]
    fn off_is_exactly_zero() {
        let m = RateLimitedTransition {
            max_rate: 0.0_f64,
            time_constant: 0.0,
        };
        assert!(m.loss(0.5, 0.5, 9.81, 1.0).is_zero());
        assert_eq!(LinearLoss::<f64>::zero().at(3.0), TransitionLoss::default());
    }

    /// (∫ê dt, ∫t·ê dt) of the law flown by fine explicit Euler from `step` toward level.
    fn simulated_moments(m: &RateLimitedTransition<f64>, step: f64) -> (f64, f64) {
        let (h, mut th, mut t) = (1e-6, step, 0.0);
        let (mut m0, mut m1) = (0.0, 0.0);
        while t < 3.0 {
            let e = th / step;
            m0 += h * e;
            m1 += h * t * e;
            let mut rate = if m.time_constant > 0.0 {
                -th / m.time_constant
            } else {
                f64::NEG_INFINITY
            };
            if m.max_rate > 0.0 {
                rate = rate.max(-m.max_rate);
            }
            th = (th + h * rate).max(0.0);
            t += h;
        }
        (m0, m1)
    }

    #[test]
    fn step_moments_equal_the_integrated_law() {
        for (rate, tau, step) in [
            (0.0, 0.05, 0.5),
            (6.0, 0.04, 0.5),
            (6.0, 0.0, 0.5),
            (6.0, 0.2, 0.5),
            (8.0, 0.03, 0.1),
        ] {
            let m = RateLimitedTransition {
                max_rate: rate,
                time_constant: tau,
            };
            let (m0, m1) = m.step_moments(step);
            let (s0, s1) = simulated_moments(&m, step);
            assert!(
                (m0 - s0).abs() < 1e-5 * (1.0 + s0 / 1e-3),
                "{rate} {tau}: {m0} vs {s0}"
            );
            assert!(
                (m1 - s1).abs() < 1e-5 * (1.0 + s1 / 1e-4),
                "{rate} {tau}: {m1} vs {s1}"
            );
        }
        assert_eq!(
            RateLimitedTransition {
                max_rate: 6.0,
                time_constant: 0.04
            }
            .step_moments(0.0),
            (0.0, 0.0)
        );
    }
}
